// Hand models from URDF: the fingers as kinematic chains from the palm to their tips (with joint
// limits and mimic joints, which KDL ignores), their collision capsules, and a HandData
// workspace for the kinematics of kinematics.hpp. HandModel is read-only and shared; HandData
// belongs to one thread.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace visgrasp::hand {

enum class JointType { kRevolute, kContinuous, kPrismatic };

/// One movable joint of a finger chain, in the frame of its parent link.
struct Joint {
  std::string name;
  JointType type = JointType::kRevolute;
  Eigen::Isometry3d origin =
      Eigen::Isometry3d::Identity();  ///< parent link (after fixed joints) -> joint frame
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();  ///< unit, joint frame
  double lower = 0, upper = 0;                      ///< rad or m
  double velocity = 0;                              ///< rad/s or m/s; 0 when the URDF gives none
  bool has_limits = false;
  /// Mimic: q = multiplier * q[mimic_of] + offset, mimic_of an index into this finger's joints
  /// (-1: independent).
  int mimic_of = -1;
  double multiplier = 1, offset = 0;
};

/// A capsule (segment a-b with a radius) rigidly attached to a finger link, in that link's frame
/// (link k = the frame after joint k). A sphere is a capsule with a = b.
struct Capsule {
  int link = 0;
  Eigen::Vector3d a = Eigen::Vector3d::Zero(), b = Eigen::Vector3d::Zero();
  double radius = 0.01;
  /// Within 2 mm of the palm box in every sampled configuration of its finger (a knuckle or a
  /// metacarpal inside the palm): MoveIt's "always in collision" pair, not a collision.
  bool palm_attached = false;
};

/// A piece of the URDF's collision geometry, kept as it is (the capsules above approximate it for
/// the planner; the physics simulator's full hand model uses these).
struct CollisionShape {
  enum class Kind { kSphere, kCylinder, kBox, kMesh };
  Kind kind = Kind::kSphere;
  int link = -1;  ///< finger link index (as Capsule::link); -1 on the palm
  Eigen::Isometry3d origin = Eigen::Isometry3d::Identity();  ///< in the link (or palm) frame
  /// Sphere: radius; cylinder: radius, length (along z); box: full sizes x, y, z.
  Eigen::Vector3d size = Eigen::Vector3d::Zero();
  /// A mesh: the vertices of its convex hull (scaled; frame `origin`), as the simulator collides.
  std::vector<Eigen::Vector3d> hull;
  std::string file;  ///< a mesh's file
};

/// A finger: the movable joints from the palm to the tip link, the tip point in the tip link.
struct Finger {
  std::string name;  ///< the tip link's name
  std::string tip_link;
  std::vector<Joint> joints;
  std::vector<int> independent;  ///< indices of the joints that are not mimics (the finger's dofs)
  Eigen::Isometry3d tip_origin =
      Eigen::Isometry3d::Identity();                    ///< last joint frame -> tip link frame
  Eigen::Vector3d tip_point = Eigen::Vector3d::Zero();  ///< fingertip, tip link frame
  /// The fingertip's radius, m: the collision sphere's radius when the tip point is a sphere's
  /// centre, else the radius of the cylinder or half the smallest side of the box or mesh it is
  /// the centre of; for a tip link without geometry (a frame at the end of the finger), that of
  /// the last link's shape nearest to the tip point. 0 when there is none (the physics
  /// simulator's fingertip model then uses its default).
  double tip_radius = 0;
  std::vector<Capsule> capsules;
  std::vector<CollisionShape> shapes;  ///< the URDF's collision geometry of the finger's links
  /// The finger's base point in the palm frame (the first joint's origin).
  Eigen::Vector3d base_palm = Eigen::Vector3d::Zero();

  int dofs() const { return static_cast<int>(independent.size()); }
  /// Limits of the independent joints.
  Eigen::VectorXd Lower() const;
  Eigen::VectorXd Upper() const;
  Eigen::VectorXd MidRange() const;
  /// The postures a finger the grasp does not use may be parked at, by name: "zero" (its zero
  /// pose clamped to the limits), "lower", "upper" and "mid" (MidRange).
  std::vector<std::pair<std::string, Eigen::VectorXd>> ParkingPostures() const;
  /// The full joint vector (mimics filled in) from the independent one.
  Eigen::VectorXd Expand(const Eigen::VectorXd& q) const;
  /// Joint k's entry of Expand(q), without building the vector.
  double JointValue(const Eigen::VectorXd& q, int k) const;
  /// The index of joint j in the independent vector (-1: a mimic).
  int Slot(int j) const;
};

/// The palm in the palm frame: the box bounding its collision shapes, and the convex hull of
/// those shapes, which the hand's checks measure (a finger's distance to the palm, the palm in
/// the object or under the table). A round palm such as the Barrett hand's fills only part of its
/// box: a finger beside a corner of the box can be centimetres from the palm itself.
struct PalmBox {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  Eigen::Vector3d half_extents = Eigen::Vector3d::Zero();
  bool valid = false;
  /// The convex hull (qhull) of the palm's collision shapes (mesh hulls, box corners, spheres
  /// and cylinders by circumscribed polygons): its vertices and outward triangles. Empty without
  /// palm geometry, or when the shapes are flat: the box stands in.
  std::vector<Eigen::Vector3d> hull_vertices;
  std::vector<std::array<int, 3>> hull_triangles;
  /// The hull's supporting planes in kDopDirections fixed directions (a k-DOP), the box's six
  /// among them: row k a unit outward normal n_k and its offset d_k, n_k.x + d_k <= 0 on the hull.
  Eigen::MatrixX3d dop_normals;
  Eigen::VectorXd dop_offsets;
  static constexpr int kDopDirections = 70;
  bool has_hull() const { return !hull_triangles.empty(); }
  /// A lower bound on a palm-frame point's distance to the hull, fast enough for every margin
  /// the barrier evaluates: the larger of its Euclidean distance to the box and its largest
  /// distance over the k-DOP's planes (exact off a face of the box or of the k-DOP; within a few
  /// millimetres of the hull's distance beside a round palm); 0 inside the box and the k-DOP.
  /// Without a hull, the box's signed distance (negative inside).
  double SignedDistance(const Eigen::Vector3d& p) const;
  /// The hull's volume (mesh::Volume of its triangles), m^3; 0 without a hull.
  double HullVolume() const;
  /// Points on the hull's surface (else the box's) at most about `spacing` apart, and its
  /// vertices (else the box's corners).
  std::vector<Eigen::Vector3d> SurfacePoints(double spacing) const;
  std::vector<Eigen::Vector3d> Corners() const;
};

/// Where the fingertip point of a finger comes from.
enum class TipPoint {
  kAuto,  ///< collision sphere centre, else collision mesh/box centre farthest out, else origin
  kLinkOrigin,       ///< the tip link's origin
  kCollisionSphere,  ///< the centre of the tip link's collision sphere (error if none)
};

struct HandOptions {
  std::string palm_link;  ///< empty: the URDF's root link
  /// Empty: found automatically. Leaves are grouped by the last movable joint above them (one
  /// finger may end in several leaves: a tip frame, a sensor); a group whose last joint also
  /// moves other groups (a wrist) or that has no movable joint (a sensor on the palm) is not a
  /// finger; the tip of a group is its leaf with a collision sphere, else the farthest one.
  std::vector<std::string> finger_tips;
  TipPoint tip_point = TipPoint::kAuto;
  double default_capsule_radius = 0.01;  ///< m, for links without collision geometry
  bool require_limits = true;            ///< revolute/prismatic joints must have limits
};

/// Why a leaf link of the URDF was or was not taken as a fingertip (automatic discovery).
struct LeafReport {
  std::string link;
  bool finger = false;
  std::string reason;
};

/// Two capsules of two fingers (finger, index in Finger::capsules; finger_a < finger_b) that
/// overlap in every pair of the fingers' sampled configurations: MoveIt's "always in collision"
/// pair, not a collision (FingerFingerDistance with the model skips it).
struct CapsulePair {
  int finger_a = 0, capsule_a = 0, finger_b = 0, capsule_b = 0;
};

/// \brief A hand: palm frame = the palm link's frame; fingers in URDF order of their tips.
struct HandModel {
  std::string name;
  std::string source;  ///< the URDF file
  /// The palm link: given (HandOptions::palm_link), else the deepest link that every finger
  /// hangs from (joints above it, such as a wrist, belong to the arm).
  std::string palm_link;
  std::vector<Finger> fingers;
  /// Every leaf link of the URDF and whether it was taken as a fingertip, with the reason (with
  /// HandOptions::finger_tips given: those, "named").
  std::vector<LeafReport> leaves;
  PalmBox palm;
  std::vector<CollisionShape> palm_shapes;  ///< the URDF's collision geometry of the palm (frame)
  /// The palm's outward normal (towards the fingers' workspace), palm frame: the mean direction
  /// from the palm centre to the fingertips at mid-range.
  Eigen::Vector3d palm_normal = Eigen::Vector3d::UnitZ();
  std::vector<CapsulePair> touching_pairs;
  /// Pairs of fingers (a < b) that never touch: each turns about one axis (no spread joint),
  /// the two axes within 10 degrees, and their links' collision geometry, projected on the mean
  /// axis over every sampled configuration, lies in two slabs at least 1 mm apart (side by side
  /// fingers such as the Ability hand's, whose capsules overlap). MoveIt's "never in collision"
  /// pair: FingerFingerDistance with the model skips it.
  std::vector<std::pair<int, int>> separate_fingers;

  size_t size() const { return fingers.size(); }
  /// Fingers fa and fb never touch (either order; separate_fingers).
  bool Separate(int fa, int fb) const;
  /// Capsule ca of finger fa and capsule cb of finger fb are a touching pair (either order).
  bool Touching(int fa, int ca, int fb, int cb) const;
};

/// \brief Parses a URDF file (urdfdom) into a HandModel (our own converter; KDL chains are built
/// from the same segments for cross-checks). Throws core::Error naming the file and the problem:
/// malformed URDF, no finger found, a named fingertip link that does not exist, a joint without
/// limits where limits are required.
HandModel LoadHand(const std::string& urdf_path, const HandOptions& options = {});
HandModel LoadHandFromString(const std::string& urdf_xml, const std::string& source,
                             const HandOptions& options = {});

/// Points on a collision shape's surface in its link (or palm) frame: a mesh's hull vertices; a
/// sphere's, cylinder's or box's surface on a grid of about `spacing` m (corners and edges
/// included). Their convex hull is the shape (all four kinds are convex).
std::vector<Eigen::Vector3d> ShapeSurfacePoints(const CollisionShape& shape,
                                                double spacing = 0.003);

/// A shipped hand name ("radial3", "radial4") or a URDF file. Shipped hands are looked up in the
/// data folder (VISGRASP_DATA_DIR, or the source tree's data/).
HandModel LoadHandByName(const std::string& name_or_path, const HandOptions& options = {});

/// Names of the hands shipped in data/hands.
std::vector<std::string> ShippedHandNames();

/// Per-thread workspace for the kinematics: joint frames of one finger, its Jacobian.
struct HandData {
  std::vector<Eigen::Isometry3d> frames;  ///< after each joint, palm frame
  Eigen::Matrix<double, 3, Eigen::Dynamic> J_full;
  Eigen::Matrix<double, 3, Eigen::Dynamic> J;
  /// SolveIk's memo: the fingertip and Jacobian of the last configuration a descent started
  /// from (warm starts repeat it: the barrier's ring starts eight solves from one solution).
  int start_finger = -1;
  Eigen::VectorXd start_q;
  Eigen::Vector3d start_p = Eigen::Vector3d::Zero();
  Eigen::Matrix<double, 3, Eigen::Dynamic> start_J;
  explicit HandData(const HandModel& model);
};

}  // namespace visgrasp::hand
