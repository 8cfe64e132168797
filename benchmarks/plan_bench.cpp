// Planner benchmarks: planning on one snapshot (the default scene's final surface, from the
// preshape's initial grasp), and reconstruction plus planning of the default scene in two
// threads (target 40 ms wall).
#include <benchmark/benchmark.h>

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

static void BM_ReconstructAndPlan(benchmark::State& state) {
  const Prepared& p = DefaultScene();
  const vision::SilhouetteLookup hull(p.views, p.sil);
  pipeline::PlanningOptions o;
  o.parallel = state.range(0) != 0;
  for (auto _ : state) {
    const pipeline::PlanningResult r =
        pipeline::ReconstructAndPlan(p.pre, hull, p.views.support_plane, o);
    benchmark::DoNotOptimize(r.final_plan.positions.data());
  }
  state.SetLabel(o.parallel ? "default scene, two threads" : "default scene, serial");
}
BENCHMARK(BM_ReconstructAndPlan)->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond)->UseRealTime();
