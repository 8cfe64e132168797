#include "visgrasp/grasp/planner.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>

#include "visgrasp/core/error.hpp"
#include "visgrasp/grasp/hand_barrier.hpp"

namespace visgrasp::grasp {
namespace {

using Eigen::Vector3d;

double Wrap(double u, int n) {
  u = std::fmod(u, static_cast<double>(n));
  return u < 0 ? u + n : u;
}

}  // namespace

const char* ToString(PlannerMode m) {
  return m == PlannerMode::kDiscrete ? "discrete" : "continuous";
}

const char* ToString(PlanStatus s) {
  switch (s) {
    case PlanStatus::kConverged:
      return "converged";
    case PlanStatus::kStationary:
      return "stationary";
    case PlanStatus::kStepCap:
      return "step cap";
    case PlanStatus::kUnreachable:
      return "unreachable";
    case PlanStatus::kNoReachableStart:
      return "no reachable initial configuration";
  }
  return "?";
}

PlannerOptions PlannerOptions::Paper() {
  PlannerOptions o;
  o.k_plane = o.k_cm = o.k_e = o.k_a = o.k_b = 1.0;
  o.k_n = 0.0;  // not in the paper
  o.sigma_f = 0.002;
  o.mode = PlannerMode::kDiscrete;
  o.hand_polygon = false;
  return o;
}

void PlannerOptions::Validate() const {
  // The weights scale dimensionless forces that are summed and normalised: beyond 1e6 one term
  // only drowns the others (and near 1e308 their sum overflows).
  constexpr double kMaxWeight = 1e6;
  core::Validator v("PlannerOptions");
  v.Require(k_plane >= 0 && k_plane <= kMaxWeight, "k_plane", k_plane, "must be in [0, 1e6]")
      .Require(k_cm >= 0 && k_cm <= kMaxWeight, "k_cm", k_cm, "must be in [0, 1e6]")
      .Require(k_e >= 0 && k_e <= kMaxWeight, "k_e", k_e, "must be in [0, 1e6]")
      .Require(k_a >= 0 && k_a <= kMaxWeight, "k_a", k_a, "must be in [0, 1e6]")
      .Require(k_b >= 0 && k_b <= kMaxWeight, "k_b", k_b, "must be in [0, 1e6]")
      .Require(k_n >= 0 && k_n <= kMaxWeight, "k_n", k_n, "must be in [0, 1e6]")
      .Require(sigma_f > 0, "sigma_f", sigma_f, "must be > 0")
      .Require(step > 0 && step <= max_step, "step", step, "must be in (0, max_step]")
      .Require(max_iterations >= 1 && max_iterations <= 100000, "max_iterations", max_iterations,
               "must be in [1, 100000] (bounded work: docs/cli.md)")
      .Require(max_ik_solves >= 0, "max_ik_solves", max_ik_solves, "must be >= 0 (0: no cap)")
      .Require(table_clearance >= 0 && table_clearance <= 1, "table_clearance", table_clearance,
               "must be in [0, 1] m")
      .Require(length_scale >= 0 && length_scale <= 10, "length_scale", length_scale,
               "must be in [0, 10] m (0: automatic)")
      .Require(stationary_tolerance >= 0, "stationary_tolerance", stationary_tolerance,
               "must be >= 0 m")
      .Require(stationary_iterations >= 1, "stationary_iterations", stationary_iterations,
               "must be >= 1")
      .Require(metric_window >= 0, "metric_window", metric_window, "must be >= 0 (0: off)");
  v.Throw();
}

ContactFrame EvaluateContact(const recon::Snapshot& s, const FloatingContact& c) {
  const recon::Grid& g = s.grid;
  const double u = Wrap(c.u, g.meridians);
  const double v = std::clamp(c.v, 0.0, g.parallels - 1.0);
  const int i0 = std::min(static_cast<int>(u), g.meridians - 1), i1 = i0 + 1;
  const int j0 = std::min(static_cast<int>(v), g.parallels - 2), j1 = j0 + 1;
  const double a = u - i0, b = v - j0;
  const Vector3d& x00 = s.positions[g.Index(j0, i0)];
  const Vector3d& x01 = s.positions[g.Index(j0, i1)];
  const Vector3d& x10 = s.positions[g.Index(j1, i0)];
  const Vector3d& x11 = s.positions[g.Index(j1, i1)];
  ContactFrame f;
  f.position = (1 - b) * ((1 - a) * x00 + a * x01) + b * ((1 - a) * x10 + a * x11);
  f.t_u = (1 - b) * (x01 - x00) + b * (x11 - x10);
  f.t_v = (1 - a) * (x10 - x00) + a * (x11 - x01);
  const Vector3d n =
      (1 - b) * ((1 - a) * s.normals[g.Index(j0, i0)] + a * s.normals[g.Index(j0, i1)]) +
      b * ((1 - a) * s.normals[g.Index(j1, i0)] + a * s.normals[g.Index(j1, i1)]);
  f.normal = n.normalized();
  return f;
}

FloatingContact NearestContact(const recon::Snapshot& s, const Vector3d& p) {
  const recon::Grid& g = s.grid;
  FloatingContact best;
  double best_d = std::numeric_limits<double>::infinity();
  for (int j = 0; j < g.parallels; ++j)
    for (int i = 0; i < g.meridians; ++i) {
      const double d = (s.positions[g.Index(j, i)] - p).squaredNorm();
      if (d < best_d) best_d = d, best = {static_cast<double>(i), static_cast<double>(j)};
    }
  return best;
}

FloatingContact ProjectContact(const recon::Snapshot& s, const Vector3d& p) {
  FloatingContact c = NearestContact(s, p);
  const double v_max = s.grid.parallels - 1.0;
  ContactFrame f = EvaluateContact(s, c);
  double best = (p - f.position).squaredNorm();
  for (int it = 0; it < 20; ++it) {
    Eigen::Matrix<double, 3, 2> T;
    T.col(0) = f.t_u;
    T.col(1) = f.t_v;
    const Eigen::Matrix2d G = T.transpose() * T + 1e-12 * Eigen::Matrix2d::Identity();
    Eigen::Vector2d d = G.ldlt().solve(T.transpose() * (p - f.position));
    // At most half a cell per step (the patch's derivatives hold over one cell), halved until
    // the distance falls: across a crease between patches the nearest point is on the crease.
    const double m = d.cwiseAbs().maxCoeff();
    if (m > 0.5) d *= 0.5 / m;
    bool improved = false;
    for (int half = 0; half < 6 && !improved; ++half, d *= 0.5) {
      const FloatingContact next{Wrap(c.u + d.x(), s.grid.meridians),
                                 std::clamp(c.v + d.y(), 0.0, v_max)};
      const ContactFrame g = EvaluateContact(s, next);
      const double e = (p - g.position).squaredNorm();
      if (e < best) best = e, c = next, f = g, improved = true;
    }
    if (!improved || m < 1e-7) break;
  }
  return c;
}

GraspMetrics MeasureGrasp(const std::vector<Vector3d>& p, const Vector3d& com,
                          const Vector3d& hint) {
  GraspMetrics m;
  const size_t n = p.size();
  Vector3d mean = Vector3d::Zero();
  for (const auto& x : p) mean += x;
  mean /= static_cast<double>(n);
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  for (const auto& x : p) C += (x - mean) * (x - mean).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(C);
  Vector3d normal = es.eigenvectors().col(0);
  if (normal.dot(hint) < 0) normal = -normal;
  m.plane_normal = normal;
  for (const auto& x : p)
    m.coplanarity_m = std::max(m.coplanarity_m, std::abs(normal.dot(x - mean)));
  m.com_plane_distance_m = std::abs(normal.dot(com - mean));
  const Vector3d c_pi = com - normal.dot(com - mean) * normal;
  // Angles about the normal, in cyclic order.
  const Vector3d ex = normal.unitOrthogonal(), ey = normal.cross(ex);
  std::vector<std::pair<double, Vector3d>> ring;
  for (const auto& x : p) {
    const Vector3d r = x - normal.dot(x - mean) * normal - c_pi;
    ring.emplace_back(std::atan2(r.dot(ey), r.dot(ex)), r);
  }
  std::sort(ring.begin(), ring.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });
  double err = 0, area = 0;
  for (size_t i = 0; i < n; ++i) {
    const auto& a = ring[i];
    const auto& b = ring[(i + 1) % n];
    double theta = b.first - a.first;
    if (i + 1 == n) theta += 2 * M_PI;
    err += std::abs(theta - 2 * M_PI / n);
    area += 0.5 * normal.dot(a.second.cross(b.second));
  }
  m.equilateral_error_deg = err / n * 180 / M_PI;
  m.polygon_area_m2 = std::abs(area);
  return m;
}

PlannerState InitialState(const recon::Snapshot& s, const std::vector<Vector3d>& points,
                          const Vector3d& normal, const PlannerOptions& o) {
  PlannerState st;
  for (const auto& p : points) st.contacts.push_back(NearestContact(s, p));
  st.step.assign(points.size(), o.step);
  st.last_force.assign(points.size(), Vector3d::Zero());
  st.plane_normal = normal.normalized();
  st.trace.resize(points.size());
  st.trace_normals.resize(points.size());
  return st;
}

SnapshotPlan PlanOnSnapshot(const recon::Snapshot& s, PlannerState& st, const PlannerOptions& o,
                            const std::optional<Eigen::Vector4d>& support, HandBarrier* hand) {
  o.Validate();
  const size_t n = st.contacts.size();
  VISGRASP_ASSERT(n >= 2);
  const recon::Grid& g = s.grid;
  const Vector3d com = s.centre_of_mass;
  double L = o.length_scale;
  if (L <= 0) {
    for (const auto& x : s.positions) L += (x - com).norm();
    L /= static_cast<double>(s.positions.size());
  }
  Eigen::Vector4d plane = Eigen::Vector4d::Zero();
  if (support) plane = *support / support->head<3>().norm();
  const bool discrete = o.mode == PlannerMode::kDiscrete;
  if (discrete) {
    for (auto& c : st.contacts) c = {std::round(c.u), std::round(c.v)};
  }
  SnapshotPlan out;
  bool stationary = false;
  int still = 0;  // consecutive iterations without a move above stationary_tolerance
  GraspMetrics window_start;
  std::vector<ContactFrame> frames(n);
  std::vector<Vector3d> p(n), normals(n), fp(n);
  auto evaluate_all = [&] {
    for (size_t i = 0; i < n; ++i) {
      frames[i] = EvaluateContact(s, st.contacts[i]);
      p[i] = frames[i].position;
      normals[i] = frames[i].normal;
    }
  };
  if (hand) {
    evaluate_all();
    const GraspMetrics m0 = MeasureGrasp(p, com, st.plane_normal);
    Vector3d mean = Vector3d::Zero();
    for (const auto& x : p) mean += x;
    mean /= static_cast<double>(n);
    const Vector3d centre = com - m0.plane_normal.dot(com - mean) * m0.plane_normal;
    hand->Place(p, normals, m0.plane_normal, centre, !hand->placed() || s.final);
    if (!st.initially_reachable) {
      bool all = true;
      for (size_t i = 0; i < n; ++i)
        all = all &&
              hand->Evaluate(i, p[i] + hand->options().delta_f * normals[i], true).ik_converged;
      st.initially_reachable = all;
    }
  }
  const int solves_at_start = hand ? hand->ik_solves() : 0;
  for (int it = 0; it < o.max_iterations; ++it) {
    if (hand && o.max_ik_solves > 0 && hand->ik_solves() - solves_at_start >= o.max_ik_solves)
      break;  // the budget: kStepCap
    evaluate_all();
    // The interpolating plane of the contacts, its normal kept on the side of the last one.
    Vector3d mean = Vector3d::Zero();
    for (size_t i = 0; i < n; ++i) mean += p[i];
    mean /= static_cast<double>(n);
    Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
    for (const auto& x : p) C += (x - mean) * (x - mean).transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(C);
    Vector3d nrm = es.eigenvectors().col(0);
    if (nrm.dot(st.plane_normal) < 0) nrm = -nrm;
    st.plane_normal = nrm;
    const Vector3d c_pi = com - nrm.dot(com - mean) * nrm;
    const Vector3d f_cm = o.k_cm * (com - c_pi) / L;
    // Cyclic order about the normal, theta_i to the next contact.
    const Vector3d ex = nrm.unitOrthogonal(), ey = nrm.cross(ex);
    std::vector<std::pair<double, size_t>> order;
    std::vector<Vector3d> r(n);
    for (size_t i = 0; i < n; ++i) {
      r[i] = p[i] - nrm.dot(p[i] - mean) * nrm - c_pi;
      order.emplace_back(std::atan2(r[i].dot(ey), r[i].dot(ex)), i);
    }
    std::sort(order.begin(), order.end());
    double max_force = 0;
    const bool shaped = hand && o.hand_polygon && hand->hand_shaped();
    std::vector<double> targets;
    if (shaped) {
      std::vector<size_t> slots;
      double radius = 0;
      for (const auto& [angle, i] : order) slots.push_back(i), radius += r[i].norm();
      targets = hand->PolygonAngles(slots, radius / static_cast<double>(n));
    }
    for (size_t k = 0; k < n; ++k) {
      const size_t i = order[k].second;
      double theta = order[(k + 1) % n].first - order[k].first;
      if (k + 1 == n) theta += 2 * M_PI;
      const double theta_target = shaped ? targets[k] : 2 * M_PI / n;
      const Vector3d p_pi = p[i] - nrm.dot(p[i] - mean) * nrm;
      Vector3d f = o.k_plane * (p_pi - p[i]) / L + f_cm;
      const double rn = r[i].norm();
      if (rn > 1e-12) {
        const Vector3d t =
            nrm.cross(r[i]).normalized();  // towards increasing angle, i.e. contact j
        f += o.k_e * (theta - theta_target) * t;
        f += o.k_a * r[i] / rn;
      }
      if (support && o.table_clearance > 0) {
        // With a hand, the floating target p + delta_f n must clear the table too (at the
        // bottom of a lying object the target is below the contact).
        double h = plane.head<3>().dot(p[i]) + plane[3];
        if (hand) {
          const Vector3d target = p[i] + hand->options().delta_f * normals[i];
          h = std::min(h, plane.head<3>().dot(target) + plane[3]);
        }
        if (h < o.table_clearance) {
          const double s_b = std::max(h / o.table_clearance, 1e-3);
          f += std::min(o.k_b * (1.0 / s_b - 1.0), 10.0) * plane.head<3>();
        }
      }
      const Vector3d& v = normals[i];
      if (o.k_n > 0) {
        // Normal alignment: ascend a = -n . (c - x)/|c - x| (the inward normal towards the
        // contacts' centre c), its gradient by central differences in grid coordinates.
        auto align = [&](double du, double dv) {
          FloatingContact c = st.contacts[i];
          c.u += du;
          c.v = std::clamp(c.v + dv, 0.0, g.parallels - 1.0);
          const ContactFrame fr = EvaluateContact(s, c);
          const Vector3d d = mean - fr.position;
          return d.norm() > 1e-12 ? -fr.normal.dot(d.normalized()) : 0.0;
        };
        const double hh = 0.25;
        const Eigen::Vector2d da((align(hh, 0) - align(-hh, 0)) / (2 * hh),
                                 (align(0, hh) - align(0, -hh)) / (2 * hh));
        Eigen::Matrix<double, 3, 2> T;
        T.col(0) = frames[i].t_u;
        T.col(1) = frames[i].t_v;
        const Eigen::Matrix2d G = T.transpose() * T + 1e-12 * Eigen::Matrix2d::Identity();
        f += o.k_n * L * (T * G.ldlt().solve(da));
      }
      if (hand) {
        const Vector3d t1 = (frames[i].t_u - frames[i].t_u.dot(v) * v).normalized();
        const Vector3d t2 = v.cross(t1);
        const double cell = 0.5 * (frames[i].t_u.norm() + frames[i].t_v.norm());
        f += hand->Force(i, p[i], v, t1, t2, hand->options().ring_cells * cell);
      }
      fp[i] = f - f.dot(v) * v;
      if (!fp[i].allFinite()) {
        // Finite weights and a finite surface give finite forces: a bug or a surface gone bad.
        core::ThrowInvalid("", "planner force", "contact " + std::to_string(i),
                           "not finite at iteration " + std::to_string(it) + " on snapshot " +
                               std::to_string(s.step) +
                               " (the surface or an option is not "
                               "finite)");
      }
      max_force = std::max(max_force, fp[i].norm());
    }
    out.max_force = max_force;
    out.iterations = it;
    if (max_force <= o.sigma_f) {
      out.converged = true;
      break;
    }
    if (!discrete && still >= o.stationary_iterations) {
      out.converged = stationary = true;
      break;
    }
    // Stationary in its metrics: over the last metric_window iterations the grasp's
    // equilateral error, centre-of-mass distance and polygon area have settled (contacts that
    // creep along a barrier without improving the grasp).
    if (!discrete && o.metric_window > 0 && it % o.metric_window == 0) {
      const GraspMetrics gm = MeasureGrasp(p, com, nrm);
      if (it > 0 &&
          std::abs(gm.equilateral_error_deg - window_start.equilateral_error_deg) <
              o.metric_tolerance_deg &&
          std::abs(gm.com_plane_distance_m - window_start.com_plane_distance_m) <
              o.metric_tolerance_m &&
          std::abs(gm.polygon_area_m2 - window_start.polygon_area_m2) <
              1e-3 * window_start.polygon_area_m2) {
        out.converged = stationary = true;
        break;
      }
      window_start = gm;
    }
    double largest_move = 0;
    if (hand) st.trace_wrist.push_back(hand->placement().T_world_palm);
    for (size_t i = 0; i < n; ++i) {
      st.trace[i].push_back(p[i]);
      st.trace_normals[i].push_back(normals[i]);
      if (discrete) {
        // The paper's rule: to the 8-ring node whose direction best matches f'.
        if (fp[i].norm() <= o.sigma_f) continue;
        const int u0 = static_cast<int>(st.contacts[i].u), v0 = static_cast<int>(st.contacts[i].v);
        double best = -2;
        FloatingContact next = st.contacts[i];
        for (int dv = -1; dv <= 1; ++dv)
          for (int du = -1; du <= 1; ++du) {
            const int vv = v0 + dv;
            if ((du == 0 && dv == 0) || vv < 0 || vv >= g.parallels) continue;
            const int uu = static_cast<int>(Wrap(u0 + du, g.meridians));
            const Vector3d d = s.positions[g.Index(vv, uu)] - p[i];
            const double c = d.normalized().dot(fp[i].normalized());
            if (c > best) best = c, next = {static_cast<double>(uu), static_cast<double>(vv)};
          }
        st.contacts[i] = next;
        continue;
      }
      // Continuous: move by eta f' in the tangent plane, expressed in grid coordinates.
      if (fp[i].dot(st.last_force[i]) < 0) {
        st.step[i] *= 0.5;  // the force reversed: we overshot
      } else {
        st.step[i] = std::min(st.step[i] * 1.1, o.max_step);
      }
      st.last_force[i] = fp[i];
      const Vector3d dp = st.step[i] * L * fp[i];
      Eigen::Matrix<double, 3, 2> T;
      T.col(0) = frames[i].t_u;
      T.col(1) = frames[i].t_v;
      Eigen::Vector2d duv = (T.transpose() * T + 1e-12 * Eigen::Matrix2d::Identity())
                                .ldlt()
                                .solve(T.transpose() * dp);
      const double cap = 0.5;  // at most half a cell per iteration
      if (duv.cwiseAbs().maxCoeff() > cap) duv *= cap / duv.cwiseAbs().maxCoeff();
      largest_move = std::max(largest_move, (T * duv).norm());
      st.contacts[i].u = Wrap(st.contacts[i].u + duv.x(), g.meridians);
      st.contacts[i].v = std::clamp(st.contacts[i].v + duv.y(), 0.0, g.parallels - 1.0);
    }
    still = (!discrete && largest_move <= o.stationary_tolerance) ? still + 1 : 0;
    ++st.iterations;
  }
  out.positions.resize(n);
  out.normals.resize(n);
  for (size_t i = 0; i < n; ++i) {
    const ContactFrame f = EvaluateContact(s, st.contacts[i]);
    out.positions[i] = f.position;
    out.normals[i] = f.normal;
  }
  out.metrics = MeasureGrasp(out.positions, com, st.plane_normal);
  out.status = !out.converged ? PlanStatus::kStepCap
               : stationary   ? PlanStatus::kStationary
                              : PlanStatus::kConverged;
  if (hand) {
    bool all = true;
    for (size_t i = 0; i < n; ++i)
      all = all &&
            hand->Evaluate(i, out.positions[i] + hand->options().delta_f * out.normals[i], true)
                .ik_converged;
    if (!all) {
      out.status = st.initially_reachable.value_or(true) ? PlanStatus::kUnreachable
                                                         : PlanStatus::kNoReachableStart;
    }
  }
  return out;
}

}  // namespace visgrasp::grasp
