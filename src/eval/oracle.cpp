#include "visgrasp/eval/oracle.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "visgrasp/core/error.hpp"

namespace visgrasp::eval {
namespace {

using Eigen::Vector3d;

struct Candidate {
  Vector3d normal;
  double rotation = 0;
  TrueGrasp grasp;
  bool valid = false;
  double score() const { return valid ? grasp.quality.epsilon : -1.0; }
};

}  // namespace

void OracleOptions::Validate() const {
  quality.Validate();
  core::Validator("OracleOptions")
      .Require(fingers >= 2 && fingers <= 8, "fingers", fingers, "must be in [2, 8]")
      .Require(plane_normals >= 1 && plane_normals <= 100000, "plane_normals", plane_normals,
               "must be in [1, 100000]")
      .Require(rotations >= 1 && rotations <= 10000, "rotations", rotations,
               "must be in [1, 10000]")
      .Require(refine >= 0 && refine <= 100, "refine", refine, "must be in [0, 100]")
      .Require(std::isfinite(table_clearance_m) && table_clearance_m >= 0, "table_clearance_m",
               table_clearance_m, "must be >= 0 m")
      .Throw();
}

OracleGrasp BestEquilateralGrasp(const mesh::TriangleMesh& truth,
                                 const std::optional<Eigen::Vector4d>& support,
                                 const OracleOptions& o) {
  o.Validate();
  if (truth.triangles.empty()) core::ThrowInvalid("", "truth", "empty", "the oracle needs a mesh");
  const Vector3d com = mesh::SolidCentreOfMass(truth);
  const double rho = LargestDistance(truth.vertices, com);
  const mesh::RadialCaster caster(truth, com, /*binned=*/true);
  const double reach = 1.5 * rho + 1e-3;
  OracleGrasp out;
  // The coarse sweep scores with 4-edge cones (a 6-D hull of 4 n_f points instead of 8 n_f:
  // several times cheaper, and ranking alike); the best are scored again with the options'.
  QualityOptions screen = o.quality;
  screen.cone_edges = std::min(4, o.quality.cone_edges);
  Vector3d angles_normal = Vector3d::Constant(std::nan(""));  // NaN: none computed yet
  std::vector<double> angles_offsets;
  auto evaluate = [&](const Vector3d& n_in, double rotation, const QualityOptions& q) {
    Candidate c;
    c.normal = n_in.normalized();
    c.rotation = rotation;
    ++out.candidates;
    Vector3d u, v;
    mesh::PlaneBasis(c.normal, &u, &v);
    TrueGrasp& g = c.grasp;
    g.options = q;
    g.centre_of_mass = com;
    g.rho_m = rho;
    g.all_hit = true;
    std::vector<Vector3d> inward;
    std::vector<double> offsets;
    if (o.angles) {
      // The hand-shaped polygon at this plane's mean radius (the same for every rotation).
      if (c.normal != angles_normal) {
        const auto [radius, hits] = caster.MeanRadius(u, v, reach);
        angles_offsets = o.angles(hits > 0 ? radius : rho);
        angles_normal = c.normal;
      }
      offsets = angles_offsets;
    }
    for (int k = 0; k < o.fingers; ++k) {
      const double a =
          rotation + (o.angles ? offsets[static_cast<size_t>(k)] : 2 * M_PI * k / o.fingers);
      const Vector3d d = std::cos(a) * u + std::sin(a) * v;
      const mesh::RayHit h = caster.Cast(d, reach);
      g.hit.push_back(h.hit);
      g.all_hit = g.all_hit && h.hit;
      g.positions.push_back(h.hit ? h.point : com + reach * d);
      Vector3d normal = h.normal;
      if (h.hit && normal.dot(d) < 0) normal = -normal;  // outward: towards the finger
      g.normals.push_back(normal);
      inward.push_back(-normal);
      if (h.hit && support &&
          support->head<3>().dot(h.point) + (*support)[3] <
              o.table_clearance_m * support->head<3>().norm())
        return c;  // under the clearance: the finger cannot get there
    }
    if (!g.all_hit) return c;
    g.quality = QualityOfWrenches(ContactWrenches(g.positions, inward, com, rho, q));
    c.valid = true;
    return c;
  };
  // Coarse: every sampled plane and rotation, best first (ties keep the earlier one).
  std::vector<Candidate> coarse;
  const double golden = M_PI * (3 - std::sqrt(5.0));
  const double step = 2 * M_PI / o.fingers / o.rotations;
  for (int i = 0; i < o.plane_normals; ++i) {
    const double z = 1 - (i + 0.5) / o.plane_normals;  // (0, 1]: the upper half sphere
    const double r = std::sqrt(std::max(0.0, 1 - z * z));
    const Vector3d n(r * std::cos(golden * i), r * std::sin(golden * i), z);
    for (int j = 0; j < o.rotations; ++j) coarse.push_back(evaluate(n, j * step, screen));
  }
  auto by_score = [](const Candidate& a, const Candidate& b) { return a.score() > b.score(); };
  std::stable_sort(coarse.begin(), coarse.end(), by_score);
  coarse.resize(std::min(coarse.size(), static_cast<size_t>(std::max(8, 4 * o.refine))));
  for (auto& c : coarse)
    if (c.valid) c = evaluate(c.normal, c.rotation, o.quality);
  std::stable_sort(coarse.begin(), coarse.end(), by_score);
  // Refine the best few: coordinate steps on the normal (two tilts) and the rotation, halved
  // when none improves.
  const double tilt0 = std::acos(1 - 1.0 / o.plane_normals);  // about the sampling spacing
  Candidate best = coarse.front();
  for (int k = 0; k < std::min<int>(o.refine, static_cast<int>(coarse.size())); ++k) {
    Candidate c = coarse[static_cast<size_t>(k)];
    if (!c.valid) break;
    double tilt = tilt0, turn = step / 2;
    for (int round = 0; round < 12 && tilt > 1e-3; ++round) {
      Vector3d u, v;
      mesh::PlaneBasis(c.normal, &u, &v);
      bool improved = false;
      for (int m = 0; m < 6; ++m) {
        const double sign = m % 2 == 0 ? 1 : -1;
        Vector3d n = c.normal;
        double rot = c.rotation;
        if (m < 2)
          n = Eigen::AngleAxisd(sign * tilt, u) * n;
        else if (m < 4)
          n = Eigen::AngleAxisd(sign * tilt, v) * n;
        else
          rot += sign * turn;
        Candidate t = evaluate(n, rot, o.quality);
        if (t.score() > c.score() + 1e-12) {
          c = std::move(t);
          improved = true;
        }
      }
      if (!improved) {
        tilt /= 2;
        turn /= 2;
      }
    }
    if (c.score() > best.score()) best = std::move(c);
  }
  out.found = best.valid;
  out.grasp = std::move(best.grasp);
  out.plane_normal = best.normal;
  out.rotation_rad = best.rotation;
  return out;
}

}  // namespace visgrasp::eval
