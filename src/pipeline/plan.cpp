#include "visgrasp/pipeline/plan.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <memory>
#include <thread>

#include "internal/parallel.hpp"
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
  if (hand) a.hand_shortfall = hand->shortfall;
  const double rho = eval::LargestDistance(s.positions, s.centre_of_mass);
  std::vector<Eigen::Vector3d> inward;
  for (const auto& n : plan.normals) inward.push_back(-n);
  a.quality = eval::QualityOfWrenches(
      eval::ContactWrenches(plan.positions, inward, s.centre_of_mass, rho, quality));
  a.equilateral_error_deg = plan.metrics.equilateral_error_deg;
  a.iterations = plan.iterations;
  a.fingers = static_cast<int>(plan.positions.size());
  return a;
}

}  // namespace

int PlanningAttempt::tier() const {
  if (!executable) return 0;
  if (!quality.force_closure) return 1;
  return robust.sure() ? 3 : 2;
}

bool PlanningAttempt::Better(const PlanningAttempt& other) const {
  if (tier() != other.tier()) return tier() > other.tier();
  if (quality.force_closure != other.quality.force_closure) return quality.force_closure;
  if (robust.value() != other.robust.value()) return robust.value() > other.robust.value();
  return quality.epsilon > other.quality.epsilon;
}

void PlanningOptions::Validate() const {
  planner.Validate();
  barrier.Validate();
  quality.Validate();
  core::Validator("PlanningOptions")
      .Require(iterations_per_snapshot >= 1, "iterations_per_snapshot", iterations_per_snapshot,
               "must be >= 1")
      .Require(iterations_per_snapshot <= 100000, "iterations_per_snapshot",
               iterations_per_snapshot, "must be <= 100000 (bounded work: docs/cli.md)")
      .Require(snapshot_queue >= 1 && snapshot_queue <= 100000, "snapshot_queue", snapshot_queue,
               "must be in [1, 100000]")
      .Require(min_fingers >= 2, "min_fingers", min_fingers, "must be >= 2")
      .Throw();
  search.Validate();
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
  out.guard_overshoot = o.barrier.guard_overshoot;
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
    if (o.on_reconstructed) o.on_reconstructed(out.reconstruction);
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
    // The caller's work on the reconstruction, beside the planner's last steps.
    std::exception_ptr caller_error;
    if (o.on_reconstructed) {
      try {
        o.on_reconstructed(out.reconstruction);
      } catch (...) {
        caller_error = std::current_exception();
      }
    }
    planner.join();
    if (planner_error) std::rethrow_exception(planner_error);
    if (caller_error) std::rethrow_exception(caller_error);
    out.reconstruction_wait_ms = buffer.WaitMs();
    out.reconstruction_ms = out.reconstruction.stats.time_ms - out.reconstruction_wait_ms;
  }
  // A surface that flew apart is not the object: the hand check and the global search on it
  // would be thrown away (Run() reports no grasp and drops the planning).
  if (out.reconstruction.status == recon::ReconstructionStatus::kDiverged) {
    out.wall_ms = Ms(t0, std::chrono::steady_clock::now());
    return out;
  }
  // The final surface's distance queries: the hand check tests the hand against it.
  std::unique_ptr<mesh::MeshDistance> final_distance;
  if (final_surface && hand) {
    final_distance = std::make_unique<mesh::MeshDistance>(
        recon::GridMesh(final_surface->grid, final_surface->positions));
  }
  auto finish = [&](const grasp::SnapshotPlan& plan, grasp::HandBarrier* hb,
                    std::optional<grasp::HandCheck>* check) {
    grasp::PlanStatus status = plan.status;
    if (!hb || !hb->placed()) return status;
    *check = hb->Check(plan.positions, plan.normals, final_distance.get());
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
    const recon::Snapshot& fs = *final_surface;
    auto judge = [&](const grasp::SnapshotPlan& plan, grasp::PlanStatus status,
                     const std::optional<grasp::HandCheck>& check) {
      PlanningAttempt a = Judge(fs, plan, status, check, o.quality);
      a.robust = grasp::ScoreGrasp(fs, plan.positions, plan.normals, &hull, o.quality, o.search);
      a.plane_normal = plan.metrics.plane_normal;
      return a;
    };
    PlanningAttempt first = judge(out.final_plan, out.status, out.hand);
    first.plane = pre.grasp.plane;
    first.plane_normal = palm_side(pre.grasp.plane_normal);
    first.k_n = o.planner.k_n;
    out.attempts.push_back(first);
    // The global search (not in the paper's discrete mode: it is kept as the paper's
    // reference). Never the true object: it is not known here.
    if (o.search.enabled && o.planner.mode == grasp::PlannerMode::kContinuous) {
      const auto a = std::chrono::steady_clock::now();
      std::vector<Eigen::Vector3d> axes;
      for (int k = 0; k < 3; ++k) axes.push_back(pre.ellipsoid.axes.col(k));
      struct Refined {
        grasp::PlannerState state;
        grasp::SnapshotPlan plan;
        grasp::PlanStatus status = grasp::PlanStatus::kStepCap;
        std::optional<grasp::HandCheck> check;
        PlanningAttempt attempt;
        int ik_solves = 0;
      };
      // Whether an attempt replaces the one kept so far: the better of the same finger count;
      // with fewer contacts than the kept grasp only a higher tier (a hand's full set is kept
      // unless fewer of its fingers give a grasp a tier more sure).
      auto beats = [&](const PlanningAttempt& x) {
        const PlanningAttempt& kept = out.attempts[static_cast<size_t>(out.chosen_attempt)];
        return x.fingers < kept.fingers ? x.tier() > kept.tier() : x.Better(kept);
      };
      auto offer = [&](Refined& r) {
        const bool better = beats(r.attempt);
        out.attempts.push_back(r.attempt);
        if (better) {
          out.chosen_attempt = static_cast<int>(out.attempts.size()) - 1;
          out.state = std::move(r.state);
          out.final_plan = r.plan;
          out.status = r.status;
          out.hand = r.check;
          out.initial_plane = r.attempt.plane;
        }
      };
      // One pass of the search with n contacts: the preshape's count first (with the first
      // grasp among the candidates), then fewer (PlanningOptions::min_fingers).
      auto search = [&](int n) {
        const bool fewer = n < n_f;
        std::optional<grasp::HandBarrier> fresh;
        if (hand) fresh.emplace(*hand, n, o.barrier, support);
        auto angles = [&](double radius) {
          if (fresh) return fresh->StartAngles(radius);
          std::vector<double> regular;
          for (int k = 0; k < n; ++k) regular.push_back(2 * M_PI * k / n);
          return regular;
        };
        const auto ts = std::chrono::steady_clock::now();
        const std::vector<grasp::GraspStart> starts =
            grasp::SearchStarts(fs, n, angles, axes, support, &hull, o.quality, o.search);
        out.search_ms += Ms(ts, std::chrono::steady_clock::now());
        struct Job {
          const grasp::GraspStart* start = nullptr;  // null: the first grasp continued
          double k_n = 0;
        };
        // The hand's reach at each start: the hand placed for it (hand::PlaceHand and one round
        // of the barrier's local placement search) and every floating target reached with a
        // positive margin (links above the table, clear of each other, the contact reached too).
        // Reachable starts first, in their robust order.
        std::vector<const grasp::GraspStart*> ranked;
        {
          std::vector<std::pair<int, const grasp::GraspStart*>> by_reach(starts.size());
          std::vector<int> reach_solves(starts.size(), 0);
          internal::ParallelFor(starts.size(), o.search.threads, [&](size_t k) {
            const grasp::GraspStart& st = starts[k];
            int reach = 1;
            if (hand) {
              grasp::HandBarrier hb(*hand, n, o.barrier, support);
              Eigen::Vector3d mean = Eigen::Vector3d::Zero();
              for (const auto& x : st.points) mean += x;
              mean /= static_cast<double>(st.points.size());
              const Eigen::Vector3d c =
                  fs.centre_of_mass -
                  st.plane_normal.dot(fs.centre_of_mass - mean) * st.plane_normal;
              hb.Place(st.points, st.normals, st.plane_normal, c, false);  // local: cheap
              bool all = true;
              for (size_t i = 0; i < st.points.size() && all; ++i) {
                const grasp::FingerMargins m =
                    hb.Evaluate(i, st.points[i] + o.barrier.delta_f * st.normals[i], false,
                                o.barrier.ik, &st.normals[i]);
                all = m.ik_converged && m.margin > 0;
              }
              reach = all ? 1 : 0;
              reach_solves[k] = hb.ik_solves();
            }
            by_reach[k] = {reach, &st};
          });
          for (const int s : reach_solves) out.ik_solves += s;
          std::stable_sort(by_reach.begin(), by_reach.end(),
                           [](const auto& x, const auto& y) { return x.first > y.first; });
          for (const auto& [reach, st] : by_reach) {
            if (static_cast<int>(ranked.size()) >= o.search.refine) break;
            ranked.push_back(st);
          }
        }
        std::vector<Job> jobs;
        const double strong = std::max(4 * o.planner.k_n, 0.15);
        if (!fewer && first.tier() < 3) jobs.push_back({nullptr, strong});
        for (const grasp::GraspStart* sp : ranked) {
          const grasp::GraspStart& st = *sp;
          // A good first grasp is refined against only the starts that score better.
          if (!fewer && first.tier() == 3 &&
              (st.score.marginal() ||
               st.score.value() <= o.search.improvement * first.robust.value()))
            continue;
          jobs.push_back({&st, o.planner.k_n});
        }
        std::vector<Refined> refined(jobs.size());
        const grasp::PlannerState resumed = out.state;
        auto refine = [&](size_t j) {
          Refined& r = refined[j];
          const Job& job = jobs[j];
          grasp::PlannerOptions po = o.planner;
          po.k_n = job.k_n;
          po.max_iterations = std::min(po.max_iterations, o.search.refine_iterations);
          po.max_ik_solves = o.search.refine_ik_solves;
          std::optional<grasp::HandBarrier> hb;
          if (job.start == nullptr) {
            if (barrier) hb = *barrier;
            r.state = resumed;
          } else {
            if (hand) hb.emplace(*hand, n, o.barrier, support);
            r.state = grasp::InitialState(fs, job.start->points, job.start->plane_normal, po);
          }
          r.plan = grasp::PlanOnSnapshot(fs, r.state, po, support, hb ? &*hb : nullptr);
          r.status = finish(r.plan, hb ? &*hb : nullptr, &r.check);
          if (hb) r.ik_solves = hb->ik_solves();
          r.attempt = judge(r.plan, r.status, r.check);
          r.attempt.k_n = job.k_n;
          if (job.start == nullptr) {
            r.attempt.plane = pre.grasp.plane;
            r.attempt.resumed = true;
          } else {
            r.attempt.plane = job.start->principal_plane;
            r.attempt.offset = job.start->section;
            r.attempt.plane_normal = job.start->plane_normal;
            r.attempt.rotation_rad = job.start->rotation_rad;
          }
        };
        // Each job alone, so the result does not depend on the thread count.
        internal::ParallelFor(jobs.size(), o.search.threads, refine);
        // The pass's best: in the first pass the grasp kept (the first grasp is among its
        // candidates), with fewer fingers the best of the pass's own refinements. Its state is
        // wanted only to polish it (below), and copied before the offers move the states.
        const bool polish = hand && o.search.polish_iterations > 0;
        std::optional<PlanningAttempt> best_attempt;
        std::optional<grasp::PlannerState> best_state;
        if (fewer && !refined.empty()) {
          size_t j_best = 0;
          for (size_t j = 1; j < refined.size(); ++j)
            if (refined[j].attempt.Better(refined[j_best].attempt)) j_best = j;
          best_attempt = refined[j_best].attempt;
          if (polish && !best_attempt->executable) best_state = refined[j_best].state;
        }
        for (auto& r : refined) {
          out.ik_solves += r.ik_solves - (r.attempt.resumed && barrier ? barrier->ik_solves() : 0);
          offer(r);
        }
        if (!fewer) {
          best_attempt = out.attempts[static_cast<size_t>(out.chosen_attempt)];
          if (polish && !best_attempt->executable) best_state = out.state;
        }
        // The pass's best grasp not executable, often by a few millimetres of one finger or by
        // a link under the table: slid into the hand's reach by the barrier and the reach pulls
        // alone, from where it ended, and kept if that makes it better.
        if (best_state) {
          grasp::PlannerOptions po = o.planner;
          po.k_plane = po.k_cm = po.k_e = po.k_a = po.k_n = 0;
          po.max_iterations = o.search.polish_iterations;
          po.max_ik_solves = o.search.refine_ik_solves;
          grasp::HandBarrier hb(*hand, n, o.barrier, support);
          Refined r;
          r.state = *best_state;
          r.plan = grasp::PlanOnSnapshot(fs, r.state, po, support, &hb);
          r.status = finish(r.plan, &hb, &r.check);
          out.ik_solves += hb.ik_solves();
          r.attempt = judge(r.plan, r.status, r.check);
          r.attempt.plane = best_attempt->plane;
          r.attempt.offset = best_attempt->offset;
          r.attempt.plane_normal = best_attempt->plane_normal;
          r.attempt.rotation_rad = best_attempt->rotation_rad;
          r.attempt.k_n = 0;
          r.attempt.polished = true;
          // Against the pass's best (the kept grasp in the first pass) and the kept grasp.
          if (r.attempt.Better(*best_attempt) && beats(r.attempt)) {
            offer(r);
          } else {
            out.attempts.push_back(r.attempt);
          }
        }
        // Grasps closed the hand's way: each finger's contact is where it lands, so fingers with
        // one or two joints, whose fingertips reach only a curve or a surface, reach them; the
        // floating contacts above rarely lie there.
        // Only for hands with such a finger among those used: on the tuning half the others
        // (radial, Allegro, Shadow) gained no case from it and planned up to 0.9 s longer.
        const PlanningAttempt& kept = out.attempts[static_cast<size_t>(out.chosen_attempt)];
        bool low_dof = false;
        if (hand)
          for (const int f : hand::ChooseFingers(*hand, n))
            low_dof = low_dof || hand->fingers[static_cast<size_t>(f)].dofs() < 3;
        if (hand && final_distance && o.closing.enabled && low_dof && kept.tier() < 3) {
          const std::vector<grasp::ClosedGrasp> closed =
              grasp::CloseHandGrasps(fs, *final_distance, *hand, n, axes, support, &hull, o.quality,
                                     o.search, o.barrier, o.closing);
          std::vector<Refined> checked(closed.size());
          internal::ParallelFor(closed.size(), o.search.threads, [&](size_t j) {
            const grasp::ClosedGrasp& cg = closed[j];
            Refined& r = checked[j];
            r.state = grasp::InitialState(fs, cg.points, cg.approach, o.planner);
            for (size_t k = 0; k < cg.points.size(); ++k)
              r.state.contacts[k] = grasp::ProjectContact(fs, cg.points[k]);
            for (size_t k = 0; k < cg.points.size(); ++k) {
              const grasp::ContactFrame f = grasp::EvaluateContact(fs, r.state.contacts[k]);
              r.plan.positions.push_back(f.position);
              r.plan.normals.push_back(f.normal);
            }
            r.plan.metrics = grasp::MeasureGrasp(r.plan.positions, fs.centre_of_mass, cg.approach);
            r.plan.converged = true;
            r.plan.status = grasp::PlanStatus::kConverged;
            grasp::HandBarrier hb(*hand, n, o.barrier, support);
            hb.SetPlacement(cg.placement, &cg.q);
            r.check = hb.Check(r.plan.positions, r.plan.normals, final_distance.get());
            r.status = r.check->reachable ? grasp::PlanStatus::kConverged
                                          : grasp::PlanStatus::kUnreachable;
            r.plan.status = r.status;
            r.ik_solves = hb.ik_solves();
            r.attempt = judge(r.plan, r.status, r.check);
            r.attempt.closed = true;
            r.attempt.plane = -1;
            r.attempt.plane_normal = cg.approach;
            r.attempt.rotation_rad = cg.rotation_rad;
            r.attempt.offset = cg.standoff_m;
          });
          for (auto& r : checked) {
            out.ik_solves += r.ik_solves;
            offer(r);
          }
        }
      };
      search(n_f);
      // A hand whose full set of fingers gives no grasp both good and sure: fewer of them
      // (hand::ChooseFingers: for a hand with a thumb, the thumb and the fingers nearest it).
      for (int n = n_f - 1; hand && n >= o.min_fingers &&
                            out.attempts[static_cast<size_t>(out.chosen_attempt)].tier() < 3;
           --n)
        search(n);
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
  // A grasp refined from one of the search's starts, or polished: its trace is the search on the
  // final surface, not a motion (it may run through places the hand cannot follow); the fingers go
  // to their floating targets at the final wrist pose and approach from there.
  const bool searched = r.chosen_attempt > 0 &&
                        r.chosen_attempt < static_cast<int>(r.attempts.size()) &&
                        !r.attempts[static_cast<size_t>(r.chosen_attempt)].resumed;
  if (!searched) {
    m.positions = r.state.trace;
    m.normals = r.state.trace_normals;
    m.wrist.assign(r.state.trace_wrist.begin(), r.state.trace_wrist.end());
  } else {
    m.positions.assign(r.final_plan.positions.size(), {});
    m.normals.assign(r.final_plan.positions.size(), {});
  }
  m.final_positions = r.final_plan.positions;
  m.final_normals = r.final_plan.normals;
  m.final_wrist = r.hand->T_world_palm;
  m.delta_f = r.delta_f;
  m.guard_overshoot = r.guard_overshoot;
  for (const auto& c : r.hand->closing) m.contact_q.push_back(c.q_contact);
  for (const auto& p : r.hand->parked) m.parked.emplace_back(p.finger, p.q);
  return m;
}

eval::TrueGrasp EvaluatePlanOnTruth(const PlanningResult& r, const mesh::TriangleMesh& truth,
                                    const eval::QualityOptions& quality) {
  std::vector<std::vector<Eigen::Vector3d>> paths;
  for (size_t i = 0; i < r.final_plan.positions.size(); ++i) {
    if (r.hand && i < r.hand->closing.size() && r.hand->closing[i].contact_reached) {
      paths.push_back(r.hand->closing[i].path);
      continue;
    }
    const Eigen::Vector3d& p = r.final_plan.positions[i];
    const Eigen::Vector3d& n = r.final_plan.normals[i];
    paths.push_back({p + r.delta_f * n, p - r.guard_overshoot * n});
  }
  return eval::EvaluateOnTruth(truth, paths, quality);
}

}  // namespace visgrasp::pipeline
