#include "visgrasp/traj/trajectory.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>

#include "visgrasp/core/error.hpp"
#include "visgrasp/hand/kinematics.hpp"

namespace visgrasp::traj {
namespace {

using Eigen::Vector3d;

// Cubic Hermite (Catmull-Rom tangents, zero at the ends) through points y_0..y_{N-1} at
// uniform parameters s_k = k / (N - 1).
struct Spline {
  std::vector<Vector3d> y, m;
  explicit Spline(std::vector<Vector3d> pts) : y(std::move(pts)) {
    const size_t n = y.size();
    m.assign(n, Vector3d::Zero());
    for (size_t k = 1; k + 1 < n; ++k) m[k] = 0.5 * (y[k + 1] - y[k - 1]);
  }
  // Position, d/ds and d2/ds2 at s in [0, 1].
  void Eval(double s, Vector3d* p, Vector3d* dp, Vector3d* ddp) const {
    const size_t n = y.size();
    if (n == 1) {
      *p = y[0];
      if (dp) dp->setZero();
      if (ddp) ddp->setZero();
      return;
    }
    const double segs = static_cast<double>(n - 1);
    const double x = std::clamp(s, 0.0, 1.0) * segs;
    const size_t k = std::min(static_cast<size_t>(x), n - 2);
    const double u = x - static_cast<double>(k);
    const double h00 = 2 * u * u * u - 3 * u * u + 1, h10 = u * u * u - 2 * u * u + u;
    const double h01 = -2 * u * u * u + 3 * u * u, h11 = u * u * u - u * u;
    *p = h00 * y[k] + h10 * m[k] + h01 * y[k + 1] + h11 * m[k + 1];
    if (dp) {
      const double d00 = 6 * u * u - 6 * u, d10 = 3 * u * u - 4 * u + 1;
      const double d01 = -6 * u * u + 6 * u, d11 = 3 * u * u - 2 * u;
      *dp = segs * (d00 * y[k] + d10 * m[k] + d01 * y[k + 1] + d11 * m[k + 1]);
    }
    if (ddp) {
      const double e00 = 12 * u - 6, e10 = 6 * u - 4, e01 = -12 * u + 6, e11 = 6 * u - 2;
      *ddp = segs * segs * (e00 * y[k] + e10 * m[k] + e01 * y[k + 1] + e11 * m[k + 1]);
    }
  }
};

// A time law s(t) over [0, 1] from rest to rest, under a bound on s' at each of M + 1 samples
// (from the speed and curvature limits) and on s'' (forward-backward pass, constant s'' between
// samples): near time-optimal, with continuous s'.
struct TimeLaw {
  std::vector<double> s, sd, t;
  TimeLaw(const std::vector<double>& sd_max, const std::vector<double>& sdd_max) {
    const size_t M = sd_max.size() - 1;
    const double ds = 1.0 / static_cast<double>(M);
    s.resize(M + 1);
    sd.assign(M + 1, 0.0);
    for (size_t k = 0; k <= M; ++k) s[k] = static_cast<double>(k) * ds;
    for (size_t k = 0; k < M; ++k)
      sd[k + 1] = std::min(sd_max[k + 1], std::sqrt(sd[k] * sd[k] + 2 * sdd_max[k] * ds));
    sd[M] = 0;
    for (size_t k = M; k-- > 0;)
      sd[k] = std::min(sd[k], std::sqrt(sd[k + 1] * sd[k + 1] + 2 * sdd_max[k] * ds));
    sd[0] = 0;
    t.assign(M + 1, 0.0);
    for (size_t k = 0; k < M; ++k) t[k + 1] = t[k] + 2 * ds / std::max(sd[k] + sd[k + 1], 1e-12);
  }
  double duration() const { return t.back(); }
  std::pair<double, double> At(double time) const {
    if (time <= 0) return {0.0, 0.0};
    if (time >= t.back()) return {1.0, 0.0};
    const size_t k =
        static_cast<size_t>(std::upper_bound(t.begin(), t.end(), time) - t.begin()) - 1;
    const double ds = s[k + 1] - s[k];
    const double c = (sd[k + 1] * sd[k + 1] - sd[k] * sd[k]) / (2 * ds);
    const double tau = time - t[k];
    return {s[k] + sd[k] * tau + 0.5 * c * tau * tau, sd[k] + c * tau};
  }
};

double Deg(double rad) { return rad * 180 / M_PI; }

// One phase of the motion: every finger along its own spline on one parameter s, under one time
// law. Sampled 20 times per spline segment, the allowed s' is min(v_max/|p'|, sqrt(0.45 a_max /
// |p''|)) and s'' <= 0.45 a_max / |p'| (a tenth of a_max left for the variation of p' and p''
// between the samples), over the fingers' worst.
struct Phase {
  std::vector<Spline> paths;
  bool moves = false;
  TimeLaw law;
  Phase(std::vector<Spline> p, double v_max, double a_max)
      : paths(std::move(p)), law(Bounds(paths, v_max, a_max, &moves)) {}
  double duration() const { return moves ? law.duration() : 0.0; }
  // Palm-frame position and velocity of finger i at time t from the phase's start.
  void At(size_t i, double t, Vector3d* p, Vector3d* v) const {
    const auto [s, ds] = moves ? law.At(t) : std::pair<double, double>{1.0, 0.0};
    Vector3d dp;
    paths[i].Eval(s, p, &dp, nullptr);
    *v = dp * ds;
  }

 private:
  static TimeLaw Bounds(const std::vector<Spline>& paths, double v_max, double a_max, bool* moves) {
    size_t segments = 1;
    for (const auto& sp : paths) segments = std::max(segments, sp.y.size() - 1);
    const int samples = static_cast<int>(segments) * 20;
    std::vector<double> sd_max(static_cast<size_t>(samples) + 1), sdd_max(sd_max.size());
    double dp_max = 0;
    for (int k = 0; k <= samples; ++k) {
      double dp_k = 0, ddp_k = 0;
      for (const auto& sp : paths) {
        Vector3d p, dp, ddp;
        sp.Eval(static_cast<double>(k) / samples, &p, &dp, &ddp);
        dp_k = std::max(dp_k, dp.norm());
        ddp_k = std::max(ddp_k, ddp.norm());
      }
      dp_max = std::max(dp_max, dp_k);
      double v = v_max / std::max(dp_k, 1e-12);
      if (ddp_k > 0) v = std::min(v, std::sqrt(0.45 * a_max / ddp_k));
      sd_max[static_cast<size_t>(k)] = v;
      sdd_max[static_cast<size_t>(k)] = 0.45 * a_max / std::max(dp_k, 1e-12);
    }
    *moves = dp_max > 1e-9;
    return TimeLaw(sd_max, sdd_max);
  }
};

}  // namespace

void TrajectoryOptions::Validate() const {
  core::Validator v("TrajectoryOptions");
  v.Require(via_spacing > 0, "via_spacing", via_spacing, "must be > 0 m")
      .Require(filter_alpha > 0 && filter_alpha <= 1, "filter_alpha", filter_alpha,
               "must be in (0, 1]")
      .Require(max_speed > 0, "max_speed", max_speed, "must be > 0 m/s")
      .Require(max_acceleration > 0, "max_acceleration", max_acceleration, "must be > 0 m/s^2")
      .Require(control_rate >= 10, "control_rate", control_rate, "must be >= 10 Hz")
      .Require(gain > 0 && gain / control_rate < 2, "gain", gain,
               "must be > 0 with K * T_s < 2 (stability of the discrete loop)")
      .Require(damping >= 0, "damping", damping, "must be >= 0")
      .Require(singular_threshold > 0 && singular_threshold < 1, "singular_threshold",
               singular_threshold, "must be in (0, 1)")
      .Require(output_rate > 0 && output_rate <= control_rate, "output_rate", output_rate,
               "must be in (0, control_rate]")
      .Require(guard_speed > 0, "guard_speed", guard_speed, "must be > 0 m/s")
      .Require(underactuated_tolerance >= 0, "underactuated_tolerance", underactuated_tolerance,
               "must be >= 0 m")
      .Require(default_joint_velocity >= 0, "default_joint_velocity", default_joint_velocity,
               "must be >= 0 (0: required in the URDF)");
  v.Throw();
}

const char* ToString(TrajectoryStatus s) {
  switch (s) {
    case TrajectoryStatus::kOk:
      return "ok";
    case TrajectoryStatus::kUnreachableStart:
      return "unreachable start";
    case TrajectoryStatus::kLeavesWorkspace:
      return "path leaves the workspace";
    case TrajectoryStatus::kNoVelocityLimit:
      return "no velocity limit";
    case TrajectoryStatus::kUnreachableContact:
      return "unreachable contact";
  }
  return "?";
}

Trajectory PlanTrajectory(const hand::HandModel& hand, const GraspMotion& mo,
                          const TrajectoryOptions& o) {
  o.Validate();
  const size_t nf = mo.fingers.size();
  core::Validator mv("GraspMotion");
  mv.Require(nf >= 1, "fingers", static_cast<int>(nf), "must be >= 1")
      .Require(mo.final_positions.size() == nf && mo.final_normals.size() == nf, "final_positions",
               static_cast<int>(mo.final_positions.size()), "must have one entry per finger")
      .Require(mo.positions.size() == nf && mo.normals.size() == nf, "positions",
               static_cast<int>(mo.positions.size()), "must have one trace per finger")
      .Require(mo.delta_f >= 0, "delta_f", mo.delta_f, "must be >= 0 m")
      .Require(mo.guard_overshoot >= 0 && mo.guard_overshoot <= 0.1, "guard_overshoot",
               mo.guard_overshoot, "must be in [0, 0.1] m");
  for (size_t i = 0; i < nf && i < mo.positions.size(); ++i) {
    mv.Require(mo.positions[i].size() == mo.wrist.size() && mo.normals[i].size() == mo.wrist.size(),
               "positions", static_cast<int>(mo.positions[i].size()),
               "every trace needs one normal and one wrist pose per point");
    mv.Require(mo.fingers[i] >= 0 && mo.fingers[i] < static_cast<int>(hand.size()), "finger",
               mo.fingers[i], "no such finger");
  }
  for (const auto& [f, q] : mo.parked) {
    const bool known = f >= 0 && f < static_cast<int>(hand.size());
    mv.Require(known, "parked", f, "no such finger");
    if (known)
      mv.Require(q.size() == hand.fingers[static_cast<size_t>(f)].dofs(), "parked", f,
                 "must give the finger's independent joints");
    for (int g : mo.fingers) mv.Require(g != f, "parked", f, "is a used finger");
  }
  mv.Throw();

  Trajectory out;
  // Joint names and velocity limits of the used fingers' independent joints.
  std::vector<Eigen::VectorXd> vel_limit(nf);
  for (size_t i = 0; i < nf; ++i) {
    const hand::Finger& f = hand.fingers[static_cast<size_t>(mo.fingers[i])];
    vel_limit[i].resize(f.dofs());
    for (int k = 0; k < f.dofs(); ++k) {
      const hand::Joint& j = f.joints[static_cast<size_t>(f.independent[static_cast<size_t>(k)])];
      out.joint_names.push_back(j.name);
      double v = j.velocity > 0 ? j.velocity : o.default_joint_velocity;
      if (!(v > 0)) {
        out.status = TrajectoryStatus::kNoVelocityLimit;
        out.message = "joint " + j.name + " of " + hand.source +
                      " has no velocity limit (give one in the URDF or a default joint velocity)";
        return out;
      }
      vel_limit[i][k] = v;
    }
  }
  // The parked fingers' joints, held (their positions are the same at every point).
  std::vector<double> held;
  for (const auto& [f, q] : mo.parked) {
    const hand::Finger& finger = hand.fingers[static_cast<size_t>(f)];
    for (int k = 0; k < finger.dofs(); ++k) {
      out.joint_names.push_back(
          finger.joints[static_cast<size_t>(finger.independent[static_cast<size_t>(k)])].name);
      held.push_back(q[k]);
    }
  }

  // 0. Each finger's closing at the final wrist pose: the contact, the approach traced back from
  // it along the outward normal (delta_f) and the guarded close on past it (hand::TraceClosing,
  // as grasp::HandBarrier::Check does it).
  std::vector<Vector3d> contact_palm(nf), normal_palm(nf);
  std::vector<Spline> approach_path, guard_path;
  {
    hand::HandData dd(hand);
    for (size_t i = 0; i < nf; ++i) {
      const int f = mo.fingers[i];
      const hand::Finger& finger = hand.fingers[static_cast<size_t>(f)];
      contact_palm[i] = mo.final_wrist.inverse() * mo.final_positions[i];
      normal_palm[i] = (mo.final_wrist.linear().transpose() * mo.final_normals[i]).normalized();
      hand::IkOptions at;
      at.restarts = 16;
      at.max_iterations = 100;
      // A finger with fewer than 3 joints: as close as it can get, accepted within
      // underactuated_tolerance.
      const double accept = finger.dofs() < 3 ? o.underactuated_tolerance : at.tolerance;
      hand::IkOptions loose = at;
      loose.tolerance = std::max(at.tolerance, accept);
      // Warm started from the check's configuration at the contact when given, else from the
      // floating target's solution, as the check is.
      const bool given = i < mo.contact_q.size() && mo.contact_q[i].size() == finger.dofs();
      const Eigen::VectorXd start =
          given
              ? mo.contact_q[i]
              : hand::SolveIk(hand, dd, f, Vector3d(contact_palm[i] + mo.delta_f * normal_palm[i]),
                              finger.MidRange(), loose)
                    .q;
      const hand::IkResult ik =
          hand::SolveIkClosest(hand, dd, f, contact_palm[i], start, at, accept);
      if (ik.status != hand::IkStatus::kConverged) {
        out.status = TrajectoryStatus::kUnreachableContact;
        out.message = "finger " + finger.name + " cannot reach its contact (IK residual " +
                      core::ToText(ik.residual_m) + " m)";
        return out;
      }
      std::vector<Vector3d> back =
          hand::TraceClosing(hand, dd, f, ik.q, normal_palm[i], mo.delta_f);
      std::reverse(back.begin(), back.end());
      approach_path.emplace_back(back);
      guard_path.emplace_back(
          hand::TraceClosing(hand, dd, f, ik.q, -normal_palm[i], mo.guard_overshoot));
    }
  }

  // 1. Via points: trace iterations where some finger moved at least via_spacing, then the
  // final configuration. Floating targets in the palm frame of their iteration.
  const size_t K = mo.wrist.size();
  std::vector<size_t> picks;
  for (size_t k = 0; k < K; ++k) {
    if (picks.empty()) {
      picks.push_back(k);
      continue;
    }
    double moved = 0;
    for (size_t i = 0; i < nf; ++i)
      moved = std::max(moved, (mo.positions[i][k] - mo.positions[i][picks.back()]).norm());
    if (moved >= o.via_spacing) picks.push_back(k);
  }
  // Iterations that the hand could not reach at their own wrist pose are skipped: the leading
  // ones (the planner's barrier works on the way; the inflated first surfaces can be out of
  // reach) and any later one where the barrier's pull brought a contact back into reach.
  {
    hand::HandData dd(hand);
    hand::IkOptions check;
    check.restarts = 4;
    std::vector<size_t> kept;
    for (const size_t k : picks) {
      const Eigen::Isometry3d Tinv = mo.wrist[k].inverse();
      bool all = true;
      for (size_t i = 0; i < nf && all; ++i) {
        const int f = mo.fingers[i];
        const Vector3d target =
            Tinv * Vector3d(mo.positions[i][k] + mo.delta_f * mo.normals[i][k].normalized());
        all = hand::SolveIk(hand, dd, f, target, hand.fingers[static_cast<size_t>(f)].MidRange(),
                            check)
                  .status == hand::IkStatus::kConverged;
      }
      if (all) kept.push_back(k);
    }
    out.skipped_via_points = static_cast<int>(picks.size() - kept.size());
    picks = std::move(kept);
  }
  const size_t N = picks.size() + 1;
  out.via_points = static_cast<int>(N);
  std::vector<std::vector<Vector3d>> via(nf, std::vector<Vector3d>(N));
  std::vector<Vector3d> wrist_t(N);
  std::vector<Eigen::Quaterniond> wrist_q(N);
  for (size_t v = 0; v < N; ++v) {
    const bool last = v + 1 == N;
    const Eigen::Isometry3d& T = last ? mo.final_wrist : mo.wrist[picks[v]];
    wrist_t[v] = T.translation();
    wrist_q[v] = Eigen::Quaterniond(T.linear());
    for (size_t i = 0; i < nf; ++i) {
      if (last) {
        via[i][v] = approach_path[i].y.front();  // the approach's start
        continue;
      }
      const Vector3d p = mo.positions[i][picks[v]];
      const Vector3d n = mo.normals[i][picks[v]].normalized();
      via[i][v] = T.inverse() * Vector3d(p + mo.delta_f * n);
    }
  }
  // 2. The spatial low-pass filter (one-step delay), the final configuration kept exact.
  for (size_t v = 1; v + 1 < N; ++v) {
    for (size_t i = 0; i < nf; ++i)
      via[i][v] = o.filter_alpha * via[i][v] + (1 - o.filter_alpha) * via[i][v - 1];
    wrist_t[v] = o.filter_alpha * wrist_t[v] + (1 - o.filter_alpha) * wrist_t[v - 1];
    wrist_q[v] = wrist_q[v - 1].slerp(o.filter_alpha, wrist_q[v]);
  }
  std::vector<Spline> paths;
  for (size_t i = 0; i < nf; ++i) paths.emplace_back(via[i]);
  const Spline wrist_path(wrist_t);
  auto wrist_at = [&](double s) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    Vector3d p;
    wrist_path.Eval(s, &p, nullptr, nullptr);
    if (N == 1) {
      T.linear() = wrist_q[0].toRotationMatrix();
    } else {
      const double x = std::clamp(s, 0.0, 1.0) * static_cast<double>(N - 1);
      const size_t k = std::min(static_cast<size_t>(x), N - 2);
      T.linear() = wrist_q[k].slerp(x - static_cast<double>(k), wrist_q[k + 1]).toRotationMatrix();
    }
    T.translation() = p;
    return T;
  };

  // 3. Time laws: the floating path, the approach and the guarded close, each with every
  // finger on one parameter.
  const Phase floating(paths, o.max_speed, o.max_acceleration);
  const Phase approach(approach_path, o.max_speed, o.max_acceleration);
  const Phase guard(guard_path, o.guard_speed, o.max_acceleration);
  const double t1 = floating.duration(), t2 = approach.duration(), t3 = guard.duration();
  out.approach_start_s = t1;
  out.guarded_close_start_s = t1 + t2;
  out.duration_s = t1 + t2 + t3;
  // Desired palm-frame fingertip position and velocity of finger i at time t; the wrist.
  auto desired = [&](size_t i, double t, Vector3d* p, Vector3d* v) {
    if (t < t1) {
      floating.At(i, t, p, v);
    } else if (t < t1 + t2 || !guard.moves) {
      approach.At(i, t - t1, p, v);
    } else {
      guard.At(i, t - t1 - t2, p, v);
    }
  };
  auto wrist_at_time = [&](double t) {
    return t < t1 ? wrist_at(floating.moves ? floating.law.At(t).first : 1.0) : mo.final_wrist;
  };

  // Bounded work: a million control steps (over 16 minutes at 1 kHz) and no more.
  constexpr double kMaxControlSteps = 1e6;
  if (!(out.duration_s * o.control_rate <= kMaxControlSteps)) {
    core::ThrowInvalid("", "TrajectoryOptions", "duration " + core::ToText(out.duration_s) + " s",
                       "at " + core::ToText(o.control_rate) +
                           " Hz that is more than 1e6 control steps: raise max_speed (" +
                           core::ToText(o.max_speed) + " m/s), max_acceleration (" +
                           core::ToText(o.max_acceleration) + " m/s^2) or guard_speed (" +
                           core::ToText(o.guard_speed) + " m/s), or lower control_rate");
  }
  // 4. CLIK per finger.
  const double Ts = 1.0 / o.control_rate;
  const long steps = static_cast<long>(std::ceil(out.duration_s * o.control_rate));
  const long out_every = std::max(1L, std::lround(o.control_rate / o.output_rate));
  hand::HandData d(hand);
  std::vector<Eigen::VectorXd> q(nf), qd(nf);
  for (size_t i = 0; i < nf; ++i) {
    const int f = mo.fingers[i];
    Vector3d p0, v0;
    desired(i, 0, &p0, &v0);
    hand::IkOptions start;
    start.restarts = 16;
    start.max_iterations = 100;
    if (hand.fingers[static_cast<size_t>(f)].dofs() < 3)
      start.tolerance = std::max(start.tolerance, o.underactuated_tolerance);
    const hand::IkResult ik =
        hand::SolveIk(hand, d, f, p0, hand.fingers[static_cast<size_t>(f)].MidRange(), start);
    if (ik.status != hand::IkStatus::kConverged) {
      out.status = TrajectoryStatus::kUnreachableStart;
      out.message = "finger " + hand.fingers[static_cast<size_t>(f)].name +
                    " cannot reach the path's first point (IK residual " +
                    core::ToText(ik.residual_m) + " m)";
      return out;
    }
    q[i] = ik.q;
    qd[i] = Eigen::VectorXd::Zero(q[i].size());
  }
  out.tracking.assign(nf, {});
  out.desired.assign(nf, {});
  out.actual.assign(nf, {});
  std::vector<double> sq(nf, 0);
  std::vector<Vector3d> last_v(nf, Vector3d::Zero());
  std::vector<Vector3d> approach_mark(nf, Vector3d::Constant(std::nan("")));
  std::vector<Vector3d> at_contact(nf, Vector3d::Constant(std::nan("")));
  const double bound = 0.01;  // m: beyond this the path has left what the finger can follow
  auto record = [&](double t) {
    JointPoint jp;
    jp.time_from_start = t;
    const Eigen::Isometry3d W = wrist_at_time(t);
    for (size_t i = 0; i < nf; ++i) {
      for (int k = 0; k < q[i].size(); ++k) {
        jp.positions.push_back(q[i][k]);
        jp.velocities.push_back(qd[i][k]);
      }
      Vector3d p, v;
      desired(i, t, &p, &v);
      out.desired[i].push_back(W * p);
      out.actual[i].push_back(W * hand::FingertipPosition(hand, d, mo.fingers[i], q[i]));
    }
    for (const double x : held) {
      jp.positions.push_back(x);
      jp.velocities.push_back(0.0);
    }
    out.points.push_back(std::move(jp));
    out.wrist.push_back(W);
  };
  for (long step = 0; step <= steps; ++step) {
    const double t = std::min(step * Ts, out.duration_s);
    for (size_t i = 0; i < nf; ++i) {
      const int f = mo.fingers[i];
      const hand::Finger& finger = hand.fingers[static_cast<size_t>(f)];
      Vector3d pd, vd;
      desired(i, t, &pd, &vd);
      if (step > 0)
        out.max_velocity_jump = std::max(out.max_velocity_jump, (vd - last_v[i]).norm());
      last_v[i] = vd;
      const Vector3d p = hand::FingertipJacobian(hand, d, f, q[i]);
      const Vector3d e = pd - p;
      const double en = e.norm();
      sq[i] += en * en;
      auto& tr = out.tracking[i];
      tr.max_error_m = std::max(tr.max_error_m, en);
      tr.final_error_m = en;
      if (en > bound) {
        out.status = TrajectoryStatus::kLeavesWorkspace;
        out.message = "finger " + finger.name + " falls " + core::ToText(en) +
                      " m behind its path at t = " + core::ToText(t) + " s";
        return out;
      }
      if (t >= t1 && std::isnan(approach_mark[i].x()) &&
          (p - contact_palm[i]).dot(normal_palm[i]) <= 0.005) {
        approach_mark[i] = p;
      }
      if (t >= t1 + t2 && std::isnan(at_contact[i].x())) at_contact[i] = p;
      if (step == steps) continue;  // the last step only measures
      // q' = J+ (p'_d + K e), damped near singularities, velocity and position limits.
      const Vector3d v = vd + o.gain * e;
      const Eigen::VectorXd lo = finger.Lower(), hi = finger.Upper();
      // (No damping at all when the threshold is 0: the singularity test never fires.)
      Eigen::VectorXd dq = hand::DampedLeastSquaresStep(
          d.J, v, q[i], lo, hi, {o.singular_threshold > 0 ? o.damping : 0.0, o.singular_threshold});
      double scale = 1;
      for (int k = 0; k < dq.size(); ++k)
        if (std::abs(dq[k]) > vel_limit[i][k])
          scale = std::min(scale, vel_limit[i][k] / std::abs(dq[k]));
      dq *= scale;
      const Eigen::VectorXd qn = (q[i] + Ts * dq).cwiseMax(lo).cwiseMin(hi);
      qd[i] = (qn - q[i]) / Ts;
      q[i] = qn;
    }
    if (step % out_every == 0 || step == steps) {
      if (step == steps)
        for (auto& v : qd) v.setZero();  // at rest at the end
      record(t);
    }
  }
  const double samples_n = static_cast<double>(steps + 1);
  for (size_t i = 0; i < nf; ++i) {
    auto& tr = out.tracking[i];
    tr.rms_error_m = std::sqrt(sq[i] / samples_n);
    const Vector3d p_end = at_contact[i];
    tr.final_to_contact_m = (p_end - contact_palm[i]).norm();
    tr.overshoot_m = (guard_path[i].y.back() - guard_path[i].y.front()).dot(-normal_palm[i]);
    if (!std::isnan(approach_mark[i].x()) && (p_end - approach_mark[i]).norm() > 1e-6) {
      const double c = (p_end - approach_mark[i]).normalized().dot(-normal_palm[i]);
      tr.approach_angle_deg = Deg(std::acos(std::clamp(c, -1.0, 1.0)));
    }
    out.max_tracking_error_m = std::max(out.max_tracking_error_m, tr.max_error_m);
  }
  return out;
}

void WriteTrajectoryJson(const std::string& path, const Trajectory& t) {
  using nlohmann::json;
  auto vec = [](const Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); };
  json points = json::array();
  for (const auto& p : t.points)
    points.push_back({{"positions", p.positions},
                      {"velocities", p.velocities},
                      {"time_from_start", p.time_from_start}});
  json wrist = json::array();
  for (const auto& T : t.wrist) {
    const Eigen::Quaterniond q(T.linear());
    wrist.push_back(
        {{"translation", vec(T.translation())}, {"rotation_xyzw", {q.x(), q.y(), q.z(), q.w()}}});
  }
  json fingers = json::array();
  for (size_t i = 0; i < t.tracking.size(); ++i) {
    json des = json::array(), act = json::array();
    for (const auto& p : t.desired[i]) des.push_back(vec(p));
    for (const auto& p : t.actual[i]) act.push_back(vec(p));
    const auto& tr = t.tracking[i];
    fingers.push_back({{"desired_path", des},
                       {"actual_path", act},
                       {"rms_error_m", tr.rms_error_m},
                       {"max_error_m", tr.max_error_m},
                       {"final_error_m", tr.final_error_m},
                       {"final_to_contact_m", tr.final_to_contact_m},
                       {"approach_angle_deg", tr.approach_angle_deg},
                       {"overshoot_m", tr.overshoot_m}});
  }
  const json j = {{"format", "visgrasp.trajectory/1"},
                  {"status", ToString(t.status)},
                  {"message", t.message},
                  {"joint_names", t.joint_names},
                  {"points", points},
                  {"wrist", wrist},
                  {"fingertips", fingers},
                  {"duration_s", t.duration_s},
                  {"approach_start_s", t.approach_start_s},
                  {"guarded_close_start_s", t.guarded_close_start_s},
                  {"via_points", t.via_points},
                  {"max_tracking_error_m", t.max_tracking_error_m},
                  {"max_velocity_jump_m_s", t.max_velocity_jump}};
  std::ofstream f(path);
  if (!f) core::ThrowIo(path, "cannot open for writing");
  f << j.dump(1) << "\n";
  if (!f) core::ThrowIo(path, "write failed");
}

void WriteTrajectoryCsv(const std::string& path, const Trajectory& t) {
  std::ofstream f(path);
  if (!f) core::ThrowIo(path, "cannot open for writing");
  f << "time_from_start";
  for (const auto& n : t.joint_names) f << "," << n;
  for (const auto& n : t.joint_names) f << "," << n << "_velocity";
  f << "\n";
  for (const auto& p : t.points) {
    f << core::ToText(p.time_from_start);
    for (double x : p.positions) f << "," << core::ToText(x);
    for (double x : p.velocities) f << "," << core::ToText(x);
    f << "\n";
  }
  if (!f) core::ThrowIo(path, "write failed");
}

}  // namespace visgrasp::traj
