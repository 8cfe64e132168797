// pipeline::Run, the one call behind every front end: the default scene's claims (README), the
// stages and statuses, cancellation, the options a result carries, the run folder, batches.
#include "visgrasp/pipeline/run.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>

#include "test_support.hpp"
#include "visgrasp/scene/objects.hpp"

namespace visgrasp::pipeline {
namespace {

namespace fs = std::filesystem;

const Scene& DefaultScene() {
  static const Scene scene = [] {
    SceneSource s;
    s.object = "teddy";
    return LoadScene(s);
  }();
  return scene;
}

const Scene& SphereScene() {
  static const Scene scene = [] {
    SceneSource s;
    s.object = "sphere";
    s.rig.views = 8;
    return LoadScene(s);
  }();
  return scene;
}

RunOptions DefaultSceneOptions() {
  RunOptions o;
  o.hand = "radial3";
  return o;
}

nlohmann::json Json(const RunResult& r) { return nlohmann::json::parse(ResultJson(r)); }

// README: "The demo's grasp is force closure on the true bear (mu = 0.5)", executable end to
// end, the fingertips on their contacts.
TEST(Run, TheDefaultScenesGraspHoldsTheTrueBear) {
  const RunResult r = pipeline::Run(DefaultScene(), DefaultSceneOptions());
  ASSERT_EQ(r.status, RunStatus::kOk) << r.message;
  EXPECT_EQ(r.ExitCode(), 0);
  EXPECT_EQ(r.stage, Stage::kTrajectory);
  ASSERT_TRUE(r.true_grasp);
  EXPECT_TRUE(r.true_grasp->all_hit);
  EXPECT_TRUE(r.true_grasp->quality.force_closure);
  EXPECT_GT(r.true_grasp->quality.epsilon, 0.01);
  EXPECT_EQ(r.true_grasp->options.mu, 0.5);
  ASSERT_TRUE(r.planning);
  EXPECT_EQ(r.planning->final_plan.positions.size(), 3u);
  // Equilateral within 3 degrees and the plane through the centre of mass within 3 mm (the
  // paper's k_cm = 1 grasp; about a tenth of the 13 cm minor semi-axis would be gross).
  EXPECT_LE(r.planning->final_plan.metrics.equilateral_error_deg, 3.0);
  EXPECT_LE(r.planning->final_plan.metrics.com_plane_distance_m, 0.003);
  ASSERT_TRUE(r.planning->hand);
  EXPECT_TRUE(r.planning->hand->ok());
  ASSERT_TRUE(r.trajectory);
  EXPECT_EQ(r.trajectory->joint_names.size(), 12u);  // 3 fingers x 4 joints
  for (const auto& f : r.trajectory->tracking) {
    EXPECT_LE(f.rms_error_m, 1e-3);
    EXPECT_LE(f.final_error_m, 0.5e-3);
    EXPECT_LE(f.final_to_contact_m, 0.5e-3);  // issue 7: the contact within 0.5 mm
    EXPECT_LE(f.approach_angle_deg, 2.0);     // and along the normal within 2 degrees
  }
  ASSERT_TRUE(r.reconstruction_accuracy);
  EXPECT_GE(r.reconstruction_accuracy->consistent_fraction, 0.99);
  EXPECT_LE(r.reconstruction_accuracy->to_truth_mean_mm, 2.0);  // a few pixels at 0.5 m
  EXPECT_TRUE(r.figures.empty());                               // not asked for
  EXPECT_TRUE(r.overlays.empty());                              // nor these
}

// Real images, unknown object (the Middlebury dino with its silhouette recipe, docs/preshape.md):
// a grasp and its trajectories, the planner's own check standing in for the unknown truth.
TEST(Run, OnTheMiddleburyDinoGivesAnExecutableGrasp) {
  VISGRASP_REQUIRE_SHARED("views/dinoSparseRing/dinoSR_par.txt");
  const Scene dino = testing::DinoScene();
  RunOptions o;
  testing::UseMiddleburyRecipe(o.silhouettes);
  const RunResult r = pipeline::Run(dino, o);
  ASSERT_EQ(r.status, RunStatus::kOk) << r.message;
  EXPECT_FALSE(r.truth_known);
  EXPECT_FALSE(r.true_grasp);
  EXPECT_FALSE(r.object);
  const auto& plan = r.planning->final_plan;
  EXPECT_EQ(plan.positions.size(), 3u);
  EXPECT_LE(plan.metrics.equilateral_error_deg, 3.0);
  EXPECT_LE(plan.metrics.com_plane_distance_m, 0.003);
  ASSERT_TRUE(r.planning->hand);
  EXPECT_TRUE(r.planning->hand->reachable);
  const PlanningAttempt& kept =
      r.planning->attempts[static_cast<size_t>(r.planning->chosen_attempt)];
  EXPECT_TRUE(kept.good());
  EXPECT_FALSE(std::isfinite(r.planning->hand->min_table_clearance_m));  // no support plane
  ASSERT_TRUE(r.trajectory);
  EXPECT_EQ(r.trajectory->status, traj::TrajectoryStatus::kOk);
}

TEST(Run, StopsAfterTheLastStageAskedFor) {
  RunOptions o;
  o.last_stage = Stage::kPreshape;
  const RunResult pre = pipeline::Run(SphereScene(), o);
  EXPECT_EQ(pre.stage, Stage::kPreshape);
  EXPECT_TRUE(pre.preshape);
  EXPECT_FALSE(pre.reconstruction);
  EXPECT_EQ(Json(pre)["stage"], "preshape");
  EXPECT_FALSE(Json(pre)["timing_ms"].contains("reconstruction"));
  o.last_stage = Stage::kReconstruction;
  const RunResult rec = pipeline::Run(SphereScene(), o);
  EXPECT_EQ(rec.stage, Stage::kReconstruction);
  ASSERT_TRUE(rec.reconstruction);
  EXPECT_FALSE(rec.planning);
  EXPECT_EQ(rec.status, RunStatus::kOk);
  const nlohmann::json j = Json(rec);
  EXPECT_EQ(j["stage"], "reconstruct");
  EXPECT_TRUE(j["timing_ms"].contains("reconstruction"));
  EXPECT_FALSE(j["timing_ms"].contains("planning"));
  EXPECT_EQ(j["reconstruction"]["mesh"], "reconstruction.ply");
  // The sphere (5 cm radius) reconstructed within a millimetre on average.
  EXPECT_LE(rec.reconstruction_accuracy->to_truth_mean_mm, 1.0);
}

TEST(Run, AStepCapIsAWarningAndTheRunGoesOn) {
  RunOptions o;
  o.last_stage = Stage::kReconstruction;
  o.reconstruction.max_steps = 5;
  const RunResult r = pipeline::Run(SphereScene(), o);
  EXPECT_EQ(r.status, RunStatus::kReconstructionNotConverged);
  EXPECT_EQ(r.ExitCode(), 0);
  EXPECT_NE(r.message.find("step cap of 5"), std::string::npos) << r.message;
  EXPECT_EQ(Json(r)["status"], r.message);
}

TEST(Run, TheProgressCallbackCancels) {
  std::vector<std::string> stages;
  RunOptions o;
  o.hand = "radial3";
  o.progress = [&](std::string_view stage, double) {
    if (stages.empty() || stages.back() != stage) stages.emplace_back(stage);
    return stage != "trajectory";
  };
  const RunResult r = pipeline::Run(SphereScene(), o);
  EXPECT_EQ(r.status, RunStatus::kCancelled);
  EXPECT_EQ(r.ExitCode(), 1);
  EXPECT_EQ(r.stage, Stage::kPlan);
  EXPECT_FALSE(r.trajectory);
  const std::vector<std::string> expected = {"silhouettes", "preshape", "reconstruction",
                                             "trajectory"};
  EXPECT_EQ(stages, expected);
  // Cancelling inside the reconstruction stops the surface; the planner still finishes on its
  // last snapshot and no trajectory is made.
  o.progress = [](std::string_view stage, double fraction) {
    return stage != "reconstruction" || fraction == 0.0;
  };
  const RunResult c = pipeline::Run(SphereScene(), o);
  EXPECT_EQ(c.status, RunStatus::kCancelled);
  ASSERT_TRUE(c.reconstruction);
  EXPECT_EQ(c.reconstruction->status, recon::ReconstructionStatus::kCancelled);
  EXPECT_FALSE(c.trajectory);
  EXPECT_FALSE(c.options.progress);  // a result does not keep the callback
}

TEST(Run, TheResultCarriesTheOptionsItWasComputedWith) {
  RunOptions o;
  o.hand = "radial3";
  o.last_stage = Stage::kPlan;
  o.planning.quality.mu = 0.3;
  o.planning.quality.cone_edges = 6;
  o.planning.barrier.delta_f = 0.025;
  const RunResult r = pipeline::Run(SphereScene(), o);
  ASSERT_TRUE(r.true_grasp);
  EXPECT_EQ(r.true_grasp->options.mu, 0.3);
  EXPECT_EQ(r.true_grasp->options.cone_edges, 6);
  EXPECT_EQ(r.planning->delta_f, 0.025);
  EXPECT_EQ(r.options.planning.quality.mu, 0.3);
  const nlohmann::json j = Json(r);
  EXPECT_EQ(j["evaluation"]["true_object"]["mu"], 0.3);
  EXPECT_EQ(j["evaluation"]["true_object"]["cone_edges"], 6);
}

// The oracle rates the planned grasp: on a sphere every equilateral grasp through the centre is
// about the best (the planner's closes along the reconstructed normals, the oracle's along the
// radii: the same directions on a sphere, to the reconstruction's accuracy).
TEST(Run, TheOracleRatesThePlannedGrasp) {
  RunOptions o;
  o.hand = "radial3";
  o.last_stage = Stage::kPlan;
  o.oracle = true;
  const RunResult r = pipeline::Run(SphereScene(), o);
  ASSERT_TRUE(r.oracle);
  ASSERT_TRUE(r.oracle->found);
  ASSERT_TRUE(r.true_grasp);
  const double star = r.oracle->grasp.quality.epsilon;
  EXPECT_GT(star, 0.2);  // three contacts 120 degrees apart on a sphere: about 0.26
  EXPECT_GE(r.true_grasp->quality.epsilon, 0.8 * star);
  EXPECT_LE(r.true_grasp->quality.epsilon, 1.02 * star);
  const nlohmann::json j = Json(r)["evaluation"]["oracle"];
  EXPECT_EQ(j["epsilon"], star);
  EXPECT_NEAR(j["epsilon_ratio"].get<double>(), r.true_grasp->quality.epsilon / star, 1e-12);
  EXPECT_EQ(j["contacts"].size(), 3u);
}

TEST(Run, BadOptionsAndHandsAreNamedBeforeAnyWork) {
  RunOptions speed;
  speed.trajectory.max_speed = -1;
  VISGRASP_EXPECT_THROW_MESSAGE(pipeline::Run(SphereScene(), speed),
                                "max_speed = -1: must be > 0 m/s");
  RunOptions iterations;
  iterations.planning.iterations_per_snapshot = 0;
  VISGRASP_EXPECT_THROW_MESSAGE(iterations.Validate(), "iterations_per_snapshot = 0: must be >= 1");
  RunOptions snapshots;
  snapshots.reconstruction.snapshot_every = 0;
  VISGRASP_EXPECT_THROW_MESSAGE(pipeline::Run(SphereScene(), snapshots),
                                "reconstruction.snapshot_every = 0");
  RunOptions octopus;
  octopus.hand = "octopus";
  VISGRASP_EXPECT_THROW_MESSAGE(pipeline::Run(SphereScene(), octopus), "octopus");
  RunOptions five;
  five.preshape.fingers = 5;
  VISGRASP_EXPECT_THROW_MESSAGE(pipeline::Run(SphereScene(), five),
                                "fingers = 5: the hand has 4 fingers");
  const RunOptions defaults;
  VISGRASP_EXPECT_THROW_MESSAGE(pipeline::Run(SphereScene(), nullptr, defaults),
                                "hand = none: planning a grasp needs a hand");
}

TEST(Run, TheRunFolderHoldsEveryFileResultJsonNames) {
  const std::string dir = testing::TempDir("run_folder");
  RunOptions o = DefaultSceneOptions();
  o.outputs.figures = true;
  o.outputs.snapshots = true;
  const RunResult r = pipeline::Run(SphereScene(), o);
  ASSERT_EQ(r.status, RunStatus::kOk) << r.message;
  WriteRunDirectory(dir, r);
  std::ifstream in(dir + "/result.json");
  std::stringstream text;
  text << in.rdbuf();
  const nlohmann::json j = nlohmann::json::parse(text.str());
  EXPECT_EQ(j["format"], "visgrasp.result/1");
  EXPECT_EQ(j["status"], "ok");
  EXPECT_EQ(j["stage"], "run");
  for (const char* role :
       {"polyhedron", "ellipsoid", "silhouettes", "object", "reconstruction", "snapshots",
        "trajectory", "trajectory_csv", "trajectory_ros2", "grasp_moveit", "figure_evolution",
        "figure_grasp", "figure_silhouettes"}) {
    ASSERT_TRUE(j["files"].contains(role)) << role;
    EXPECT_TRUE(fs::exists(fs::path(dir) / j["files"][role].get<std::string>())) << role;
  }
  EXPECT_EQ(j["files"].size(), 13u);
  EXPECT_EQ(ResultJson(r), text.str());
  VISGRASP_EXPECT_THROW_MESSAGE(WriteRunDirectory("/proc/visgrasp/run", r), "/proc/visgrasp/run");
}

TEST(RunThreads, ABatchGivesTheSameRowsOnAnyNumberOfThreads) {
  const std::vector<BatchCase> cases = {
      {"sphere", "radial3", 3}, {"box", "radial3", 3}, {"sphere", "radial4", 4}};
  RunOptions o;
  BatchOptions one;
  one.threads = 1;
  std::vector<size_t> seen;
  one.on_result = [&](size_t k, const BatchCase&, RunResult& r) {
    seen.push_back(k);
    EXPECT_TRUE(r.planning);
    // The evaluation's parts (result.json's timing_ms) are within it.
    EXPECT_GT(r.timing.evaluation_reconstruction_ms, 0);
    EXPECT_LE(r.timing.evaluation_reconstruction_ms + r.timing.evaluation_oracle_ms,
              r.timing.evaluation_ms + 1e-9);
  };
  const std::vector<BatchRow> a = RunBatch(cases, o, one);
  BatchOptions two;
  two.threads = 2;
  const std::vector<BatchRow> b = RunBatch(cases, o, two);
  EXPECT_EQ(seen.size(), cases.size());
  ASSERT_EQ(a.size(), cases.size());
  ASSERT_EQ(b.size(), cases.size());
  for (size_t k = 0; k < cases.size(); ++k) {
    EXPECT_EQ(a[k].c.object, cases[k].object);
    EXPECT_EQ(a[k].status, b[k].status) << k;
    EXPECT_EQ(a[k].epsilon, b[k].epsilon) << k;
    EXPECT_EQ(a[k].equilateral_error_deg, b[k].equilateral_error_deg) << k;
    EXPECT_EQ(a[k].reconstruction_steps, b[k].reconstruction_steps) << k;
  }
  EXPECT_TRUE(a[0].force_closure);  // three contacts 120 degrees apart on a sphere
  const std::string md = BatchMarkdown(a);
  EXPECT_NE(md.find("| sphere | radial3 | 3 | ok |"), std::string::npos) << md;
  EXPECT_NE(md.find("(mu 0.5, 8-edge cones, L1)"), std::string::npos) << md;
  EXPECT_EQ(BatchCsv(a).rfind("object,hand,fingers,status", 0), 0u);
  VISGRASP_EXPECT_THROW_MESSAGE(RunBatch({{"nothing", "radial3", 3}}, o),
                                "nothing: no such procedural object or mesh file");
  VISGRASP_EXPECT_THROW_MESSAGE(RunBatch({{"sphere", "radial3", 1}}, o), "fingers = 1");
}

// Every field of a result.json but the clocks (keys ending in _ms).
nlohmann::json WithoutTimes(nlohmann::json j) {
  if (j.is_object()) {
    nlohmann::json out = nlohmann::json::object();
    for (auto it = j.begin(); it != j.end(); ++it) {
      const std::string& key = it.key();
      if (key.size() >= 3 && key.compare(key.size() - 3, 3, "_ms") == 0) continue;
      out[key] = WithoutTimes(it.value());
    }
    return out;
  }
  if (j.is_array())
    for (auto& x : j) x = WithoutTimes(x);
  return j;
}

// Issue 20's repeatability: the same scene gives the same result, to the bit, with 1, 2 or 4
// silhouette and search threads, serial or with the planner's thread, and with the object meshed
// again after the heap has moved on (CGAL's mesher: handles ordered by insertion, not address).
// `make sanitize` runs it under AddressSanitizer, whose allocator places every block elsewhere.
TEST(RunThreads, TheSameSceneGivesTheSameResultOnAnyThreadsAndHeap) {
  RunOptions o = DefaultSceneOptions();
  o.accuracy.carve_hull = false;  // the dense hull's figures: serial, and half of a run's time
  auto run = [&](const Scene& scene, int threads, bool parallel) {
    RunOptions k = o;
    k.silhouettes.threads = threads;
    k.planning.search.threads = threads;
    k.planning.parallel = parallel;
    const RunResult r = pipeline::Run(scene, k);
    EXPECT_EQ(r.status, RunStatus::kOk) << r.message;
    return WithoutTimes(Json(r));
  };
  // The differences as a JSON patch (empty when the same).
  auto diff = [](const nlohmann::json& a, const nlohmann::json& b) {
    return nlohmann::json::diff(a, b).dump().substr(0, 3000);
  };
  const nlohmann::json one = run(DefaultScene(), 1, true);
  ASSERT_TRUE(one.contains("grasp"));
  EXPECT_EQ(diff(one, run(DefaultScene(), 2, true)), "[]") << "2 threads";
  EXPECT_EQ(diff(one, run(DefaultScene(), 4, true)), "[]") << "4 threads";
  // Serial, the reconstruction keeps its snapshots (the files list names them): all else alike.
  nlohmann::json serial = run(DefaultScene(), 1, false), parallel = one;
  serial.erase("files");
  parallel.erase("files");
  EXPECT_EQ(diff(parallel, serial), "[]") << "serial";
  std::vector<std::unique_ptr<double[]>> clutter;  // the heap moved on before the next mesh
  for (int k = 1; k < 300; ++k) clutter.emplace_back(new double[static_cast<size_t>(k) * 53]);
  // The object meshed anew (not the process's cached mesh): the same mesh, hence the same views
  // and the same run.
  const scene::Object again = scene::BuildProceduralObject("teddy");
  ASSERT_TRUE(DefaultScene().truth);
  EXPECT_EQ(again.mesh.vertices, DefaultScene().truth->mesh.vertices);
  EXPECT_EQ(again.mesh.triangles, DefaultScene().truth->mesh.triangles);
}

}  // namespace
}  // namespace visgrasp::pipeline
