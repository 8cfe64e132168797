// Planner benchmarks: planning on one snapshot (the default scene's final surface, from the
// preshape's initial grasp), and reconstruction plus planning of the default scene in two
// threads (target 40 ms wall).
#include <benchmark/benchmark.h>

#include <chrono>

#include "visgrasp/eval/grasp_quality.hpp"
#include "visgrasp/eval/reconstruction.hpp"
#include "visgrasp/hand/hand_model.hpp"
#include "visgrasp/pipeline/plan.hpp"
#include "visgrasp/scene/cameras.hpp"
#include "visgrasp/scene/objects.hpp"
#include "visgrasp/scene/render.hpp"

using namespace visgrasp;

namespace {
struct Prepared {
  camera::ViewSet views;
  std::vector<vision::Silhouette> sil;
  recon::PreshapeResult pre;
  recon::ReconstructionResult rec;
};
const Prepared& DefaultScene() {
  static const Prepared p = [] {
    Prepared q;
    const scene::Object teddy = scene::MakeProceduralObject("teddy");
    q.views = scene::RenderViews(teddy.mesh, scene::MakeEyeInHandCameras(teddy.mesh, {}));
    q.sil = vision::ExtractSilhouettes(q.views);
    q.pre = recon::Preshape(q.views, q.sil);
    const vision::SilhouetteLookup hull(q.views, q.sil);
    q.rec = recon::Reconstruct(q.pre.ellipsoid, q.pre.centroid.point, hull, {});
    return q;
  }();
  return p;
}
}  // namespace

static void BM_PlanFinalSnapshot(benchmark::State& state) {
  const Prepared& p = DefaultScene();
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
  const Prepared& p = DefaultScene();
  const hand::HandModel radial3 = hand::LoadHandByName("radial3");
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
  const Prepared& p = DefaultScene();
  const vision::SilhouetteLookup hull(p.views, p.sil);
  static const hand::HandModel radial3 = hand::LoadHandByName("radial3");
  pipeline::PlanningOptions o;
  o.parallel = state.range(0) != 0;
  o.every_snapshot = state.range(0) != 2;
  o.hand = state.range(1) != 0 ? &radial3 : nullptr;
  o.snapshot_queue = static_cast<int>(state.range(2));
  double recon = 0, planning = 0, wait = 0;
  for (auto _ : state) {
    const pipeline::PlanningResult r =
        pipeline::ReconstructAndPlan(p.pre, hull, p.views.support_plane, o);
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
                 (o.hand ? ", radial3 barrier" : ", floating contacts only") +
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
  const Prepared& p = DefaultScene();
  const vision::SilhouetteLookup hull(p.views, p.sil);
  static const hand::HandModel radial3 = hand::LoadHandByName("radial3");
  pipeline::PlanningOptions o;
  o.parallel = false;  // one fixed planner record for every repetition
  o.hand = &radial3;
  const pipeline::PlanningResult r =
      pipeline::ReconstructAndPlan(p.pre, hull, p.views.support_plane, o);
  const traj::GraspMotion motion = pipeline::MotionFromPlan(r, o.barrier.delta_f);
  traj::Trajectory t;
  for (auto _ : state) {
    t = traj::PlanTrajectory(radial3, motion);
    benchmark::DoNotOptimize(t.points.data());
  }
  state.counters["via_points"] = t.via_points;
  state.counters["duration_s"] = t.duration_s;
  state.counters["control_steps"] = t.duration_s * 1000;
  state.SetLabel(std::string("default scene, radial3, 1 kHz CLIK: ") + traj::ToString(t.status));
}
BENCHMARK(BM_Trajectory)->Unit(benchmark::kMillisecond);

// `visgrasp run` on the default scene without file writing and figures: silhouettes from the
// 13 images, preshape, reconstruction and planning (two threads, radial3 barrier), the
// trajectories with CLIK, and the grasp closed onto the true object (force closure). The
// reconstruction's accuracy evaluation (a dense voxel hull) is a separate benchmark.
static void BM_RunDefaultScene(benchmark::State& state) {
  const Prepared& p = DefaultScene();
  static const hand::HandModel radial3 = hand::LoadHandByName("radial3");
  static const scene::Object teddy = scene::MakeProceduralObject("teddy");
  // Per stage, summed over the iterations (ms): where the time goes.
  double stage[6] = {0, 0, 0, 0, 0, 0};
  auto lap = [](std::chrono::steady_clock::time_point& t) {
    const auto now = std::chrono::steady_clock::now();
    const double ms = std::chrono::duration<double, std::milli>(now - t).count();
    t = now;
    return ms;
  };
  for (auto _ : state) {
    auto t = std::chrono::steady_clock::now();
    const auto sil = vision::ExtractSilhouettes(p.views);
    stage[0] += lap(t);
    const recon::PreshapeResult pre = recon::Preshape(p.views, sil);
    stage[1] += lap(t);
    const vision::SilhouetteLookup hull(p.views, sil);
    stage[2] += lap(t);
    pipeline::PlanningOptions o;
    o.hand = &radial3;
    const pipeline::PlanningResult r =
        pipeline::ReconstructAndPlan(pre, hull, p.views.support_plane, o);
    stage[3] += lap(t);
    const traj::Trajectory tr =
        traj::PlanTrajectory(radial3, pipeline::MotionFromPlan(r, o.barrier.delta_f));
    stage[4] += lap(t);
    const eval::TrueGrasp g = pipeline::EvaluatePlanOnTruth(r, teddy.mesh, o.barrier.delta_f);
    stage[5] += lap(t);
    benchmark::DoNotOptimize(g.quality.epsilon);
    benchmark::DoNotOptimize(tr.points.data());
  }
  const char* names[6] = {"silhouettes_ms", "preshape_ms",   "hull_lookup_ms",
                          "recon_plan_ms",  "trajectory_ms", "true_eval_ms"};
  for (int k = 0; k < 6; ++k)
    state.counters[names[k]] = stage[k] / static_cast<double>(state.iterations());
  state.SetLabel("default scene end to end, no files, no figures");
}
BENCHMARK(BM_RunDefaultScene)->Unit(benchmark::kMillisecond)->UseRealTime();

static void BM_EvaluateReconstruction(benchmark::State& state) {
  const Prepared& p = DefaultScene();
  static const scene::Object teddy = scene::MakeProceduralObject("teddy");
  for (auto _ : state) {
    const auto a = eval::EvaluateReconstruction(p.views, p.sil, p.rec.surface.positions,
                                                p.rec.Mesh(), &teddy.mesh);
    benchmark::DoNotOptimize(a.to_hull_mean_mm);
  }
  state.SetLabel("consistency, dense 1 mm hull, true-surface distance");
}
BENCHMARK(BM_EvaluateReconstruction)->Unit(benchmark::kMillisecond);

static void BM_EvaluateOnTruth(benchmark::State& state) {
  static const scene::Object teddy = scene::MakeProceduralObject("teddy");
  const Prepared& p = DefaultScene();
  std::vector<Eigen::Vector3d> start, dir;
  for (size_t i = 0; i < p.pre.grasp.contacts.size(); ++i) {
    start.push_back(p.pre.grasp.contacts[i] + 0.02 * p.pre.grasp.normals[i]);
    dir.push_back(-p.pre.grasp.normals[i]);
  }
  for (auto _ : state) {
    const eval::TrueGrasp g = eval::EvaluateOnTruth(teddy.mesh, start, dir, 0.2);
    benchmark::DoNotOptimize(g.quality.epsilon);
  }
  state.SetLabel("20k-triangle teddy: 3 brute-force rays, centre of mass, rho, 6-D hull");
}
BENCHMARK(BM_EvaluateOnTruth)->Unit(benchmark::kMillisecond);
