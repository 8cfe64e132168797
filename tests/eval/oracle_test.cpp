// The oracle grasp: the best equilateral planar grasp through the true centre of mass, checked
// against members of the same family evaluated by the true-object closing (an independent ray
// caster), on a sphere and on boxes.
#include "visgrasp/eval/oracle.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "test_support.hpp"
#include "visgrasp/recon/preshape.hpp"

namespace visgrasp::eval {
namespace {

using Eigen::Vector3d;

const Eigen::Vector4d kTable(0, 0, 1, 0);  // z >= 0

mesh::TriangleMesh Sphere() {
  recon::Ellipsoid e;
  e.centre = Vector3d(0, 0, 0.05);
  e.semi_axes = Vector3d::Constant(0.05);
  return e.Mesh(48, 96);
}

mesh::TriangleMesh Box(const Vector3d& size) {
  std::vector<Vector3d> corners;
  for (int k = 0; k < 8; ++k)
    corners.emplace_back((k & 1 ? 0.5 : -0.5) * size.x(), (k & 2 ? 0.5 : -0.5) * size.y(),
                         (k & 4 ? 1.0 : 0.0) * size.z());
  return recon::ConvexHullMesh(corners);
}

// A member of the family closed onto the truth by eval::EvaluateOnTruth (brute-force rays).
TrueGrasp Member(const mesh::TriangleMesh& m, const Vector3d& normal, double rotation, int n_f) {
  const Vector3d com = mesh::SolidCentreOfMass(m);
  const Vector3d n = normal.normalized();
  const Vector3d ref = std::abs(n.z()) < 0.9 ? Vector3d::UnitZ() : Vector3d::UnitX();
  const Vector3d u = n.cross(ref).normalized(), v = n.cross(u);
  std::vector<Vector3d> start, dir;
  for (int k = 0; k < n_f; ++k) {
    const double a = rotation + 2 * M_PI * k / n_f;
    const Vector3d d = std::cos(a) * u + std::sin(a) * v;
    start.push_back(com + 0.5 * d);
    dir.push_back(-d);
  }
  return EvaluateOnTruth(m, start, dir, 0.5);
}

TEST(Oracle, ThreeContactsOnASphereAreAsGoodAsTheEquator) {
  const mesh::TriangleMesh sphere = Sphere();
  const OracleGrasp o = BestEquilateralGrasp(sphere, kTable);
  ASSERT_TRUE(o.found);
  EXPECT_TRUE(o.grasp.quality.force_closure);
  // Every plane through a sphere's centre gives the equator's grasp, up to the tessellation
  // (48 x 96 quads: facet normals up to about 2 degrees off radial, which move epsilon by a few
  // percent): at least the equator's, and not far above it.
  const TrueGrasp equator = Member(sphere, Vector3d::UnitZ(), 0.0, 3);
  ASSERT_TRUE(equator.quality.force_closure);
  EXPECT_GE(o.grasp.quality.epsilon, equator.quality.epsilon * (1 - 1e-9));
  EXPECT_LE(o.grasp.quality.epsilon, equator.quality.epsilon * 1.06);
  for (const auto& p : o.grasp.positions) {
    EXPECT_GE(p.z(), 0.005 - 1e-12);                              // above the table's clearance
    EXPECT_NEAR((p - Vector3d(0, 0, 0.05)).norm(), 0.05, 0.001);  // on the sphere
  }
  EXPECT_EQ(o.candidates >= 96 * 12, true);
}

TEST(Oracle, OnBoxesItBeatsEveryOtherMemberOfTheFamily) {
  for (const Vector3d& size : {Vector3d(0.10, 0.06, 0.04), Vector3d(0.05, 0.05, 0.15)}) {
    const mesh::TriangleMesh box = Box(size);
    for (int n_f : {3, 4}) {
      OracleOptions opt;
      opt.fingers = n_f;
      const OracleGrasp o = BestEquilateralGrasp(box, kTable, opt);
      ASSERT_TRUE(o.found);
      // The oracle's own grasp, closed by the independent caster: the same epsilon.
      const TrueGrasp again = Member(box, o.plane_normal, o.rotation_rad, n_f);
      EXPECT_NEAR(again.quality.epsilon, o.grasp.quality.epsilon, 1e-9);
      // 100 members of the family off the search grid: none better (beyond the refinement's
      // resolution, a fraction of a percent).
      double best_member = 0;
      for (int k = 0; k < 100; ++k) {
        const double z = std::fmod(0.618034 * k, 1.0);
        const double phi = 2.399963 * k;
        const Vector3d n(std::sqrt(1 - z * z) * std::cos(phi), std::sqrt(1 - z * z) * std::sin(phi),
                         z);
        const TrueGrasp g = Member(box, n, 0.37 * k, n_f);
        bool above = true;
        for (const auto& p : g.positions) above = above && p.z() >= 0.005;
        if (g.all_hit && above) best_member = std::max(best_member, g.quality.epsilon);
      }
      EXPECT_GE(o.grasp.quality.epsilon, 0.99 * best_member) << size.transpose() << " " << n_f;
      EXPECT_GT(o.grasp.quality.epsilon, 0.0);
      for (const auto& p : o.grasp.positions) EXPECT_GE(p.z(), 0.005 - 1e-12);
    }
  }
}

TEST(Oracle, BadOptionsAreNamed) {
  OracleOptions o;
  o.fingers = 1;
  VISGRASP_EXPECT_THROW_MESSAGE(BestEquilateralGrasp(Sphere(), kTable, o),
                                "OracleOptions.fingers = 1: must be in [2, 8]");
  VISGRASP_EXPECT_THROW_MESSAGE(BestEquilateralGrasp(mesh::TriangleMesh{}, kTable),
                                "truth = empty");
}

}  // namespace
}  // namespace visgrasp::eval
