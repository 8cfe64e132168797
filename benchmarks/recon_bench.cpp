// Reconstruction benchmarks: the default scene (13 views, n_s about 1500) from the ellipsoid to
// equilibrium, target 20 ms on one core; growth with n_s and with the number of views.
#include <benchmark/benchmark.h>

#include "bench_support.hpp"

using namespace visgrasp;

namespace {
void RunReconstruction(benchmark::State& state, int views, int points) {
  const pipeline::RunResult& run = bench::RunUpTo(pipeline::Stage::kPreshape, views);
  const vision::SilhouetteLookup hull(bench::Teddy(views).views, run.silhouettes);
  const recon::PreshapeResult& pre = *run.preshape;
  recon::ReconstructionOptions o;
  o.grid = recon::Grid::FromPoints(points);
  int steps = 0;
  bool converged = true;
  for (auto _ : state) {
    const recon::ReconstructionResult r =
        recon::Reconstruct(pre.ellipsoid, pre.centroid.point, hull, o);
    steps = r.stats.steps;
    converged = converged && r.status == recon::ReconstructionStatus::kConverged;
    benchmark::DoNotOptimize(r.surface.positions.data());
  }
  state.counters["steps"] = steps;
  state.counters["points"] = o.grid.size();
  state.counters["steps_per_s"] =
      benchmark::Counter(steps, benchmark::Counter::kIsIterationInvariantRate);
  if (!converged) state.SkipWithError("did not converge");
}
}  // namespace

static void BM_ReconstructDefaultScene(benchmark::State& state) {
  RunReconstruction(state, 13, 1500);
}
BENCHMARK(BM_ReconstructDefaultScene)->Unit(benchmark::kMillisecond);

static void BM_ReconstructPoints(benchmark::State& state) {
  RunReconstruction(state, 13, static_cast<int>(state.range(0)));
}
BENCHMARK(BM_ReconstructPoints)->Arg(500)->Arg(1500)->Arg(6000)->Unit(benchmark::kMillisecond);

static void BM_ReconstructViews(benchmark::State& state) {
  RunReconstruction(state, static_cast<int>(state.range(0)), 1500);
}
BENCHMARK(BM_ReconstructViews)->Arg(4)->Arg(13)->Arg(32)->Unit(benchmark::kMillisecond);
