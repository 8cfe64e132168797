// The local grasp planner (the paper's section V-A): floating contacts on the current
// reconstruction surface, moved by the field of equation (5) (plane, centre of mass,
// equilateral, area and barrier forces, projected on the tangent plane) towards a planar,
// equilateral grasp. This first part works on one surface snapshot, without the hand's
// kinematic barriers; the hand barriers and the two-thread pipeline build on it.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "visgrasp/recon/surface.hpp"

namespace visgrasp::grasp {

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

struct PlannerOptions {
  double k_plane = 1.0;    ///< k_Pi
  double k_cm = 1.0;       ///< k_cm
  double k_e = 1.0;        ///< k_e
  double k_a = 0.03;       ///< k_a (DESIGN.md "Planner, measured": k_a = 1 swamps the others)
  double k_b = 1.0;        ///< barrier weight (the table)
  double sigma_f = 0.002;  ///< convergence threshold on every |f'_i|
  double step = 0.05;      ///< initial step, fraction of the length scale per unit force
  double max_step = 0.5;
  int max_iterations = 2000;
  double table_clearance = 0.01;  ///< m; the support plane repels contacts closer than this
  /// Lengths are divided by this (m) so that plane and centre-of-mass forces are comparable
  /// with the angle (rad) and unit area forces; 0: the surface's mean radius.
  double length_scale = 0;

  void Validate() const;
};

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
  int iterations = 0;
};

/// Seeds the planner from world points (the preshape's initial grasp) on `surface`.
PlannerState InitialState(const recon::Snapshot& surface,
                          const std::vector<Eigen::Vector3d>& points,
                          const Eigen::Vector3d& plane_normal, const PlannerOptions& options);

struct SnapshotPlan {
  bool converged = false;
  int iterations = 0;
  double max_force = 0;  ///< largest |f'_i| at the end
  GraspMetrics metrics;
  std::vector<Eigen::Vector3d> positions, normals;
};

/// \brief Moves the contacts on one snapshot until every |f'_i| <= sigma_f or the iteration cap.
/// `support_plane` (a, b, c, d; object where a x + b y + c z + d >= 0) repels contacts.
SnapshotPlan PlanOnSnapshot(const recon::Snapshot& surface, PlannerState& state,
                            const PlannerOptions& options,
                            const std::optional<Eigen::Vector4d>& support_plane = std::nullopt);

}  // namespace visgrasp::grasp
