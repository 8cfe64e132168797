#include "visgrasp/eval/grasp_quality.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>

#include "internal/qhull.hpp"
#include "visgrasp/core/error.hpp"

namespace visgrasp::eval {

void QualityOptions::Validate() const {
  core::Validator v("QualityOptions");
  v.Require(mu >= 0, "mu", mu, "must be >= 0")
      .Require(cone_edges >= 3, "cone_edges", cone_edges, "must be >= 3");
  v.Throw();
}

WrenchQuality QualityOfWrenches(const std::vector<Wrench>& w) {
  WrenchQuality q;
  q.wrenches = static_cast<int>(w.size());
  if (w.size() < 7) return q;
  // Not spanning 6-D (e.g. frictionless contacts through one point): no interior at all.
  Eigen::Matrix<double, 6, Eigen::Dynamic> M(6, static_cast<Eigen::Index>(w.size()));
  for (size_t i = 0; i < w.size(); ++i) M.col(static_cast<Eigen::Index>(i)) = w[i];
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(M);
  if (svd.singularValues()[5] < 1e-9 * std::max(svd.singularValues()[0], 1e-300)) return q;
  auto coordinates = [&w] {  // qhull may reorder them: one copy per hull
    std::vector<coordT> c;
    c.reserve(6 * w.size());
    for (const auto& x : w) c.insert(c.end(), x.data(), x.data() + 6);
    return c;
  };
  // Qhull without merging first ("Q0"). Each friction cone's edges lie on an ellipse in a plane
  // of the wrench space, which makes many coplanar facets; merging them, qhull's default in 6-D,
  // is most of its time (3 contacts of 8 edges: 2.3 ms merged, 0.3 ms not). Triangulated ("Qt"),
  // each facet's hyperplane passes through input points, so the smallest offset is epsilon to
  // rounding: on 6000 random grasps (3-5 contacts, 4 and 8 edges, mu 0.2-0.5, near-planar and
  // near-coincident contacts) force closure agreed in every case and epsilon within 8e-13 of the
  // merged hull's. Where the unmerged hull meets a precision error (1.7 % of those, nearly
  // coincident contacts), the merged one is computed.
  auto smallest_offset = [&](internal::Qhull& hull) {
    qhT* qh = hull.qh();  // FORALLfacets reads `qh`
    facetT* facet;
    double eps = std::numeric_limits<double>::infinity();
    FORALLfacets {
      ++q.facets;
      eps = std::min(eps, -facet->offset);  // outward unit normals: offset = -distance to 0
    }
    return eps;
  };
  double eps = 0;
  {
    std::vector<coordT> coords = coordinates();
    internal::Qhull fast(6, coords, "Qt Q0");
    if (fast.ok()) eps = smallest_offset(fast);
  }
  if (q.facets == 0) {
    std::vector<coordT> coords = coordinates();
    internal::Qhull merged(6, coords, "Qt");
    if (!merged.ok()) return q;  // degenerate (flat) hull
    eps = smallest_offset(merged);
  }
  q.force_closure = eps > 1e-12;
  q.epsilon = q.force_closure ? eps : 0;
  return q;
}

std::vector<Wrench> ContactWrenches(const std::vector<Eigen::Vector3d>& p,
                                    const std::vector<Eigen::Vector3d>& n, const Eigen::Vector3d& c,
                                    double rho, const QualityOptions& o) {
  return ContactWrenches(p, n, c, rho, std::vector<double>(p.size(), o.mu), o);
}

std::vector<Wrench> ContactWrenches(const std::vector<Eigen::Vector3d>& p,
                                    const std::vector<Eigen::Vector3d>& n, const Eigen::Vector3d& c,
                                    double rho, const std::vector<double>& mu,
                                    const QualityOptions& o) {
  o.Validate();
  VISGRASP_ASSERT(p.size() == n.size() && p.size() == mu.size() && rho > 0);
  std::vector<Wrench> out;
  for (size_t i = 0; i < p.size(); ++i) {
    const Eigen::Vector3d ni = n[i].normalized();
    const Eigen::Vector3d t1 = ni.unitOrthogonal(), t2 = ni.cross(t1);
    for (int k = 0; k < o.cone_edges; ++k) {
      const double phi = 2 * M_PI * k / o.cone_edges;
      const Eigen::Vector3d f = ni + mu[i] * (std::cos(phi) * t1 + std::sin(phi) * t2);
      Wrench w;
      w.head<3>() = f;
      w.tail<3>() = (p[i] - c).cross(f) / rho;
      out.push_back(w);
    }
  }
  return out;
}

double LargestDistance(const std::vector<Eigen::Vector3d>& points, const Eigen::Vector3d& c) {
  double rho = 0;
  for (const auto& x : points) rho = std::max(rho, (x - c).norm());
  return rho;
}

TrueGrasp EvaluateOnTruth(const mesh::TriangleMesh& truth,
                          const std::vector<Eigen::Vector3d>& start,
                          const std::vector<Eigen::Vector3d>& dir, double max_travel,
                          const QualityOptions& o) {
  VISGRASP_ASSERT(start.size() == dir.size());
  std::vector<std::vector<Eigen::Vector3d>> paths;
  for (size_t i = 0; i < start.size(); ++i)
    paths.push_back({start[i], start[i] + max_travel * dir[i].normalized()});
  return EvaluateOnTruth(truth, paths, o);
}

TrueGrasp EvaluateOnTruth(const mesh::TriangleMesh& truth,
                          const std::vector<std::vector<Eigen::Vector3d>>& paths,
                          const QualityOptions& o) {
  o.Validate();
  TrueGrasp g;
  g.options = o;
  g.centre_of_mass = mesh::SolidCentreOfMass(truth);
  g.rho_m = LargestDistance(truth.vertices, g.centre_of_mass);
  g.all_hit = true;
  std::vector<Eigen::Vector3d> inward;
  for (const auto& path : paths) {
    VISGRASP_ASSERT(!path.empty());
    mesh::RayHit h;
    Eigen::Vector3d u = Eigen::Vector3d::Zero();
    // Segment after segment; runs of (nearly) collinear segments are cast as one ray.
    for (size_t a = 0; a + 1 < path.size() && !h.hit;) {
      size_t b = a + 1;
      const Eigen::Vector3d d = path[b] - path[a];
      if (d.norm() < 1e-12) {
        a = b;
        continue;
      }
      u = d.normalized();
      while (b + 1 < path.size() && (path[b + 1] - path[b]).norm() > 1e-12 &&
             (path[b + 1] - path[b]).normalized().dot(u) > std::cos(1e-3))
        ++b;
      h = mesh::FirstHit(truth, path[a], u, (path[b] - path[a]).norm());
      a = b;
    }
    g.hit.push_back(h.hit);
    g.all_hit = g.all_hit && h.hit;
    g.positions.push_back(h.hit ? h.point : path.front());
    Eigen::Vector3d n = h.normal;
    if (h.hit && n.dot(u) > 0) n = -n;  // the outward normal faces the approaching finger
    g.normals.push_back(n);
    inward.push_back(-n);
  }
  if (g.all_hit && g.rho_m > 0) {
    g.quality =
        QualityOfWrenches(ContactWrenches(g.positions, inward, g.centre_of_mass, g.rho_m, o));
  }
  return g;
}

}  // namespace visgrasp::eval
