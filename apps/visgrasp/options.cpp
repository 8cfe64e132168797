#include "options.hpp"

#include <fstream>
#include <stdexcept>

#include "visgrasp/core/error.hpp"
#include "visgrasp/hand/hand_model.hpp"
#include "visgrasp/scene/objects.hpp"

namespace visgrasp::cli {

pipeline::SceneSource SceneFlags::Source() const {
  pipeline::SceneSource s = source;
  const scene::Background b = scene::ParseBackground(background);
  if (b == scene::Background::kWood || b == scene::Background::kCloth) {
    // The harder images: soft shadows, vignetting and auto exposure; noise as --noise says.
    const double noise = s.shading.noise_sigma;
    s.shading = scene::HarderShading(b, s.rig.seed);
    s.shading.noise_sigma = noise;
  }
  s.shading.background = b;
  s.shading.seed = s.rig.seed;
  return s;
}

void AddObjectOptions(CLI::App* cmd, SceneFlags& s, bool required) {
  std::string names;
  for (const auto& n : scene::ProceduralObjectNames()) names += (names.empty() ? "" : ", ") + n;
  auto* opt =
      cmd->add_option("--object", s.source.object,
                      "procedural object (" + names +
                          ", gen:N for the generated development set) or a mesh file "
                          "(OBJ, PLY, STL, OFF, or another format assimp reads: docs/formats.md)");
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
  cmd->add_option("--background", s.background,
                  "background of the shaded images: plain (dark), table (tiled), wood (a "
                  "wood-grain table and a wall with posters) or cloth (a felt table and a dark "
                  "folded cloth); wood and cloth add soft shadows, vignetting and auto exposure")
      ->check(CLI::IsMember({"plain", "table", "wood", "cloth"}))
      ->capture_default_str();
  cmd->add_option("--noise", s.source.shading.noise_sigma, "Gaussian image noise, grey levels")
      ->check(CLI::NonNegativeNumber);
}

void AddSilhouetteOptions(CLI::App* cmd, vision::SilhouetteOptions& o) {
  cmd->add_option_function<double>(
      "--threshold",
      [&o](double t) {
        o.threshold = t;
        o.mode = vision::ThresholdMode::kFixed;
      },
      "fixed grey threshold in (0, 1) for images (--segmentation fixed)");
  cmd->add_option_function<std::string>(
         "--segmentation",
         [&o](const std::string& m) {
           o.mode = m == "auto"         ? vision::ThresholdMode::kAuto
                    : m == "background" ? vision::ThresholdMode::kBackground
                    : m == "otsu"       ? vision::ThresholdMode::kOtsu
                                        : vision::ThresholdMode::kFixed;
         },
         "how images are segmented: auto (default: the views together, a border colour model, "
         "the views' carved hull and GrabCut), background (the border's grey level + "
         "--background-delta), otsu, or fixed (--threshold)")
      ->check(CLI::IsMember({"auto", "background", "otsu", "fixed"}));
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
  cmd->add_option("--silhouette-threads", o.threads,
                  "worker threads extracting the silhouettes and carving the consistency gate "
                  "(the result does not depend on it)")
      ->check(CLI::Range(1, 256))
      ->capture_default_str();
}

void AddReconOptions(CLI::App* cmd, StageFlags& f) {
  recon::ReconstructionOptions& o = f.options.reconstruction;
  cmd->add_option("--points", f.points, "number of surface points n_s (grid n x n + 2)")
      ->capture_default_str();
  cmd->add_flag(
      "--literal", f.literal,
      "the paper's equations taken literally (no velocity reset at a crossing: diverges)");
  cmd->add_option("--epsilon", o.epsilon, "alpha <- -epsilon alpha at a crossing")
      ->capture_default_str();
  cmd->add_option("--dt", o.dt, "integration step, s")->capture_default_str();
  cmd->add_option("--mass", o.mass, "mass per point m, kg")->capture_default_str();
  cmd->add_option("--stiffness", o.stiffness, "spring constant k, N/m")->capture_default_str();
  cmd->add_option("--damping", o.damping, "damper b, N s/m")->capture_default_str();
  cmd->add_option("--force", o.force, "reconstruction force amplitude F_a, N")
      ->capture_default_str();
  cmd->add_option("--max-steps", o.max_steps, "step cap")->capture_default_str();
  cmd->add_option("--snapshots", f.snapshots_every,
                  "write the surface every K steps into snapshots/ (0: none); in plan and run "
                  "also the planner's snapshot interval (0: every 20 steps, not written)")
      ->capture_default_str();
}

void AddPlanOptions(CLI::App* cmd, StageFlags& f) {
  pipeline::PlanningOptions& o = f.options.planning;
  cmd->add_option("--hand", f.options.hand, "shipped hand (radial3, radial4) or a URDF file")
      ->capture_default_str();
  cmd->add_option("--kcm", f.k_cm,
                  "centre-of-mass weight k_cm (1: grasp plane through the centre of mass)")
      ->capture_default_str();
  cmd->add_option("--ka", f.k_a, "area weight k_a")->capture_default_str();
  cmd->add_option("--kn", f.k_n,
                  "normal-alignment weight k_n (ours: inward normals towards the grasp centre)")
      ->capture_default_str();
  cmd->add_option("--delta-f", o.barrier.delta_f,
                  "floating safety distance delta_f, m (planning, trajectories, closing)")
      ->capture_default_str();
  cmd->add_option("--guard-overshoot", o.barrier.guard_overshoot,
                  "how far past its planned contact each finger's guarded close may go, m "
                  "(trajectories end with it; the evaluation on a known object models it)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 0.1));
  cmd->add_option("--min-overshoot", o.barrier.min_overshoot,
                  "how far past its contact each finger must be able to close for the grasp to be "
                  "executable, m (at most --guard-overshoot)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 0.1));
  cmd->add_option("--safety", o.barrier.safety_distance,
                  "finger-finger and finger-palm safety distance, m (the collision barrier)")
      ->capture_default_str();
  CLI::Option* serial = cmd->add_flag(
      "--serial", f.serial, "reconstruct first, then plan on every snapshot (no second thread)");
  cmd->add_flag("--newest", f.newest,
                "two threads, the planner skipping to the newest snapshot and the reconstruction "
                "never waiting (the result then depends on thread timing; default: the planner "
                "takes every snapshot, same result as --serial)")
      ->excludes(serial);
  cmd->add_option("--snapshot-iterations", o.iterations_per_snapshot,
                  "planner iterations at most on each intermediate snapshot (the final one runs "
                  "to convergence)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->add_flag("--no-search,--no-fallback", f.no_fallback,
                "keep the grasp planned from the preshape's plane (the paper's single start): "
                "no global search over other starts on the final reconstruction "
                "(docs/planner.md)");
  cmd->add_flag("--no-closing", f.no_closing,
                "no grasps closed the hand's way (the hand placed around the final "
                "reconstruction, each finger closed until it touches), which the search otherwise "
                "tries for a hand with a finger of fewer than 3 joints when its best grasp is not "
                "executable with force closure and sure (docs/planner.md)");
  cmd->add_option("--min-fingers", o.min_fingers,
                  "when no grasp with all --fingers is executable with force closure and sure, "
                  "search again with one finger fewer, down to this many (for a hand with a "
                  "thumb: the thumb and the fingers nearest it); a grasp with fewer fingers is "
                  "kept only when it is more sure (docs/planner.md; --fingers or more: never)")
      ->check(CLI::Range(2, 64))
      ->capture_default_str();
  cmd->add_option("--search-threads", o.search.threads,
                  "worker threads of the global search: its planes, scores, the hand's reach at "
                  "each start and the refinements (the result does not depend on it)")
      ->check(CLI::Range(1, 256))
      ->capture_default_str();
  cmd->add_flag("--discrete", f.discrete,
                "the paper's discrete rule: move to the best-aligned 8-ring node (cycles; see "
                "docs/planner.md)");
  cmd->add_flag("--paper", f.paper,
                "the paper's parameters: every k = 1 (k_cm from --kcm), k_n 0, sigma_f 0.002, "
                "discrete rule, no fallback");
}

void AddTrajOptions(CLI::App* cmd, traj::TrajectoryOptions& o) {
  cmd->add_option("--max-speed", o.max_speed, "fingertip speed limit, m/s")->capture_default_str();
  cmd->add_option("--max-accel", o.max_acceleration, "fingertip acceleration limit, m/s^2")
      ->capture_default_str();
  cmd->add_option("--control-rate", o.control_rate, "CLIK rate, Hz")->capture_default_str();
  cmd->add_option("--gain", o.gain, "CLIK gain K, 1/s (K / rate < 2)")->capture_default_str();
  cmd->add_option("--output-rate", o.output_rate, "rate of the written points, Hz")
      ->capture_default_str();
  cmd->add_option("--default-joint-velocity", o.default_joint_velocity,
                  "rad/s (m/s) for joints whose URDF gives no velocity limit (0: an error)")
      ->capture_default_str();
}

pipeline::RunOptions StageFlags::Finish(pipeline::Stage stage) const {
  pipeline::RunOptions o = options;
  o.last_stage = stage;
  o.outputs.silhouette_overlays = true;  // the run folder's silhouettes/
  o.reconstruction.grid = recon::Grid::FromPoints(points);
  o.reconstruction.reset_velocity_on_crossing = !literal;
  const bool planning = stage >= pipeline::Stage::kPlan;
  o.outputs.figures = stage == pipeline::Stage::kTrajectory && !no_figures;
  if (!planning) {
    o.reconstruction.snapshot_every = snapshots_every;
    o.outputs.snapshots = snapshots_every > 0;
    return o;
  }
  // The planner follows the surface through its snapshots: publish at the default interval
  // unless the user asked for another one; keep them when the user wants the files.
  o.reconstruction.snapshot_every =
      snapshots_every > 0 ? snapshots_every : recon::ReconstructionOptions{}.snapshot_every;
  o.outputs.snapshots = snapshots_every > 0 || o.outputs.figures;
  grasp::PlannerOptions& p = o.planning.planner;
  if (paper) {
    p = grasp::PlannerOptions::Paper();
    o.planning.barrier.reach_contact = false;  // the paper's barrier: floating targets only
  }
  if (discrete) p.mode = grasp::PlannerMode::kDiscrete;
  p.k_cm = k_cm;
  if (!paper) {
    p.k_a = k_a;
    p.k_n = k_n;
  }
  o.planning.parallel = !serial;
  o.planning.every_snapshot = !newest;
  o.planning.search.enabled = !no_fallback && !paper;
  o.planning.closing.enabled = !no_closing;
  return o;
}

void AddStageOptions(CLI::App* cmd, StageFlags& f, pipeline::Stage stage) {
  using pipeline::Stage;
  cmd->add_option("--views", f.scene.source.views_dir,
                  "folder with views.yaml, or a Middlebury folder");
  AddObjectOptions(cmd, f.scene, false);
  AddSilhouetteOptions(cmd, f.options.silhouettes);
  cmd->add_option("--min-view-support", f.options.min_view_support,
                  "the consistency gate: every view's silhouette must be backed by the other "
                  "views for at least this share of its pixels, else the run stops with \"the "
                  "silhouettes disagree\" (exit 1) and names the views (0: no gate)")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  if (stage >= Stage::kReconstruction) {
    cmd->add_option("--min-consistency", f.options.min_consistent_fraction,
                    "the gate after the reconstruction: at least this share of the surface's "
                    "points must be consistent with the silhouettes, else the run stops with "
                    "\"the silhouettes disagree\" (exit 1) and names the views most points lie "
                    "outside (0: no gate)")
        ->check(CLI::Range(0.0, 1.0))
        ->capture_default_str();
    AddReconOptions(cmd, f);
    cmd->add_flag(
        "--no-dense-hull", [&f](std::int64_t) { f.options.accuracy.carve_hull = false; },
        "skip the dense visual hull carved for the accuracy figures (most of a run's time: "
        "0.4 s on the default scene); result.json then has no evaluation.reconstruction."
        "dense_hull");
  }
  if (stage >= Stage::kPlan) AddPlanOptions(cmd, f);
  if (stage >= Stage::kTrajectory) AddTrajOptions(cmd, f.options.trajectory);
  cmd->add_option("--fingers", f.options.preshape.fingers, "number of fingers n_f")
      ->capture_default_str();
}

void AddRunOnlyOptions(CLI::App* run, StageFlags& f) {
  run->add_flag("--no-figures", f.no_figures,
                "skip fig_evolution.png, fig_grasp.png and fig_silhouettes.png");
  run->add_flag("--oracle", f.options.oracle,
                "with a known object: also the oracle, the best equilateral grasp on the true "
                "mesh (evaluation.oracle in result.json: epsilon*, epsilon / epsilon*)");
  run->add_flag("--physics", f.options.physics,
                "simulate the grasp in MuJoCo (docs/physics.md): result.json's physics block");
  AddPhysicsOptions(run, f.options.physics_options);
}

// The object list with the development set's names expanded: dev:N (the first N generated
// objects), dev-tuning:N and dev-held-out:N (the first N of each half).
namespace {

std::vector<std::string> ExpandObjects(const std::vector<std::string>& objects) {
  std::vector<std::string> out;
  for (const auto& o : objects) {
    const size_t colon = o.find(':');
    const std::string prefix = o.substr(0, colon);
    if (colon == std::string::npos ||
        (prefix != "dev" && prefix != "dev-tuning" && prefix != "dev-held-out")) {
      out.push_back(o);
      continue;
    }
    const std::string count = o.substr(colon + 1);
    int n = 0;
    try {
      size_t used = 0;
      n = std::stoi(count, &used);
      if (used != count.size()) n = 0;
    } catch (const std::exception&) {
      n = 0;
    }
    if (n < 1 || n > 10000)
      core::ThrowInvalid("", "--objects " + o, count, "give a count of objects in 1..10000");
    const scene::DevelopmentHalf half = prefix == "dev"          ? scene::DevelopmentHalf::kAll
                                        : prefix == "dev-tuning" ? scene::DevelopmentHalf::kTuning
                                                                 : scene::DevelopmentHalf::kHeldOut;
    for (const auto& name : scene::DevelopmentSet(n, half)) out.push_back(name);
  }
  return out;
}

}  // namespace

void AddEvalOptions(CLI::App* cmd, EvalFlags& f) {
  cmd->add_option("--objects", f.objects,
                  "procedural objects, gen:N (generated object N), dev:N, dev-tuning:N, "
                  "dev-held-out:N (the first N of the development set or of its tuning half, "
                  "gen:0-5, 12-17, ..., or its held-out half, gen:6-11, 18-23, ...), or mesh files")
      ->delimiter(',')
      ->capture_default_str();
  cmd->add_option("--hands", f.hands, "shipped hands or URDF files")
      ->delimiter(',')
      ->capture_default_str();
  cmd->add_option("--fingers", f.fingers, "finger counts (default: each hand's own count)")
      ->delimiter(',');
  cmd->add_option("--kn", f.k_n, "normal-alignment weight k_n (as plan --kn)")
      ->capture_default_str();
  cmd->add_flag("--no-closing", f.no_closing,
                "as plan --no-closing: no grasps closed the hand's way");
  cmd->add_option("--min-fingers", f.min_fingers,
                  "as plan --min-fingers: fewer fingers when a case's own count gives no sure "
                  "executable grasp (the fingers column is the count asked for, fingers_used the "
                  "count the grasp uses)")
      ->check(CLI::Range(2, 64))
      ->capture_default_str();
  cmd->add_option("--guard-overshoot", f.guard_overshoot, "as plan --guard-overshoot (m)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 0.1));
  cmd->add_option("--min-overshoot", f.min_overshoot, "as plan --min-overshoot (m)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 0.1));
  cmd->add_option("--threads", f.threads,
                  "cases run at once (0: one per core); the tables are the same for any number")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd->add_flag("--no-oracle", f.no_oracle,
                "skip the oracle (the best equilateral grasp on the true mesh, epsilon*) and the "
                "epsilon / epsilon* columns");
  cmd->add_flag("--no-dense-hull", f.no_dense_hull,
                "as run --no-dense-hull: no dense visual hull carved for each case (about a "
                "quarter of a case's time); the hull (px) column is empty");
  cmd->add_flag("--physics", f.physics,
                "simulate each case's grasp in MuJoCo (docs/physics.md): a physics column and the "
                "summary's physics success rate");
  AddPhysicsOptions(cmd, f.physics_options);
}

std::vector<pipeline::BatchCase> EvalCases(const EvalFlags& ef) {
  for (int n : ef.fingers)
    if (n < 2) core::ThrowInvalid("", "--fingers", std::to_string(n), "must be >= 2");
  std::vector<int> own;  // each hand's finger count (a bad hand: exit 2 before any work)
  for (const auto& h : ef.hands) own.push_back(static_cast<int>(hand::LoadHandByName(h).size()));
  std::vector<pipeline::BatchCase> cases;
  for (const auto& o : ExpandObjects(ef.objects))
    for (size_t h = 0; h < ef.hands.size(); ++h) {
      std::vector<int> counts = ef.fingers;
      if (counts.empty()) counts.push_back(own[h]);
      for (int n : counts)
        if (n <= own[h]) cases.push_back({o, ef.hands[h], n});
    }
  return cases;
}

pipeline::RunOptions EvalRunOptions(const EvalFlags& ef) {
  StageFlags f;
  f.k_n = ef.k_n;
  f.no_closing = ef.no_closing;
  f.no_figures = true;
  pipeline::RunOptions options = f.Finish(pipeline::Stage::kTrajectory);
  options.oracle = !ef.no_oracle;
  options.accuracy.carve_hull = !ef.no_dense_hull;
  options.physics = ef.physics;
  options.physics_options = ef.physics_options;
  options.planning.barrier.guard_overshoot = ef.guard_overshoot;
  options.planning.barrier.min_overshoot = ef.min_overshoot;
  options.planning.min_fingers = ef.min_fingers;
  return options;
}

pipeline::SceneSource EvalScene() { return StageFlags{}.scene.Source(); }

void WriteText(const std::string& path, const std::string& text) {
  std::ofstream f(path);
  if (!f) core::ThrowIo(path, "cannot open for writing");
  f << text;
  if (!f) core::ThrowIo(path, "write failed");
}

void AddPhysicsOptions(CLI::App* cmd, physics::PhysicsOptions& o) {
  cmd->add_option("--object-mass", o.mass_kg, "the object's mass in the simulation, kg")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->add_option("--physics-mu", o.mu, "friction coefficient of every simulated contact")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--squeeze", o.squeeze_n, "squeeze per fingertip (on average), N")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  cmd->add_option_function<std::string>(
         "--squeeze-forces", [&o](const std::string& v) { o.balanced_squeeze = v == "balanced"; },
         "balanced (internal forces that balance in force and torque inside the narrowest of "
         "half, three quarters or all of the friction cones that has them, else equal) or equal "
         "(the same force along every contact normal)")
      ->check(CLI::IsMember({"balanced", "equal"}))
      ->default_str("balanced");
  cmd->add_option_function<std::string>(
         "--hand-model",
         [&o](const std::string& v) {
           o.model =
               v == "full" ? physics::HandModelKind::kFull : physics::HandModelKind::kFingertips;
         },
         "fingertips (spheres on position servos at the contacts) or full (the URDF hand's "
         "collision geometry on joint servos, palm welded at the planned wrist)")
      ->check(CLI::IsMember({"fingertips", "full"}))
      ->default_str("fingertips");
  cmd->add_flag("--shake", o.shake,
                "after the pushes, a lift-and-shake with gravity on (a 10 cm lift in 0.5 s, then "
                "2 cm at 2 Hz along x, y and z); the grasp must hold through it too");
}

}  // namespace visgrasp::cli
