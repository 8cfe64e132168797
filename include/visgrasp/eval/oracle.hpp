// The oracle grasp: on the true mesh, an exhaustive search for the best grasp of the planner's
// family (n_f contacts equally spaced in angle about the true centre of mass, in a plane
// through it, each fingertip closing along its radial approach onto the surface, contacts a
// margin above the support plane), scored by the Ferrari-Canny epsilon (point contacts with
// friction, L1). eval reports the planned grasp's epsilon against it (epsilon / epsilon*).
#pragma once

#include <functional>

#include <Eigen/Core>
#include <optional>

#include "visgrasp/eval/grasp_quality.hpp"
#include "visgrasp/mesh/mesh.hpp"

namespace visgrasp::eval {

struct OracleOptions {
  int fingers = 3;
  /// Plane normals sampled on the half sphere (Fibonacci spiral): n and -n are one plane.
  int plane_normals = 96;
  /// Rotations of the polygon about each normal, over 2 pi / fingers.
  int rotations = 12;
  /// The sweep is scored with 4-edge cones; its best max(8, 4 refine) are scored again with
  /// `quality`, and the best `refine` of those refined by a local search over the normal and
  /// the rotation.
  int refine = 3;
  /// Contacts at least this far above the support plane, m (the fingers must get under them).
  double table_clearance_m = 0.005;
  QualityOptions quality;
  /// The polygon's family: slot k's angle from slot 0's for a polygon of mean radius r
  /// (grasp::HandBarrier::StartAngles, the hand-shaped polygon); empty: the regular polygon.
  std::function<std::vector<double>(double)> angles;
  void Validate() const;
};

struct OracleGrasp {
  bool found = false;  ///< some candidate had every finger on the surface, above the table
  TrueGrasp grasp;     ///< the best: contacts, true normals, quality (epsilon* when found)
  Eigen::Vector3d plane_normal = Eigen::Vector3d::UnitZ();
  double rotation_rad = 0;  ///< of the first contact about the normal
  int candidates = 0;       ///< grasps evaluated
};

/// \brief The best equilateral planar grasp through the centre of mass of `truth` (a closed
/// mesh, world frame); `support_plane` (a, b, c, d: a x + b y + c z + d >= 0 above the table)
/// when known. Deterministic. Throws core::Error for invalid options or an empty mesh.
OracleGrasp BestEquilateralGrasp(const mesh::TriangleMesh& truth,
                                 const std::optional<Eigen::Vector4d>& support_plane,
                                 const OracleOptions& options = {});

}  // namespace visgrasp::eval
