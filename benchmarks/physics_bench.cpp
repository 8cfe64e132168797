// Physics validation (docs/physics.md): one grasp in MuJoCo with the fingertip model (target
// 100 ms: the approach, the squeeze and six 1 s disturbances at 2 ms steps), the object's pieces
// from the cache; the same with the full hand model (target 500 ms); and the decomposition of a
// non-convex object (V-HACD, done once per object).
#include <benchmark/benchmark.h>

#include <cmath>

#include "visgrasp/grasp/hand_barrier.hpp"
#include "visgrasp/physics/physics.hpp"
#include "visgrasp/pipeline/run.hpp"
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

// The full hand model: a shipped hand (radial3, radial4) around the upright cylinder, its
// fingers n contacts evenly around it at 60 % of its height, placed and checked by the planner's
// hand check; the guarded close, the squeeze and six 1 s disturbances (target 500 ms).
static void BM_SimulateHand(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const hand::HandModel h = hand::LoadHandByName(n == 3 ? "radial3" : "radial4");
  const scene::Object can = scene::MakeProceduralObject("cylinder");
  const mesh::Box box = mesh::BoundingBox(can.mesh);
  const double r = 0.25 * (box.Size().x() + box.Size().y());
  const Eigen::Vector3d centre(0, 0, box.min.z() + 0.6 * box.Size().z());
  std::vector<Eigen::Vector3d> contacts, normals;
  for (int k = 0; k < n; ++k) {
    const double a = 2 * M_PI * k / n;
    normals.emplace_back(std::cos(a), std::sin(a), 0);
    contacts.push_back(centre + r * normals.back());
  }
  grasp::HandBarrier barrier(h, n);
  barrier.Place(contacts, normals, Eigen::Vector3d::UnitZ(), centre, true);
  const grasp::HandCheck check = barrier.Check(contacts, normals);
  physics::Decompose(can.mesh);  // the cache, as in a batch
  std::string verdict;
  for (auto _ : state) {
    const physics::PhysicsResult res =
        pipeline::SimulateHand(can.mesh, h, check, normals, physics::PhysicsOptions{});
    verdict = physics::ToString(res.verdict);
    benchmark::DoNotOptimize(res.directions.data());
  }
  state.SetLabel(h.name + " on the cylinder, " + std::to_string(n) + " fingers: " + verdict);
}
BENCHMARK(BM_SimulateHand)->Arg(3)->Arg(4)->Unit(benchmark::kMillisecond);
