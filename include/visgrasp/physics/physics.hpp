// Physics validation of a planned grasp (DESIGN.md "Physics"): does it hold the object? MuJoCo
// (Debian's 2.2.2) simulates the object, as a convex decomposition (V-HACD 4.1), held by
// fingertip spheres on position servos: the grasp is approached along each contact's inward
// normal, squeezed, then disturbed along +-x, +-y, +-z, each from the same squeezed state, as the
// field's benchmarks (BODex, DexGraspNet) do.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "visgrasp/hand/hand_model.hpp"
#include "visgrasp/mesh/mesh.hpp"

namespace visgrasp::physics {

/// The object as convex pieces (V-HACD), each a set of hull vertices (world frame).
struct ConvexDecomposition {
  std::vector<std::vector<Eigen::Vector3d>> hulls;
  /// How far the hulls stand out of the mesh, m: the distance to it of their face centres that
  /// lie outside it (0 inside), area-weighted mean and largest. A single hull fills every cavity.
  double mean_distance_m = 0, max_distance_m = 0;
  double time_ms = 0;  ///< of the decomposition (0 when it came from the cache)
  bool cached = false;
  bool convex = false;  ///< the mesh filled its convex hull (DecompositionOptions::convex_fraction)
};

struct DecompositionOptions {
  int max_hulls = 16;
  int resolution = 100000;  ///< voxels
  int max_vertices_per_hull = 64;
  /// A mesh whose volume is at least this fraction of its convex hull's is that hull (one
  /// piece, no V-HACD: a box, a can, a bottle without its neck's waist).
  double convex_fraction = 0.97;
  void Validate() const;
};

/// \brief The convex pieces of a closed mesh: its convex hull when it fills it, else V-HACD's
/// decomposition. Cached in the process by the mesh's content
/// (vertices, triangles) and the options, so that a batch decomposes each object once.
/// Thread-safe. Throws core::Error for an empty mesh or a failed decomposition.
ConvexDecomposition Decompose(const mesh::TriangleMesh& mesh,
                              const DecompositionOptions& options = {});

enum class HandModelKind { kFingertips, kFull };
const char* ToString(HandModelKind k);

struct PhysicsOptions {
  HandModelKind model = HandModelKind::kFingertips;
  double mass_kg = 0.1;        ///< of the object
  double mu = 0.5;             ///< sliding friction, every contact
  double torsional_m = 0.005;  ///< torsional friction (condim 4), m
  double timestep_s = 0.002;
  double tip_radius_m = 0.008;  ///< the fingertip spheres, when the hand's are not given
  double approach_m = 0.02;     ///< pregrasp: this far out along each contact's normal
  double approach_s = 0.3;      ///< time of the approach to the contacts (sets the speed)
  /// Fingertip model: the guarded close goes on past the planned grasp along the inward normal
  /// by up to this until the sphere touches (the full hand follows its planned path's close).
  double close_overshoot_m = 0.02;
  double squeeze_n = 3.0;  ///< per finger on average, ramped over squeeze_s
  /// The squeeze's forces balance (BalancedSqueeze, inside cones of balance_mu_fraction * mu);
  /// false, or when no balanced set exists: squeeze_n along each contact's normal.
  bool balanced_squeeze = true;
  double balance_mu_fraction = 0.5;
  double squeeze_s = 0.3;
  double settle_s = 0.2;  ///< after the squeeze, before the disturbances
  /// N/m, the fingertip position servos; the full hand's joint servos have this stiffness at
  /// the fingertip (kp = servo_kp * the tip's distance from the joint axis squared).
  double servo_kp = 1000;
  double disturbance_n = 1.0;  ///< force on the object's centre of mass along each axis
  double disturbance_s = 1.0;
  double max_translation_m = 0.02;   ///< held: the object moves less than this ...
  double max_rotation_deg = 15;      ///< ... and turns less than this, in every direction
  double max_penetration_m = 0.003;  ///< an initial penetration above this is a failure
  /// The optional lift-and-shake, after the disturbances from the squeezed state: gravity on
  /// (ramped in over 0.2 s, then 0.2 s hanging), a lift of lift_m over lift_s (accelerating up
  /// half the time, braking the other half), then the hand shaken sinusoidally along x, y and z
  /// in turn (shake_amplitude_m, shake_hz, shake_periods each). Held when the object never
  /// moves max_translation_m or turns max_rotation_deg from its squeezed pose in the hand.
  bool shake = false;
  double gravity_mps2 = 9.81;
  double lift_m = 0.1;
  double lift_s = 0.5;
  double shake_amplitude_m = 0.02;
  double shake_hz = 2;
  double shake_periods = 2;
  DecompositionOptions decomposition;
  void Validate() const;
};

/// The lift-and-shake's outcome (PhysicsOptions::shake).
struct ShakeResult {
  bool held = true;
  /// The most the object moved and turned in the hand from its squeezed pose, over every phase.
  double translation_m = 0, rotation_deg = 0;
  std::string failed_in;  ///< the first phase that moved it past the limits ("" when held)
};

struct DirectionResult {
  std::string axis;  ///< "+x", "-x", ...
  /// Of the object at the end of the disturbance, from its squeezed pose.
  double translation_m = 0, rotation_deg = 0;
  bool held = false;
};

enum class PhysicsVerdict { kHeld, kDropped, kPenetration, kDiverged };
const char* ToString(PhysicsVerdict v);

struct PhysicsResult {
  PhysicsVerdict verdict = PhysicsVerdict::kDropped;
  bool success() const { return verdict == PhysicsVerdict::kHeld; }
  std::string reason;  ///< for a failure: which direction, how far; the penetration; the warning
  HandModelKind model = HandModelKind::kFingertips;
  double mu = 0.5, mass_kg = 0.1;
  std::vector<DirectionResult> directions;
  std::optional<ShakeResult> shake;  ///< with PhysicsOptions::shake, when it ran
  double initial_penetration_m = 0;  ///< the largest, fingertip spheres at the planned grasp
  std::vector<double> tip_radii_m;   ///< fingertip model: the spheres' radii, per contact
  /// Of the object during the approach and squeeze, m: from max_translation_m on the grasp
  /// pushes the object away and is not held (no disturbance is tried).
  double squeeze_translation_m = 0;
  std::string squeeze;  ///< "balanced" or "equal" (and why)
  int hulls = 0;
  double hull_mean_distance_m = 0;
  /// Full hand model: per finger used, where it met the object while closing ("" when it closed
  /// on nothing) and the posture of the fingers the grasp does not use.
  std::vector<std::string> touched_links;
  std::string unused_fingers;
  double sim_time_ms = 0;  ///< the simulations (the decomposition not included)
  double decomposition_ms = 0;
};

/// \brief Simulates fingertip contacts (world positions on `object` and outward normals) holding
/// `object` (a closed mesh, world frame, z up; gravity is off). Bad options or input throw
/// core::Error; a MuJoCo error is a core::Error, never an exit. Deterministic. `tip_radii`: the
/// sphere of each contact's fingertip (hand::Finger::tip_radius); empty: options.tip_radius_m.
PhysicsResult SimulateGrasp(const mesh::TriangleMesh& object,
                            const std::vector<Eigen::Vector3d>& contacts,
                            const std::vector<Eigen::Vector3d>& normals,
                            const PhysicsOptions& options = {},
                            const std::vector<double>& tip_radii = {});

/// \brief Internal forces of a grasp (a grasp force optimisation): inward contact forces, inside
/// friction cones of `mu` (8 edges), that balance in force and torque, each with a normal part
/// of at least 1, the least in total (a linear program, cddlib), scaled to `mean_force` normal
/// force per contact on average. Empty when no such set exists (the contacts cannot squeeze the
/// object without pushing it: not force closure with `mu`). `normals` outward.
std::optional<std::vector<Eigen::Vector3d>> BalancedSqueeze(
    const std::vector<Eigen::Vector3d>& contacts, const std::vector<Eigen::Vector3d>& normals,
    double mu, double mean_force);

/// One finger of a planned hand grasp, for the full hand model.
struct FingerGrasp {
  int finger = 0;             ///< index into HandModel::fingers
  Eigen::VectorXd q_contact;  ///< its independent joints at the planned contact
  /// The fingertip path (world): approach start, ..., the contact (contact_index), ..., the end
  /// of the close past it (grasp::FingerClosing::path).
  std::vector<Eigen::Vector3d> path;
  size_t contact_index = 0;
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  ///< outward, world, at the contact
};

struct HandGrasp {
  Eigen::Isometry3d T_world_palm = Eigen::Isometry3d::Identity();
  std::vector<FingerGrasp> fingers;
  /// Fingers not used, at the posture the planner parked them at (grasp::HandCheck::parked:
  /// finger index, independent joints); a finger neither used nor here is parked by the
  /// simulation at its posture farthest from the object.
  std::vector<std::pair<int, Eigen::VectorXd>> parked;
};

/// \brief The whole hand (its URDF collision geometry, a position servo per independent joint,
/// mimic joints as equality constraints, joint damping and armature) with its palm welded at the
/// planned wrist pose: each used finger follows its planned path from the approach start and
/// stops where any of its links meets the object (the guarded close of the trajectory), then
/// squeezes with squeeze_n at its fingertip along the contact's inward normal; the fingers the
/// grasp does not use are held at HandGrasp::parked's postures (the planner's), else parked at
/// the posture farthest from the object. Then the disturbances,
/// as SimulateGrasp. Links of the hand do not collide with each other (the planner checks that).
PhysicsResult SimulateHandGrasp(const mesh::TriangleMesh& object, const hand::HandModel& hand,
                                const HandGrasp& grasp, const PhysicsOptions& options = {});

}  // namespace visgrasp::physics
