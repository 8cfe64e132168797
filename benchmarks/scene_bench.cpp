// Rendering benchmarks: the synthetic-scene generator must stay cheap (13 masks of a 10k-triangle
// mesh, target 20 ms on one core).
#include <benchmark/benchmark.h>

#include "visgrasp/scene/cameras.hpp"
#include "visgrasp/scene/objects.hpp"
#include "visgrasp/scene/render.hpp"

using namespace visgrasp;

static void BM_RenderMasks13(benchmark::State& state) {
  const scene::Object teddy = scene::MakeProceduralObject("teddy");
  scene::CameraRigOptions rig;
  rig.views = 13;
  const auto cameras = scene::MakeEyeInHandCameras(teddy.mesh, rig);
  for (auto _ : state) {
    for (const auto& cam : cameras) {
      core::Image mask = scene::RenderMask(teddy.mesh, cam, state.range(0) != 0);
      benchmark::DoNotOptimize(mask.pixels.data());
    }
  }
  state.counters["triangles"] = static_cast<double>(teddy.mesh.triangles.size());
  state.SetLabel(state.range(0) ? "13 masks 640x480, procedural teddy, back faces culled"
                                : "13 masks 640x480, procedural teddy, every triangle");
}
BENCHMARK(BM_RenderMasks13)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

// The reference case: a 10k-triangle mesh (a 70 x 72 latitude-longitude ellipsoid the
// teddy's size), 13 masks, back faces culled as RenderViews does for closed meshes.
static void BM_RenderMasks13_10kTriangles(benchmark::State& state) {
  const scene::Object teddy = scene::MakeProceduralObject("teddy");
  mesh::TriangleMesh m;
  const int P = 70, M = 72;
  auto at = [&](double th, double ph) {
    return Eigen::Vector3d(0.05 * std::sin(th) * std::cos(ph), 0.075 * std::sin(th) * std::sin(ph),
                           0.1 + 0.1 * std::cos(th));
  };
  for (int j = 0; j <= P; ++j)
    for (int i = 0; i < M; ++i) m.vertices.push_back(at(M_PI * j / P, 2 * M_PI * i / M));
  for (int j = 0; j < P; ++j)
    for (int i = 0; i < M; ++i) {
      const int a = j * M + i, b = j * M + (i + 1) % M, c = (j + 1) * M + i,
                d = (j + 1) * M + (i + 1) % M;
      m.triangles.emplace_back(a, c, d);
      m.triangles.emplace_back(a, d, b);
    }
  scene::CameraRigOptions rig;
  const auto cameras = scene::MakeEyeInHandCameras(teddy.mesh, rig);
  for (auto _ : state) {
    for (const auto& cam : cameras) {
      core::Image mask = scene::RenderMask(m, cam, true);
      benchmark::DoNotOptimize(mask.pixels.data());
    }
  }
  state.counters["triangles"] = static_cast<double>(m.triangles.size());
}
BENCHMARK(BM_RenderMasks13_10kTriangles)->Unit(benchmark::kMillisecond);

static void BM_RenderShaded(benchmark::State& state) {
  const scene::Object teddy = scene::MakeProceduralObject("teddy");
  scene::CameraRigOptions rig;
  rig.views = 1;
  const auto cameras = scene::MakeEyeInHandCameras(teddy.mesh, rig);
  for (auto _ : state) {
    core::Image img = scene::RenderShaded(teddy.mesh, cameras[0]);
    benchmark::DoNotOptimize(img.pixels.data());
  }
}
BENCHMARK(BM_RenderShaded)->Unit(benchmark::kMillisecond);

static void BM_MeshTeddy(benchmark::State& state) {
  for (auto _ : state) {
    scene::Object teddy = scene::BuildProceduralObject("teddy");
    benchmark::DoNotOptimize(teddy.mesh.vertices.data());
  }
}
BENCHMARK(BM_MeshTeddy)->Unit(benchmark::kMillisecond)->Iterations(3);
