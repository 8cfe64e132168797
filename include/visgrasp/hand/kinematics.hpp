// Finger kinematics as free functions on (HandModel, HandData): forward kinematics, the
// fingertip position Jacobian, position IK by damped least squares inside the joint limits, the
// singularity and joint-limit margins, collision distances, and the placement of the hand
// relative to a grasp plane. Positions are in the palm frame, metres, unless a name says world.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "visgrasp/hand/hand_model.hpp"

namespace visgrasp::hand {

/// \brief Fingertip position of finger `f`, palm frame, for the finger's independent joint
/// vector `q` (dim Finger::dofs()). Fills `data.frames`.
Eigen::Vector3d FingertipPosition(const HandModel& model, HandData& data, int f,
                                  const Eigen::VectorXd& q);

/// Fingertip position and the 3 x dofs position Jacobian (mimic columns folded in) in `data.J`.
Eigen::Vector3d FingertipJacobian(const HandModel& model, HandData& data, int f,
                                  const Eigen::VectorXd& q);

/// KDL's ChainFkSolverPos_recursive on a KDL chain built from the same finger (a cross-check).
Eigen::Vector3d FingertipPositionKdl(const HandModel& model, int f, const Eigen::VectorXd& q);

enum class IkStatus { kConverged, kUnreachable };
const char* ToString(IkStatus s);

struct IkOptions {
  double tolerance = 1e-4;  ///< m
  int max_iterations = 60;
  int restarts = 8;       ///< deterministic restarts from spread in-limit seeds when stuck
  double damping = 1e-3;  ///< initial lambda (m)

  void Validate() const;
};

struct IkResult {
  IkStatus status = IkStatus::kUnreachable;
  Eigen::VectorXd q;      ///< inside the limits; the best found when unreachable
  double residual_m = 0;  ///< |target - FK(q)|
  int iterations = 0;
};

/// \brief Position IK of finger `f` by our own damped least squares (Levenberg-Marquardt
/// damping, joint limits enforced by clamping and freezing joints pushed against them), warm
/// started from `q0`. Never throws for an unreachable target: it returns kUnreachable. `data` is
/// scratch: its frames and Jacobian afterwards need not be the solution's.
IkResult SolveIk(const HandModel& model, HandData& data, int f, const Eigen::Vector3d& target_palm,
                 const Eigen::VectorXd& q0, const IkOptions& options = {});

/// \brief SolveIk to `options.tolerance`, and where that fails, the result accepted (converged)
/// within `accept` m: a finger with fewer than 3 joints reaches a surface, and a target on it
/// (to a fraction of a millimetre) is reached as closely as the finger can, not merely within
/// the looser tolerance (a solve to `accept` alone stops as soon as it is inside it).
IkResult SolveIkClosest(const HandModel& model, HandData& data, int f,
                        const Eigen::Vector3d& target_palm, const Eigen::VectorXd& q0,
                        const IkOptions& options, double accept);

/// \brief The path along which a finger closes (DESIGN.md "Closing"): the fingertips, palm
/// frame, FK(q0) first, then one per step. From configuration `q0`, moves the fingertip along the
/// unit `direction` (palm frame) in steps of `step` m up to `length` m of advance along it: each
/// step's target is the current fingertip plus step * direction, reached by the damped least
/// squares of SolveIk from the previous configuration. A finger with 3 or more joints follows the
/// straight line; one with fewer follows the nearest path its reachable surface allows. The path
/// stops early (a joint limit) where a step advances along `direction` by less than a quarter of a
/// step, or, for a finger with 3 or more joints, where it leaves the line by more than 0.01 mm.
std::vector<Eigen::Vector3d> TraceClosing(const HandModel& model, HandData& data, int f,
                                          const Eigen::VectorXd& q0,
                                          const Eigen::Vector3d& direction, double length,
                                          double step = 1e-3);

/// sigma_min / sigma_max of the 3 x n fingertip Jacobian (0 when singular; for n < 3 uses the
/// n singular values).
double InverseConditionNumber(const Eigen::Matrix<double, 3, Eigen::Dynamic>& J);

/// The damping of a damped least-squares step.
struct DlsDamping {
  double lambda = 0;  ///< m; constant, or the largest value near a singularity
  /// 0: constant damping. Else the damping grows from 0 as sigma_min / sigma_max of J falls
  /// below this threshold: lambda^2 (1 - (sigma_min / (threshold sigma_max))^2).
  double singular_threshold = 0;
};

/// \brief One damped least-squares step for a fingertip velocity or error `v` (3, palm frame):
/// dq = J^T (J J^T + lambda^2 I)^-1 v, J the 3 x dofs fingertip Jacobian at `q`. Joints at a
/// limit (`lo`, `hi`) that the step would push further out are frozen and the step is taken
/// again once without them. Shared by the IK (SolveIk) and the trajectories' CLIK.
Eigen::VectorXd DampedLeastSquaresStep(Eigen::Matrix<double, 3, Eigen::Dynamic> J,
                                       const Eigen::Vector3d& v, const Eigen::VectorXd& q,
                                       const Eigen::VectorXd& lo, const Eigen::VectorXd& hi,
                                       const DlsDamping& damping);

/// Joint-limit margin in [0, 1]: min over joints of 2 min(q - lo, hi - q) / (hi - lo).
double JointLimitMargin(const Finger& finger, const Eigen::VectorXd& q);

/// World-frame (palm-frame) segments of a finger's capsules at q.
struct PlacedCapsule {
  Eigen::Vector3d a, b;
  double radius;
  int link;
  bool palm_attached = false;  ///< Capsule::palm_attached: skipped by FingerPalmDistance
};
std::vector<PlacedCapsule> PlaceCapsules(const HandModel& model, HandData& data, int f,
                                         const Eigen::VectorXd& q);
/// The same at the configuration of the last FingertipPosition or FingertipJacobian call on
/// `data` for finger f (its frames), without computing them again. (After SolveIk the frames are
/// not the solution's.)
std::vector<PlacedCapsule> PlaceCapsulesAtFrames(const HandModel& model, const HandData& data,
                                                 int f);

/// Smallest surface distance between two fingers' capsules (negative when they overlap), m.
double FingerFingerDistance(const std::vector<PlacedCapsule>& a,
                            const std::vector<PlacedCapsule>& b);
/// The same for fingers fa and fb of `model` (their capsules from PlaceCapsules, in order),
/// without the pairs that touch in every configuration (HandModel::touching_pairs); infinite for
/// two fingers that never touch (HandModel::separate_fingers).
double FingerFingerDistance(const HandModel& model, int fa, const std::vector<PlacedCapsule>& a,
                            int fb, const std::vector<PlacedCapsule>& b);
/// Smallest distance between a finger's capsules and the palm, except the capsules attached to it
/// (of link 0 or 1, with an end within radius + 2 mm of the palm box, or palm_attached).
double FingerPalmDistance(const HandModel& model, const std::vector<PlacedCapsule>& finger);
/// Distance between segments [p0, p1] and [q0, q1].
double SegmentDistance(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1,
                       const Eigen::Vector3d& q0, const Eigen::Vector3d& q1);

/// Workspace extents of a finger: the box of fingertip positions over a joint grid, palm frame.
struct Workspace {
  Eigen::Vector3d min, max;
  double reach_min = 0, reach_max = 0;  ///< distance from the finger base
};
Workspace FingerWorkspace(const HandModel& model, int f, int samples_per_joint = 7);

/// \brief The wrist (palm) pose for a grasp: palm normal along -plane_normal (facing the plane
/// from the side `plane_normal` points to), palm centre on the line through `centre` along the
/// normal at the standoff that puts the fingertips at mid-range on the plane, rotated about the
/// normal so that the chosen fingers' bases best align with the contacts (in their cyclic order).
struct Placement {
  Eigen::Isometry3d T_world_palm = Eigen::Isometry3d::Identity();
  std::vector<int> fingers;  ///< finger index assigned to each contact
  double standoff_m = 0;     ///< palm to grasp plane
};
Placement PlaceHand(const HandModel& model, const std::vector<Eigen::Vector3d>& contacts_world,
                    const Eigen::Vector3d& plane_normal_world, const Eigen::Vector3d& centre_world);

/// \brief The hand's own fingertip polygon (DESIGN.md "Hands that are not radially symmetric"):
/// the fingertips at mid-range (the natural pre-grasp posture) projected on the palm plane, their
/// azimuths about their centroid, measured about -palm_normal (once placed, the grasp plane's
/// normal on the palm's side). `symmetric`: every finger of the hand (not only these) lies
/// within `kSymmetryToleranceDeg` of a regular polygon, so the paper's regular polygon applies.
struct FingertipPolygon {
  std::vector<double> azimuths;         ///< rad, one per entry of `fingers`
  std::vector<Eigen::Vector2d> points;  ///< the natural fingertips in the palm plane, m
  bool symmetric = true;
  int thumb = -1;  ///< the opposed finger of an asymmetric hand (-1: none)
  /// Palm frame: the point placed on the grasp's normal through its centre. The palm box's
  /// centre for a symmetric hand; else moved in the palm plane under the natural fingertips'
  /// centroid.
  Eigen::Vector3d centre_palm = Eigen::Vector3d::Zero();
};
inline constexpr double kSymmetryToleranceDeg = 10.0;
FingertipPolygon HandPolygon(const HandModel& model, const std::vector<int>& fingers);

/// The n_f fingers of a hand to use. A symmetric hand: the n_f whose bases are most evenly spread
/// around the palm (for radial4 with 3 fingers: three of the four). A hand with an opposed thumb:
/// the thumb and the n_f - 1 fingers whose natural fingertips are nearest to its own. Throws if
/// the hand has fewer fingers.
std::vector<int> ChooseFingers(const HandModel& model, int n_f);

}  // namespace visgrasp::hand
