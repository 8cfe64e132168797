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
      core::Image mask = scene::RenderMask(teddy.mesh, cam);
      benchmark::DoNotOptimize(mask.pixels.data());
    }
  }
  state.counters["triangles"] = static_cast<double>(teddy.mesh.triangles.size());
  state.SetLabel("13 masks 640x480, procedural teddy");
}
BENCHMARK(BM_RenderMasks13)->Unit(benchmark::kMillisecond);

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
    scene::Object teddy = scene::MakeProceduralObject("teddy");
    benchmark::DoNotOptimize(teddy.mesh.vertices.data());
  }
}
BENCHMARK(BM_MeshTeddy)->Unit(benchmark::kMillisecond)->Iterations(3);
