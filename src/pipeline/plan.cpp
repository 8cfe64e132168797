#include "visgrasp/pipeline/plan.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <thread>

#include "visgrasp/core/error.hpp"

namespace visgrasp::pipeline {
namespace {

double Ms(std::chrono::steady_clock::time_point a, std::chrono::steady_clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

// The planner's own check of a grasp on the surface it was planned on: the hand's kinematic
// check and force closure of point contacts with friction there (the true object is not known).
PlanningAttempt Judge(const recon::Snapshot& s, const grasp::SnapshotPlan& plan,
                      grasp::PlanStatus status, const std::optional<grasp::HandCheck>& hand,
                      const eval::QualityOptions& quality) {
  PlanningAttempt a;
  a.status = status;
  a.executable =
      (status == grasp::PlanStatus::kConverged || status == grasp::PlanStatus::kStationary) &&
      (!hand || hand->ok());
  double rho = 0;
  for (const auto& x : s.positions) rho = std::max(rho, (x - s.centre_of_mass).norm());
  std::vector<Eigen::Vector3d> inward;
  for (const auto& n : plan.normals) inward.push_back(-n);
  a.quality = eval::QualityOfWrenches(
      eval::ContactWrenches(plan.positions, inward, s.centre_of_mass, rho, quality));
  a.equilateral_error_deg = plan.metrics.equilateral_error_deg;
  a.iterations = plan.iterations;
  return a;
}

}  // namespace

bool PlanningAttempt::Better(const PlanningAttempt& other) const {
  if (good() != other.good()) return good();
  if (executable != other.executable) return executable;
  if (quality.force_closure != other.quality.force_closure) return quality.force_closure;
  return quality.epsilon > other.quality.epsilon;
}

void PlanningOptions::Validate() const {
  planner.Validate();
  barrier.Validate();
  quality.Validate();
  core::Validator("PlanningOptions")
      .Require(iterations_per_snapshot >= 1, "iterations_per_snapshot", iterations_per_snapshot,
               "must be >= 1")
      .Require(snapshot_queue >= 1, "snapshot_queue", snapshot_queue, "must be >= 1")
      .Require(offset_section >= 0 && offset_section <= 0.9, "offset_section", offset_section,
               "must be in [0, 0.9]")
      .Throw();
}

PlanningResult ReconstructAndPlan(const recon::PreshapeResult& pre,
                                  const vision::SilhouetteLookup& hull,
                                  const std::optional<Eigen::Vector4d>& support,
                                  const hand::HandModel* hand,
                                  const recon::ReconstructionOptions& ro,
                                  const PlanningOptions& o) {
  ro.Validate();
  o.Validate();
  PlanningResult out;
  out.delta_f = o.barrier.delta_f;
  const auto t0 = std::chrono::steady_clock::now();
  grasp::PlannerOptions intermediate = o.planner;
  intermediate.max_iterations = std::max(1, o.iterations_per_snapshot);
  bool seeded = false;
  std::optional<grasp::HandBarrier> barrier;
  const int n_f = static_cast<int>(pre.grasp.contacts.size());
  if (hand) barrier.emplace(*hand, n_f, o.barrier, support);
  // The grasp plane's normal on the side away from the support plane: the palm's side.
  auto palm_side = [&](Eigen::Vector3d normal) {
    if (support && normal.dot(support->head<3>()) < 0) normal = -normal;
    return normal;
  };
  std::shared_ptr<const recon::Snapshot> final_surface;
  auto plan_on = [&](const std::shared_ptr<const recon::Snapshot>& snapshot, bool final) {
    const recon::Snapshot& s = *snapshot;
    if (final) final_surface = snapshot;
    const auto a = std::chrono::steady_clock::now();
    if (!seeded) {
      out.state =
          grasp::InitialState(s, pre.grasp.contacts, palm_side(pre.grasp.plane_normal), o.planner);
      seeded = true;
    }
    out.final_plan = grasp::PlanOnSnapshot(s, out.state, final ? o.planner : intermediate, support,
                                           barrier ? &*barrier : nullptr);
    out.iterations_per_snapshot.push_back(out.final_plan.iterations);
    out.planning_ms += Ms(a, std::chrono::steady_clock::now());
  };
  if (!o.parallel) {
    out.reconstruction =
        recon::Reconstruct(pre.ellipsoid, pre.centroid.point, hull, ro, nullptr, true, o.progress);
    out.reconstruction_ms = out.reconstruction.stats.time_ms;
    for (const auto& s : out.reconstruction.history) plan_on(s, s->final);
  } else {
    recon::SnapshotBuffer buffer(o.every_snapshot ? recon::SnapshotBuffer::Handover::kEverySnapshot
                                                  : recon::SnapshotBuffer::Handover::kNewest,
                                 o.snapshot_queue);
    std::exception_ptr planner_error;
    std::thread planner([&] {
      try {
        while (const auto s = buffer.Next()) {
          plan_on(s, s->final);
          if (s->final) break;
        }
      } catch (...) {
        planner_error = std::current_exception();
      }
      buffer.Close();  // the reconstruction must not wait for a reader that has stopped
    });
    try {
      out.reconstruction = recon::Reconstruct(pre.ellipsoid, pre.centroid.point, hull, ro, &buffer,
                                              o.keep_history, o.progress);
    } catch (...) {
      buffer.Close();
      planner.join();
      throw;
    }
    buffer.Close();
    planner.join();
    if (planner_error) std::rethrow_exception(planner_error);
    out.reconstruction_wait_ms = buffer.WaitMs();
    out.reconstruction_ms = out.reconstruction.stats.time_ms - out.reconstruction_wait_ms;
  }
  auto finish = [&](const grasp::SnapshotPlan& plan, grasp::HandBarrier* hb,
                    std::optional<grasp::HandCheck>* check) {
    grasp::PlanStatus status = plan.status;
    if (!hb || !hb->placed()) return status;
    *check = hb->Check(plan.positions, plan.normals);
    const bool unreachable =
        status == grasp::PlanStatus::kUnreachable || status == grasp::PlanStatus::kNoReachableStart;
    if (unreachable && (*check)->reachable) {  // the final check's restarts found a solution
      status = !plan.converged                       ? grasp::PlanStatus::kStepCap
               : plan.max_force <= o.planner.sigma_f ? grasp::PlanStatus::kConverged
                                                     : grasp::PlanStatus::kStationary;
    } else if (!unreachable && !(*check)->reachable) {
      status = grasp::PlanStatus::kUnreachable;
    }
    return status;
  };
  out.status = finish(out.final_plan, barrier ? &*barrier : nullptr, &out.hand);
  if (barrier) out.ik_solves = barrier->ik_solves();
  out.initial_plane = pre.grasp.plane;
  if (final_surface) {
    PlanningAttempt first = Judge(*final_surface, out.final_plan, out.status, out.hand, o.quality);
    first.plane = pre.grasp.plane;
    first.k_n = o.planner.k_n;
    out.attempts.push_back(first);
    // The planner's own check failed: plan again on the final surface from the other
    // principal planes and keep the best grasp (never the true object: it is not known here).
    // Not in the paper's discrete mode: it is kept as the paper's reference.
    if (o.fallback_planes && o.planner.mode == grasp::PlannerMode::kContinuous && !first.good()) {
      const auto a = std::chrono::steady_clock::now();
      // First the same grasp continued with a stronger normal alignment (towards friction
      // cones that balance); then the same plane's section nearer the palm (offset_section:
      // a smaller ring that short fingers reach, the links higher above the support); then
      // each other principal plane through the centre and nearer the palm. Each start with the
      // planner's k_n and then with the stronger one.
      struct Candidate {
        int plane;
        double offset;
        double k_n;
        bool resume;
      };
      const double strong = std::max(4 * o.planner.k_n, 0.15);
      std::vector<double> offsets = {0.0};
      if (o.offset_section > 0) offsets.push_back(o.offset_section);
      std::vector<Candidate> candidates = {{pre.grasp.plane, 0, strong, true}};
      for (int k = 0; k < 3; ++k) {
        const int plane = (pre.grasp.plane + k) % 3;
        for (const double offset : offsets) {
          if (plane == pre.grasp.plane && offset == 0) continue;  // the first attempt
          candidates.push_back({plane, offset, o.planner.k_n, false});
          candidates.push_back({plane, offset, strong, false});
        }
      }
      const grasp::PlannerState resumed = out.state;
      for (const Candidate& c : candidates) {
        grasp::PlannerOptions po = o.planner;
        po.k_n = c.k_n;
        std::optional<grasp::HandBarrier> hb;
        grasp::PlannerState st;
        if (c.resume) {
          if (barrier) hb = *barrier;
          st = resumed;
        } else {
          const recon::InitialGrasp g =
              recon::InitialGraspOnPlane(pre.ellipsoid, n_f, c.plane, support, c.offset);
          if (hand) hb.emplace(*hand, n_f, o.barrier, support);
          st = grasp::InitialState(*final_surface, g.contacts, palm_side(g.plane_normal), po);
        }
        const int solves_before = hb ? hb->ik_solves() : 0;
        const grasp::SnapshotPlan plan =
            grasp::PlanOnSnapshot(*final_surface, st, po, support, hb ? &*hb : nullptr);
        std::optional<grasp::HandCheck> check;
        const grasp::PlanStatus status = finish(plan, hb ? &*hb : nullptr, &check);
        if (hb) out.ik_solves += hb->ik_solves() - solves_before;
        PlanningAttempt attempt = Judge(*final_surface, plan, status, check, o.quality);
        attempt.plane = c.plane;
        attempt.offset = c.offset;
        attempt.k_n = c.k_n;
        attempt.resumed = c.resume;
        out.attempts.push_back(attempt);
        if (attempt.Better(out.attempts[static_cast<size_t>(out.chosen_attempt)])) {
          out.chosen_attempt = static_cast<int>(out.attempts.size()) - 1;
          out.state = std::move(st);
          out.final_plan = plan;
          out.status = status;
          out.hand = check;
          out.initial_plane = c.plane;
        }
        if (attempt.good()) break;
      }
      out.planning_ms += Ms(a, std::chrono::steady_clock::now());
    }
  }
  out.wall_ms = Ms(t0, std::chrono::steady_clock::now());
  return out;
}

traj::GraspMotion MotionFromPlan(const PlanningResult& r) {
  if (!r.hand) {
    throw core::Error(core::ErrorKind::kInvalidInput, "", "hand", "none",
                      "a trajectory needs a plan made with a hand");
  }
  traj::GraspMotion m;
  m.fingers = r.hand->fingers;
  m.positions = r.state.trace;
  m.normals = r.state.trace_normals;
  m.wrist.assign(r.state.trace_wrist.begin(), r.state.trace_wrist.end());
  m.final_positions = r.final_plan.positions;
  m.final_normals = r.final_plan.normals;
  m.final_wrist = r.hand->T_world_palm;
  m.delta_f = r.delta_f;
  return m;
}

eval::TrueGrasp EvaluatePlanOnTruth(const PlanningResult& r, const mesh::TriangleMesh& truth,
                                    const eval::QualityOptions& quality) {
  const double delta_f = r.delta_f;
  std::vector<Eigen::Vector3d> start, dir;
  for (size_t i = 0; i < r.final_plan.positions.size(); ++i) {
    start.push_back(r.final_plan.positions[i] + delta_f * r.final_plan.normals[i]);
    dir.push_back(-r.final_plan.normals[i]);
  }
  return eval::EvaluateOnTruth(truth, start, dir, delta_f + 0.03, quality);
}

}  // namespace visgrasp::pipeline
