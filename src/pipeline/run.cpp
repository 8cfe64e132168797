#include "visgrasp/pipeline/run.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "visgrasp/core/error.hpp"
#include "visgrasp/hand/kinematics.hpp"
#include "visgrasp/viz/figures.hpp"
#include "visgrasp/viz/hand_mesh.hpp"

namespace visgrasp::pipeline {
namespace {

using Clock = std::chrono::steady_clock;

double MsSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

// The status of a planned grasp, as the command-line tool has always reported it.
void SetPlanStatus(RunResult& r, const hand::HandModel& hand) {
  const PlanningResult& pr = *r.planning;
  const std::string hand_name = pr.hand ? pr.hand->hand : hand.name;
  switch (pr.status) {
    case grasp::PlanStatus::kConverged:
    case grasp::PlanStatus::kStationary:
      if (pr.hand && !pr.hand->ok()) {
        r.status = RunStatus::kNoGrasp;
        r.message = "no grasp found: the hand " + hand_name + " " + pr.hand->shortfall;
      }
      return;
    case grasp::PlanStatus::kStepCap:
      r.status = RunStatus::kPlannerNotConverged;
      r.message = "planner did not converge (step cap): max projected force " +
                  core::ToText(pr.final_plan.max_force);
      return;
    case grasp::PlanStatus::kUnreachable:
    case grasp::PlanStatus::kNoReachableStart:
      r.status = RunStatus::kNoGrasp;
      r.message = std::string("no grasp found: ") + grasp::ToString(pr.status) + ": the hand " +
                  hand_name + " " +
                  (pr.hand && !pr.hand->shortfall.empty() ? pr.hand->shortfall
                                                          : "cannot reach every floating contact");
      return;
  }
}

void SetReconstructionStatus(RunResult& r) {
  const recon::ReconstructionResult& rec = *r.reconstruction;
  if (rec.status == recon::ReconstructionStatus::kConverged) return;
  r.status = rec.status == recon::ReconstructionStatus::kCancelled ? RunStatus::kCancelled
             : rec.status == recon::ReconstructionStatus::kDiverged
                 ? RunStatus::kReconstructionDiverged
                 : RunStatus::kReconstructionNotConverged;
  r.message = std::string("reconstruction ") + recon::ToString(rec.status) + ": " + rec.message;
}

// The grasp as moveit_msgs/Grasp (docs/formats.md, "MoveIt grasp"): pre-grasp posture at the
// approach start, grasp posture at the guarded close's end, the palm's pose, an approach along
// the palm's normal and retreats of kRetreat (at least kMinRetreat).
traj::MoveItGrasp MoveItGraspOf(const RunResult& r, const hand::HandModel& hand) {
  constexpr double kRetreat = 0.10, kMinRetreat = 0.05;
  const traj::Trajectory& t = *r.trajectory;
  traj::MoveItGrasp g;
  g.id = "visgrasp " + r.source;
  g.joint_names = t.joint_names;
  size_t pre = 0;
  while (pre + 1 < t.points.size() && t.points[pre].time_from_start < t.approach_start_s) ++pre;
  g.pre_grasp_positions = t.points[pre].positions;
  g.pre_grasp_time_s = t.points[pre].time_from_start;
  g.grasp_positions = t.points.back().positions;
  g.grasp_time_s = t.points.back().time_from_start - g.pre_grasp_time_s;
  g.grasp_pose = t.wrist.empty() ? r.planning->hand->T_world_palm : t.wrist.back();
  const PlanningResult& pl = *r.planning;
  if (pl.chosen_attempt >= 0 && pl.chosen_attempt < static_cast<int>(pl.attempts.size()))
    g.grasp_quality = pl.attempts[static_cast<size_t>(pl.chosen_attempt)].quality.epsilon;
  const Eigen::Vector3d n = hand.palm_normal.normalized();
  g.pre_grasp_approach = {hand.palm_link, n, kRetreat, kMinRetreat};
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  if (r.support_plane && r.support_plane->head<3>().norm() > 0)
    up = r.support_plane->head<3>().normalized();
  g.post_grasp_retreat = {"world", up, kRetreat, kMinRetreat};
  g.post_place_retreat = {hand.palm_link, -n, kRetreat, kMinRetreat};
  return g;
}

// The figures of a run: the surface's evolution (Fig. 6), the grasp (Fig. 7), the silhouettes.
void DrawFigures(RunResult& r, const hand::HandModel* hand) {
  if (!r.planning || !r.reconstruction) return;
  const auto& rec = *r.reconstruction;
  const auto& pl = *r.planning;
  const mesh::TriangleMesh* truth = r.object ? &*r.object : nullptr;
  const Eigen::Vector3d com = rec.surface.centre_of_mass;
  double radius = 0;
  for (const auto& x : rec.surface.positions) radius = std::max(radius, (x - com).norm());
  Eigen::Vector3d n = pl.final_plan.metrics.plane_normal;
  mesh::TriangleMesh hand_surface;
  if (pl.hand && hand) {
    // The hand at the grasp, seen three-quarters from the side so that it does not hide the
    // contacts.
    const grasp::HandCheck& h = *pl.hand;
    n = -(h.T_world_palm.linear() * hand->palm_normal);
    std::vector<Eigen::VectorXd> q(hand->size());
    // Each finger at its contact (h.q is the floating point's configuration, delta_f out).
    for (size_t i = 0; i < h.fingers.size() && i < h.q.size(); ++i) {
      const bool at_contact = i < h.closing.size() && h.closing[i].contact_reached;
      q[static_cast<size_t>(h.fingers[i])] = at_contact ? h.closing[i].q_contact : h.q[i];
    }
    hand_surface = viz::HandSurface(*hand, viz::HandPieces(*hand), h.T_world_palm, q);
    n = viz::HandSideDirection(n) - 0.5 * Eigen::Vector3d::UnitZ();
    for (const auto& v : hand_surface.vertices) radius = std::max(radius, 0.8 * (v - com).norm());
  }
  const camera::Camera cam =
      viz::FigureCamera(com, n.normalized() + 0.8 * Eigen::Vector3d::UnitZ(), radius);
  if (!rec.history.empty()) {
    // The evolution seen from a generic side, so that the shrinking is visible.
    double first = 0;  // frame the first (largest) surface
    for (const auto& x : rec.history.front()->positions) first = std::max(first, (x - com).norm());
    const camera::Camera side = viz::FigureCamera(com, Eigen::Vector3d(1, -1.2, 0.6), first);
    r.figures["fig_evolution.png"] = viz::EvolutionFigure(side, rec.history, truth);
  }
  viz::GraspDrawing g;
  g.floating_paths = pl.state.trace;
  g.contacts = pl.final_plan.positions;
  g.normals = pl.final_plan.normals;
  g.centre_of_mass = com;
  if (r.trajectory && !r.trajectory->desired.empty()) {
    const auto& t = *r.trajectory;
    for (const auto& path : t.desired) {
      std::vector<Eigen::Vector3d> a;
      for (size_t k = 0; k < path.size(); ++k)
        if (t.points[k].time_from_start >= t.approach_start_s) a.push_back(path[k]);
      g.approach_paths.push_back(a);
    }
  } else {
    for (size_t i = 0; i < g.contacts.size(); ++i)
      g.approach_paths.push_back({g.contacts[i] + pl.delta_f * g.normals[i], g.contacts[i]});
  }
  if (r.true_grasp) g.true_contacts = r.true_grasp->positions;
  g.hand = std::move(hand_surface);
  const auto& m = pl.final_plan.metrics;
  char truth_text[128] = "";
  if (r.true_grasp) {
    std::snprintf(truth_text, sizeof truth_text, "; %s on the true object (mu %.2g, %d-edge cones)",
                  r.true_grasp->quality.force_closure ? "force closure" : "NO force closure",
                  r.true_grasp->options.mu, r.true_grasp->options.cone_edges);
  }
  char caption[256];
  std::snprintf(caption, sizeof caption,
                "planner %s: equilateral error %.2f deg, centre of mass %.2f mm from the plane%s",
                grasp::ToString(pl.status), m.equilateral_error_deg, 1e3 * m.com_plane_distance_m,
                truth_text);
  g.caption = caption;
  r.figures["fig_grasp.png"] = viz::GraspFigure(cam, rec.Mesh(), truth, g);
  if (!r.overlays.empty()) r.figures["fig_silhouettes.png"] = viz::ContactSheet(r.overlays);
  if (r.physics) r.figures["fig_physics.png"] = viz::PhysicsFigure(*r.physics);
}

}  // namespace

const char* ToString(Stage stage) {
  switch (stage) {
    case Stage::kPreshape:
      return "preshape";
    case Stage::kReconstruction:
      return "reconstruct";
    case Stage::kPlan:
      return "plan";
    case Stage::kTrajectory:
      return "run";
  }
  return "?";
}

const char* ToString(RunStatus status) {
  switch (status) {
    case RunStatus::kOk:
      return "ok";
    case RunStatus::kReconstructionNotConverged:
      return "reconstruction not converged";
    case RunStatus::kPlannerNotConverged:
      return "planner not converged";
    case RunStatus::kNoGrasp:
      return "no grasp";
    case RunStatus::kNoTrajectory:
      return "no trajectory";
    case RunStatus::kCancelled:
      return "cancelled";
    case RunStatus::kSilhouettesDisagree:
      return "the silhouettes disagree";
    case RunStatus::kReconstructionDiverged:
      return "reconstruction diverged";
  }
  return "?";
}

int ExitCode(RunStatus status) {
  switch (status) {
    case RunStatus::kOk:
    case RunStatus::kReconstructionNotConverged:
    case RunStatus::kPlannerNotConverged:
      return 0;
    case RunStatus::kNoGrasp:
    case RunStatus::kNoTrajectory:
    case RunStatus::kCancelled:
    case RunStatus::kSilhouettesDisagree:
    case RunStatus::kReconstructionDiverged:
      return 1;
  }
  return 1;
}

void RunOptions::Validate() const {
  silhouettes.Validate();
  core::Validator("RunOptions")
      .Require(std::isfinite(min_view_support) && min_view_support >= 0 && min_view_support <= 1,
               "min_view_support", min_view_support, "must be in [0, 1] (0: no gate)")
      .Require(std::isfinite(min_consistent_fraction) && min_consistent_fraction >= 0 &&
                   min_consistent_fraction <= 1,
               "min_consistent_fraction", min_consistent_fraction, "must be in [0, 1] (0: no gate)")
      .Require(gate_voxels >= 8 && gate_voxels <= 256, "gate_voxels", gate_voxels,
               "must be in [8, 256]")
      .Throw();
  accuracy.Validate();
  if (oracle) {
    eval::OracleOptions oo = oracle_options;
    oo.fingers = preshape.fingers;
    oo.Validate();
  }
  preshape.Validate();
  reconstruction.Validate();
  if (last_stage >= Stage::kPlan) {
    planning.Validate();
    core::Validator("RunOptions")
        .Require(reconstruction.snapshot_every > 0, "reconstruction.snapshot_every",
                 reconstruction.snapshot_every,
                 "must be > 0 steps when the planner follows the surface")
        .Throw();
  }
  if (last_stage >= Stage::kTrajectory) trajectory.Validate();
  if (physics) {
    physics_options.Validate();
    core::Validator("RunOptions")
        .Require(last_stage >= Stage::kPlan, "physics", "true", "needs a plan (the plan stage)")
        .Throw();
  }
}

namespace {

// A grasp that cannot be simulated (a finger meets nothing or cannot reach): not held, why.
physics::PhysicsResult NotSimulated(physics::HandModelKind model, const physics::PhysicsOptions& o,
                                    std::string reason) {
  physics::PhysicsResult r;
  r.verdict = physics::PhysicsVerdict::kDropped;
  r.model = model;
  r.mu = o.mu;
  r.mass_kg = o.mass_kg;
  r.reason = std::move(reason) + ": no simulation";
  return r;
}

}  // namespace

physics::PhysicsResult SimulateContacts(const mesh::TriangleMesh& object,
                                        const std::vector<Eigen::Vector3d>& contacts,
                                        const std::vector<Eigen::Vector3d>& normals,
                                        const std::vector<bool>& hit,
                                        const physics::PhysicsOptions& o,
                                        const std::vector<double>& tip_radii) {
  for (size_t i = 0; i < hit.size(); ++i) {
    if (hit[i]) continue;
    return NotSimulated(physics::HandModelKind::kFingertips, o,
                        "finger " + std::to_string(i) + " closes on nothing");
  }
  std::vector<double> radii = tip_radii;
  for (double& r : radii) r = r > 0 ? r : o.tip_radius_m;
  return physics::SimulateGrasp(object, contacts, normals, o, radii);
}

physics::PhysicsResult SimulateHand(const mesh::TriangleMesh& object, const hand::HandModel& hand,
                                    const grasp::HandCheck& check,
                                    const std::vector<Eigen::Vector3d>& normals,
                                    const physics::PhysicsOptions& o) {
  physics::HandGrasp g;
  g.T_world_palm = check.T_world_palm;
  for (size_t i = 0; i < check.fingers.size(); ++i) {
    const bool reached = i < check.closing.size() && check.closing[i].contact_reached &&
                         !check.closing[i].path.empty();
    if (!reached || i >= normals.size()) {
      return NotSimulated(physics::HandModelKind::kFull, o,
                          "finger " + hand.fingers[static_cast<size_t>(check.fingers[i])].name +
                              " cannot reach its contact");
    }
    const grasp::FingerClosing& c = check.closing[i];
    g.fingers.push_back({check.fingers[i], c.q_contact, c.path, c.contact_index, normals[i]});
  }
  for (const auto& p : check.parked) g.parked.emplace_back(p.finger, p.q);
  return physics::SimulateHandGrasp(object, hand, g, o);
}

physics::PhysicsResult SimulateRun(const RunResult& r, const hand::HandModel& hand,
                                   const physics::PhysicsOptions& o, std::string* simulated) {
  if (!r.planning || r.planning->final_plan.positions.empty() || !r.reconstruction)
    throw core::Error(core::ErrorKind::kInvalidInput, "", "run", r.StatusLine(),
                      "the run has no planned grasp to simulate");
  const grasp::SnapshotPlan& p = r.planning->final_plan;
  const bool on_truth = r.object && r.true_grasp;
  const mesh::TriangleMesh& object = on_truth ? *r.object : r.reconstruction->Mesh();
  if (simulated) *simulated = on_truth ? "true object" : "reconstruction";
  const std::vector<double> tip_radii =
      r.planning->hand && r.planning->hand->tip_radii.size() == p.positions.size()
          ? r.planning->hand->tip_radii
          : std::vector<double>{};
  if (o.model == physics::HandModelKind::kFull) {
    if (!r.planning->hand) {
      throw core::Error(core::ErrorKind::kInvalidInput, "", "hand-model", "full",
                        "the plan has no hand check to simulate");
    }
    return SimulateHand(object, hand, *r.planning->hand, p.normals, o);
  }
  if (on_truth) {
    const eval::TrueGrasp& g = *r.true_grasp;
    return SimulateContacts(object, g.positions, g.normals, g.hit, o, tip_radii);
  }
  return SimulateContacts(object, p.positions, p.normals, {}, o, tip_radii);
}

RunResult Run(const Scene& scene, const RunOptions& options) {
  options.Validate();
  if (options.last_stage < Stage::kPlan) return Run(scene, nullptr, options);
  const hand::HandModel hand = hand::LoadHandByName(options.hand, options.hand_options);
  return Run(scene, &hand, options);
}

RunResult Run(const Scene& scene, const hand::HandModel* hand, const RunOptions& options) {
  options.Validate();
  const bool planning = options.last_stage >= Stage::kPlan;
  if (planning) {
    if (hand == nullptr) {
      throw core::Error(core::ErrorKind::kInvalidInput, "", "hand", "none",
                        "planning a grasp needs a hand");
    }
    hand::ChooseFingers(*hand, options.preshape.fingers);  // too few fingers: bad input
  }
  const auto t_total = Clock::now();
  const camera::ViewSet& views = scene.views;
  RunResult r;
  r.options = options;
  r.options.progress = nullptr;
  r.source = views.source;
  r.truth_known = scene.truth.has_value();
  if (scene.truth) r.object = scene.truth->mesh;
  r.support_plane = views.support_plane;
  for (const auto& v : views.views) {
    r.view_names.push_back(v.name);
    r.cameras.push_back(v.camera);
  }
  const mesh::TriangleMesh* truth = scene.truth ? &scene.truth->mesh : nullptr;
  auto finish = [&]() {
    if (options.outputs.figures) {
      const auto t0 = Clock::now();
      DrawFigures(r, hand);
      r.timing.figures_ms = MsSince(t0);
    }
    r.timing.total_ms = MsSince(t_total);
    return std::move(r);
  };
  auto go_on = [&](const char* stage) {
    if (core::ReportProgress(options.progress, stage, 0.0)) return true;
    r.status = RunStatus::kCancelled;
    r.message = std::string("cancelled before the ") + stage;
    return false;
  };

  if (!go_on("silhouettes")) return finish();
  auto t0 = Clock::now();
  r.silhouettes = vision::ExtractSilhouettes(views, options.silhouettes);
  r.timing.silhouettes_ms = MsSince(t0);
  if (!go_on("preshape")) return finish();
  t0 = Clock::now();
  r.preshape = recon::Preshape(views, r.silhouettes, options.preshape);
  r.stage = Stage::kPreshape;
  if (options.min_view_support > 0) {
    // The gate: a view that the others do not back has a wrong silhouette or a wrong camera.
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
    for (const auto& x : r.preshape->vertices) lo = lo.cwiseMin(x), hi = hi.cwiseMax(x);
    r.view_support = vision::SilhouetteSupport(views, r.silhouettes, lo, hi, options.gate_voxels,
                                               options.silhouettes.threads);
    std::vector<size_t> order(views.size());
    for (size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::stable_sort(order.begin(), order.end(),
                     [&](size_t a, size_t b) { return r.view_support[a] < r.view_support[b]; });
    if (!order.empty() && r.view_support[order[0]] < options.min_view_support) {
      r.status = RunStatus::kSilhouettesDisagree;
      // A view that is wrong also carves the others' hull, so they lose support too: blame
      // first the view without which the others agree best (its silhouette counted as the
      // whole frame: it carves nothing), among the views under the threshold.
      std::vector<double> without(views.size(), -1);
      for (const size_t j : order) {
        if (r.view_support[j] >= options.min_view_support) break;
        std::vector<vision::Silhouette> rest = r.silhouettes;
        std::fill(rest[j].mask.pixels.begin(), rest[j].mask.pixels.end(), 255);
        const std::vector<double> s = vision::SilhouetteSupport(
            views, rest, lo, hi, options.gate_voxels, options.silhouettes.threads);
        double worst = 1;
        for (size_t i = 0; i < s.size(); ++i)
          if (i != j) worst = std::min(worst, s[i]);
        without[j] = worst;
      }
      std::stable_sort(order.begin(), order.end(),
                       [&](size_t a, size_t b) { return without[a] > without[b]; });
      std::string worst;
      for (size_t k = 0; k < order.size() && k < 3; ++k) {
        if (r.view_support[order[k]] >= options.min_view_support) break;
        worst += (worst.empty() ? "" : ", ") + views.views[order[k]].name + " (" +
                 core::ToText(std::round(1000 * r.view_support[order[k]]) / 10) + " %)";
      }
      r.message = "the silhouettes disagree: the other views back only part of " + worst +
                  " (at least " + core::ToText(100 * options.min_view_support) +
                  " % needed): a wrong silhouette or a wrong camera";
    }
  }
  r.timing.preshape_ms = MsSince(t0);
  if (options.outputs.silhouette_overlays || options.outputs.figures) {
    for (size_t i = 0; i < views.size(); ++i) {
      r.overlays.push_back(vision::DrawSilhouette(views.views[i], r.silhouettes[i]));
      if (i < r.view_support.size() && r.view_support[i] < options.min_view_support) {
        // A view that the others do not back: framed in red, 6 pixels wide.
        core::Image& img = r.overlays.back();
        for (int v = 0; v < img.height; ++v)
          for (int u = 0; u < img.width; ++u) {
            if (u >= 6 && v >= 6 && u < img.width - 6 && v < img.height - 6) continue;
            img.at(u, v, 0) = 230;
            img.at(u, v, 1) = img.at(u, v, 2) = 20;
          }
      }
    }
  }
  if (options.last_stage == Stage::kPreshape || r.status == RunStatus::kSilhouettesDisagree ||
      !go_on("reconstruction"))
    return finish();

  const vision::SilhouetteLookup hull(views, r.silhouettes);
  const recon::PreshapeResult& pre = *r.preshape;
  // The gate after the reconstruction: silhouettes that agree on a wrong volume (a backdrop in
  // every view) pass the first gate, but the surface cannot settle on a hull that runs out of
  // the frames: most of its points end off every silhouette's border. An unconverged surface
  // (the step cap, a cancel) is reported as such instead.
  auto gate_applies = [&](const recon::ReconstructionResult& rec) {
    return options.min_consistent_fraction > 0 &&
           rec.status == recon::ReconstructionStatus::kConverged;
  };
  // The reconstruction measured against the silhouettes: with the truth and the dense hull when
  // `evaluate`, else only the points against the silhouettes, for the gate (no mesh needed).
  std::optional<eval::ReconstructionAccuracy> gate_accuracy;
  auto measure_reconstruction = [&](const recon::ReconstructionResult& rec) {
    const auto t = Clock::now();
    if (options.evaluate) {
      r.reconstruction_accuracy = eval::EvaluateReconstruction(
          views, r.silhouettes, rec.surface.positions, rec.Mesh(), truth, options.accuracy);
    } else if (gate_applies(rec)) {
      gate_accuracy = eval::SilhouetteConsistency(views, r.silhouettes, rec.surface.positions,
                                                  options.accuracy);
    }
    r.timing.evaluation_reconstruction_ms = MsSince(t);
    r.timing.evaluation_ms += r.timing.evaluation_reconstruction_ms;
  };
  // True when the reconstruction passes the gate.
  auto reconstruction_gate = [&]() {
    if (!gate_applies(*r.reconstruction)) return true;
    const eval::ReconstructionAccuracy& a =
        gate_accuracy ? *gate_accuracy : *r.reconstruction_accuracy;
    r.consistent_fraction = a.consistent_fraction;
    if (a.consistent_fraction >= options.min_consistent_fraction) return true;
    r.status = RunStatus::kSilhouettesDisagree;
    std::vector<size_t> order(a.outside_points.size());
    for (size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::stable_sort(order.begin(), order.end(),
                     [&](size_t x, size_t y) { return a.outside_points[x] > a.outside_points[y]; });
    std::string most;
    for (size_t k = 0; k < order.size() && k < 3 && a.outside_points[order[k]] > 0; ++k) {
      const double share = static_cast<double>(a.outside_points[order[k]]) / std::max(1, a.points);
      most += (most.empty() ? "" : ", ") + views.views[order[k]].name + " (" +
              core::ToText(std::round(1000 * share) / 10) + " %)";
    }
    r.message = "the silhouettes disagree: only " +
                core::ToText(std::round(1000 * a.consistent_fraction) / 10) +
                " % of the reconstruction's points are consistent with the silhouettes (at least " +
                core::ToText(100 * options.min_consistent_fraction) + " % needed)" +
                (most.empty() ? std::string() : "; of the points, outside " + most) +
                ": a backdrop or the table taken for the object, or an object out of the frames";
    return false;
  };
  if (!planning) {
    t0 = Clock::now();
    r.reconstruction =
        recon::Reconstruct(pre.ellipsoid, pre.centroid.point, hull, options.reconstruction, nullptr,
                           options.outputs.snapshots, options.progress);
    r.timing.reconstruction_ms = MsSince(t0);
    r.stage = Stage::kReconstruction;
    measure_reconstruction(*r.reconstruction);
    if (!reconstruction_gate()) return finish();
    SetReconstructionStatus(r);
    return finish();
  }

  PlanningOptions po = options.planning;
  po.keep_history = options.outputs.snapshots;
  po.progress = options.progress;
  // The gate's own measure (no truth, no dense hull) beside the planner; the evaluation's, which
  // takes longer, after it (the planning's wall time is then the planning's own).
  if (!options.evaluate) po.on_reconstructed = measure_reconstruction;
  t0 = Clock::now();
  PlanningResult pl =
      ReconstructAndPlan(pre, hull, views.support_plane, hand, options.reconstruction, po);
  r.timing.reconstruction_and_planning_wall_ms = MsSince(t0);
  r.timing.reconstruction_ms = pl.reconstruction_ms;
  r.timing.planning_ms = pl.planning_ms;
  r.reconstruction = std::move(pl.reconstruction);
  r.planning = std::move(pl);
  r.hand_name = hand->name;
  r.stage = Stage::kPlan;
  if (options.evaluate) measure_reconstruction(*r.reconstruction);
  if (r.reconstruction->status == recon::ReconstructionStatus::kDiverged) {
    // What the planner did on the snapshots before is not a grasp of this object.
    SetReconstructionStatus(r);
    r.planning.reset();
    return finish();
  }
  if (!reconstruction_gate()) return finish();
  if (truth && options.evaluate) {
    const auto t = Clock::now();
    r.true_grasp = EvaluatePlanOnTruth(*r.planning, *truth, options.planning.quality);
    if (options.oracle) {
      eval::OracleOptions oo = options.oracle_options;
      // The same family as the planner's: as many contacts as the kept grasp (fewer than the
      // preshape's when the planner fell back to fewer fingers), the hand-shaped polygon for an
      // asymmetric hand.
      const int used = static_cast<int>(r.planning->final_plan.positions.size());
      oo.fingers = used > 0 ? used : options.preshape.fingers;
      oo.quality = options.planning.quality;
      std::optional<grasp::HandBarrier> shape;
      if (options.planning.planner.hand_polygon) {
        shape.emplace(*hand, oo.fingers, options.planning.barrier, views.support_plane);
        if (shape->hand_shaped())
          oo.angles = [&shape](double radius) { return shape->StartAngles(radius); };
      }
      const auto t_oracle = Clock::now();
      r.oracle = eval::BestEquilateralGrasp(*truth, views.support_plane, oo);
      r.timing.evaluation_oracle_ms = MsSince(t_oracle);
    }
    r.timing.evaluation_ms += MsSince(t);
  }
  if (options.physics && !r.planning->final_plan.positions.empty()) {
    const auto t = Clock::now();
    r.physics = SimulateRun(r, *hand, options.physics_options, &r.physics_object);
    r.timing.physics_ms = MsSince(t);
  }
  SetReconstructionStatus(r);
  if (r.status != RunStatus::kCancelled) SetPlanStatus(r, *hand);
  if (options.last_stage == Stage::kPlan || ExitCode(r.status) != 0 || !go_on("trajectory"))
    return finish();

  t0 = Clock::now();
  r.trajectory = traj::PlanTrajectory(*hand, MotionFromPlan(*r.planning), options.trajectory);
  r.timing.trajectory_ms = MsSince(t0);
  r.stage = Stage::kTrajectory;
  const traj::Trajectory& t = *r.trajectory;
  if (t.status != traj::TrajectoryStatus::kOk) {
    r.status = RunStatus::kNoTrajectory;
    r.message = std::string("no trajectory: ") + traj::ToString(t.status) + ": " + t.message;
  } else if (!t.points.empty()) {
    r.moveit_grasp = MoveItGraspOf(r, *hand);
  }
  return finish();
}

}  // namespace visgrasp::pipeline
