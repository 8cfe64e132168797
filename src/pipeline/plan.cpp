#include "visgrasp/pipeline/plan.hpp"

#include <chrono>
#include <exception>
#include <thread>

#include "visgrasp/core/error.hpp"

namespace visgrasp::pipeline {
namespace {

double Ms(std::chrono::steady_clock::time_point a, std::chrono::steady_clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

}  // namespace

PlanningResult ReconstructAndPlan(const recon::PreshapeResult& pre,
                                  const vision::SilhouetteLookup& hull,
                                  const std::optional<Eigen::Vector4d>& support,
                                  const PlanningOptions& o) {
  o.reconstruction.Validate();
  o.planner.Validate();
  core::Validator("PlanningOptions")
      .Require(o.iterations_per_snapshot >= 1, "iterations_per_snapshot", o.iterations_per_snapshot,
               "must be >= 1")
      .Require(o.snapshot_queue >= 1, "snapshot_queue", o.snapshot_queue, "must be >= 1")
      .Throw();
  PlanningResult out;
  const auto t0 = std::chrono::steady_clock::now();
  grasp::PlannerOptions intermediate = o.planner;
  intermediate.max_iterations = std::max(1, o.iterations_per_snapshot);
  bool seeded = false;
  std::optional<grasp::HandBarrier> barrier;
  const int n_f = static_cast<int>(pre.grasp.contacts.size());
  if (o.hand) barrier.emplace(*o.hand, n_f, o.barrier, support);
  auto plan_on = [&](const recon::Snapshot& s, bool final) {
    const auto a = std::chrono::steady_clock::now();
    if (!seeded) {
      // The palm goes on the side of the grasp plane away from the support plane.
      Eigen::Vector3d normal = pre.grasp.plane_normal;
      if (support && normal.dot(support->head<3>()) < 0) normal = -normal;
      out.state = grasp::InitialState(s, pre.grasp.contacts, normal, o.planner);
      seeded = true;
    }
    out.final_plan = grasp::PlanOnSnapshot(s, out.state, final ? o.planner : intermediate, support,
                                           barrier ? &*barrier : nullptr);
    out.iterations_per_snapshot.push_back(out.final_plan.iterations);
    out.planning_ms += Ms(a, std::chrono::steady_clock::now());
  };
  if (!o.parallel) {
    out.reconstruction = recon::Reconstruct(pre.ellipsoid, pre.centroid.point, hull,
                                            o.reconstruction, nullptr, true);
    out.reconstruction_ms = out.reconstruction.stats.time_ms;
    for (const auto& s : out.reconstruction.history) plan_on(*s, s->final);
  } else {
    recon::SnapshotBuffer buffer(o.every_snapshot ? recon::SnapshotBuffer::Handover::kEverySnapshot
                                                  : recon::SnapshotBuffer::Handover::kNewest,
                                 o.snapshot_queue);
    std::exception_ptr planner_error;
    std::thread planner([&] {
      try {
        while (const auto s = buffer.Next()) {
          plan_on(*s, s->final);
          if (s->final) break;
        }
      } catch (...) {
        planner_error = std::current_exception();
      }
      buffer.Close();  // the reconstruction must not wait for a reader that has stopped
    });
    try {
      out.reconstruction = recon::Reconstruct(pre.ellipsoid, pre.centroid.point, hull,
                                              o.reconstruction, &buffer, o.keep_history);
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
  out.status = out.final_plan.status;
  if (barrier && barrier->placed()) {
    out.hand = barrier->Check(out.final_plan.positions, out.final_plan.normals);
    out.ik_solves = barrier->ik_solves();
    const bool unreachable = out.status == grasp::PlanStatus::kUnreachable ||
                             out.status == grasp::PlanStatus::kNoReachableStart;
    if (unreachable && out.hand->reachable) {  // the final check's restarts found a solution
      out.status = !out.final_plan.converged                       ? grasp::PlanStatus::kStepCap
                   : out.final_plan.max_force <= o.planner.sigma_f ? grasp::PlanStatus::kConverged
                                                                   : grasp::PlanStatus::kStationary;
    } else if (!unreachable && !out.hand->reachable) {
      out.status = grasp::PlanStatus::kUnreachable;
    }
  }
  out.wall_ms = Ms(t0, std::chrono::steady_clock::now());
  return out;
}

traj::GraspMotion MotionFromPlan(const PlanningResult& r, double delta_f) {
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
  m.delta_f = delta_f;
  return m;
}

eval::TrueGrasp EvaluatePlanOnTruth(const PlanningResult& r, const mesh::TriangleMesh& truth,
                                    double delta_f, const eval::QualityOptions& quality) {
  std::vector<Eigen::Vector3d> start, dir;
  for (size_t i = 0; i < r.final_plan.positions.size(); ++i) {
    start.push_back(r.final_plan.positions[i] + delta_f * r.final_plan.normals[i]);
    dir.push_back(-r.final_plan.normals[i]);
  }
  return eval::EvaluateOnTruth(truth, start, dir, delta_f + 0.03, quality);
}

}  // namespace visgrasp::pipeline
