// Silhouette and preshaping benchmarks: 13 images of 640x480 (target 10 ms), preshaping for
// n = 13 (target 1 ms), and the visual-hull test the reconstruction calls n_s x n times a step.
#include <benchmark/benchmark.h>

#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "bench_support.hpp"
#include "visgrasp/camera/view_set.hpp"
#include "visgrasp/core/image.hpp"
#include "visgrasp/scene/cameras.hpp"
#include "visgrasp/scene/objects.hpp"
#include "visgrasp/scene/render.hpp"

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
  o.mode = vision::ThresholdMode::kBackground;
  for (auto _ : state) benchmark::DoNotOptimize(vision::ExtractSilhouettes(views, o).data());
  state.SetLabel("13 shaded images 640x480, background threshold + open + close + CC + holes");
}
BENCHMARK(BM_Silhouettes13Images)->Unit(benchmark::kMillisecond);

// Reading the default scene's 13 images and 13 masks (PNG, as `visgrasp render` writes them):
// core::ReadImage (libpng directly, issue 20) against OpenCV's reader (imread, then BGR to RGB:
// what ReadImage did before), in one binary.
static void BM_ReadImages13(benchmark::State& state) {
  static const std::vector<std::string> files = [] {
    const std::string dir =
        (std::filesystem::temp_directory_path() / "visgrasp_bench_read_images").string();
    camera::WriteViewSet(dir, DefaultScene());
    std::vector<std::string> f;
    for (const auto& e : std::filesystem::recursive_directory_iterator(dir))
      if (e.path().extension() == ".png") f.push_back(e.path().string());
    return f;
  }();
  const bool opencv = state.range(0) == 1;
  for (auto _ : state) {
    for (const std::string& f : files) {
      if (opencv) {
        cv::Mat m = cv::imread(f, cv::IMREAD_UNCHANGED);
        if (m.channels() == 3) cv::cvtColor(m, m, cv::COLOR_BGR2RGB);
        benchmark::DoNotOptimize(m.data);
      } else {
        benchmark::DoNotOptimize(core::ReadImage(f).pixels.data());
      }
    }
  }
  state.SetLabel(std::to_string(files.size()) + " PNG files, " +
                 (opencv ? "OpenCV imread" : "core::ReadImage"));
}
BENCHMARK(BM_ReadImages13)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

// Issue 19: the automatic segmentation (the default for images) of 13 views together.
static void BM_SegmentAuto13(benchmark::State& state) {
  const bool wood = state.range(0) == 1;
  static const camera::ViewSet plain = DefaultScene();
  static const camera::ViewSet harder = [] {
    const scene::Object teddy = scene::MakeProceduralObject("teddy");
    scene::ShadingOptions shading = scene::HarderShading(scene::Background::kWood, 7);
    shading.object_rgb = Eigen::Vector3d(0.72, 0.18, 0.14);
    return scene::RenderViews(teddy.mesh, scene::MakeEyeInHandCameras(teddy.mesh, {}), shading);
  }();
  const camera::ViewSet& views = wood ? harder : plain;
  vision::SilhouetteOptions o;
  o.prefer_masks = false;
  for (auto _ : state) benchmark::DoNotOptimize(vision::ExtractSilhouettes(views, o).data());
  state.SetLabel(wood ? "13 views 640x480, wood and wall, shadows, vignetting, noise (red teddy)"
                      : "13 views 640x480, plain dark background");
}
BENCHMARK(BM_SegmentAuto13)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

// Issue 19's consistency gate on the default scene (28 voxels per side, as in a run), on 1 and
// 2 threads.
static void BM_Gate13(benchmark::State& state) {
  const camera::ViewSet& views = DefaultScene();
  const auto& sil = DefaultSilhouettes();
  const recon::PreshapeResult& pre = *bench::RunUpTo(pipeline::Stage::kPreshape).preshape;
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
  for (const auto& x : pre.vertices) lo = lo.cwiseMin(x), hi = hi.cwiseMax(x);
  const int threads = static_cast<int>(state.range(0));
  for (auto _ : state)
    benchmark::DoNotOptimize(vision::SilhouetteSupport(views, sil, lo, hi, 28, threads).data());
  state.SetLabel(threads == 1 ? "one thread" : "two threads (a run's default)");
}
BENCHMARK(BM_Gate13)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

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
