// One call from views to joint trajectories: every front end (the command-line tool, the
// benchmarks, the tests, other programs that link the library) runs the pipeline through
// `Run` and writes a run folder through `WriteRunDirectory`; none assembles the stages itself.
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "visgrasp/core/image.hpp"
#include "visgrasp/core/progress.hpp"
#include "visgrasp/eval/grasp_quality.hpp"
#include "visgrasp/eval/oracle.hpp"
#include "visgrasp/eval/reconstruction.hpp"
#include "visgrasp/hand/hand_model.hpp"
#include "visgrasp/physics/physics.hpp"
#include "visgrasp/pipeline/plan.hpp"
#include "visgrasp/pipeline/scene_input.hpp"
#include "visgrasp/recon/preshape.hpp"
#include "visgrasp/recon/surface.hpp"
#include "visgrasp/traj/trajectory.hpp"
#include "visgrasp/vision/silhouette.hpp"

namespace visgrasp::pipeline {

/// The stages in their order; a run stops after `RunOptions::last_stage`.
enum class Stage { kPreshape, kReconstruction, kPlan, kTrajectory };
/// The name result.json gives the last stage run: "preshape", "reconstruct", "plan", "run".
const char* ToString(Stage stage);

/// How a run ended. Bad input is not a status: it throws core::Error (exit code 2).
enum class RunStatus {
  kOk,
  kReconstructionNotConverged,  ///< the surface hit its step cap; later stages still ran
  kPlannerNotConverged,         ///< the planner hit its step cap; the grasp is still reported
  kNoGrasp,                     ///< the hand cannot reach or execute the planned grasp
  kNoTrajectory,                ///< the finger paths cannot be tracked
  kCancelled,                   ///< the progress callback returned false
  /// The consistency gate after the preshape: some view's silhouette is not backed by the
  /// others (a wrong silhouette or a wrong camera); the run stops before the reconstruction.
  kSilhouettesDisagree,
  /// The elastic surface diverged (recon::ReconstructionStatus::kDiverged: `--literal` does, the
  /// paper's equations as written); no grasp is planned on it.
  kReconstructionDiverged,
};
const char* ToString(RunStatus status);
/// The command-line exit code of a status: 0 for a result that holds a grasp (ok, or a stage
/// that hit its step cap: a warning), 1 for no grasp, no trajectory or a cancelled run.
int ExitCode(RunStatus status);

/// What `Run` keeps beside the numbers, for `WriteRunDirectory` (drawing costs time).
struct OutputOptions {
  /// Each silhouette drawn over its image (silhouettes/; with `figures` too, for
  /// fig_silhouettes.png). Off by default, like the figures: 13 overlays are 12 MB of images a
  /// run in a loop would draw and fault in anew each time. The command line and the Python module
  /// turn it on (their run folders hold silhouettes/).
  bool silhouette_overlays = false;
  bool figures = false;  ///< fig_evolution.png, fig_grasp.png, fig_silhouettes.png
  /// Keep every snapshot the reconstruction published (snapshots/, and the evolution figure).
  bool snapshots = false;
};

/// Every stage's options. Switches and callbacks live here, so that a call site reads by name.
struct RunOptions {
  vision::SilhouetteOptions silhouettes;
  recon::PreshapeOptions preshape;  ///< preshape.fingers is the number of contacts n_f
  /// The elastic surface. In the plan stage `snapshot_every` is also the planner's snapshot
  /// interval (it must then be > 0).
  recon::ReconstructionOptions reconstruction;
  PlanningOptions planning;  ///< planner, hand barrier (with delta_f), the planner's check
  traj::TrajectoryOptions trajectory;
  Stage last_stage = Stage::kTrajectory;
  /// The hand for `Run(scene, options)`: a shipped hand's name or a URDF file.
  std::string hand = "radial4";
  hand::HandOptions hand_options;
  /// Compare the reconstruction with the silhouettes (and the truth when the scene has it) and
  /// close the grasp onto the true object.
  bool evaluate = true;
  /// The reconstruction's accuracy figures. Its dense visual hull (carve_hull) is the costly
  /// part: about 0.4 s of the default scene's 0.47 s; carve_hull = false leaves it out.
  eval::AccuracyOptions accuracy;
  /// With the truth: also search it for the best grasp of the planner's family (the oracle,
  /// epsilon*; eval/oracle.hpp), its fingers and friction model taken from this run. About
  /// 0.1-0.5 s per case.
  bool oracle = false;
  eval::OracleOptions oracle_options;
  /// Simulate the grasp (physics/physics.hpp, docs/physics.md): on the true object when the
  /// scene has it, at the contacts where the fingers close onto it, else on the reconstruction
  /// at the planned contacts. Needs a plan.
  bool physics = false;
  physics::PhysicsOptions physics_options;
  OutputOptions outputs;
  /// The consistency gate (docs/preshape.md): after the preshape every view's silhouette must
  /// be backed by the other views' carved hull (vision::SilhouetteSupport, `gate_voxels` per
  /// side over the bounding polyhedron's box) for at least this share of its pixels; else the
  /// run stops with kSilhouettesDisagree. 0 turns the gate off.
  double min_view_support = 0.9;
  int gate_voxels = 28;
  /// The gate after a reconstruction that converged: at least this share of its points must be
  /// consistent with the silhouettes (eval::ReconstructionAccuracy::consistent_fraction: inside
  /// every one and on the border of one, within `accuracy`'s tolerances); else the run stops
  /// with kSilhouettesDisagree before the plan is used. 0 turns it off.
  double min_consistent_fraction = 0.9;
  /// Called with a stage name and a fraction in [0, 1]; returning false cancels the run, which
  /// then ends with RunStatus::kCancelled and the stages done so far.
  core::ProgressCallback progress;

  /// Throws core::Error naming the first invalid field of any stage's options.
  void Validate() const;
};

/// The per-stage wall times of a run, milliseconds.
struct RunTimings {
  double silhouettes_ms = 0;
  double preshape_ms = 0;
  double reconstruction_ms = 0;  ///< the reconstruction's own time (without waiting)
  double planning_ms = 0;        ///< the planner's time, summed over snapshots and fallbacks
  double reconstruction_and_planning_wall_ms = 0;
  double trajectory_ms = 0;
  double evaluation_ms = 0;  ///< reconstruction accuracy and the grasp on the true object
  /// Of evaluation_ms: the reconstruction against the silhouettes, the dense visual hull and the
  /// true surface (in the reconstruction's thread, beside the planning), and the oracle.
  double evaluation_reconstruction_ms = 0;
  double evaluation_oracle_ms = 0;
  double figures_ms = 0;
  double physics_ms = 0;  ///< the simulations and the object's decomposition
  double total_ms = 0;
};

/// Everything a run computed, typed; result.json is written from it.
struct RunResult {
  RunStatus status = RunStatus::kOk;
  std::string message = "ok";      ///< "ok", or why not (one line)
  Stage stage = Stage::kPreshape;  ///< the last stage that ran
  /// The options the run was computed with (the progress callback dropped), so that a front
  /// end reports the mu, cone edges or delta_f that were used, not the defaults.
  RunOptions options;
  std::string source;  ///< the views' folder or the object
  bool truth_known = false;
  std::vector<std::string> view_names;
  std::vector<camera::Camera> cameras;           ///< per view, as calibrated
  std::optional<Eigen::Vector4d> support_plane;  ///< the views' table (camera::ViewSet), if known
  std::vector<vision::Silhouette> silhouettes;
  /// Per view, the share of its silhouette that the other views back (the gate's measure;
  /// empty when the gate is off).
  std::vector<double> view_support;
  /// The share of the reconstruction's points consistent with the silhouettes (the second
  /// gate's measure; nullopt when it did not run).
  std::optional<double> consistent_fraction;
  std::optional<recon::PreshapeResult> preshape;
  std::optional<recon::ReconstructionResult> reconstruction;
  std::optional<eval::ReconstructionAccuracy> reconstruction_accuracy;
  std::optional<PlanningResult> planning;  ///< its reconstruction is moved to `reconstruction`
  std::string hand_name;                   ///< the hand that planned, when a plan ran
  std::optional<traj::Trajectory> trajectory;
  /// The grasp as moveit_msgs/Grasp (docs/formats.md), with a trajectory.
  std::optional<traj::MoveItGrasp> moveit_grasp;
  std::optional<eval::TrueGrasp> true_grasp;      ///< the grasp closed onto the true object
  std::optional<eval::OracleGrasp> oracle;        ///< with options.oracle and the truth
  std::optional<physics::PhysicsResult> physics;  ///< with options.physics and a plan
  std::string physics_object;  ///< what was simulated: "true object" or "reconstruction"
  std::optional<mesh::TriangleMesh> object;    ///< the true object, world frame, when known
  std::vector<core::Image> overlays;           ///< per view, with outputs.silhouette_overlays
  std::map<std::string, core::Image> figures;  ///< file name -> figure, with outputs.figures
  RunTimings timing;

  /// The status line of result.json: "ok" or the message.
  std::string StatusLine() const { return status == RunStatus::kOk ? "ok" : message; }
  int ExitCode() const { return pipeline::ExitCode(status); }
};

/// \brief Runs the pipeline on `scene` up to `options.last_stage`, loading `options.hand`.
/// Throws core::Error on bad input (views, options, hand) before any stage runs where it can.
RunResult Run(const Scene& scene, const RunOptions& options);

/// \brief As above with a hand already loaded (`hand` may be null only when the last stage is
/// the reconstruction or before). The model is read only; it must outlive the call.
RunResult Run(const Scene& scene, const hand::HandModel* hand, const RunOptions& options);

/// Writes the run folder: the files of the stages that ran (polyhedron.ply, ellipsoid.ply,
/// silhouettes/, object.ply, reconstruction.ply, snapshots/, trajectory.json and .csv, the
/// figures) and, last, result.json naming them. Throws core::Error on I/O failure.
void WriteRunDirectory(const std::string& dir, const RunResult& result);

/// result.json's content (format "visgrasp.result/1", docs/results.md) with the files that
/// `WriteRunDirectory` writes, as JSON text.
std::string ResultJson(const RunResult& result);

/// \brief The grasp at `contacts` (outward `normals`) on `object` in the physics simulator; a
/// contact whose finger met nothing (`hit[i]` false; `hit` may be empty: all met) makes the
/// grasp not held without a simulation (the reason names the finger). `tip_radii`: each
/// contact's fingertip sphere (the hand's hand::Finger::tip_radius; 0 or empty:
/// options.tip_radius_m).
physics::PhysicsResult SimulateContacts(const mesh::TriangleMesh& object,
                                        const std::vector<Eigen::Vector3d>& contacts,
                                        const std::vector<Eigen::Vector3d>& normals,
                                        const std::vector<bool>& hit,
                                        const physics::PhysicsOptions& options,
                                        const std::vector<double>& tip_radii = {});

/// \brief The planned hand grasp (its kinematic check: wrist pose, fingers, closing paths) with
/// the full hand model on `object`, squeezing along the planned outward `normals`. A finger
/// that cannot reach its contact makes the grasp not held without a simulation.
physics::PhysicsResult SimulateHand(const mesh::TriangleMesh& object, const hand::HandModel& hand,
                                    const grasp::HandCheck& check,
                                    const std::vector<Eigen::Vector3d>& normals,
                                    const physics::PhysicsOptions& options);

/// \brief A finished run's grasp in the physics simulator, as `run --physics` simulates it: on
/// the true object (r.object) where the fingers were closed onto it, else the planned contacts
/// on the reconstruction; `o.model` full needs the plan's hand check and `hand` (the run's).
/// `simulated` (may be null) receives "true object" or "reconstruction". Throws core::Error
/// when the run has no planned grasp.
physics::PhysicsResult SimulateRun(const RunResult& r, const hand::HandModel& hand,
                                   const physics::PhysicsOptions& o,
                                   std::string* simulated = nullptr);

/// result.json's "physics" block (and physics.json's content, with `object`).
std::string PhysicsJson(const physics::PhysicsResult& r, const std::string& object);

/// Writes a scene's views (views.yaml, images/, masks/) and, when known, object.ply.
void WriteScene(const std::string& dir, const Scene& scene);

// --- Batches --------------------------------------------------------------------------------

/// One case of a batch: an object (procedural name or mesh file) with a hand and a number of
/// fingers.
struct BatchCase {
  std::string object;
  std::string hand;
  int fingers = 3;
  /// The case's folder name: object file name (with extension, so that the procedural teddy
  /// and teddy.obj stay apart), hand file stem and finger count.
  std::string Name() const;
};

/// The figures of one case that the batch tables show.
struct BatchRow {
  BatchCase c;
  bool error = false;  ///< bad input in this case (the message says which)
  std::string status;  ///< result.json's status line, or "error: ..."
  int reconstruction_steps = 0;
  /// Contacts of the kept grasp: c.fingers, or fewer when the planner fell back to fewer
  /// fingers (PlanningOptions::min_fingers); 0 without a plan.
  int fingers_used = 0;
  RunTimings timing;
  double equilateral_error_deg = 0;
  double com_plane_distance_m = 0;
  double polygon_area_m2 = 0;
  bool force_closure = false;  ///< on the true object
  int closes_on_nothing = 0;   ///< fingers whose guarded close met nothing on the true object
  double epsilon = 0;
  bool oracle = false;       ///< the oracle ran (and epsilon_star is its epsilon)
  double epsilon_star = 0;   ///< the best epsilon of the family on the true object
  double epsilon_ratio = 0;  ///< epsilon / epsilon_star (0 when epsilon_star is 0)
  bool hull = false;         ///< the dense visual hull was carved (hull_mean_px holds)
  double hull_mean_px = 0;
  double true_surface_mean_mm = 0;
  double mu = 0;
  int cone_edges = 0;
  bool physics = false;       ///< the simulation ran (options.physics and a plan)
  bool physics_held = false;  ///< its verdict
  std::string physics_verdict;
  std::string physics_model;  ///< fingertips, full
};

struct BatchOptions {
  /// Cases run at once (each with the planner's own thread); 0: the number of cores. The rows
  /// are the same for any number.
  int threads = 0;
  SceneSource scene;  ///< camera rig and shading for every object (its `object` is ignored)
  /// Called with each case's result as it finishes (under a lock: one call at a time, in any
  /// order); the result may be moved from. Used to write each case's folder.
  std::function<void(size_t index, const BatchCase& c, RunResult& result)> on_result;
  /// Called under the same lock as each case starts: index, case.
  std::function<void(size_t index, const BatchCase& c)> on_start;
};

/// \brief Runs every case (`options.preshape.fingers` and `options.hand` are taken from each
/// case) and returns one row per case, in case order. Every object and hand is loaded, in
/// order, before any case runs, so that bad input fails before any work; a case whose stages
/// throw core::Error is a row with its message, and the batch goes on.
std::vector<BatchRow> RunBatch(const std::vector<BatchCase>& cases, const RunOptions& options,
                               const BatchOptions& batch = {});

/// The batch tables: CSV (`eval.csv`'s columns) and markdown with a closing summary line.
std::string BatchCsv(const std::vector<BatchRow>& rows);
std::string BatchMarkdown(const std::vector<BatchRow>& rows);

}  // namespace visgrasp::pipeline
