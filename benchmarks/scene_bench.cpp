// Rendering benchmarks: the synthetic-scene generator must stay cheap (13 masks of a 10k-triangle
// mesh, target 20 ms on one core); and loading meshes.
#include <benchmark/benchmark.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

#include "internal/mesh_readers.hpp"
#include "visgrasp/mesh/mesh.hpp"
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

// Loading the procedural teddy (written as OBJ, binary PLY or binary STL) by visgrasp's own
// readers (Arg 0) and by assimp, which read these formats before (Arg 1), with the merging and
// normals LoadMesh adds.
static void BM_LoadMesh(benchmark::State& state) {
  static const char* const kExt[] = {".obj", ".ply", ".stl"};
  const scene::Object teddy = scene::MakeProceduralObject("teddy");
  const std::string path = (std::filesystem::temp_directory_path() /
                            ("visgrasp_bench_teddy" + std::string(kExt[state.range(0)])))
                               .string();
  if (state.range(0) == 0) mesh::WriteObj(path, teddy.mesh);
  if (state.range(0) == 1) mesh::WritePly(path, teddy.mesh);
  if (state.range(0) == 2) {  // binary STL: a soup of float triangles
    std::ofstream f(path, std::ios::binary);
    f << std::string(80, ' ');
    const auto n = static_cast<std::uint32_t>(teddy.mesh.triangles.size());
    f.write(reinterpret_cast<const char*>(&n), 4);
    for (const auto& t : teddy.mesh.triangles) {
      float row[12] = {};
      for (int k = 0; k < 3; ++k)
        for (int a = 0; a < 3; ++a)
          row[3 + 3 * k + a] =
              static_cast<float>(teddy.mesh.vertices[static_cast<size_t>(t[k])][a]);
      f.write(reinterpret_cast<const char*>(row), sizeof row);
      f.write("\0\0", 2);
    }
  }
  const bool assimp = state.range(1) != 0;
  size_t triangles = 0;
  for (auto _ : state) {
    mesh::TriangleMesh m;
    if (assimp) {
      m = mesh::detail::LoadWithAssimp(path);
      mesh::MergeDuplicateVertices(m);
      mesh::ComputeVertexNormals(m);
    } else {
      m = mesh::LoadMesh(path);
    }
    triangles = m.triangles.size();
    benchmark::DoNotOptimize(m.vertices.data());
  }
  state.counters["triangles"] = static_cast<double>(triangles);
  state.SetLabel(std::string("teddy") + kExt[state.range(0)] +
                 (assimp ? ", assimp" : ", visgrasp"));
  std::filesystem::remove(path);
}
BENCHMARK(BM_LoadMesh)->ArgsProduct({{0, 1, 2}, {0, 1}})->Unit(benchmark::kMillisecond);
