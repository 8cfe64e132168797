// Silhouette and preshaping benchmarks: 13 images of 640x480 (target 10 ms), preshaping for
// n = 13 (target 1 ms), and the visual-hull test the reconstruction calls n_s x n times a step.
#include <benchmark/benchmark.h>

#include "bench_support.hpp"

using namespace visgrasp;

namespace {
const camera::ViewSet& DefaultScene() { return bench::Teddy().views; }
const std::vector<vision::Silhouette>& DefaultSilhouettes() {
  return bench::RunUpTo(pipeline::Stage::kPreshape).silhouettes;
}
}  // namespace

static void BM_Silhouettes13Images(benchmark::State& state) {
  const camera::ViewSet& views = DefaultScene();
  vision::SilhouetteOptions o;
  o.prefer_masks = false;
  for (auto _ : state) benchmark::DoNotOptimize(vision::ExtractSilhouettes(views, o).data());
  state.SetLabel("13 shaded images 640x480, background threshold + open + close + CC + holes");
}
BENCHMARK(BM_Silhouettes13Images)->Unit(benchmark::kMillisecond);

static void BM_Silhouettes13Masks(benchmark::State& state) {
  const camera::ViewSet& views = DefaultScene();
  for (auto _ : state) benchmark::DoNotOptimize(vision::ExtractSilhouettes(views).data());
}
BENCHMARK(BM_Silhouettes13Masks)->Unit(benchmark::kMillisecond);

static void BM_Preshape13(benchmark::State& state) {
  const camera::ViewSet& views = DefaultScene();
  const auto& sil = DefaultSilhouettes();
  for (auto _ : state) benchmark::DoNotOptimize(recon::Preshape(views, sil).vertices.data());
  state.SetLabel("centroid + 53 half-spaces + cddlib + ellipsoid + initial grasp");
}
BENCHMARK(BM_Preshape13)->Unit(benchmark::kMicrosecond);

static void BM_InsideHull13(benchmark::State& state) {
  const camera::ViewSet& views = DefaultScene();
  const auto& sil = DefaultSilhouettes();
  const vision::SilhouetteLookup lookup(views, sil);
  const recon::PreshapeResult& pre = *bench::RunUpTo(pipeline::Stage::kPreshape).preshape;
  const mesh::TriangleMesh e = pre.ellipsoid.Mesh(38, 38);
  std::vector<Eigen::Vector3d> pts;
  for (const auto& v : e.vertices)
    pts.push_back(pre.ellipsoid.centre + 0.5 * (v - pre.ellipsoid.centre));
  for (auto _ : state) {
    int inside = 0;
    for (const auto& p : pts) inside += lookup.InsideHull(p) ? 1 : 0;
    benchmark::DoNotOptimize(inside);
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(pts.size()));
  state.SetLabel("1446 points x 13 views (one reconstruction step)");
}
BENCHMARK(BM_InsideHull13)->Unit(benchmark::kMicrosecond);
