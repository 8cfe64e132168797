// What the fingertip and the full-hand simulations share (internal to the physics module): MuJoCo
// errors as core::Error, a model from MJCF text in a virtual file system, the object's MJCF, and
// the protocol's disturbances from the squeezed state.
#pragma once

#include <mujoco/mujoco.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <chrono>
#include <memory>
#include <string>

#include "visgrasp/mesh/mesh.hpp"
#include "visgrasp/physics/physics.hpp"

namespace visgrasp::physics::internal {

struct ModelDeleter {
  void operator()(mjModel* m) const { mj_deleteModel(m); }
};
struct DataDeleter {
  void operator()(mjData* d) const { mj_deleteData(d); }
};
using ModelPtr = std::unique_ptr<mjModel, ModelDeleter>;
using DataPtr = std::unique_ptr<mjData, DataDeleter>;

std::string Num(double x);
std::string Vec(const Eigen::Vector3d& v);
/// MJCF "w x y z".
std::string Quat(const Eigen::Matrix3d& R);

/// \brief Compiles MJCF text (from memory, through mjVFS; one compile at a time: MuJoCo's
/// compiler keeps its last model in a global). MuJoCo's errors throw core::Error.
ModelPtr LoadModel(const std::string& xml);

/// The MJCF header: options of the protocol (gravity off, elliptic cones, impratio 10, noslip),
/// default friction and condim 4; then `<asset>` with the object's pieces and `extra_assets`.
std::string Header(const ConvexDecomposition& parts, const PhysicsOptions& o,
                   const std::string& extra_assets = "");
/// The object's free body: its pieces, mass and inertia (a box of the mesh's size). `geom_attrs`
/// is added to each of its geoms (collision bits).
std::string ObjectBody(const mesh::TriangleMesh& object, const ConvexDecomposition& parts,
                       const PhysicsOptions& o, const std::string& geom_attrs = "");

/// The object's body and the address of its free joint in qpos.
struct ObjectHandle {
  int body = -1, qpos = -1;
  ObjectHandle(const mjModel* m);
  void Pose(const mjData* d, Eigen::Vector3d* p, Eigen::Quaterniond* q) const;
  /// The bodies whose geoms touch the object now (a contact at distance <= 0), one entry per
  /// contact.
  std::vector<int> TouchingBodies(const mjModel* m, const mjData* d) const;
};

bool Diverged(const mjModel* m, const mjData* d);

/// A result with the options' figures and the object's pieces (Decompose, into `parts`).
PhysicsResult StartResult(const mesh::TriangleMesh& object, HandModelKind model,
                          const PhysicsOptions& o, ConvexDecomposition* parts);

/// \brief After the close and the squeeze: how far they pushed the object from `p_start`
/// (dropped from max_translation_m on, no disturbance tried), else Disturb.
void FromSqueezed(mjModel* m, mjData* d, const ObjectHandle& object, const Eigen::Vector3d& p_start,
                  const PhysicsOptions& o, PhysicsResult& r);

/// \brief The lift-and-shake (PhysicsOptions::shake) from the squeezed state in `d`: gravity
/// on, a lift and a shake along x, y and z, simulated in the hand's frame (the palm and the
/// fingers' servos stay put and the field on every body is gravity minus the hand's
/// acceleration). Fills r.shake; a grasp held so far that fails it is dropped. Leaves gravity off.
void Shake(mjModel* m, mjData* d, const ObjectHandle& object, const PhysicsOptions& o,
           PhysicsResult& r);

/// \brief From the squeezed state in `d` (kept: restored before each direction), a force of
/// disturbance_n on the object along +x, -x, +y, -y, +z, -z for disturbance_s each; fills
/// r.directions and the verdict (held, dropped with the first failing direction, or diverged).
/// The servos keep their targets (the controls of the squeezed state).
void Disturb(const mjModel* m, mjData* d, const ObjectHandle& object, const PhysicsOptions& o,
             PhysicsResult& r);

/// The squeeze's inward forces, one per contact (BalancedSqueeze, else squeeze_n along each
/// normal); sets r.squeeze.
std::vector<Eigen::Vector3d> SqueezeForces(const std::vector<Eigen::Vector3d>& contacts,
                                           const std::vector<Eigen::Vector3d>& normals,
                                           const PhysicsOptions& o, PhysicsResult& r);

double MsSince(std::chrono::steady_clock::time_point t0);

}  // namespace visgrasp::physics::internal
