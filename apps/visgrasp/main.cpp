// The visgrasp command-line tool: wires options to library calls. Data goes to files and stdout,
// messages to stderr. Exit codes: 0 success, 1 valid input but no grasp, 2 bad input or usage.
#include <unistd.h>
#include <CLI/CLI.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <string>

#include "visgrasp/camera/view_set.hpp"
#include "visgrasp/core/error.hpp"
#include "visgrasp/core/log.hpp"
#include "visgrasp/core/version.hpp"
#include "visgrasp/eval/grasp_quality.hpp"
#include "visgrasp/eval/reconstruction.hpp"
#include "visgrasp/hand/hand_model.hpp"
#include "visgrasp/hand/kinematics.hpp"
#include "visgrasp/mesh/mesh.hpp"
#include "visgrasp/pipeline/config.hpp"
#include "visgrasp/pipeline/plan.hpp"
#include "visgrasp/pipeline/result.hpp"
#include "visgrasp/pipeline/scene_input.hpp"
#include "visgrasp/recon/preshape.hpp"
#include "visgrasp/recon/surface.hpp"
#include "visgrasp/scene/cameras.hpp"
#include "visgrasp/scene/objects.hpp"
#include "visgrasp/scene/render.hpp"
#include "visgrasp/traj/trajectory.hpp"
#include "visgrasp/vision/silhouette.hpp"
#include "visgrasp/viz/figures.hpp"

namespace fs = std::filesystem;
using namespace visgrasp;

namespace {

constexpr int kExitBadInput = 2;

struct SceneFlags {
  pipeline::SceneSource source;
  std::string background = "plain";
};

void AddObjectOptions(CLI::App* cmd, SceneFlags& s, bool required) {
  std::string names;
  for (const auto& n : scene::ProceduralObjectNames()) names += (names.empty() ? "" : ", ") + n;
  auto* opt = cmd->add_option("--object", s.source.object,
                              "procedural object (" + names + ") or a mesh file (OBJ/PLY/STL/OFF)");
  if (required) opt->required();
  auto& rig = s.source.rig;
  cmd->add_option("--size", s.source.size,
                  "rescale the object so its longest side is METRES (0: natural size; a mesh "
                  "whose longest side is not within 1 cm..1 m is rescaled to 0.2 m)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--up", s.source.up, "which axis of the mesh file points up: x, y, z, -x, -y, -z")
      ->capture_default_str();
  cmd->add_option("--num-views", rig.views, "number of simulated camera views")
      ->capture_default_str();
  cmd->add_option("--seed", rig.seed, "seed of the camera jitter and image noise")
      ->capture_default_str();
  cmd->add_option("--distance", rig.distance,
                  "camera distance from the object centre, m (0: fit the object in the frame)")
      ->capture_default_str();
  cmd->add_option("--elevation-min", rig.elevation_min_deg, "lowest camera elevation, degrees")
      ->capture_default_str();
  cmd->add_option("--elevation-max", rig.elevation_max_deg, "highest camera elevation, degrees")
      ->capture_default_str();
  cmd->add_option("--azimuth-range", rig.azimuth_range_deg,
                  "azimuth coverage of the cameras, degrees")
      ->capture_default_str();
  cmd->add_option("--jitter", rig.jitter, "relative jitter of camera poses")->capture_default_str();
  cmd->add_option("--width", rig.width, "image width, pixels")->capture_default_str();
  cmd->add_option("--height", rig.height, "image height, pixels")->capture_default_str();
  cmd->add_option("--hfov", rig.hfov_deg, "horizontal field of view, degrees")
      ->capture_default_str();
  cmd->add_option("--background", s.background, "background of the shaded images: plain or table")
      ->check(CLI::IsMember({"plain", "table"}))
      ->capture_default_str();
  cmd->add_option("--noise", s.source.shading.noise_sigma, "Gaussian image noise, grey levels")
      ->check(CLI::NonNegativeNumber);
}

void FinishSceneFlags(SceneFlags& s) {
  s.source.shading.background =
      s.background == "table" ? scene::Background::kTable : scene::Background::kPlain;
  s.source.shading.seed = s.source.rig.seed;
}

void AddSilhouetteOptions(CLI::App* cmd, vision::SilhouetteOptions& o) {
  cmd->add_option_function<double>(
      "--threshold",
      [&o](double t) {
        o.threshold = t;
        o.mode = vision::ThresholdMode::kFixed;
      },
      "fixed grey threshold in (0, 1) for images (default: background level from the image "
      "border + --background-delta)");
  cmd->add_option("--background-delta", o.background_delta,
                  "grey difference from the border's background level that makes an object pixel")
      ->capture_default_str();
  cmd->add_flag_function(
      "--otsu", [&o](std::int64_t) { o.mode = vision::ThresholdMode::kOtsu; },
      "threshold images with Otsu's method");
  cmd->add_flag("--dark-object", o.object_darker, "the object is darker than the background");
  cmd->add_option("--open", o.open_px, "morphological opening radius, pixels")
      ->capture_default_str();
  cmd->add_option("--close", o.close_px, "morphological closing radius, pixels")
      ->capture_default_str();
  cmd->add_option("--dilate", o.dilate_px, "dilation radius, pixels (Middlebury recipe: 10)")
      ->capture_default_str();
  cmd->add_option("--erode", o.erode_px, "erosion radius after dilation, pixels (Middlebury: 7)")
      ->capture_default_str();
  cmd->add_flag(
      "--from-images", [&o](std::int64_t) { o.prefer_masks = false; },
      "threshold the images even where masks are given");
}

double MsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

void PrintSceneSummary(const std::string& dir, const scene::Object& object, size_t views) {
  const mesh::Box box = mesh::BoundingBox(object.mesh);
  std::printf("object %s: %zu triangles, %.1f x %.1f x %.1f cm, volume %.1f cm^3\n",
              object.name.c_str(), object.mesh.triangles.size(), 100 * box.Size().x(),
              100 * box.Size().y(), 100 * box.Size().z(), 1e6 * mesh::Volume(object.mesh));
  std::printf("wrote %zu views (images, masks, views.yaml) and object.ply to %s\n", views,
              dir.c_str());
}

void WriteRenderedScene(const std::string& dir, const pipeline::SceneInput& in) {
  camera::WriteViewSet(dir, in.views);
  mesh::WritePly((fs::path(dir) / "object.ply").string(), in.truth->mesh);
}

void PrintViews(const camera::ViewSet& set) {
  std::printf("%zu views from %s\n", set.size(), set.source.c_str());
  if (set.support_plane) {
    const auto& p = *set.support_plane;
    std::printf("support plane: %.6g x + %.6g y + %.6g z + %.6g >= 0\n", p[0], p[1], p[2], p[3]);
  } else {
    std::printf("support plane: none\n");
  }
  std::printf("%-16s %9s %10s %10s %8s %8s %6s %29s %s\n", "name", "size", "fx", "fy", "cx", "cy",
              "dist", "centre (m)", "data");
  for (const auto& v : set.views) {
    const auto& c = v.camera;
    const Eigen::Vector3d o = c.Centre();
    std::string data;
    if (!v.image.empty()) data += "image";
    if (!v.mask.empty()) data += data.empty() ? "mask" : "+mask";
    std::printf("%-16s %4dx%-4d %10.3f %10.3f %8.2f %8.2f %6s %9.4f %9.4f %9.4f %s\n",
                v.name.c_str(), c.width, c.height, c.K(0, 0), c.K(1, 1), c.K(0, 2), c.K(1, 2),
                c.HasDistortion() ? "yes" : "no", o.x(), o.y(), o.z(), data.c_str());
  }
}

// The preshape stage, computed entirely before anything is written.
struct PreshapeOutput {
  pipeline::SceneInput scene;
  pipeline::RunRecord record;
  std::vector<core::Image> overlays;
  std::optional<hand::HandModel> hand;  ///< loaded by RunPlan, used by the later stages
};

PreshapeOutput RunPreshape(const SceneFlags& flags, const vision::SilhouetteOptions& so,
                           const recon::PreshapeOptions& po) {
  po.Validate();
  so.Validate();
  PreshapeOutput out;
  const auto t_total = std::chrono::steady_clock::now();
  out.scene = pipeline::LoadScene(flags.source);
  const camera::ViewSet& views = out.scene.views;
  auto t0 = std::chrono::steady_clock::now();
  std::vector<vision::Silhouette> sil = vision::ExtractSilhouettes(views, so);
  out.record.timing_ms["silhouettes"] = MsSince(t0);
  t0 = std::chrono::steady_clock::now();
  out.record.preshape = recon::Preshape(views, sil, po);
  out.record.timing_ms["preshape"] = MsSince(t0);
  out.record.timing_ms["total"] = MsSince(t_total);
  out.record.stage = "preshape";
  out.record.source = views.source;
  out.record.truth_known = out.scene.truth.has_value();
  for (size_t i = 0; i < views.size(); ++i) {
    out.record.view_names.push_back(views.views[i].name);
    out.overlays.push_back(vision::DrawSilhouette(views.views[i], sil[i]));
  }
  out.record.silhouettes = std::move(sil);
  return out;
}

void WritePreshape(const std::string& dir, PreshapeOutput& p) {
  std::error_code ec;
  fs::create_directories(fs::path(dir) / "silhouettes", ec);
  if (ec) core::ThrowIo(dir, "cannot create folder: " + ec.message());
  const auto& pre = *p.record.preshape;
  mesh::WritePly((fs::path(dir) / "polyhedron.ply").string(), recon::ConvexHullMesh(pre.vertices));
  mesh::WritePly((fs::path(dir) / "ellipsoid.ply").string(), pre.ellipsoid.Mesh());
  p.record.files["polyhedron"] = "polyhedron.ply";
  p.record.files["ellipsoid"] = "ellipsoid.ply";
  for (size_t i = 0; i < p.overlays.size(); ++i) {
    core::WriteImage((fs::path(dir) / "silhouettes" / (p.record.view_names[i] + ".png")).string(),
                     p.overlays[i]);
  }
  p.record.files["silhouettes"] = "silhouettes/";
  if (p.scene.truth) {
    mesh::WritePly((fs::path(dir) / "object.ply").string(), p.scene.truth->mesh);
    p.record.files["object"] = "object.ply";
  }
  pipeline::WriteResultJson((fs::path(dir) / "result.json").string(), p.record);
}

void PrintPreshape(const std::string& dir, const PreshapeOutput& p) {
  const auto& pre = *p.record.preshape;
  std::printf("%zu views, centroid (%.4f, %.4f, %.4f) m, residual %.2f mm\n", p.scene.views.size(),
              pre.centroid.point.x(), pre.centroid.point.y(), pre.centroid.point.z(),
              1e3 * pre.centroid.residual_m);
  std::printf("polyhedron: %zu planes (%d box sides on the border skipped), %zu vertices\n",
              pre.half_spaces.rows(), pre.half_spaces.sides_skipped, pre.vertices.size());
  std::printf("ellipsoid: semi-axes %.1f, %.1f, %.1f mm\n", 1e3 * pre.ellipsoid.semi_axes[0],
              1e3 * pre.ellipsoid.semi_axes[1], 1e3 * pre.ellipsoid.semi_axes[2]);
  std::printf("initial grasp: %zu contacts, plane %s\n", pre.grasp.contacts.size(),
              pre.grasp.reason.c_str());
  std::printf("silhouettes %.2f ms, preshape %.2f ms; wrote %s/result.json\n",
              p.record.timing_ms.at("silhouettes"), p.record.timing_ms.at("preshape"), dir.c_str());
}

struct ReconFlags {
  int points = 1500;
  bool literal = false;
  int snapshots_every = 0;
  recon::ReconstructionOptions options;
};

void AddReconOptions(CLI::App* cmd, ReconFlags& f) {
  cmd->add_option("--points", f.points, "number of surface points n_s (grid n x n + 2)")
      ->capture_default_str();
  cmd->add_flag(
      "--literal", f.literal,
      "the paper's equations taken literally (no velocity reset at a crossing: diverges)");
  cmd->add_option("--epsilon", f.options.epsilon, "alpha <- -epsilon alpha at a crossing")
      ->capture_default_str();
  cmd->add_option("--dt", f.options.dt, "integration step, s")->capture_default_str();
  cmd->add_option("--mass", f.options.mass, "mass per point m, kg")->capture_default_str();
  cmd->add_option("--stiffness", f.options.stiffness, "spring constant k, N/m")
      ->capture_default_str();
  cmd->add_option("--damping", f.options.damping, "damper b, N s/m")->capture_default_str();
  cmd->add_option("--force", f.options.force, "reconstruction force amplitude F_a, N")
      ->capture_default_str();
  cmd->add_option("--max-steps", f.options.max_steps, "step cap")->capture_default_str();
  cmd->add_option("--snapshots", f.snapshots_every,
                  "write the surface every K steps into snapshots/ (0: none); in plan and run "
                  "also the planner's snapshot interval (0: every 20 steps, not written)")
      ->capture_default_str();
}

recon::ReconstructionOptions ReconOptions(const ReconFlags& flags) {
  recon::ReconstructionOptions o = flags.options;
  o.grid = recon::Grid::FromPoints(flags.points);
  o.reset_velocity_on_crossing = !flags.literal;
  o.snapshot_every = flags.snapshots_every;
  o.Validate();
  return o;
}

void RunReconstruct(PreshapeOutput& p, const ReconFlags& flags) {
  const recon::ReconstructionOptions o = ReconOptions(flags);
  const auto& pre = *p.record.preshape;
  const vision::SilhouetteLookup hull(p.scene.views, p.record.silhouettes);
  auto t0 = std::chrono::steady_clock::now();
  p.record.reconstruction = recon::Reconstruct(pre.ellipsoid, pre.centroid.point, hull, o, nullptr,
                                               flags.snapshots_every > 0);
  p.record.timing_ms["reconstruction"] = MsSince(t0);
  p.record.timing_ms["total"] += p.record.timing_ms["reconstruction"];
  const auto& rec = *p.record.reconstruction;
  p.record.reconstruction_accuracy =
      eval::EvaluateReconstruction(p.scene.views, p.record.silhouettes, rec.surface.positions,
                                   rec.Mesh(), p.scene.truth ? &p.scene.truth->mesh : nullptr);
  p.record.stage = "reconstruct";
  if (rec.status != recon::ReconstructionStatus::kConverged) {
    p.record.status =
        std::string("reconstruction ") + recon::ToString(rec.status) + ": " + rec.message;
  }
}

void WriteReconstruct(const std::string& dir, PreshapeOutput& p) {
  const auto& rec = *p.record.reconstruction;
  std::error_code ec;
  fs::create_directories(dir, ec);
  mesh::WritePly((fs::path(dir) / "reconstruction.ply").string(), rec.Mesh());
  p.record.files["reconstruction"] = "reconstruction.ply";
  if (!rec.history.empty()) {
    fs::create_directories(fs::path(dir) / "snapshots", ec);
    for (const auto& s : rec.history) {
      char name[64];
      std::snprintf(name, sizeof name, "step_%05d.ply", s->step);
      mesh::WritePly((fs::path(dir) / "snapshots" / name).string(),
                     recon::GridMesh(s->grid, s->positions));
    }
    p.record.files["snapshots"] = "snapshots/";
  }
  WritePreshape(dir, p);  // writes result.json last
}

void PrintReconstruct(const PreshapeOutput& p) {
  const auto& rec = *p.record.reconstruction;
  const auto& a = *p.record.reconstruction_accuracy;
  std::printf("reconstruction: %s, %d steps, %zu points, %.2f ms\n", recon::ToString(rec.status),
              rec.stats.steps, rec.surface.positions.size(),
              p.record.timing_ms.at("reconstruction"));
  std::printf("  image-consistent %.1f %% of points; dense visual hull %.3f mm mean (%.2f px)",
              100 * a.consistent_fraction, a.to_hull_mean_mm, a.to_hull_mean_px);
  if (a.truth_known)
    std::printf("; true surface %.2f mm mean, %.2f mm max", a.to_truth_mean_mm, a.to_truth_max_mm);
  std::printf("\n");
  if (rec.status != recon::ReconstructionStatus::kConverged) {
    std::fprintf(stderr, "visgrasp: warning: %s\n", rec.message.c_str());
  }
}

struct PlanFlags {
  std::string hand = "radial4";
  double k_cm = 1.0;
  double k_a = grasp::PlannerOptions{}.k_a;
  double k_n = grasp::PlannerOptions{}.k_n;
  double delta_f = 0.02;
  double safety = grasp::HandBarrierOptions{}.safety_distance;
  bool serial = false;
  bool newest = false;
  bool no_fallback = false;
  int iterations_per_snapshot = pipeline::PlanningOptions{}.iterations_per_snapshot;
  bool discrete = false;
  bool paper = false;
  bool figures = false;  ///< keep the snapshots for the evolution figure (run, demo)
};

void AddPlanOptions(CLI::App* cmd, PlanFlags& f) {
  cmd->add_option("--hand", f.hand, "shipped hand (radial3, radial4) or a URDF file")
      ->capture_default_str();
  cmd->add_option("--kcm", f.k_cm,
                  "centre-of-mass weight k_cm (1: grasp plane through the centre of mass)")
      ->capture_default_str();
  cmd->add_option("--ka", f.k_a, "area weight k_a")->capture_default_str();
  cmd->add_option("--kn", f.k_n,
                  "normal-alignment weight k_n (ours: inward normals towards the grasp centre)")
      ->capture_default_str();
  cmd->add_option("--delta-f", f.delta_f, "floating safety distance delta_f, m")
      ->capture_default_str();
  cmd->add_option("--safety", f.safety,
                  "finger-finger and finger-palm safety distance, m (the collision barrier)")
      ->capture_default_str();
  CLI::Option* serial = cmd->add_flag(
      "--serial", f.serial, "reconstruct first, then plan on every snapshot (no second thread)");
  cmd->add_flag("--newest", f.newest,
                "two threads, the planner skipping to the newest snapshot and the reconstruction "
                "never waiting (the result then depends on thread timing; default: the planner "
                "takes every snapshot, same result as --serial)")
      ->excludes(serial);
  cmd->add_option("--snapshot-iterations", f.iterations_per_snapshot,
                  "planner iterations at most on each intermediate snapshot (the final one runs "
                  "to convergence)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->add_flag("--no-fallback", f.no_fallback,
                "keep the first planned grasp even when the planner's own check fails (not "
                "executable, or not force closure on the reconstruction); by default the "
                "planner tries again from other starts (docs/evaluation.md)");
  cmd->add_flag("--discrete", f.discrete,
                "the paper's discrete rule: move to the best-aligned 8-ring node (cycles; see "
                "docs/planner.md)");
  cmd->add_flag("--paper", f.paper,
                "the paper's parameters: every k = 1 (k_cm from --kcm), k_n 0, sigma_f 0.002, "
                "discrete rule, no fallback");
}

// Plans on top of a preshape, checks the hand, fills the record. Returns the exit code.
int RunPlan(PreshapeOutput& p, const ReconFlags& rf, const PlanFlags& pf) {
  p.hand = hand::LoadHandByName(pf.hand);
  const hand::HandModel& hand_model = *p.hand;
  const int n_f = static_cast<int>(p.record.preshape->grasp.contacts.size());
  hand::ChooseFingers(hand_model, n_f);  // a hand with too few fingers is bad input
  pipeline::PlanningOptions o;
  o.reconstruction = ReconOptions(rf);
  // The planner follows the surface through its snapshots: publish at the default interval
  // unless the user asked for another one; keep them when the user wants the files.
  if (o.reconstruction.snapshot_every == 0)
    o.reconstruction.snapshot_every = recon::ReconstructionOptions{}.snapshot_every;
  o.keep_history = rf.snapshots_every > 0 || pf.figures;
  if (pf.paper) o.planner = grasp::PlannerOptions::Paper();
  if (pf.discrete) o.planner.mode = grasp::PlannerMode::kDiscrete;
  o.planner.k_cm = pf.k_cm;
  if (!pf.paper) o.planner.k_a = pf.k_a;
  if (!pf.paper) o.planner.k_n = pf.k_n;
  o.parallel = !pf.serial;
  o.every_snapshot = !pf.newest;
  o.iterations_per_snapshot = pf.iterations_per_snapshot;
  o.fallback_planes = !pf.no_fallback && !pf.paper;
  o.hand = &hand_model;
  o.barrier.delta_f = pf.delta_f;
  o.barrier.safety_distance = pf.safety;
  p.record.planner_mode = grasp::ToString(o.planner.mode);
  const vision::SilhouetteLookup hull(p.scene.views, p.record.silhouettes);
  auto t0 = std::chrono::steady_clock::now();
  pipeline::PlanningResult pl =
      pipeline::ReconstructAndPlan(*p.record.preshape, hull, p.scene.views.support_plane, o);
  const double wall = MsSince(t0);
  p.record.timing_ms["reconstruction"] = pl.reconstruction_ms;
  p.record.timing_ms["reconstruction_and_planning_wall"] = wall;
  p.record.timing_ms["total"] += wall;
  p.record.reconstruction = pl.reconstruction;
  const auto& rec = *p.record.reconstruction;
  p.record.reconstruction_accuracy =
      eval::EvaluateReconstruction(p.scene.views, p.record.silhouettes, rec.surface.positions,
                                   rec.Mesh(), p.scene.truth ? &p.scene.truth->mesh : nullptr);
  p.record.planning = std::move(pl);
  p.record.stage = "plan";
  const auto& pr = *p.record.planning;
  const auto& hc = *pr.hand;
  if (p.scene.truth) {
    p.record.true_grasp = pipeline::EvaluatePlanOnTruth(pr, p.scene.truth->mesh, pf.delta_f);
  }
  if (rec.status != recon::ReconstructionStatus::kConverged) {
    p.record.status =
        std::string("reconstruction ") + recon::ToString(rec.status) + ": " + rec.message;
  }
  switch (pr.status) {
    case grasp::PlanStatus::kConverged:
    case grasp::PlanStatus::kStationary:
      if (!hc.ok()) {
        p.record.status = "no grasp found: the hand " + hc.hand +
                          (hc.within_limits ? "" : " leaves its joint limits") +
                          (hc.collision_free ? "" : " collides (fingers, palm or table)");
        return 1;
      }
      return 0;
    case grasp::PlanStatus::kStepCap:
      p.record.status = "planner did not converge (step cap): max projected force " +
                        core::ToText(pr.final_plan.max_force);
      return 0;
    case grasp::PlanStatus::kUnreachable:
    case grasp::PlanStatus::kNoReachableStart:
      p.record.status = std::string("no grasp found: ") + grasp::ToString(pr.status) +
                        ": the hand " + hc.hand + " cannot reach every floating contact";
      return 1;
  }
  return 0;
}

void PrintPlan(const PreshapeOutput& p) {
  const auto& pl = *p.record.planning;
  const auto& m = pl.final_plan.metrics;
  std::printf(
      "grasp (%s planner): %s after %zu snapshots; equilateral error %.2f deg, centre of mass "
      "%.2f mm from the plane, polygon %.1f cm^2\n",
      p.record.planner_mode.c_str(), grasp::ToString(pl.status), pl.iterations_per_snapshot.size(),
      m.equilateral_error_deg, 1e3 * m.com_plane_distance_m, 1e4 * m.polygon_area_m2);
  if (pl.hand) {
    const auto& h = *pl.hand;
    double worst = 0;
    for (const auto& m : h.margins) worst = std::max(worst, m.ik_residual_m);
    char table[64] = "no table";
    if (std::isfinite(h.min_table_clearance_m)) {
      std::snprintf(table, sizeof table, "links %.1f mm above the table",
                    1e3 * h.min_table_clearance_m);
    }
    std::printf(
        "hand %s: %s (worst IK residual %.2f mm), %s, fingers apart %.1f mm, palm %.1f mm, %s; "
        "%d IK solves\n",
        h.hand.c_str(), h.reachable ? "every floating contact reachable" : "NOT reachable",
        1e3 * worst, h.within_limits ? "inside the joint limits" : "OUTSIDE the joint limits",
        1e3 * h.min_finger_distance_m, 1e3 * h.min_palm_distance_m, table, pl.ik_solves);
  }
  if (!pl.attempts.empty()) {
    const pipeline::PlanningAttempt& kept = pl.attempts[static_cast<size_t>(pl.chosen_attempt)];
    std::printf(
        "planner check on the reconstruction (mu %.2f, %d-edge cones): %s (epsilon %.4f), %s; "
        "%zu attempt%s, kept the one from the plane %s, section offset %.2f, k_n %.3f%s\n",
        pipeline::PlanningOptions{}.quality.mu, pipeline::PlanningOptions{}.quality.cone_edges,
        kept.quality.force_closure ? "force closure" : "NOT force closure", kept.quality.epsilon,
        kept.executable ? "executable" : "NOT executable", pl.attempts.size(),
        pl.attempts.size() == 1 ? "" : "s", recon::PrincipalPlaneName(kept.plane), kept.offset,
        kept.k_n, kept.resumed ? " (continued from the first)" : "");
  }
  std::printf(
      "reconstruction + planning: %.1f ms wall (reconstruction %.1f ms, planning %.1f ms)\n",
      p.record.timing_ms.at("reconstruction_and_planning_wall"), pl.reconstruction_ms,
      pl.planning_ms);
  if (p.record.true_grasp) {
    const auto& g = *p.record.true_grasp;
    std::printf(
        "true object: %s, %s (epsilon %.4f; mu %.2f, %d-edge cones, torque scale 1/rho, rho "
        "%.1f mm, L1 wrench space)\n",
        g.all_hit ? "every fingertip meets the surface" : "a fingertip MISSES the surface",
        g.quality.force_closure ? "force closure" : "NO force closure", g.quality.epsilon,
        g.options.mu, g.options.cone_edges, 1e3 * g.rho_m);
  }
}

struct TrajFlags {
  traj::TrajectoryOptions options;
};

void AddTrajOptions(CLI::App* cmd, TrajFlags& f) {
  cmd->add_option("--max-speed", f.options.max_speed, "fingertip speed limit, m/s")
      ->capture_default_str();
  cmd->add_option("--max-accel", f.options.max_acceleration, "fingertip acceleration limit, m/s^2")
      ->capture_default_str();
  cmd->add_option("--control-rate", f.options.control_rate, "CLIK rate, Hz")->capture_default_str();
  cmd->add_option("--gain", f.options.gain, "CLIK gain K, 1/s (K / rate < 2)")
      ->capture_default_str();
  cmd->add_option("--output-rate", f.options.output_rate, "rate of the written points, Hz")
      ->capture_default_str();
  cmd->add_option("--default-joint-velocity", f.options.default_joint_velocity,
                  "rad/s (m/s) for joints whose URDF gives no velocity limit (0: an error)")
      ->capture_default_str();
}

// The finger trajectories and their tracking, after RunPlan. Returns the exit code.
int RunTrajectory(PreshapeOutput& p, const PlanFlags& pf, const TrajFlags& tf) {
  tf.options.Validate();
  const auto t0 = std::chrono::steady_clock::now();
  p.record.trajectory = traj::PlanTrajectory(
      *p.hand, pipeline::MotionFromPlan(*p.record.planning, pf.delta_f), tf.options);
  p.record.timing_ms["trajectory"] = MsSince(t0);
  p.record.timing_ms["total"] += p.record.timing_ms["trajectory"];
  p.record.stage = "run";
  const auto& t = *p.record.trajectory;
  if (t.status != traj::TrajectoryStatus::kOk) {
    p.record.status = std::string("no trajectory: ") + traj::ToString(t.status) + ": " + t.message;
    return 1;
  }
  return 0;
}

void WriteTrajectory(const std::string& dir, PreshapeOutput& p) {
  if (!p.record.trajectory || p.record.trajectory->points.empty()) return;
  std::error_code ec;
  fs::create_directories(dir, ec);
  traj::WriteTrajectoryJson((fs::path(dir) / "trajectory.json").string(), *p.record.trajectory);
  traj::WriteTrajectoryCsv((fs::path(dir) / "trajectory.csv").string(), *p.record.trajectory);
  p.record.files["trajectory"] = "trajectory.json";
  p.record.files["trajectory_csv"] = "trajectory.csv";
}

void PrintTrajectory(const PreshapeOutput& p) {
  if (!p.record.trajectory) return;
  const auto& t = *p.record.trajectory;
  if (t.status != traj::TrajectoryStatus::kOk) {
    std::printf("trajectory: %s: %s\n", traj::ToString(t.status), t.message.c_str());
    return;
  }
  double rms = 0, fin = 0, angle = 0;
  for (const auto& tr : t.tracking) {
    rms = std::max(rms, tr.rms_error_m);
    fin = std::max(fin, tr.final_to_contact_m);
    angle = std::max(angle, tr.approach_angle_deg);
  }
  std::printf(
      "trajectory: %.2f s (approach from %.2f s), %d via points, %zu points; CLIK tracking RMS "
      "%.3f mm, max %.3f mm; fingertips %.3f mm from the contacts, approach %.2f deg off the "
      "normal; %.2f ms\n",
      t.duration_s, t.approach_start_s, t.via_points, t.points.size(), 1e3 * rms,
      1e3 * t.max_tracking_error_m, 1e3 * fin, angle, p.record.timing_ms.at("trajectory"));
}

// The figures of a run: the surface's evolution (Fig. 6), the grasp (Fig. 7), the silhouettes.
void WriteFigures(const std::string& dir, PreshapeOutput& p, const PlanFlags& pf) {
  if (!p.record.planning || !p.record.reconstruction) return;
  const auto& rec = *p.record.reconstruction;
  const auto& pl = *p.record.planning;
  const mesh::TriangleMesh* truth = p.scene.truth ? &p.scene.truth->mesh : nullptr;
  const Eigen::Vector3d com = rec.surface.centre_of_mass;
  double radius = 0;
  for (const auto& x : rec.surface.positions) radius = std::max(radius, (x - com).norm());
  Eigen::Vector3d n = pl.final_plan.metrics.plane_normal;
  if (pl.hand && p.hand) n = -(pl.hand->T_world_palm.linear() * p.hand->palm_normal);
  const camera::Camera cam =
      viz::FigureCamera(com, n.normalized() + 0.8 * Eigen::Vector3d::UnitZ(), radius);
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (!rec.history.empty()) {
    // The evolution seen from a generic side, so that the shrinking is visible.
    double first = 0;  // frame the first (largest) surface
    for (const auto& x : rec.history.front()->positions) first = std::max(first, (x - com).norm());
    const camera::Camera side = viz::FigureCamera(com, Eigen::Vector3d(1, -1.2, 0.6), first);
    core::WriteImage((fs::path(dir) / "fig_evolution.png").string(),
                     viz::EvolutionFigure(side, rec.history, truth));
    p.record.files["figure_evolution"] = "fig_evolution.png";
  }
  viz::GraspDrawing g;
  g.floating_paths = pl.state.trace;
  g.contacts = pl.final_plan.positions;
  g.normals = pl.final_plan.normals;
  g.centre_of_mass = com;
  if (p.record.trajectory && !p.record.trajectory->desired.empty()) {
    const auto& t = *p.record.trajectory;
    for (const auto& path : t.desired) {
      std::vector<Eigen::Vector3d> a;
      for (size_t k = 0; k < path.size(); ++k)
        if (t.points[k].time_from_start >= t.approach_start_s) a.push_back(path[k]);
      g.approach_paths.push_back(a);
    }
  } else {
    for (size_t i = 0; i < g.contacts.size(); ++i)
      g.approach_paths.push_back({g.contacts[i] + pf.delta_f * g.normals[i], g.contacts[i]});
  }
  if (p.record.true_grasp) g.true_contacts = p.record.true_grasp->positions;
  const auto& m = pl.final_plan.metrics;
  char caption[256];
  std::snprintf(caption, sizeof caption,
                "planner %s: equilateral error %.2f deg, centre of mass %.2f mm from the plane%s",
                grasp::ToString(pl.status), m.equilateral_error_deg, 1e3 * m.com_plane_distance_m,
                p.record.true_grasp
                    ? (p.record.true_grasp->quality.force_closure
                           ? "; force closure on the true object (mu 0.5, 8-edge cones)"
                           : "; NO force closure on the true object (mu 0.5, 8-edge cones)")
                    : "");
  g.caption = caption;
  core::WriteImage((fs::path(dir) / "fig_grasp.png").string(),
                   viz::GraspFigure(cam, rec.Mesh(), truth, g));
  p.record.files["figure_grasp"] = "fig_grasp.png";
  if (!p.overlays.empty()) {
    core::WriteImage((fs::path(dir) / "fig_silhouettes.png").string(),
                     viz::ContactSheet(p.overlays));
    p.record.files["figure_silhouettes"] = "fig_silhouettes.png";
  }
}

// visgrasp eval: a batch over objects x hands x finger counts, each case run end to end (no
// figures), into DIR/eval.csv and DIR/eval.md, with a progress line on stderr.
struct EvalFlags {
  std::vector<std::string> objects{"sphere", "ellipsoid", "box", "cylinder", "bottle", "teddy"};
  std::vector<std::string> hands{"radial3", "radial4"};
  std::vector<int> fingers;  ///< empty: each hand's own finger count
  double k_n = grasp::PlannerOptions{}.k_n;
  std::string out;
};

int RunEval(const EvalFlags& ef, bool quiet) {
  // Bad input fails before any work: every hand loads, every object name or file exists.
  std::vector<hand::HandModel> hands;
  for (const auto& h : ef.hands) hands.push_back(hand::LoadHandByName(h));
  for (const auto& o : ef.objects) {
    const auto names = scene::ProceduralObjectNames();
    if (std::find(names.begin(), names.end(), o) == names.end() && !fs::exists(o))
      core::ThrowIo(o, "no such procedural object or mesh file");
  }
  for (int n : ef.fingers)
    if (n < 2) core::ThrowInvalid("", "--fingers", std::to_string(n), "must be >= 2");
  struct Case {
    std::string object, hand;
    int fingers;
  };
  std::vector<Case> cases;
  for (const auto& o : ef.objects)
    for (size_t h = 0; h < hands.size(); ++h) {
      std::vector<int> counts = ef.fingers;
      if (counts.empty()) counts.push_back(static_cast<int>(hands[h].size()));
      for (int n : counts)
        if (n <= static_cast<int>(hands[h].size())) cases.push_back({o, ef.hands[h], n});
    }
  std::error_code ec;
  fs::create_directories(ef.out, ec);
  if (ec) core::ThrowIo(ef.out, "cannot create folder: " + ec.message());
  std::ofstream csv((fs::path(ef.out) / "eval.csv").string());
  if (!csv) core::ThrowIo(ef.out + "/eval.csv", "cannot open for writing");
  csv << "object,hand,fingers,status,reconstruction_steps,reconstruction_ms,plan_wall_ms,"
         "trajectory_ms,equilateral_error_deg,com_plane_distance_mm,polygon_cm2,force_closure,"
         "epsilon,hull_mean_px,true_surface_mean_mm\n";
  std::string md =
      "| object | hand | n_f | status | steps | reconstruction (ms) | plan wall (ms) | "
      "trajectory (ms) | equilateral (deg) | com to plane (mm) | force closure | epsilon | hull "
      "(px) | true surface (mm) |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  const bool tty = isatty(fileno(stderr)) != 0;
  int closures = 0, executable_closures = 0, done = 0;
  for (size_t k = 0; k < cases.size(); ++k) {
    const Case& c = cases[k];
    if (!quiet) {
      std::fprintf(stderr, "%s[%zu/%zu] %s, %s, %d fingers%s", tty ? "\r\033[K" : "", k + 1,
                   cases.size(), c.object.c_str(), c.hand.c_str(), c.fingers, tty ? "" : "\n");
      std::fflush(stderr);
    }
    SceneFlags sf;
    sf.source.object = c.object;
    FinishSceneFlags(sf);
    recon::PreshapeOptions po;
    po.fingers = c.fingers;
    std::string status;
    char row[1024];
    try {
      PreshapeOutput p = RunPreshape(sf, vision::SilhouetteOptions{}, po);
      ReconFlags rf;
      PlanFlags pf;
      pf.hand = c.hand;
      pf.k_n = ef.k_n;
      int code = RunPlan(p, rf, pf);
      if (code == 0) code = RunTrajectory(p, pf, TrajFlags{});
      // The file name with its extension: the procedural teddy and teddy.obj stay apart.
      const std::string dir =
          (fs::path(ef.out) / (fs::path(c.object).filename().string() + "-" +
                               fs::path(c.hand).stem().string() + "-" + std::to_string(c.fingers)))
              .string();
      WriteTrajectory(dir, p);
      WriteReconstruct(dir, p);
      const auto& r = p.record;
      const auto& m = r.planning->final_plan.metrics;
      const bool fc = r.true_grasp && r.true_grasp->quality.force_closure;
      closures += fc;
      executable_closures += fc && r.status == "ok";
      ++done;
      status = r.status;
      auto t = [&](const char* key) { return r.timing_ms.count(key) ? r.timing_ms.at(key) : 0.0; };
      const auto& acc = *r.reconstruction_accuracy;
      std::snprintf(
          row, sizeof row, "%s,%s,%d,\"%s\",%d,%.1f,%.1f,%.1f,%.2f,%.2f,%.1f,%d,%.4f,%.2f,%.2f\n",
          c.object.c_str(), c.hand.c_str(), c.fingers, status.c_str(),
          r.reconstruction->stats.steps, t("reconstruction"), t("reconstruction_and_planning_wall"),
          t("trajectory"), m.equilateral_error_deg, 1e3 * m.com_plane_distance_m,
          1e4 * m.polygon_area_m2, fc ? 1 : 0, r.true_grasp ? r.true_grasp->quality.epsilon : 0.0,
          acc.to_hull_mean_px, acc.to_truth_mean_mm);
      csv << row;
      std::snprintf(
          row, sizeof row,
          "| %s | %s | %d | %s | %d | %.1f | %.1f | %.1f | %.2f | %.2f | %s | %.4f | %.2f | "
          "%.2f |\n",
          fs::path(c.object).filename().string().c_str(), c.hand.c_str(), c.fingers, status.c_str(),
          r.reconstruction->stats.steps, t("reconstruction"), t("reconstruction_and_planning_wall"),
          t("trajectory"), m.equilateral_error_deg, 1e3 * m.com_plane_distance_m, fc ? "yes" : "no",
          r.true_grasp ? r.true_grasp->quality.epsilon : 0.0, acc.to_hull_mean_px,
          acc.to_truth_mean_mm);
      md += row;
    } catch (const core::Error& e) {
      // One case's bad input (e.g. views that do not surround a flat object) does not stop the
      // batch: it is a row with its reason.
      ++done;
      csv << c.object << "," << c.hand << "," << c.fingers << ",\"error: " << e.what()
          << "\",,,,,,,,0,,,\n";
      md += "| " + fs::path(c.object).filename().string() + " | " + c.hand + " | " +
            std::to_string(c.fingers) + " | error: " + e.what() + " | | | | | | | no | | | |\n";
    }
  }
  if (!quiet && tty) std::fprintf(stderr, "\n");
  char summary[512];
  const double n_cases = std::max<double>(1.0, static_cast<double>(cases.size()));
  std::snprintf(summary, sizeof summary,
                "\nForce closure on the true object (mu 0.5, 8-edge cones, L1): %d of %zu cases "
                "(%.0f %%); executable end to end (status ok) and force closure: %d of %zu "
                "(%.0f %%).\n",
                closures, cases.size(), 100.0 * closures / n_cases, executable_closures,
                cases.size(), 100.0 * executable_closures / n_cases);
  md += summary;
  std::ofstream mdf((fs::path(ef.out) / "eval.md").string());
  if (!mdf) core::ThrowIo(ef.out + "/eval.md", "cannot open for writing");
  mdf << md;
  if (!quiet) std::printf("%s", md.c_str());
  return 0;
}

struct HandFlags {
  std::string hand = "radial4";
  std::string palm_link;
  std::vector<std::string> tips;
  std::string tip_point = "auto";
  int finger = -1;
  std::vector<double> fk;
  std::vector<double> ik;
};

void RunHand(const HandFlags& f) {
  hand::HandOptions o;
  o.palm_link = f.palm_link;
  o.finger_tips = f.tips;
  o.tip_point = f.tip_point == "origin"   ? hand::TipPoint::kLinkOrigin
                : f.tip_point == "sphere" ? hand::TipPoint::kCollisionSphere
                                          : hand::TipPoint::kAuto;
  const hand::HandModel h = hand::LoadHandByName(f.hand, o);
  if ((!f.fk.empty() || !f.ik.empty()) &&
      (f.finger < 0 || f.finger >= static_cast<int>(h.size()))) {
    core::ThrowInvalid(h.source, "--finger", std::to_string(f.finger),
                       "must name a finger 0.." + std::to_string(h.size() - 1));
  }
  hand::HandData d(h);
  if (!f.fk.empty()) {
    const hand::Finger& fi = h.fingers[static_cast<size_t>(f.finger)];
    if (static_cast<int>(f.fk.size()) != fi.dofs()) {
      core::ThrowInvalid(h.source, "--fk", std::to_string(f.fk.size()) + " values",
                         "finger " + fi.name + " has " + std::to_string(fi.dofs()) + " joints");
    }
    const Eigen::VectorXd q =
        Eigen::Map<const Eigen::VectorXd>(f.fk.data(), static_cast<long>(f.fk.size()));
    for (int i = 0; i < fi.dofs(); ++i) {
      const hand::Joint& j = fi.joints[static_cast<size_t>(fi.independent[static_cast<size_t>(i)])];
      if (q[i] < j.lower || q[i] > j.upper) {
        core::ThrowInvalid(
            h.source, "--fk " + j.name, core::ToText(q[i]),
            "outside the limits [" + core::ToText(j.lower) + ", " + core::ToText(j.upper) + "]");
      }
    }
    const Eigen::Vector3d p = hand::FingertipJacobian(h, d, f.finger, q);
    std::printf(
        "finger %d (%s): fingertip %.6f %.6f %.6f m (palm frame); inverse condition %.4f; "
        "joint-limit margin %.4f\n",
        f.finger, fi.name.c_str(), p.x(), p.y(), p.z(), hand::InverseConditionNumber(d.J),
        hand::JointLimitMargin(fi, q));
    return;
  }
  if (!f.ik.empty()) {
    if (f.ik.size() != 3)
      core::ThrowInvalid(h.source, "--ik", std::to_string(f.ik.size()) + " values",
                         "give x y z (palm frame, m)");
    const hand::Finger& fi = h.fingers[static_cast<size_t>(f.finger)];
    const hand::IkResult r =
        hand::SolveIk(h, d, f.finger, {f.ik[0], f.ik[1], f.ik[2]}, fi.MidRange());
    std::printf("finger %d (%s): IK %s, residual %.3f mm, %d iterations; q =", f.finger,
                fi.name.c_str(), hand::ToString(r.status), 1e3 * r.residual, r.iterations);
    for (int i = 0; i < r.q.size(); ++i) std::printf(" %.6f", r.q[i]);
    std::printf("\n");
    return;
  }
  std::printf("hand %s (%s): palm link %s, %zu fingers\n", h.name.c_str(), h.source.c_str(),
              h.palm_link.c_str(), h.size());
  std::printf(
      "palm box centre %.4f %.4f %.4f, half extents %.4f %.4f %.4f m; palm normal %.3f %.3f %.3f\n",
      h.palm.centre.x(), h.palm.centre.y(), h.palm.centre.z(), h.palm.half_extents.x(),
      h.palm.half_extents.y(), h.palm.half_extents.z(), h.palm_normal.x(), h.palm_normal.y(),
      h.palm_normal.z());
  for (size_t i = 0; i < h.size(); ++i) {
    const hand::Finger& fi = h.fingers[i];
    const hand::Workspace w = hand::FingerWorkspace(h, static_cast<int>(i), 5);
    std::printf(
        "finger %zu: %s, %zu joints (%d independent), base %.4f %.4f %.4f, tip point %.4f %.4f "
        "%.4f\n",
        i, fi.name.c_str(), fi.joints.size(), fi.dofs(), fi.base_palm.x(), fi.base_palm.y(),
        fi.base_palm.z(), fi.tip_point.x(), fi.tip_point.y(), fi.tip_point.z());
    for (const auto& j : fi.joints) {
      std::printf("  %-24s %-10s [%8.4f, %8.4f] velocity %.3g%s\n", j.name.c_str(),
                  j.type == hand::JointType::kPrismatic ? "prismatic" : "revolute", j.lower,
                  j.upper, j.velocity,
                  j.mimic_of >= 0
                      ? (" mimics " + fi.joints[static_cast<size_t>(j.mimic_of)].name).c_str()
                      : "");
    }
    std::printf(
        "  workspace x [%.4f, %.4f] y [%.4f, %.4f] z [%.4f, %.4f] m, reach %.4f..%.4f m from the "
        "base\n",
        w.min.x(), w.max.x(), w.min.y(), w.max.y(), w.min.z(), w.max.z(), w.reach_min, w.reach_max);
  }
}

// The options every stage command (preshape, reconstruct, plan) shares.
struct StageFlags {
  SceneFlags scene;
  vision::SilhouetteOptions sil;
  recon::PreshapeOptions pre;
  ReconFlags rec;
  PlanFlags plan;
  std::string out;
};

CLI::App* AddStageCommand(CLI::App& app, const std::string& name, const std::string& help,
                          StageFlags& f, bool reconstruction, bool planning) {
  auto* cmd = app.add_subcommand(name, help);
  cmd->add_option("--views", f.scene.source.views_dir,
                  "folder with views.yaml, or a Middlebury folder");
  AddObjectOptions(cmd, f.scene, false);
  AddSilhouetteOptions(cmd, f.sil);
  if (reconstruction) AddReconOptions(cmd, f.rec);
  if (planning) AddPlanOptions(cmd, f.plan);
  cmd->add_option("--fingers", f.pre.fingers, "number of fingers n_f")->capture_default_str();
  cmd->add_option("--out", f.out, "output folder")->required();
  return cmd;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "visgrasp: plan a human-like fingertip grasp of an unknown object from calibrated images.\n"
      "Exit codes: 0 success, 1 no grasp found, 2 bad input or usage."};
  app.set_version_flag("--version", std::string("visgrasp ") + kVersion);
  app.require_subcommand(1);
  app.fallthrough();  // global flags (-q, -v) also after the subcommand
  bool quiet = false, verbose = false;
  app.add_flag("-q,--quiet", quiet, "only errors on stderr");
  app.add_flag("-v,--verbose", verbose, "debug messages on stderr");

  SceneFlags render_flags;
  std::string render_out;
  auto* render = app.add_subcommand(
      "render", "render a synthetic view set of an object: images, masks, views.yaml, object.ply");
  AddObjectOptions(render, render_flags, true);
  render
      ->add_option("--views", render_flags.source.rig.views,
                   "number of camera views (as --num-views)")
      ->capture_default_str();
  render->add_option("--out", render_out, "output folder")->required();

  std::string views_in;
  auto* views = app.add_subcommand(
      "views", "read a view set (views.yaml folder or Middlebury folder) and print its cameras");
  views->add_option("--views", views_in, "folder with views.yaml, or a Middlebury folder")
      ->required();

  StageFlags pre;
  auto* preshape = AddStageCommand(
      app, "preshape",
      "silhouettes, centroid, bounding polyhedron, ellipsoid and initial grasp: writes "
      "polyhedron.ply, ellipsoid.ply, silhouettes/*.png and result.json",
      pre, false, false);
  preshape->add_option("--margin", pre.pre.margin, "ellipsoid enlargement (0.1 = 10 %)")
      ->capture_default_str();

  StageFlags rec;
  auto* reconstruct = AddStageCommand(
      app, "reconstruct",
      "preshape, then shrink the elastic surface onto the visual hull: writes reconstruction.ply, "
      "the preshape files, optional snapshots/ and result.json",
      rec, true, false);

  StageFlags pl;
  auto* plan = AddStageCommand(
      app, "plan",
      "preshape, then reconstruction and grasp planning in parallel: writes the reconstruction "
      "files and result.json with the grasp (contacts, metrics, wrist pose, floating points)",
      pl, true, true);

  StageFlags rn;
  TrajFlags run_traj;
  auto* run = AddStageCommand(
      app, "run",
      "end to end: preshape, reconstruction and planning in parallel, finger trajectories "
      "tracked by CLIK: writes the files of plan, trajectory.json, trajectory.csv and result.json",
      rn, true, true);
  AddTrajOptions(run, run_traj);
  bool no_figures = false;
  run->add_flag("--no-figures", no_figures,
                "skip fig_evolution.png, fig_grasp.png and fig_silhouettes.png");

  HandFlags hand_flags;
  auto* hand_cmd = app.add_subcommand(
      "hand",
      "print a hand's fingers, joints, limits and workspace; --fk / --ik evaluate one finger");
  hand_cmd->add_option("--hand", hand_flags.hand, "shipped hand (radial3, radial4) or a URDF file")
      ->capture_default_str();
  hand_cmd->add_option("--palm-link", hand_flags.palm_link,
                       "the palm link (default: the URDF's root)");
  hand_cmd->add_option("--tips", hand_flags.tips,
                       "fingertip links, in finger order (default: found automatically)");
  hand_cmd
      ->add_option("--tip-point", hand_flags.tip_point,
                   "fingertip point: auto (collision sphere, else farthest collision centre), "
                   "origin (tip link origin), sphere (collision sphere centre)")
      ->check(CLI::IsMember({"auto", "origin", "sphere"}))
      ->capture_default_str();
  hand_cmd->add_option("--finger", hand_flags.finger, "finger index for --fk and --ik");
  hand_cmd->add_option("--fk", hand_flags.fk,
                       "joint values of the finger's independent joints (rad, m)");
  hand_cmd->add_option("--ik", hand_flags.ik, "fingertip target x y z in the palm frame (m)")
      ->expected(3);

  EvalFlags eval_flags;
  auto* eval_cmd = app.add_subcommand(
      "eval",
      "a batch over objects x hands x finger counts, each run end to end (no figures): writes "
      "eval.csv, eval.md and one folder per case");
  eval_cmd->add_option("--objects", eval_flags.objects, "procedural objects or mesh files")
      ->delimiter(',')
      ->capture_default_str();
  eval_cmd->add_option("--hands", eval_flags.hands, "shipped hands or URDF files")
      ->delimiter(',')
      ->capture_default_str();
  eval_cmd
      ->add_option("--fingers", eval_flags.fingers,
                   "finger counts (default: each hand's own count)")
      ->delimiter(',');
  eval_cmd->add_option("--kn", eval_flags.k_n, "normal-alignment weight k_n (as plan --kn)")
      ->capture_default_str();
  eval_cmd->add_option("--out", eval_flags.out, "output folder")->required();

  SceneFlags demo_flags;
  demo_flags.source.object = "teddy";
  std::string demo_out = "out/demo";
  auto* demo = app.add_subcommand(
      "demo",
      "the default scene (procedural teddy bear, 13 views, radial3) end to end: render, "
      "preshape, reconstruction and planning, trajectories");
  demo->add_option("--out", demo_out, "output folder")->capture_default_str();

  // Single-valued options take the last value given, so that flags override a config file.
  for (CLI::App* sub : app.get_subcommands([](const CLI::App*) { return true; }))
    for (CLI::Option* opt : sub->get_options())
      if (opt->get_items_expected_max() == 1)
        opt->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
  for (auto* cmd : {preshape, reconstruct, plan, run, eval_cmd}) {
    cmd->add_option("--config", "YAML file of options (names without dashes); flags override it");
  }
  // --config FILE: its options go right after the subcommand, before the command line's own.
  std::vector<std::string> args(argv, argv + argc);
  std::string config_file;
  std::vector<std::string> config_args;
  try {
    for (size_t i = 1; i < args.size(); ++i) {
      std::string file;
      size_t erase = 0;
      if (args[i] == "--config" && i + 1 < args.size()) {
        file = args[i + 1];
        erase = 2;
      } else if (args[i].rfind("--config=", 0) == 0) {
        file = args[i].substr(9);
        erase = 1;
      }
      if (erase == 0) continue;
      args.erase(args.begin() + static_cast<long>(i), args.begin() + static_cast<long>(i + erase));
      size_t sub = 1;  // the first argument that is not a global flag: the subcommand
      while (sub < args.size() && !args[sub].empty() && args[sub][0] == '-') ++sub;
      config_file = file;
      config_args = pipeline::ConfigArguments(file);
      args.insert(args.begin() + static_cast<long>(std::min(sub + 1, args.size())),
                  config_args.begin(), config_args.end());
      break;
    }
  } catch (const core::Error& e) {
    std::fprintf(stderr, "visgrasp: error: %s\n", e.what());
    return kExitBadInput;
  }
  std::vector<char*> cargs;
  for (auto& a : args) cargs.push_back(a.data());
  try {
    app.parse(static_cast<int>(cargs.size()), cargs.data());
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    // An option or value from the config file: name the file and the key.
    const std::string what = e.what();
    for (const auto& a : config_args) {
      if (a.size() < 2 || a[0] != '-') continue;
      const std::string key = a.substr(a.find_first_not_of('-'));
      if (what.find(a) != std::string::npos) {
        std::fprintf(stderr, "visgrasp: error: %s: %s: %s (see visgrasp %s --help)\n",
                     config_file.c_str(), key.c_str(), what.c_str(),
                     args.size() > 1 ? args[1].c_str() : "");
        return kExitBadInput;
      }
    }
    std::fprintf(stderr, "visgrasp: error: %s (see visgrasp --help)\n", e.what());
    return kExitBadInput;
  }
  core::SetLogLevel(quiet ? core::LogLevel::kError
                          : (verbose ? core::LogLevel::kDebug : core::LogLevel::kWarn));

  try {
    if (*render) {
      FinishSceneFlags(render_flags);
      const pipeline::SceneInput in = pipeline::LoadScene(render_flags.source);
      WriteRenderedScene(render_out, in);
      if (!quiet) PrintSceneSummary(render_out, *in.truth, in.views.size());
    } else if (*views) {
      PrintViews(camera::ReadViewSet(views_in));
    } else if (*preshape) {
      FinishSceneFlags(pre.scene);
      PreshapeOutput p = RunPreshape(pre.scene, pre.sil, pre.pre);
      WritePreshape(pre.out, p);
      if (!quiet) PrintPreshape(pre.out, p);
    } else if (*plan) {
      FinishSceneFlags(pl.scene);
      ReconOptions(pl.rec);
      hand::LoadHandByName(pl.plan.hand);  // a bad hand fails before any work
      PreshapeOutput p = RunPreshape(pl.scene, pl.sil, pl.pre);
      const int code = RunPlan(p, pl.rec, pl.plan);
      WriteReconstruct(pl.out, p);
      if (!quiet) {
        PrintPreshape(pl.out, p);
        PrintReconstruct(p);
        PrintPlan(p);
      }
      if (code != 0) std::fprintf(stderr, "visgrasp: %s\n", p.record.status.c_str());
      return code;
    } else if (*run) {
      FinishSceneFlags(rn.scene);
      ReconOptions(rn.rec);
      run_traj.options.Validate();
      hand::LoadHandByName(rn.plan.hand);
      PreshapeOutput p = RunPreshape(rn.scene, rn.sil, rn.pre);
      rn.plan.figures = !no_figures;
      int code = RunPlan(p, rn.rec, rn.plan);
      if (code == 0) code = RunTrajectory(p, rn.plan, run_traj);
      WriteTrajectory(rn.out, p);
      if (!no_figures) WriteFigures(rn.out, p, rn.plan);
      WriteReconstruct(rn.out, p);
      if (!quiet) {
        PrintPreshape(rn.out, p);
        PrintReconstruct(p);
        PrintPlan(p);
        PrintTrajectory(p);
      }
      if (code != 0) std::fprintf(stderr, "visgrasp: %s\n", p.record.status.c_str());
      return code;
    } else if (*eval_cmd) {
      return RunEval(eval_flags, quiet);
    } else if (*hand_cmd) {
      RunHand(hand_flags);
    } else if (*reconstruct) {
      FinishSceneFlags(rec.scene);
      ReconOptions(rec.rec);  // bad parameters fail before any work
      PreshapeOutput p = RunPreshape(rec.scene, rec.sil, rec.pre);
      RunReconstruct(p, rec.rec);
      WriteReconstruct(rec.out, p);
      if (!quiet) {
        PrintPreshape(rec.out, p);
        PrintReconstruct(p);
      }
    } else if (*demo) {
      FinishSceneFlags(demo_flags);
      PreshapeOutput p =
          RunPreshape(demo_flags, vision::SilhouetteOptions{}, recon::PreshapeOptions{});
      ReconFlags rf;
      rf.snapshots_every = recon::ReconstructionOptions{}.snapshot_every;  // and keep them
      PlanFlags pf;
      pf.hand = "radial3";
      pf.figures = true;
      int code = RunPlan(p, rf, pf);  // 1: the hand cannot reach the grasp (reported)
      if (code == 0) code = RunTrajectory(p, pf, TrajFlags{});
      WriteRenderedScene(demo_out, p.scene);
      WriteTrajectory(demo_out, p);
      WriteFigures(demo_out, p, pf);
      WriteReconstruct(demo_out, p);
      if (!quiet) {
        PrintSceneSummary(demo_out, *p.scene.truth, p.scene.views.size());
        PrintPreshape(demo_out, p);
        PrintReconstruct(p);
        PrintPlan(p);
        PrintTrajectory(p);
        if (code != 0) std::printf("result: %s\n", p.record.status.c_str());
        std::printf("figures: %s/fig_evolution.png, fig_grasp.png, fig_silhouettes.png\n",
                    demo_out.c_str());
      }
    }
  } catch (const core::Error& e) {
    std::fprintf(stderr, "visgrasp: error: %s\n", e.what());
    return kExitBadInput;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "visgrasp: internal error: %s\n", e.what());
    return 3;
  }
  return 0;
}
