// The grasp on the true object (DESIGN.md "Evaluation"): each fingertip closes along its approach
// direction onto the true surface; point contacts with Coulomb friction (mu, a polyhedral cone
// of m edges), torques scaled by 1/rho; the grasp wrench space as the convex hull of the edge
// wrenches (the L1 / "sum" space of Ferrari and Canny); force closure when the origin is strictly
// inside, and the quality epsilon = distance from the origin to the hull's boundary (qhull).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "visgrasp/mesh/mesh.hpp"

namespace visgrasp::eval {

using Wrench = Eigen::Matrix<double, 6, 1>;

struct QualityOptions {
  double mu = 0.5;
  int cone_edges = 8;
  void Validate() const;
};

struct WrenchQuality {
  bool force_closure = false;
  double epsilon = 0;  ///< 0 unless force closure
  int wrenches = 0;
  int facets = 0;
};

/// \brief Force closure and epsilon of a set of wrenches (convex hull with qhull). Degenerate
/// sets (fewer than 7 points, or not spanning 6-D) are not force closure.
WrenchQuality QualityOfWrenches(const std::vector<Wrench>& wrenches);

/// The friction-cone edge wrenches of point contacts (positions, inward unit normals) about
/// `centre`, torque divided by `rho`: edge k = n + mu (cos phi_k t1 + sin phi_k t2).
std::vector<Wrench> ContactWrenches(const std::vector<Eigen::Vector3d>& positions,
                                    const std::vector<Eigen::Vector3d>& inward_normals,
                                    const Eigen::Vector3d& centre, double rho,
                                    const QualityOptions& options);
/// The same with a friction coefficient per contact (options.mu unused): narrowed cones.
std::vector<Wrench> ContactWrenches(const std::vector<Eigen::Vector3d>& positions,
                                    const std::vector<Eigen::Vector3d>& inward_normals,
                                    const Eigen::Vector3d& centre, double rho,
                                    const std::vector<double>& mu, const QualityOptions& options);

/// The largest distance from `centre` to the points: the torque scale rho.
double LargestDistance(const std::vector<Eigen::Vector3d>& points, const Eigen::Vector3d& centre);

struct TrueGrasp {
  bool all_hit = false;  ///< every fingertip met the true surface
  std::vector<bool> hit;
  std::vector<Eigen::Vector3d> positions, normals;  ///< outward true normals
  Eigen::Vector3d centre_of_mass = Eigen::Vector3d::Zero();
  double rho_m = 0;  ///< largest distance from the centre of mass to the surface
  QualityOptions options;
  WrenchQuality quality;
};

/// \brief Closes each fingertip from `start[i]` along `direction[i]` onto `truth` (a closed
/// mesh), up to `max_travel` m, and evaluates the grasp there. A finger that misses leaves the
/// grasp without force closure.
TrueGrasp EvaluateOnTruth(const mesh::TriangleMesh& truth,
                          const std::vector<Eigen::Vector3d>& start,
                          const std::vector<Eigen::Vector3d>& direction, double max_travel,
                          const QualityOptions& options = {});
/// The same along a polyline per fingertip (a closing path: the first surface point met from
/// paths[i][0] on, segment after segment).
TrueGrasp EvaluateOnTruth(const mesh::TriangleMesh& truth,
                          const std::vector<std::vector<Eigen::Vector3d>>& paths,
                          const QualityOptions& options = {});

}  // namespace visgrasp::eval
