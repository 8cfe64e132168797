// The local grasp planner (the paper's section V-A): floating contacts on the current
// reconstruction surface, moved by the field of equation (5) (plane, centre of mass,
// equilateral, area and barrier forces, projected on the tangent plane) towards a planar,
// equilateral grasp, on one surface snapshot at a time. With a HandBarrier the hand's kinematic
// barrier joins the field (hand_barrier.hpp); the two-thread pipeline is pipeline/plan.hpp.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <Eigen/StdVector>
#include <optional>
#include <string>
#include <vector>

#include "visgrasp/recon/surface.hpp"

namespace visgrasp::grasp {

class HandBarrier;

/// How contacts move: continuously inside the grid's quads with a controlled step (ours), or the
/// paper's rule (to the 8-ring node best aligned with f', while |f'| > sigma_f).
enum class PlannerMode { kContinuous, kDiscrete };
const char* ToString(PlannerMode m);

/// A contact floating on the grid: u along the meridian index (wraps at n_m), v along the
/// parallel index in [0, n_p - 1] (the poles are not reached).
struct FloatingContact {
  double u = 0;
  double v = 0;
};

/// Position, outward normal and the two parametric tangents of a floating contact.
struct ContactFrame {
  Eigen::Vector3d position, normal, t_u, t_v;
};
ContactFrame EvaluateContact(const recon::Snapshot& surface, const FloatingContact& c);

/// The grid coordinates of the node nearest to `p` (to seed contacts from world points).
FloatingContact NearestContact(const recon::Snapshot& surface, const Eigen::Vector3d& p);
/// The continuous grid coordinates of the surface point nearest to `p`: from the nearest node,
/// Gauss-Newton steps on the bilinear patches (EvaluateContact) while they bring it nearer, the
/// parallel clamped to the grid (the caps about the grid's poles have no coordinates).
FloatingContact ProjectContact(const recon::Snapshot& surface, const Eigen::Vector3d& p);

struct PlannerOptions {
  double k_plane = 1.0;  ///< k_Pi
  double k_cm = 1.0;     ///< k_cm
  double k_e = 1.0;      ///< k_e
  double k_a = 0.03;     ///< k_a (DESIGN.md "Planner, measured": k_a = 1 swamps the others)
  double k_b = 1.0;      ///< barrier weight (the table; the hand's is HandBarrierOptions::k_b)
  /// Normal alignment (ours, not the paper's): ascends the cosine between each inward normal
  /// and the direction to the contacts' centre, for grasps whose friction cones can balance.
  /// 0.04 by measurement (docs/planner.md, docs/evaluation.md); the paper's preset has 0.
  double k_n = 0.04;
  double sigma_f = 0.002;  ///< convergence threshold on every |f'_i|
  double step = 0.05;      ///< initial step, fraction of the length scale per unit force
  double max_step = 0.5;
  int max_iterations = 2000;
  double table_clearance = 0.01;  ///< m; the support plane repels contacts closer than this
  /// Lengths are divided by this (m) so that plane and centre-of-mass forces are comparable
  /// with the angle (rad) and unit area forces; 0: the surface's mean radius.
  double length_scale = 0;
  PlannerMode mode = PlannerMode::kContinuous;
  /// With a hand: the planning on one snapshot also ends (as kStepCap) once the barrier has
  /// made this many IK solves since it began (0: no cap). A budget that does not depend on the
  /// machine's speed, so the result does not either.
  int max_ik_solves = 0;
  /// With a hand that is not radially symmetric (HandBarrier::hand_shaped), the equilateral
  /// force pulls each angle theta_i towards the hand's own fingertip polygon (the natural
  /// fingertips' angle from contact i's finger to the next one) instead of 2 pi / n_f. The
  /// paper's preset: off (the regular polygon for every hand).
  bool hand_polygon = true;
  /// Continuous mode: a snapshot's planning also ends when no contact has moved more than
  /// stationary_tolerance (m) per iteration for stationary_iterations iterations (the step
  /// control shrinks the step at each reversal, so forces balanced across a barrier's ring end
  /// here rather than below sigma_f). Reported as kStationary.
  double stationary_tolerance = 1e-5;
  int stationary_iterations = 10;
  /// Also kStationary: over each window of metric_window iterations the equilateral error
  /// changed by less than metric_tolerance_deg, the centre-of-mass distance by less than
  /// metric_tolerance_m and the polygon area by less than 0.1 % (0: off).
  int metric_window = 100;
  double metric_tolerance_deg = 0.05;
  double metric_tolerance_m = 5e-5;

  void Validate() const;
  /// The paper's values: every k = 1, sigma_f = 0.002, the discrete 8-ring rule.
  static PlannerOptions Paper();
};

enum class PlanStatus {
  kConverged,         ///< every |f'_i| <= sigma_f
  kStationary,        ///< the contacts stopped moving with some |f'_i| > sigma_f (a balance)
  kStepCap,           ///< the iteration cap came first
  kUnreachable,       ///< converged or not, the hand cannot reach the final floating contacts
  kNoReachableStart,  ///< no placement of the hand reached the initial contacts, nor the final
};
const char* ToString(PlanStatus s);

struct GraspMetrics {
  double equilateral_error_deg = 0;  ///< mean |theta_i - 2 pi / n_f|
  double polygon_area_m2 = 0;        ///< of the contacts projected on the grasp plane
  double com_plane_distance_m = 0;   ///< centre of mass to the grasp plane
  double coplanarity_m = 0;          ///< largest distance of a contact from the grasp plane
  Eigen::Vector3d plane_normal = Eigen::Vector3d::UnitZ();
};

/// Metrics of contact positions around a centre of mass.
GraspMetrics MeasureGrasp(const std::vector<Eigen::Vector3d>& contacts, const Eigen::Vector3d& com,
                          const Eigen::Vector3d& normal_hint);

struct PlannerState {
  std::vector<FloatingContact> contacts;
  std::vector<double> step;  ///< per contact
  std::vector<Eigen::Vector3d> last_force;
  Eigen::Vector3d plane_normal = Eigen::Vector3d::UnitZ();  ///< orientation kept between iterations
  std::vector<std::vector<Eigen::Vector3d>> trace;          ///< every contact position visited
  std::vector<std::vector<Eigen::Vector3d>> trace_normals;  ///< the surface normal there
  /// With a hand: the wrist (palm) pose at each traced iteration (the same for every finger).
  std::vector<Eigen::Isometry3d, Eigen::aligned_allocator<Eigen::Isometry3d>> trace_wrist;
  int iterations = 0;
  /// With a hand: whether the first placement reached every initial floating contact.
  std::optional<bool> initially_reachable;
};

/// Seeds the planner from world points (the preshape's initial grasp) on `surface`.
PlannerState InitialState(const recon::Snapshot& surface,
                          const std::vector<Eigen::Vector3d>& points,
                          const Eigen::Vector3d& plane_normal, const PlannerOptions& options);

struct SnapshotPlan {
  PlanStatus status = PlanStatus::kStepCap;
  bool converged = false;  ///< kConverged or kStationary
  int iterations = 0;
  double max_force = 0;  ///< largest |f'_i| at the end
  GraspMetrics metrics;
  std::vector<Eigen::Vector3d> positions, normals;
};

/// \brief Moves the contacts on one snapshot until every |f'_i| <= sigma_f or the iteration cap.
/// `support_plane` (a, b, c, d; object where a x + b y + c z + d >= 0) repels contacts. With
/// `hand`, the hand is (re)placed for the contacts at the start (a wide search on the first and
/// the final snapshot) and its kinematic barrier acts on every contact.
SnapshotPlan PlanOnSnapshot(const recon::Snapshot& surface, PlannerState& state,
                            const PlannerOptions& options,
                            const std::optional<Eigen::Vector4d>& support_plane = std::nullopt,
                            HandBarrier* hand = nullptr);

}  // namespace visgrasp::grasp
