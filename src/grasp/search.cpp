#include "visgrasp/grasp/search.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>

#include "internal/parallel.hpp"
#include "visgrasp/core/error.hpp"
#include "visgrasp/grasp/planner.hpp"
#include "visgrasp/mesh/mesh.hpp"

namespace visgrasp::grasp {
namespace {

using Eigen::Vector3d;

double Rho(const recon::Snapshot& s) {
  return std::max(eval::LargestDistance(s.positions, s.centre_of_mass), 1e-9);
}

// The normal's uncertainty at the fingertip's scale (rad): half the mean angle between the
// normal at c and the normals a fingertip radius r away along the surface's two parametric
// directions (the patch under the fingertip turns by about that much either way of its centre).
double NormalSpread(const recon::Snapshot& s, const FloatingContact& c, double r) {
  const ContactFrame f = EvaluateContact(s, c);
  const double du = r / std::max(f.t_u.norm(), 1e-9), dv = r / std::max(f.t_v.norm(), 1e-9);
  double worst = 0;
  const double grid_v = s.grid.parallels - 1.0;
  for (const auto& [a, b] : {std::pair{du, 0.0}, {-du, 0.0}, {0.0, dv}, {0.0, -dv}}) {
    FloatingContact q{c.u + a, std::clamp(c.v + b, 0.0, grid_v)};
    const ContactFrame g = EvaluateContact(s, q);
    worst += std::acos(std::clamp(f.normal.dot(g.normal), -1.0, 1.0));
  }
  return 0.5 * worst / 4;
}

}  // namespace

void SearchOptions::Validate() const {
  core::Validator("SearchOptions")
      .Require(plane_normals >= 0 && plane_normals <= 10000, "plane_normals", plane_normals,
               "must be in [0, 10000]")
      .Require(rotations >= 1 && rotations <= 1000, "rotations", rotations, "must be in [1, 1000]")
      .Require(palm_section >= 0 && palm_section <= 0.9, "palm_section", palm_section,
               "must be in [0, 0.9]")
      .Require(refine >= 0 && refine <= 64, "refine", refine, "must be in [0, 64]")
      .Require(threads >= 1 && threads <= 256, "threads", threads, "must be in [1, 256]")
      .Require(refine_iterations >= 1, "refine_iterations", refine_iterations, "must be >= 1")
      .Require(refine_ik_solves >= 0, "refine_ik_solves", refine_ik_solves,
               "must be >= 0 (0: no cap)")
      .Require(polish_iterations >= 0 && polish_iterations <= 100000, "polish_iterations",
               polish_iterations, "must be in [0, 100000] (0: none)")
      .Require(std::isfinite(fingertip_radius_m) && fingertip_radius_m >= 0, "fingertip_radius_m",
               fingertip_radius_m, "must be >= 0 m")
      .Require(std::isfinite(rim_sure_m) && rim_sure_m >= 0, "rim_sure_m", rim_sure_m,
               "must be >= 0 m")
      .Require(std::isfinite(rim_doubtful_m) && rim_doubtful_m > rim_sure_m, "rim_doubtful_m",
               rim_doubtful_m, "must be > rim_sure_m")
      .Require(std::isfinite(min_epsilon) && min_epsilon >= 0, "min_epsilon", min_epsilon,
               "must be >= 0")
      .Require(std::isfinite(improvement) && improvement >= 1, "improvement", improvement,
               "must be >= 1")
      .Require(std::isfinite(table_clearance_m) && table_clearance_m >= 0, "table_clearance_m",
               table_clearance_m, "must be >= 0 m")
      .Throw();
}

double TangentSegment(const vision::SilhouetteLookup& hull, const Vector3d& point,
                      const Vector3d& normal, double reach) {
  // The views whose cone bounds the hull here: moved out along the normal, the point leaves
  // their silhouettes first (0.5 mm steps, up to 5 mm).
  std::vector<size_t> rim;
  for (int k = 1; k <= 10 && rim.empty(); ++k) {
    const Vector3d q = point + 0.0005 * k * normal;
    for (size_t i = 0; i < hull.size(); ++i)
      if (hull.Test(i, q) == vision::Membership::kOutside) rim.push_back(i);
  }
  if (rim.empty()) return 0;
  const Vector3d p0 = point - 0.0005 * normal;  // just inside: the reconstruction is a hair off
  // 1.5 mm steps, each side capped at `reach` (a segment that long is doubtful anyway).
  const double step = 0.0015;
  double best = std::numeric_limits<double>::infinity();
  for (const size_t i : rim) {
    const Vector3d d = (p0 - hull.CameraCentre(i)).normalized();
    double length = 0;
    for (const double sign : {1.0, -1.0}) {
      double t = 0;
      while (t < reach && hull.InsideAllBut(i, p0 + sign * (t + step) * d)) t += step;
      length += t;
    }
    best = std::min(best, length);
  }
  return best;
}

RobustScore ScoreGrasp(const recon::Snapshot& s, const std::vector<Vector3d>& positions,
                       const std::vector<Vector3d>& normals, const vision::SilhouetteLookup* hull,
                       const eval::QualityOptions& quality, const SearchOptions& o) {
  RobustScore r;
  r.min_epsilon = o.min_epsilon;
  const double friction_angle = std::atan(quality.mu);
  std::vector<Vector3d> inward;
  for (size_t i = 0; i < positions.size(); ++i) {
    const FloatingContact c = NearestContact(s, positions[i]);
    const double spread = o.fingertip_radius_m > 0 ? NormalSpread(s, c, o.fingertip_radius_m) : 0;
    r.normal_spread_deg.push_back(spread * 180 / M_PI);
    r.mu.push_back(std::tan(std::max(0.0, friction_angle - spread)));
    inward.push_back(-normals[i]);
    const double segment =
        hull ? TangentSegment(*hull, positions[i], normals[i], o.rim_doubtful_m) : 0;
    r.tangent_segment_m.push_back(segment);
    const double support =
        std::clamp((o.rim_doubtful_m - segment) / (o.rim_doubtful_m - o.rim_sure_m), 0.0, 1.0);
    r.rim_support = std::min(r.rim_support, support);
  }
  const eval::WrenchQuality q = eval::QualityOfWrenches(
      eval::ContactWrenches(positions, inward, s.centre_of_mass, Rho(s), r.mu, quality));
  r.force_closure = q.force_closure;
  r.epsilon = q.epsilon;
  return r;
}

double InwardProxy(const std::vector<Vector3d>& points, const std::vector<Vector3d>& normals) {
  Vector3d centroid = Vector3d::Zero();
  for (const auto& q : points) centroid += q;
  centroid /= static_cast<double>(std::max<size_t>(1, points.size()));
  double worst = 1;
  for (size_t k = 0; k < points.size(); ++k)
    worst = std::min(worst, -normals[k].dot((centroid - points[k]).normalized()));
  return worst;
}

std::vector<std::pair<Vector3d, int>> SearchPlaneNormals(
    const std::vector<Vector3d>& principal_axes, int count) {
  std::vector<std::pair<Vector3d, int>> out;
  for (size_t k = 0; k < principal_axes.size(); ++k)
    out.emplace_back(principal_axes[k].normalized(), static_cast<int>(k));
  const double golden = M_PI * (3 - std::sqrt(5.0));
  for (int i = 0; i < count; ++i) {
    const double z = 1 - (i + 0.5) / count;
    const double r = std::sqrt(std::max(0.0, 1 - z * z));
    out.emplace_back(Vector3d(r * std::cos(golden * i), r * std::sin(golden * i), z), -1);
  }
  return out;
}

std::vector<GraspStart> SearchStarts(const recon::Snapshot& s, int n_f,
                                     const std::function<std::vector<double>(double)>& angles,
                                     const std::vector<Vector3d>& principal_axes,
                                     const std::optional<Eigen::Vector4d>& support,
                                     const vision::SilhouetteLookup* hull,
                                     const eval::QualityOptions& quality, const SearchOptions& o) {
  o.Validate();
  quality.Validate();
  const mesh::TriangleMesh m = recon::GridMesh(s.grid, s.positions);
  const Vector3d com = s.centre_of_mass;
  const double rho = Rho(s);
  const double reach = 1.5 * rho + 1e-3;
  std::optional<Eigen::Vector4d> plane;
  if (support) plane = *support / support->head<3>().norm();
  eval::QualityOptions screen = quality;
  screen.cone_edges = std::min(4, quality.cone_edges);
  // The plane normals (turned to the palm's side below).
  const std::vector<std::pair<Vector3d, int>> plane_normals =
      SearchPlaneNormals(principal_axes, o.plane_normals);
  std::vector<double> sections = {0.0};
  if (o.palm_section > 0) sections.push_back(o.palm_section);
  // Each plane (normal and section) on its own, in the worker threads; gathered in order.
  struct PlaneStarts {
    std::vector<GraspStart> starts;
    std::vector<double> proxy;
  };
  const size_t n_sections = sections.size();
  std::vector<PlaneStarts> per_plane(plane_normals.size() * n_sections);
  // Every plane's section through the centre of mass casts from it: one caster for them all.
  const mesh::RadialCaster at_com(m, com, true);  // binned: it casts for every plane
  internal::ParallelFor(plane_normals.size(), o.threads, [&](size_t p) {
    auto [n, principal] = plane_normals[p];
    if (plane && n.dot(plane->head<3>()) < 0) n = -n;
    double extent = 0;
    for (const auto& x : s.positions) extent = std::max(extent, n.dot(x - com));
    Vector3d u, v;
    mesh::PlaneBasis(n, &u, &v);
    for (size_t si = 0; si < n_sections; ++si) {
      PlaneStarts& out = per_plane[p * n_sections + si];
      const double section = sections[si];
      const Vector3d c = com + section * extent * n;
      std::optional<mesh::RadialCaster> own;
      if (section != 0) own.emplace(m, c);
      const mesh::RadialCaster& caster = own ? *own : at_com;
      // The section's mean radius, for the polygon's angles.
      const auto [radius, hits] = caster.MeanRadius(u, v, reach);
      if (hits < 3) continue;
      const std::vector<double> offsets = angles(radius);
      VISGRASP_ASSERT(static_cast<int>(offsets.size()) == n_f);
      const double step = 2 * M_PI / n_f / o.rotations;
      for (int j = 0; j < o.rotations; ++j) {
        GraspStart g;
        g.plane_normal = n;
        g.principal_plane = principal;
        g.section = section;
        g.rotation_rad = j * step;
        bool ok = true;
        for (int k = 0; k < n_f && ok; ++k) {
          const double a = g.rotation_rad + offsets[static_cast<size_t>(k)];
          const Vector3d d = std::cos(a) * u + std::sin(a) * v;
          const mesh::RayHit h = caster.Cast(d, reach);
          ok = h.hit;
          if (!ok) break;
          Vector3d normal = h.normal;
          if (normal.dot(d) < 0) normal = -normal;
          if (plane && plane->head<3>().dot(h.point) + (*plane)[3] < o.table_clearance_m)
            ok = false;
          g.points.push_back(h.point);
          g.normals.push_back(normal);
        }
        if (!ok) continue;
        const double proxy = InwardProxy(g.points, g.normals);
        out.starts.push_back(std::move(g));
        out.proxy.push_back(proxy);
      }
    }
  });
  std::vector<GraspStart> all;
  std::vector<double> screen_eps;
  std::vector<int> plane_key;  // per start: which plane (normal and section) it lies in
  const int key = static_cast<int>(per_plane.size());
  for (size_t k = 0; k < per_plane.size(); ++k) {
    for (size_t j = 0; j < per_plane[k].starts.size(); ++j) {
      all.push_back(std::move(per_plane[k].starts[j]));
      screen_eps.push_back(per_plane[k].proxy[j]);
      plane_key.push_back(static_cast<int>(k) + 1);
    }
  }
  // The best by the proxy get epsilon with 4-edge cones on the facets, the best of those the
  // robust score on the surface's own (smooth) normals.
  std::vector<size_t> idx(all.size());
  for (size_t i = 0; i < idx.size(); ++i) idx[i] = i;
  std::stable_sort(idx.begin(), idx.end(),
                   [&](size_t a, size_t b) { return screen_eps[a] > screen_eps[b]; });
  {
    // One start per plane (its best rotation): the planes differ in how the hand can approach,
    // which only the hand's reach, later, can tell.
    std::vector<size_t> one;
    std::vector<bool> seen(static_cast<size_t>(key) + 1, false);
    for (const size_t i : idx) {
      if (seen[static_cast<size_t>(plane_key[i])]) continue;
      seen[static_cast<size_t>(plane_key[i])] = true;
      one.push_back(i);
    }
    idx = std::move(one);
  }
  idx.resize(std::min(idx.size(), static_cast<size_t>(6 * std::max(1, o.refine))));
  internal::ParallelFor(idx.size(), o.threads, [&](size_t j) {
    const size_t i = idx[j];
    std::vector<Vector3d> inward;
    for (const auto& n : all[i].normals) inward.push_back(-n);
    screen_eps[i] =
        eval::QualityOfWrenches(eval::ContactWrenches(all[i].points, inward, com, rho, screen))
            .epsilon;
  });
  std::stable_sort(idx.begin(), idx.end(),
                   [&](size_t a, size_t b) { return screen_eps[a] > screen_eps[b]; });
  idx.resize(std::min(idx.size(), static_cast<size_t>(3 * std::max(1, o.refine))));
  std::vector<GraspStart> scored(idx.size());
  internal::ParallelFor(idx.size(), o.threads, [&](size_t j) {
    GraspStart& g = scored[j];
    g = std::move(all[idx[j]]);
    std::vector<Vector3d> normals;
    for (const auto& p : g.points)
      normals.push_back(EvaluateContact(s, NearestContact(s, p)).normal);
    g.score = ScoreGrasp(s, g.points, normals, hull, screen, o);  // 4 edges: a ranking
  });
  // Mutually distinct: no two starts with every contact within 1 cm of the other's.
  return DistinctBest(std::move(scored), idx.size());
}

}  // namespace visgrasp::grasp
