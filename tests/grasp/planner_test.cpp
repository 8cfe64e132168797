#include "visgrasp/grasp/planner.hpp"

#include <gtest/gtest.h>

#include "visgrasp/recon/preshape.hpp"

namespace visgrasp::grasp {
namespace {

// The analytic surface of an ellipsoid as a snapshot (a 36 x 36 grid, as DESIGN.md's probe).
recon::Snapshot EllipsoidSnapshot(const Eigen::Vector3d& semi,
                                  const Eigen::Matrix3d& R = Eigen::Matrix3d::Identity()) {
  recon::Ellipsoid e;
  e.centre = Eigen::Vector3d(0, 0, 0.1);
  e.axes = R;
  e.semi_axes = semi;
  recon::Snapshot s;
  s.grid.parallels = s.grid.meridians = 36;
  s.positions = recon::GridOnEllipsoid(s.grid, e);
  s.centre_of_mass = e.centre;
  s.normals = recon::GridNormals(s.grid, s.positions, e.centre);
  return s;
}

SnapshotPlan Plan(const recon::Snapshot& s, int fingers, double k_cm,
                  const Eigen::Vector3d& offset_dir) {
  // Start from an equilateral-ish ring tilted off the section, away from the centre of mass.
  std::vector<Eigen::Vector3d> start;
  for (int i = 0; i < fingers; ++i) {
    const double a = 2 * M_PI * i / fingers + 0.3;
    Eigen::Vector3d d(0.3 * offset_dir.x() + std::cos(a), std::sin(a), 0.5 * offset_dir.z());
    start.push_back(s.centre_of_mass + 0.2 * d.normalized());
  }
  PlannerOptions o;
  o.k_cm = k_cm;
  PlannerState st = InitialState(s, start, Eigen::Vector3d::UnitZ(), o);
  return PlanOnSnapshot(s, st, o);
}

TEST(Planner, SphereAndEllipsoidReachAnEquilateralGraspThroughTheCentreOfMass) {
  const recon::Snapshot sphere = EllipsoidSnapshot({0.05, 0.05, 0.05});
  const recon::Snapshot ellipsoid = EllipsoidSnapshot({0.045, 0.025, 0.02});
  for (int fingers : {3, 4}) {
    for (const auto* s : {&sphere, &ellipsoid}) {
      const SnapshotPlan plan = Plan(*s, fingers, 1.0, Eigen::Vector3d(0.2, 0, 0.3));
      EXPECT_TRUE(plan.converged) << fingers << " fingers, max force " << plan.max_force;
      EXPECT_LE(plan.metrics.equilateral_error_deg, 1.0) << fingers;
      EXPECT_LE(plan.metrics.com_plane_distance_m, 0.001) << fingers;
      EXPECT_LE(plan.metrics.coplanarity_m, 0.001) << fingers;
    }
  }
}

TEST(Planner, TheCentreOfMassForceMovesThePlaneAndOnlyIt) {
  // A centre of mass 6 mm above the largest section (a heavier top): with k_cm = 1 the plane
  // goes through it; with k_cm = 0 the area force keeps the largest section.
  recon::Snapshot ellipsoid = EllipsoidSnapshot({0.045, 0.025, 0.02});
  ellipsoid.centre_of_mass += Eigen::Vector3d(0, 0, 0.006);
  const SnapshotPlan with = Plan(ellipsoid, 3, 1.0, Eigen::Vector3d(0.2, 0, 0.3));
  const SnapshotPlan without = Plan(ellipsoid, 3, 0.0, Eigen::Vector3d(0.2, 0, 0.3));
  EXPECT_TRUE(with.converged);
  EXPECT_TRUE(without.converged);
  EXPECT_LE(with.metrics.com_plane_distance_m, 0.001);
  EXPECT_GT(without.metrics.com_plane_distance_m, 0.004);
  EXPECT_GT(without.metrics.polygon_area_m2, with.metrics.polygon_area_m2);
}

TEST(Planner, MeasureGraspOfAnExactTriangle) {
  std::vector<Eigen::Vector3d> p;
  for (int i = 0; i < 3; ++i)
    p.emplace_back(0.04 * std::cos(2 * M_PI * i / 3), 0.04 * std::sin(2 * M_PI * i / 3), 0.1);
  const GraspMetrics m = MeasureGrasp(p, {0, 0, 0.103}, Eigen::Vector3d::UnitZ());
  EXPECT_NEAR(m.equilateral_error_deg, 0, 1e-9);
  EXPECT_NEAR(m.com_plane_distance_m, 0.003, 1e-12);
  EXPECT_NEAR(m.polygon_area_m2, 3 * std::sqrt(3.0) / 4 * 0.04 * 0.04, 1e-12);
}

}  // namespace
}  // namespace visgrasp::grasp
