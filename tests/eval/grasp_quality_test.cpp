#include "visgrasp/eval/grasp_quality.hpp"

#include <gtest/gtest.h>

#include "test_support.hpp"

#include <random>

#include "internal/qhull.hpp"
#include "visgrasp/core/error.hpp"
#include "visgrasp/scene/objects.hpp"

namespace visgrasp::eval {
namespace {

using Eigen::Vector3d;

// min over unit u of max_i u . w_i: the distance from the origin to the hull's boundary when
// the origin is inside, computed without qhull (random directions, then a shrinking local
// search from the best ones). Always >= the true epsilon; converges to it.
double SupportMinimum(const std::vector<Wrench>& w) {
  auto h = [&](const Wrench& u) {
    double m = -1e300;
    for (const auto& x : w) m = std::max(m, u.dot(x));
    return m;
  };
  std::mt19937 rng(7);
  std::normal_distribution<double> g;
  auto random_unit = [&] {
    Wrench u;
    for (int k = 0; k < 6; ++k) u[k] = g(rng);
    return Wrench(u.normalized());
  };
  double best = 1e300;
  Wrench bu = Wrench::Zero();
  for (int s = 0; s < 20000; ++s) {
    const Wrench u = random_unit();
    const double v = h(u);
    if (v < best) best = v, bu = u;
  }
  for (double step = 0.3; step > 1e-7; step *= 0.7) {
    for (int s = 0; s < 200; ++s) {
      const Wrench u = (bu + step * random_unit()).normalized();
      const double v = h(u);
      if (v < best) best = v, bu = u;
    }
  }
  return best;
}

TEST(GraspQuality, KnownHulls) {
  std::vector<Wrench> cross;
  for (int k = 0; k < 6; ++k)
    for (double s : {1.0, -1.0}) cross.push_back(s * Wrench::Unit(k));
  const WrenchQuality c = QualityOfWrenches(cross);
  EXPECT_TRUE(c.force_closure);
  EXPECT_NEAR(c.epsilon, 1 / std::sqrt(6.0), 1e-12);  // the cross-polytope's facet distance
  std::vector<Wrench> cube;
  for (int m = 0; m < 64; ++m) {
    Wrench x;
    for (int k = 0; k < 6; ++k) x[k] = (m >> k & 1) ? 1 : -1;
    cube.push_back(x);
  }
  EXPECT_NEAR(QualityOfWrenches(cube).epsilon, 1.0, 1e-12);
  std::vector<Wrench> shifted = cross;
  for (auto& x : shifted) x[0] += 2;  // the origin outside
  EXPECT_FALSE(QualityOfWrenches(shifted).force_closure);
  EXPECT_EQ(QualityOfWrenches(shifted).epsilon, 0.0);
  std::vector<Wrench> flat = cross;
  for (auto& x : flat) x[5] = 0;  // spans 5-D only
  EXPECT_FALSE(QualityOfWrenches(flat).force_closure);
}

std::vector<Vector3d> Equatorial(int n, double r) {
  std::vector<Vector3d> p;
  for (int i = 0; i < n; ++i)
    p.emplace_back(r * std::cos(2 * M_PI * i / n), r * std::sin(2 * M_PI * i / n), 0);
  return p;
}

TEST(GraspQuality, SphereGraspsAndAnIndependentEpsilon) {
  const double r = 0.05;
  auto inward = [](const std::vector<Vector3d>& p) {
    std::vector<Vector3d> n;
    for (const auto& x : p) n.push_back(-x.normalized());
    return n;
  };
  const auto tri = Equatorial(3, r);
  QualityOptions o;  // mu 0.5, 8 edges
  const auto w = ContactWrenches(tri, inward(tri), Vector3d::Zero(), r, o);
  EXPECT_EQ(w.size(), 24u);
  const WrenchQuality q = QualityOfWrenches(w);
  ASSERT_TRUE(q.force_closure);
  const double independent = SupportMinimum(w);
  EXPECT_LE(q.epsilon, independent + 1e-9);
  EXPECT_NEAR(q.epsilon, independent, 0.02 * independent);
  // Frictionless: no force closure with 3 contacts.
  QualityOptions frictionless = o;
  frictionless.mu = 0;
  EXPECT_FALSE(
      QualityOfWrenches(ContactWrenches(tri, inward(tri), Vector3d::Zero(), r, frictionless))
          .force_closure);
  // Two antipodal contacts cannot resist a torque about their axis.
  const auto two = Equatorial(2, r);
  EXPECT_FALSE(
      QualityOfWrenches(ContactWrenches(two, inward(two), Vector3d::Zero(), r, o)).force_closure);
  // More friction, better grasp.
  QualityOptions grippy = o;
  grippy.mu = 1.0;
  EXPECT_GT(
      QualityOfWrenches(ContactWrenches(tri, inward(tri), Vector3d::Zero(), r, grippy)).epsilon,
      q.epsilon);
  o.cone_edges = 2;
  VISGRASP_EXPECT_THROW_MESSAGE(ContactWrenches(tri, inward(tri), Vector3d::Zero(), r, o),
                                "QualityOptions.cone_edges = 2: must be >= 3");
}

// QualityOfWrenches takes qhull's hull without merging (fast) and falls back to the merged one
// on a precision error: force closure and epsilon must be the merged hull's, to rounding, on
// planar grasps of 3-5 contacts (4 and 8 edges, narrowed friction), nearly planar, with normals
// off the centre, and with two nearly coincident contacts (where the unmerged hull fails).
TEST(GraspQuality, TheUnmergedHullGivesTheMergedHullsEpsilon) {
  std::mt19937 rng(3);
  std::normal_distribution<double> g;
  std::uniform_real_distribution<double> u(0, 1);
  int closures = 0;
  for (int trial = 0; trial < 240; ++trial) {
    const int nf = 3 + trial % 3, kind = (trial / 3) % 4;
    const Vector3d pn = Vector3d(g(rng), g(rng), g(rng)).normalized();
    const Vector3d a1 = pn.unitOrthogonal(), a2 = pn.cross(a1);
    std::vector<Vector3d> p, n;
    for (int i = 0; i < nf; ++i) {
      const double a = 2 * M_PI * i / nf + 0.1 * g(rng), r = 0.03 + 0.03 * u(rng);
      Vector3d x = r * (std::cos(a) * a1 + std::sin(a) * a2) + 0.002 * g(rng) * pn;
      Vector3d normal = -x.normalized();
      if (kind == 1) normal = (normal + 0.5 * Vector3d(g(rng), g(rng), g(rng))).normalized();
      if (kind == 2 && i == 1) {
        x = p[0] + 1e-6 * Vector3d(g(rng), g(rng), g(rng));
        normal = n[0];
      }
      if (kind == 3) x -= x.dot(pn) * pn;  // exactly planar
      p.push_back(x);
      n.push_back(normal);
    }
    QualityOptions o;
    o.cone_edges = trial % 2 ? 8 : 4;
    std::vector<double> mu(static_cast<size_t>(nf));
    for (auto& m : mu) m = 0.2 + 0.3 * u(rng);
    const auto w = ContactWrenches(p, n, Vector3d(0.003 * g(rng), 0, 0), 0.06, mu, o);
    const WrenchQuality q = QualityOfWrenches(w);
    std::vector<double> coords;
    for (const auto& x : w) coords.insert(coords.end(), x.data(), x.data() + 6);
    internal::Qhull merged(6, coords, "Qt");
    ASSERT_TRUE(merged.ok()) << "trial " << trial;
    double eps = std::numeric_limits<double>::infinity();
    qhT* qh = merged.qh();
    facetT* facet;
    FORALLfacets { eps = std::min(eps, -facet->offset); }
    EXPECT_EQ(q.force_closure, eps > 1e-12) << "trial " << trial << " kind " << kind;
    if (q.force_closure) {
      ++closures;
      EXPECT_NEAR(q.epsilon, eps, 1e-11 * eps) << "trial " << trial << " kind " << kind;
    }
  }
  EXPECT_GT(closures, 150);
}

TEST(GraspQuality, FingertipsCloseOntoTheTrueSurface) {
  const scene::Object sphere = scene::MakeProceduralObject("sphere");
  const Vector3d c = mesh::SolidCentreOfMass(sphere.mesh);
  double r = 0;
  for (const auto& v : sphere.mesh.vertices) r = std::max(r, (v - c).norm());
  std::vector<Vector3d> start, dir;
  for (const auto& p : Equatorial(3, r + 0.02)) {
    start.push_back(c + p);
    dir.push_back(-p.normalized());
  }
  const TrueGrasp g = EvaluateOnTruth(sphere.mesh, start, dir, 0.05);
  ASSERT_TRUE(g.all_hit);
  for (size_t i = 0; i < 3; ++i) {
    EXPECT_NEAR((g.positions[i] - c).norm(), r, 0.002);  // the mesh's chordal error
    EXPECT_GT(g.normals[i].dot((g.positions[i] - c).normalized()), 0.99);
  }
  EXPECT_NEAR(g.rho_m, r, 1e-9);
  EXPECT_TRUE(g.quality.force_closure);
  // A finger aimed past the object misses: no force closure.
  dir[1] = Vector3d::UnitZ();
  const TrueGrasp miss = EvaluateOnTruth(sphere.mesh, start, dir, 0.05);
  EXPECT_FALSE(miss.all_hit);
  EXPECT_FALSE(miss.quality.force_closure);
}

}  // namespace
}  // namespace visgrasp::eval
