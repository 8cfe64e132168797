// The hand's surface for pictures (the grasp figure, the browser viewer, the GLB scene): each
// collision shape of the URDF as its convex hull (spheres, cylinders and boxes tessellated; a
// mesh's hull as the simulator collides it; a finger link without collision geometry as its
// capsules), rigid in its link's frame and placed by forward kinematics.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

#include "visgrasp/hand/hand_model.hpp"
#include "visgrasp/mesh/mesh.hpp"

namespace visgrasp::viz {

/// One piece of the hand's surface, rigid in the frame of one link.
struct HandPiece {
  int finger = -1;          ///< -1: the palm
  int link = -1;            ///< the finger's link (hand::Capsule::link); -1 on the palm
  mesh::TriangleMesh mesh;  ///< in that link's frame (the palm frame on the palm)
};

/// The hand's pieces: the palm's collision shapes (or its box), then each finger's shapes (or,
/// for a finger without collision geometry, its capsules). Surfaces sampled every `spacing` m.
std::vector<HandPiece> HandPieces(const hand::HandModel& hand, double spacing = 0.003);

/// Each piece's frame in the world for the palm pose `T_world_palm` and each finger's
/// independent joints `q[f]` (an empty or missing vector: the finger at mid-range).
std::vector<Eigen::Isometry3d> PieceFrames(const hand::HandModel& hand,
                                           const std::vector<HandPiece>& pieces,
                                           const Eigen::Isometry3d& T_world_palm,
                                           const std::vector<Eigen::VectorXd>& q);

/// The pieces placed by PieceFrames, merged into one mesh (world frame).
mesh::TriangleMesh HandSurface(const hand::HandModel& hand, const std::vector<HandPiece>& pieces,
                               const Eigen::Isometry3d& T_world_palm,
                               const std::vector<Eigen::VectorXd>& q);

/// The side a picture of the hand at the grasp is seen from (unit z not added): across the palm's
/// outward normal `away` (world, from the object towards the palm), a little from the palm's
/// side, so that the hand hides little of the contacts. The grasp figure and the viewer add
/// their own share of "from above".
Eigen::Vector3d HandSideDirection(const Eigen::Vector3d& away);

}  // namespace visgrasp::viz
