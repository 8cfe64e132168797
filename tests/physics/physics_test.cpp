#include "visgrasp/physics/physics.hpp"

#include <gtest/gtest.h>

#include "test_support.hpp"
#include "visgrasp/core/error.hpp"
#include "visgrasp/scene/objects.hpp"

namespace visgrasp::physics {
namespace {

using Eigen::Vector3d;

const Vector3d kCentre(0, 0, 0.03);
const Vector3d kHalf(0.03, 0.03, 0.03);

// Two fingertips pressing opposite faces of a 6 cm box through its centre: 3 N each with mu 0.5
// resist 3 N along the faces (more than the 1 N disturbance) and the squeeze itself along the
// line; the box moves well under the 2 cm limit in all six directions.
TEST(Physics, AnAntipodalGraspOfABoxHolds) {
  const mesh::TriangleMesh box = testing::BoxMesh(kHalf, kCentre);
  const PhysicsResult r =
      SimulateGrasp(box, {kCentre + Vector3d(0.03, 0, 0), kCentre - Vector3d(0.03, 0, 0)},
                    {Vector3d::UnitX(), -Vector3d::UnitX()});
  EXPECT_EQ(r.verdict, PhysicsVerdict::kHeld) << r.reason;
  ASSERT_EQ(r.directions.size(), 6u);
  for (const auto& d : r.directions) {
    EXPECT_TRUE(d.held) << d.axis;
    EXPECT_LT(d.translation_m, 0.005) << d.axis;
    EXPECT_LT(d.rotation_deg, 5.0) << d.axis;
  }
  EXPECT_LE(r.initial_penetration_m, 1e-3);
  EXPECT_EQ(r.hulls, 1);  // a box is convex
  EXPECT_LE(r.hull_mean_distance_m, 1e-3);
  EXPECT_DOUBLE_EQ(r.mu, 0.5);
  EXPECT_DOUBLE_EQ(r.mass_kg, 0.1);
}

// Every fingertip on one face pushes the box away: it leaves in some direction.
TEST(Physics, FingersAllOnOneSideDoNotHold) {
  const mesh::TriangleMesh box = testing::BoxMesh(kHalf, kCentre);
  const std::vector<Vector3d> contacts = {kCentre + Vector3d(0.03, 0.015, 0),
                                          kCentre + Vector3d(0.03, -0.015, 0.01),
                                          kCentre + Vector3d(0.03, 0, -0.015)};
  const PhysicsResult r = SimulateGrasp(box, contacts, std::vector<Vector3d>(3, Vector3d::UnitX()));
  EXPECT_EQ(r.verdict, PhysicsVerdict::kDropped);
  EXPECT_FALSE(r.reason.empty());
  bool lost = false;
  for (const auto& d : r.directions) lost = lost || !d.held;
  EXPECT_TRUE(lost);
}

// Without friction an antipodal pair cannot resist a force along the faces.
TEST(Physics, WithoutFrictionTheBoxSlipsOut) {
  const mesh::TriangleMesh box = testing::BoxMesh(kHalf, kCentre);
  PhysicsOptions o;
  o.mu = 0;
  o.torsional_m = 0;
  const PhysicsResult r =
      SimulateGrasp(box, {kCentre + Vector3d(0.03, 0, 0), kCentre - Vector3d(0.03, 0, 0)},
                    {Vector3d::UnitX(), -Vector3d::UnitX()}, o);
  EXPECT_EQ(r.verdict, PhysicsVerdict::kDropped);
  for (const auto& d : r.directions)
    if (d.axis == "+y" || d.axis == "-z") {
      EXPECT_FALSE(d.held) << d.axis;
    }
}

// Contacts 1 cm inside the box: the fingertip spheres start 1 cm deep, over the 3 mm limit.
TEST(Physics, ContactsInsideTheObjectFailOnPenetration) {
  const mesh::TriangleMesh box = testing::BoxMesh(kHalf, kCentre);
  const PhysicsResult r =
      SimulateGrasp(box, {kCentre + Vector3d(0.02, 0, 0), kCentre - Vector3d(0.02, 0, 0)},
                    {Vector3d::UnitX(), -Vector3d::UnitX()});
  EXPECT_EQ(r.verdict, PhysicsVerdict::kPenetration);
  EXPECT_NEAR(r.initial_penetration_m, 0.01, 1.5e-3);
  EXPECT_TRUE(r.directions.empty());
}

// Each fingertip is a sphere of its own radius: placed touching at its contact (its centre one
// radius out along the normal), neither starts inside the box, and the radii are reported.
TEST(Physics, EachFingertipHasItsOwnRadius) {
  const mesh::TriangleMesh box = testing::BoxMesh(kHalf, kCentre);
  const PhysicsResult r =
      SimulateGrasp(box, {kCentre + Vector3d(0.03, 0, 0), kCentre - Vector3d(0.03, 0, 0)},
                    {Vector3d::UnitX(), -Vector3d::UnitX()}, {}, {0.004, 0.012});
  EXPECT_EQ(r.verdict, PhysicsVerdict::kHeld) << r.reason;
  EXPECT_EQ(r.tip_radii_m, (std::vector<double>{0.004, 0.012}));
  EXPECT_LE(r.initial_penetration_m, 1e-3);
  const PhysicsResult d = SimulateGrasp(box, {kCentre}, {Vector3d::UnitX()});
  EXPECT_EQ(d.tip_radii_m, std::vector<double>{PhysicsOptions{}.tip_radius_m});
}

// The lift-and-shake in the hand's frame. 0.1 kg: gravity and the shake's 3.2 m/s^2 load the
// grip with 1.3 N at most, under the 3 N that two 3 N squeezes with mu 0.5 resist: it holds,
// sagging by millimetres. 1 kg: 9.8 N of weight is over those 3 N, and the box slides out while
// hanging, though it resisted pushes of 0.1 N.
TEST(Physics, TheLiftAndShakeHoldsALightBoxAndDropsAHeavyOne) {
  const mesh::TriangleMesh box = testing::BoxMesh(kHalf, kCentre);
  const std::vector<Vector3d> c = {kCentre + Vector3d(0.03, 0, 0), kCentre - Vector3d(0.03, 0, 0)};
  const std::vector<Vector3d> n = {Vector3d::UnitX(), -Vector3d::UnitX()};
  PhysicsOptions o;
  o.shake = true;
  const PhysicsResult light = SimulateGrasp(box, c, n, o);
  EXPECT_EQ(light.verdict, PhysicsVerdict::kHeld) << light.reason;
  ASSERT_TRUE(light.shake.has_value());
  EXPECT_TRUE(light.shake->held);
  EXPECT_LT(light.shake->translation_m, 0.005);
  EXPECT_LT(light.shake->rotation_deg, 5.0);
  o.mass_kg = 1;
  o.disturbance_n = 0.1;
  const PhysicsResult heavy = SimulateGrasp(box, c, n, o);
  EXPECT_EQ(heavy.verdict, PhysicsVerdict::kDropped);
  ASSERT_EQ(heavy.directions.size(), 6u);
  for (const auto& d : heavy.directions) EXPECT_TRUE(d.held) << d.axis;
  ASSERT_TRUE(heavy.shake.has_value());
  EXPECT_FALSE(heavy.shake->held);
  EXPECT_EQ(heavy.shake->failed_in, "hanging");
  EXPECT_GE(heavy.shake->translation_m, o.max_translation_m);
  EXPECT_NE(heavy.reason.find("hanging"), std::string::npos) << heavy.reason;
  EXPECT_FALSE(SimulateGrasp(box, c, n).shake.has_value());  // off by default
}

// The guarded close: contacts planned 1 cm out from the faces (the reconstruction a little
// off the true object) are met 1 cm past the planned grasp, within the 2 cm overshoot, and the
// grasp holds; a fingertip whose line passes 2 cm over the box closes on nothing.
TEST(Physics, TheFingertipsCloseUntilTheyTouch) {
  const mesh::TriangleMesh box = testing::BoxMesh(kHalf, kCentre);
  const PhysicsResult out =
      SimulateGrasp(box, {kCentre + Vector3d(0.04, 0, 0), kCentre - Vector3d(0.04, 0, 0)},
                    {Vector3d::UnitX(), -Vector3d::UnitX()});
  EXPECT_EQ(out.verdict, PhysicsVerdict::kHeld) << out.reason;
  EXPECT_LT(out.squeeze_translation_m, 0.002);
  const PhysicsResult over =
      SimulateGrasp(box, {kCentre + Vector3d(0.03, 0, 0), kCentre + Vector3d(-0.03, 0, 0.05)},
                    {Vector3d::UnitX(), -Vector3d::UnitX()});
  EXPECT_EQ(over.verdict, PhysicsVerdict::kDropped);
  EXPECT_NE(over.reason.find("fingertip 1 closes"), std::string::npos) << over.reason;
  EXPECT_TRUE(over.directions.empty());
}

TEST(Physics, TheSameInputGivesTheSameVerdictAndNumbers) {
  const mesh::TriangleMesh box = testing::BoxMesh(kHalf, kCentre);
  const std::vector<Vector3d> c = {kCentre + Vector3d(0.03, 0.01, 0),
                                   kCentre - Vector3d(0.03, 0, 0.005)};
  const std::vector<Vector3d> n = {Vector3d::UnitX(), -Vector3d::UnitX()};
  const PhysicsResult a = SimulateGrasp(box, c, n), b = SimulateGrasp(box, c, n);
  EXPECT_EQ(a.verdict, b.verdict);
  ASSERT_EQ(a.directions.size(), b.directions.size());
  for (size_t k = 0; k < a.directions.size(); ++k) {
    EXPECT_EQ(a.directions[k].translation_m, b.directions[k].translation_m);
    EXPECT_EQ(a.directions[k].rotation_deg, b.directions[k].rotation_deg);
  }
  EXPECT_EQ(a.squeeze_translation_m, b.squeeze_translation_m);
}

// A torus is not convex: V-HACD's pieces follow it (mean vertex distance under 2 mm), where one
// hull would fill its hole; the second call comes from the cache.
TEST(Physics, ATorusIsDecomposedIntoPiecesThatFollowIt) {
  const scene::Object torus = scene::MakeProceduralObject("torus");
  DecompositionOptions o;
  o.resolution = 20000;  // coarser than the default: a test's time
  const ConvexDecomposition d = Decompose(torus.mesh, o);
  EXPECT_GT(d.hulls.size(), 4u);
  EXPECT_LE(d.hulls.size(), static_cast<size_t>(o.max_hulls));
  EXPECT_LT(d.mean_distance_m, 2e-3);
  EXPECT_FALSE(d.cached);
  const ConvexDecomposition again = Decompose(torus.mesh, o);
  EXPECT_TRUE(again.cached);
  EXPECT_EQ(again.hulls.size(), d.hulls.size());
  DecompositionOptions one = o;
  one.max_hulls = 1;
  const ConvexDecomposition single = Decompose(torus.mesh, one);
  EXPECT_EQ(single.hulls.size(), 1u);
  EXPECT_GT(single.mean_distance_m, 2 * d.mean_distance_m);
  EXPECT_GT(single.max_distance_m, d.max_distance_m);
}

TEST(Physics, BadInputIsNamed) {
  const mesh::TriangleMesh box = testing::BoxMesh(kHalf, kCentre);
  VISGRASP_EXPECT_ERROR(SimulateGrasp(box, {kCentre}, {}), core::ErrorKind::kInvalidInput,
                        "SimulateGrasp.normals = 0: must be one per contact");
  PhysicsOptions heavy;
  heavy.mass_kg = -1;
  VISGRASP_EXPECT_ERROR(SimulateGrasp(box, {kCentre}, {Vector3d::UnitX()}, heavy),
                        core::ErrorKind::kInvalidInput, "PhysicsOptions.mass_kg = -1: must be > 0");
  VISGRASP_EXPECT_ERROR(SimulateGrasp(box, {kCentre}, {Vector3d::UnitX()}, {}, {0.0}),
                        core::ErrorKind::kInvalidInput,
                        "SimulateGrasp.tip_radii = 0: must be > 0 m");
  PhysicsOptions shake;
  shake.shake_hz = 0;
  VISGRASP_EXPECT_ERROR(SimulateGrasp(box, {kCentre}, {Vector3d::UnitX()}, shake),
                        core::ErrorKind::kInvalidInput, "PhysicsOptions.shake_hz = 0: must be > 0");
  // Bounded work: a phase of an hour, or a step so small that the simulation takes 1e7 steps.
  PhysicsOptions hour;
  hour.settle_s = 3600;
  VISGRASP_EXPECT_ERROR(SimulateGrasp(box, {kCentre}, {Vector3d::UnitX()}, hour),
                        core::ErrorKind::kInvalidInput,
                        "PhysicsOptions.settle_s = 3600: must be at most 60 s of simulated time");
  PhysicsOptions tiny;
  tiny.timestep_s = 1e-9;
  VISGRASP_EXPECT_ERROR(SimulateGrasp(box, {kCentre}, {Vector3d::UnitX()}, tiny),
                        core::ErrorKind::kInvalidInput,
                        "PhysicsOptions.timestep_s = 1e-09: gives more than 1e7 steps");
  VISGRASP_EXPECT_ERROR(Decompose(mesh::TriangleMesh{}), core::ErrorKind::kInvalidInput,
                        "nothing to decompose");
}

}  // namespace
}  // namespace visgrasp::physics
