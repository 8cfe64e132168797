// The command-line tool's flags, bound to the library's options (pipeline::RunOptions and the
// scene source), and the few presets that combine several fields (--paper, --points, ...).
#pragma once

#include <CLI/CLI.hpp>
#include <string>

#include "visgrasp/pipeline/run.hpp"
#include "visgrasp/pipeline/scene_input.hpp"

namespace visgrasp::cli {

inline constexpr int kExitBadInput = 2;

/// Where the views come from: --views DIR or --object NAME|MESH with the camera rig.
struct SceneFlags {
  pipeline::SceneSource source;
  std::string background = "plain";
  /// The source with the shading flags applied (background, seed).
  pipeline::SceneSource Source() const;
};

void AddObjectOptions(CLI::App* cmd, SceneFlags& s, bool required);

/// The options of the stage commands (preshape, reconstruct, plan, run) and of eval and demo.
struct StageFlags {
  SceneFlags scene;
  pipeline::RunOptions options;
  int points = 1500;
  bool literal = false;
  int snapshots_every = 0;
  double k_cm = 1.0;
  double k_a = grasp::PlannerOptions{}.k_a;
  double k_n = grasp::PlannerOptions{}.k_n;
  bool serial = false;
  bool newest = false;
  bool no_fallback = false;
  bool no_closing = false;
  bool discrete = false;
  bool paper = false;
  bool no_figures = false;
  std::string out;

  /// The run's options for a command whose last stage is `stage`; throws core::Error on a bad
  /// value (e.g. --points).
  pipeline::RunOptions Finish(pipeline::Stage stage) const;
};

void AddSilhouetteOptions(CLI::App* cmd, vision::SilhouetteOptions& o);
void AddReconOptions(CLI::App* cmd, StageFlags& f);
void AddPlanOptions(CLI::App* cmd, StageFlags& f);
void AddTrajOptions(CLI::App* cmd, traj::TrajectoryOptions& o);
/// Writes `text` to `path`; throws core::Error (I/O) naming the file.
void WriteText(const std::string& path, const std::string& text);

/// The simulator's options (--object-mass, --physics-mu, --hand-model), for run, eval, simulate.
void AddPhysicsOptions(CLI::App* cmd, physics::PhysicsOptions& o);

/// The options of a stage command whose last stage is `stage` (the views or the object, the
/// silhouettes, and the stages' own), without --out.
void AddStageOptions(CLI::App* cmd, StageFlags& f, pipeline::Stage stage);

/// `visgrasp eval`'s options (docs/cli.md), shared with the Python batch runner.
struct EvalFlags {
  std::vector<std::string> objects{"sphere", "ellipsoid", "box", "cylinder", "bottle", "teddy"};
  std::vector<std::string> hands{"radial3", "radial4"};
  std::vector<int> fingers;  ///< empty: each hand's own finger count
  double k_n = grasp::PlannerOptions{}.k_n;
  int min_fingers = pipeline::PlanningOptions{}.min_fingers;
  double guard_overshoot = grasp::HandBarrierOptions{}.guard_overshoot;
  double min_overshoot = grasp::HandBarrierOptions{}.min_overshoot;
  int threads = 0;
  bool no_oracle = false;
  bool no_dense_hull = false;
  bool no_closing = false;
  bool physics = false;
  physics::PhysicsOptions physics_options;
  std::string out;
};

/// eval's options (without --out).
void AddEvalOptions(CLI::App* cmd, EvalFlags& f);
/// The cases: objects (dev:N and its halves expanded) x hands x finger counts (each hand's own
/// when none are given; counts above a hand's fingers skipped). Loads every hand (bad input
/// throws before any work).
std::vector<pipeline::BatchCase> EvalCases(const EvalFlags& f);
/// The run options of every case (no figures; the oracle, physics and closing options).
pipeline::RunOptions EvalRunOptions(const EvalFlags& f);
/// The camera rig and shading of every case.
pipeline::SceneSource EvalScene();

/// The options only `run` has: --no-figures, --oracle, --physics and the physics options.
void AddRunOnlyOptions(CLI::App* run, StageFlags& f);

}  // namespace visgrasp::cli
