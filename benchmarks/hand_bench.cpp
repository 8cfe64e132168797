// Finger kinematics benchmarks: FK plus Jacobian (target 1 us) and one warm-started 4-joint IK
// (target 5 us); the planner calls the IK 8 x n_f times per move.
#include <benchmark/benchmark.h>

#include <random>

#include "visgrasp/hand/hand_model.hpp"
#include "visgrasp/hand/kinematics.hpp"

using namespace visgrasp;

static void BM_FingertipJacobian(benchmark::State& state) {
  const hand::HandModel h = hand::LoadHandByName("radial4");
  hand::HandData d(h);
  Eigen::VectorXd q = h.fingers[0].MidRange();
  for (auto _ : state) {
    benchmark::DoNotOptimize(hand::FingertipJacobian(h, d, 0, q));
    benchmark::DoNotOptimize(d.J.data());
  }
  state.SetLabel("radial4 finger, 4 joints: FK + 3x4 Jacobian");
}
BENCHMARK(BM_FingertipJacobian);

// Warm start: the target moves by about 2 mm from the last solution, as a floating contact does
// between planner moves.
static void BM_IkWarmStarted(benchmark::State& state) {
  const hand::HandModel h = hand::LoadHandByName("radial4");
  hand::HandData d(h);
  const hand::Finger& f = h.fingers[0];
  std::mt19937 rng(3);
  std::vector<Eigen::VectorXd> qs;
  std::vector<Eigen::Vector3d> targets;
  for (int i = 0; i < 256; ++i) {
    Eigen::VectorXd q = f.MidRange();
    for (int k = 0; k < 4; ++k) q[k] += std::uniform_real_distribution<double>(-0.3, 0.3)(rng);
    q = q.cwiseMax(f.Lower()).cwiseMin(f.Upper());
    qs.push_back(q);
    Eigen::VectorXd q2 = q;
    for (int k = 0; k < 4; ++k) q2[k] += std::uniform_real_distribution<double>(-0.02, 0.02)(rng);
    q2 = q2.cwiseMax(f.Lower()).cwiseMin(f.Upper());
    targets.push_back(hand::FingertipPosition(h, d, 0, q2));
  }
  size_t i = 0;
  int converged = 0, total = 0;
  for (auto _ : state) {
    const hand::IkResult r = hand::SolveIk(h, d, 0, targets[i], qs[i]);
    converged += r.status == hand::IkStatus::kConverged;
    ++total;
    benchmark::DoNotOptimize(r.q.data());
    i = (i + 1) % qs.size();
  }
  state.counters["converged"] = static_cast<double>(converged) / std::max(1, total);
}
BENCHMARK(BM_IkWarmStarted)->Unit(benchmark::kMicrosecond);

static void BM_IkColdStart(benchmark::State& state) {
  const hand::HandModel h = hand::LoadHandByName("radial4");
  hand::HandData d(h);
  const hand::Finger& f = h.fingers[0];
  std::mt19937 rng(5);
  std::vector<Eigen::Vector3d> targets;
  for (int i = 0; i < 256; ++i) {
    Eigen::VectorXd q(4);
    for (int k = 0; k < 4; ++k)
      q[k] = std::uniform_real_distribution<double>(f.Lower()[k], f.Upper()[k])(rng);
    targets.push_back(hand::FingertipPosition(h, d, 0, q));
  }
  size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(hand::SolveIk(h, d, 0, targets[i], f.MidRange()).q.data());
    i = (i + 1) % targets.size();
  }
}
BENCHMARK(BM_IkColdStart)->Unit(benchmark::kMicrosecond);
