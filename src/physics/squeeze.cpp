// The squeeze's contact forces (physics.hpp BalancedSqueeze): the internal forces of a grasp, by
// a linear program over linearised friction cones (cddlib), as a grasp force optimisation does.
#include <Eigen/Geometry>
#include <cmath>
#include <mutex>

#include "internal/cdd.hpp"

#include "visgrasp/physics/physics.hpp"

namespace visgrasp::physics {

std::optional<std::vector<Eigen::Vector3d>> BalancedSqueeze(
    const std::vector<Eigen::Vector3d>& contacts, const std::vector<Eigen::Vector3d>& normals,
    double mu, double mean_force) {
  const int n = static_cast<int>(contacts.size());
  if (n < 2 || normals.size() != contacts.size() || !(mean_force > 0)) return std::nullopt;
  std::lock_guard<std::mutex> lock(internal::CddMutex());
  constexpr int kEdges = 8;
  const int vars = n * kEdges;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const auto& c : contacts) centre += c;
  centre /= n;
  // Edge k of contact i: an inward force of unit normal component at the cone's rim.
  std::vector<Eigen::Vector3d> edges(static_cast<size_t>(vars));
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d u = -normals[static_cast<size_t>(i)].normalized();
    const Eigen::Vector3d t1 = u.unitOrthogonal(), t2 = u.cross(t1);
    for (int k = 0; k < kEdges; ++k) {
      const double a = 2 * M_PI * k / kEdges;
      edges[static_cast<size_t>(i * kEdges + k)] = u + mu * (std::cos(a) * t1 + std::sin(a) * t2);
    }
  }
  // Rows b + a x >= 0: x >= 0; each contact's normal force >= 1; zero net force and torque.
  const int rows = vars + n + 6;
  dd_MatrixPtr M = dd_CreateMatrix(rows, vars + 1);
  M->representation = dd_Inequality;
  M->numbtype = dd_Real;
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c <= vars; ++c) dd_set_d(M->matrix[r][c], 0.0);
  for (int j = 0; j < vars; ++j) dd_set_d(M->matrix[j][j + 1], 1.0);
  for (int i = 0; i < n; ++i) {
    dd_set_d(M->matrix[vars + i][0], -1.0);
    for (int k = 0; k < kEdges; ++k) dd_set_d(M->matrix[vars + i][1 + i * kEdges + k], 1.0);
  }
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d r = contacts[static_cast<size_t>(i)] - centre;
    for (int k = 0; k < kEdges; ++k) {
      const Eigen::Vector3d& e = edges[static_cast<size_t>(i * kEdges + k)];
      const Eigen::Vector3d tau = r.cross(e) / 0.05;  // a 5 cm lever: rows of one scale
      for (int a = 0; a < 3; ++a) {
        dd_set_d(M->matrix[vars + n + a][1 + i * kEdges + k], e[a]);
        dd_set_d(M->matrix[vars + n + 3 + a][1 + i * kEdges + k], tau[a]);
      }
    }
  }
  for (int a = 0; a < 6; ++a) set_addelem(M->linset, vars + n + a + 1);
  // The least total normal force.
  M->objective = dd_LPmin;
  dd_set_d(M->rowvec[0], 0.0);
  for (int j = 0; j < vars; ++j) dd_set_d(M->rowvec[j + 1], 1.0);
  dd_ErrorType err = dd_NoError;
  dd_LPPtr lp = dd_Matrix2LP(M, &err);
  std::optional<std::vector<Eigen::Vector3d>> out;
  if (lp != nullptr && err == dd_NoError && dd_LPSolve(lp, dd_DualSimplex, &err) &&
      err == dd_NoError && lp->LPS == dd_Optimal) {
    std::vector<Eigen::Vector3d> f(static_cast<size_t>(n), Eigen::Vector3d::Zero());
    double total = 0;
    for (int i = 0; i < n; ++i)
      for (int k = 0; k < kEdges; ++k) {
        const double x = std::max(0.0, dd_get_d(lp->sol[1 + i * kEdges + k]));
        f[static_cast<size_t>(i)] += x * edges[static_cast<size_t>(i * kEdges + k)];
        total += x;
      }
    if (total > 0) {
      for (auto& v : f) v *= mean_force * n / total;
      out = f;
    }
  }
  if (lp != nullptr) dd_FreeLPData(lp);
  dd_FreeMatrix(M);
  return out;
}

}  // namespace visgrasp::physics
