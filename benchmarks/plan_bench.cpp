// Planner benchmarks: planning on one snapshot (the default scene's final surface, from the
// preshape's initial grasp), and reconstruction plus planning of the default scene in two
// threads (target 40 ms wall).
#include <benchmark/benchmark.h>

#include <cmath>
#include <string>

#include "bench_support.hpp"
#include "visgrasp/eval/grasp_quality.hpp"
#include "visgrasp/eval/oracle.hpp"
#include "visgrasp/eval/reconstruction.hpp"

using namespace visgrasp;

namespace {
// The default scene's views, silhouettes, preshape and final surface, as the pipeline made them.
struct Prepared {
  const camera::ViewSet& views;
  const std::vector<vision::Silhouette>& sil;
  const recon::PreshapeResult& pre;
  const recon::ReconstructionResult& rec;
};
Prepared DefaultScene() {
  const pipeline::RunResult& r = bench::RunUpTo(pipeline::Stage::kReconstruction);
  return {bench::Teddy().views, r.silhouettes, *r.preshape, *r.reconstruction};
}
}  // namespace

static void BM_PlanFinalSnapshot(benchmark::State& state) {
  const Prepared p = DefaultScene();
  grasp::PlannerOptions o;
  int iterations = 0;
  for (auto _ : state) {
    grasp::PlannerState st =
        grasp::InitialState(p.rec.surface, p.pre.grasp.contacts, p.pre.grasp.plane_normal, o);
    const grasp::SnapshotPlan plan =
        grasp::PlanOnSnapshot(p.rec.surface, st, o, p.views.support_plane);
    iterations = plan.iterations;
    benchmark::DoNotOptimize(plan.positions.data());
  }
  state.counters["iterations"] = iterations;
  state.counters["us_per_move"] = benchmark::Counter(
      iterations, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
  state.SetLabel("teddy, 3 fingers, from the initial grasp to convergence on the final surface");
}
BENCHMARK(BM_PlanFinalSnapshot)->Unit(benchmark::kMicrosecond);

static void BM_PlanFinalSnapshotWithHand(benchmark::State& state) {
  const Prepared p = DefaultScene();
  const hand::HandModel& radial3 = bench::Radial3();
  grasp::PlannerOptions o;
  int iterations = 0, solves = 0;
  for (auto _ : state) {
    grasp::HandBarrier barrier(radial3, 3, {}, p.views.support_plane);
    Eigen::Vector3d n = p.pre.grasp.plane_normal;
    if (n.z() < 0) n = -n;
    grasp::PlannerState st = grasp::InitialState(p.rec.surface, p.pre.grasp.contacts, n, o);
    const grasp::SnapshotPlan plan =
        grasp::PlanOnSnapshot(p.rec.surface, st, o, p.views.support_plane, &barrier);
    iterations = plan.iterations;
    solves = barrier.ik_solves();
    benchmark::DoNotOptimize(plan.positions.data());
  }
  state.counters["iterations"] = iterations;
  state.counters["ik_solves"] = solves;
  state.counters["us_per_move"] = benchmark::Counter(
      iterations, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
  state.SetLabel(
      "teddy, radial3 barrier: wide placement, then to convergence on the final surface");
}
BENCHMARK(BM_PlanFinalSnapshotWithHand)->Unit(benchmark::kMillisecond);

static void BM_ReconstructAndPlan(benchmark::State& state) {
  const Prepared p = DefaultScene();
  const vision::SilhouetteLookup hull(p.views, p.sil);
  const hand::HandModel* hand = state.range(1) != 0 ? &bench::Radial3() : nullptr;
  pipeline::PlanningOptions o;
  o.parallel = state.range(0) != 0;
  o.every_snapshot = state.range(0) != 2;
  o.snapshot_queue = static_cast<int>(state.range(2));
  double recon = 0, planning = 0, wait = 0;
  for (auto _ : state) {
    const pipeline::PlanningResult r =
        pipeline::ReconstructAndPlan(p.pre, hull, p.views.support_plane, hand, {}, o);
    benchmark::DoNotOptimize(r.final_plan.positions.data());
    recon += r.reconstruction_ms;
    planning += r.planning_ms;
    wait += r.reconstruction_wait_ms;
  }
  const double n = static_cast<double>(state.iterations());
  state.counters["recon_ms"] = recon / n;
  state.counters["planning_ms"] = planning / n;
  state.counters["recon_wait_ms"] = wait / n;
  state.SetLabel(std::string(!o.parallel        ? "default scene, serial"
                             : o.every_snapshot ? "default scene, two threads, every snapshot"
                                                : "default scene, two threads, newest snapshot") +
                 (hand ? ", radial3 barrier" : ", floating contacts only") +
                 (o.parallel && o.every_snapshot ? ", queue of " + std::to_string(o.snapshot_queue)
                                                 : std::string()));
}
// Arguments: hand-over (0 serial, 1 every snapshot, 2 newest), hand (0/1), queue depth.
BENCHMARK(BM_ReconstructAndPlan)
    ->Args({1, 1, 64})
    ->Args({1, 1, 4})
    ->Args({1, 1, 1})
    ->Args({2, 1, 1})
    ->Args({0, 1, 1})
    ->Args({1, 0, 64})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

static void BM_Trajectory(benchmark::State& state) {
  const pipeline::RunResult& run = bench::RunUpTo(pipeline::Stage::kPlan);
  const traj::GraspMotion motion = pipeline::MotionFromPlan(*run.planning);
  traj::Trajectory t;
  for (auto _ : state) {
    t = traj::PlanTrajectory(bench::Radial3(), motion);
    benchmark::DoNotOptimize(t.points.data());
  }
  state.counters["via_points"] = t.via_points;
  state.counters["duration_s"] = t.duration_s;
  state.counters["control_steps"] = t.duration_s * 1000;
  state.SetLabel(std::string("default scene, radial3, 1 kHz CLIK: ") + traj::ToString(t.status));
}
BENCHMARK(BM_Trajectory)->Unit(benchmark::kMillisecond);

// `visgrasp run --object teddy --hand radial3 --no-figures` without writing files: pipeline::Run
// itself (silhouettes from the 13 images' masks, preshape with the overlays drawn, the hull
// lookup, reconstruction and planning in two threads with the radial3 barrier and the planner's
// check, the reconstruction's accuracy against a dense hull and the truth, the grasp closed
// onto the true object, the trajectories with CLIK). Argument 1: the figures too (as `run`
// without --no-figures); 2: without the dense visual hull of the accuracy figures (as `run
// --no-figures --no-dense-hull`); 3: no evaluation at all (RunOptions::evaluate = false: the
// pipeline alone, as a robot would run it, and as this benchmark measured before 15 December,
// then with the true-object grasp's 3 ms).
static void BM_RunDefaultScene(benchmark::State& state) {
  const pipeline::Scene& scene = bench::Teddy();
  pipeline::RunOptions o;
  o.hand = "radial3";
  o.outputs.figures = state.range(0) == 1;
  o.outputs.silhouette_overlays = state.range(0) < 3;  // as the command line draws them
  o.accuracy.carve_hull = state.range(0) < 2;
  o.evaluate = state.range(0) != 3;
  o.outputs.snapshots = o.outputs.figures;  // as the command line keeps them for the figure
  pipeline::RunTimings sum;
  for (auto _ : state) {
    const pipeline::RunResult r = pipeline::Run(scene, &bench::Radial3(), o);
    if (r.status != pipeline::RunStatus::kOk) state.SkipWithError(r.message.c_str());
    sum.silhouettes_ms += r.timing.silhouettes_ms;
    sum.preshape_ms += r.timing.preshape_ms;
    sum.reconstruction_and_planning_wall_ms += r.timing.reconstruction_and_planning_wall_ms;
    sum.trajectory_ms += r.timing.trajectory_ms;
    sum.evaluation_ms += r.timing.evaluation_ms;
    sum.figures_ms += r.timing.figures_ms;
    benchmark::DoNotOptimize(r.trajectory->points.data());
  }
  const double n = static_cast<double>(state.iterations());
  state.counters["silhouettes_ms"] = sum.silhouettes_ms / n;
  state.counters["preshape_ms"] = sum.preshape_ms / n;
  state.counters["recon_plan_ms"] = sum.reconstruction_and_planning_wall_ms / n;
  state.counters["trajectory_ms"] = sum.trajectory_ms / n;
  state.counters["evaluation_ms"] = sum.evaluation_ms / n;
  if (o.outputs.figures) state.counters["figures_ms"] = sum.figures_ms / n;
  const char* labels[4] = {"visgrasp run --no-figures's computation (no files)",
                           "visgrasp run's computation, with figures",
                           "visgrasp run --no-figures --no-dense-hull",
                           "the pipeline without evaluation (library, evaluate = false)"};
  state.SetLabel(labels[state.range(0)]);
}
BENCHMARK(BM_RunDefaultScene)->DenseRange(0, 3)->Unit(benchmark::kMillisecond)->UseRealTime();

static void BM_EvaluateReconstruction(benchmark::State& state) {
  const Prepared p = DefaultScene();
  const mesh::TriangleMesh& teddy = bench::Teddy().truth->mesh;
  for (auto _ : state) {
    const auto a =
        eval::EvaluateReconstruction(p.views, p.sil, p.rec.surface.positions, p.rec.Mesh(), &teddy);
    benchmark::DoNotOptimize(a.to_hull_mean_mm);
  }
  state.SetLabel("consistency, dense 1 mm hull, true-surface distance");
}
BENCHMARK(BM_EvaluateReconstruction)->Unit(benchmark::kMillisecond);

// The second consistency gate (pipeline::Run with evaluate = false): the reconstruction's 1446
// points against the 13 silhouettes, no dense hull, no truth. Arg 1: as every such run computes
// it since 22 December (eval::SilhouetteConsistency); Arg 0: the full evaluation's signed
// distances, as before (the same counts).
static void BM_ReconstructionGate(benchmark::State& state) {
  const Prepared p = DefaultScene();
  eval::AccuracyOptions o;
  o.carve_hull = false;
  for (auto _ : state) {
    const auto a = state.range(0)
                       ? eval::SilhouetteConsistency(p.views, p.sil, p.rec.surface.positions, o)
                       : eval::EvaluateReconstruction(p.views, p.sil, p.rec.surface.positions,
                                                      mesh::TriangleMesh(), nullptr, o);
    benchmark::DoNotOptimize(a.consistent_fraction);
  }
  state.SetLabel(state.range(0) ? "13 views 640x480, 1446 points: eval::SilhouetteConsistency"
                                : "the same by the full evaluation's signed distances");
}
BENCHMARK(BM_ReconstructionGate)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

// The signed distances behind it: the 13 views' distance maps over the whole frame (Arg 0) or
// the edge pixels' lookup (Arg 1, what the gate uses), then every point against every view.
static void BM_SilhouetteDistances(benchmark::State& state) {
  const Prepared p = DefaultScene();
  const std::vector<Eigen::Vector3d>& points = p.rec.surface.positions;
  for (auto _ : state) {
    const eval::SilhouetteDistances sd(p.views, p.sil,
                                       state.range(0)
                                           ? eval::SilhouetteDistances::Lookup::kNearestEdge
                                           : eval::SilhouetteDistances::Lookup::kDistanceMaps);
    double sum = 0;
    for (const auto& x : points)
      for (size_t i = 0; i < sd.size(); ++i) sum += sd.Signed(i, x).value_or(0);
    benchmark::DoNotOptimize(sum);
  }
  state.SetLabel(state.range(0) ? "13 views, nearest edge pixels"
                                : "13 views, distance maps over the whole 640x480 frame");
}
BENCHMARK(BM_SilhouetteDistances)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

static void BM_EvaluateOnTruth(benchmark::State& state) {
  const mesh::TriangleMesh& teddy = bench::Teddy().truth->mesh;
  const Prepared p = DefaultScene();
  std::vector<Eigen::Vector3d> start, dir;
  for (size_t i = 0; i < p.pre.grasp.contacts.size(); ++i) {
    start.push_back(p.pre.grasp.contacts[i] + 0.02 * p.pre.grasp.normals[i]);
    dir.push_back(-p.pre.grasp.normals[i]);
  }
  for (auto _ : state) {
    const eval::TrueGrasp g = eval::EvaluateOnTruth(teddy, start, dir, 0.2);
    benchmark::DoNotOptimize(g.quality.epsilon);
  }
  state.SetLabel("20k-triangle teddy: 3 brute-force rays, centre of mass, rho, 6-D hull");
}
BENCHMARK(BM_EvaluateOnTruth)->Unit(benchmark::kMillisecond);

// Force closure and epsilon of n_f contacts (Arg 0) with cones of 4 or 8 edges (Arg 1): a planar
// grasp, contacts 120 (or 90, 72) degrees apart on a 5 cm circle, normals towards the centre.
static void BM_QualityOfWrenches(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  std::vector<Eigen::Vector3d> p, normals;
  for (int i = 0; i < n; ++i) {
    const double a = 2 * M_PI * i / n + 0.1 * std::sin(3.0 * i);
    p.push_back(0.05 * Eigen::Vector3d(std::cos(a), std::sin(a), 0.002 * std::cos(5.0 * i)));
    normals.push_back(-p.back().normalized());
  }
  eval::QualityOptions o;
  o.cone_edges = static_cast<int>(state.range(1));
  const std::vector<eval::Wrench> w =
      eval::ContactWrenches(p, normals, Eigen::Vector3d::Zero(), 0.06, o);
  eval::WrenchQuality q;
  for (auto _ : state) {
    q = eval::QualityOfWrenches(w);
    benchmark::DoNotOptimize(q.epsilon);
  }
  state.counters["facets"] = q.facets;
  state.SetLabel(std::to_string(w.size()) + " wrenches, 6-D hull");
}
BENCHMARK(BM_QualityOfWrenches)->ArgsProduct({{3, 4, 5}, {4, 8}})->Unit(benchmark::kMicrosecond);

static void BM_Oracle(benchmark::State& state) {
  const pipeline::Scene& scene = bench::Teddy();
  eval::OracleOptions o;
  o.fingers = static_cast<int>(state.range(0));
  eval::OracleGrasp g;
  for (auto _ : state) {
    g = eval::BestEquilateralGrasp(scene.truth->mesh, scene.views.support_plane, o);
    benchmark::ClobberMemory();
  }
  state.counters["candidates"] = g.candidates;
  state.counters["epsilon_star"] = g.grasp.quality.epsilon;
  state.SetLabel("20k-triangle teddy: 96 planes x 12 rotations (4-edge cones), best 12 refined");
}
BENCHMARK(BM_Oracle)->Arg(3)->Arg(4)->Unit(benchmark::kMillisecond);
