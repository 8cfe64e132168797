// Physics validation (docs/physics.md): one grasp in MuJoCo with the fingertip model (target
// 100 ms: the approach, the squeeze and six 1 s disturbances at 2 ms steps), the object's pieces
// from the cache; and the decomposition of a non-convex object (V-HACD, done once per object).
#include <benchmark/benchmark.h>

#include "visgrasp/physics/physics.hpp"
#include "visgrasp/scene/objects.hpp"

using namespace visgrasp;

static void BM_SimulateFingertips(benchmark::State& state) {
  const scene::Object object = scene::MakeProceduralObject(state.range(0) == 0 ? "box" : "torus");
  const mesh::Box box = mesh::BoundingBox(object.mesh);
  const Eigen::Vector3d c = 0.5 * (box.min + box.max);
  // Three contacts 120 degrees apart on the object's horizontal section through its centre.
  std::vector<Eigen::Vector3d> contacts, normals;
  const double r = 0.5 * box.Size().x();
  for (int k = 0; k < 3; ++k) {
    const double a = 2 * M_PI * k / 3;
    const Eigen::Vector3d n(std::cos(a), std::sin(a), 0);
    contacts.push_back(c + r * n);
    normals.push_back(n);
  }
  physics::Decompose(object.mesh);  // the cache, as in a batch
  for (auto _ : state) {
    const physics::PhysicsResult res = physics::SimulateGrasp(object.mesh, contacts, normals);
    benchmark::DoNotOptimize(res.directions.data());
  }
  state.SetLabel(std::string(state.range(0) == 0 ? "box (1 piece)" : "torus (V-HACD pieces)") +
                 ", 3 fingertips, 2.8 s simulated");
}
BENCHMARK(BM_SimulateFingertips)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

static void BM_DecomposeTorus(benchmark::State& state) {
  const scene::Object object = scene::MakeProceduralObject("torus");
  static int round = 0;  // across repetitions too: every decomposition is a real one
  for (auto _ : state) {
    physics::DecompositionOptions o;
    o.resolution = 100000 + round++;  // a new cache key each time: a real decomposition
    benchmark::DoNotOptimize(physics::Decompose(object.mesh, o).hulls.data());
  }
  state.SetLabel("V-HACD 4.1, 16 pieces at most, 100000 voxels");
}
BENCHMARK(BM_DecomposeTorus)->Unit(benchmark::kMillisecond)->Iterations(1);
