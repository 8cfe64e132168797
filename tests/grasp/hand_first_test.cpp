#include "visgrasp/grasp/hand_first.hpp"

#include <gtest/gtest.h>

#include "test_support.hpp"

#include "visgrasp/core/error.hpp"
#include "visgrasp/grasp/planner.hpp"
#include "visgrasp/mesh/distance.hpp"
#include "visgrasp/recon/preshape.hpp"
#include "visgrasp/recon/surface.hpp"

namespace visgrasp::grasp {
namespace {

using Eigen::Vector3d;

// A sphere of radius r centred r + lift above the table z = 0, as a 36 x 36 snapshot.
recon::Snapshot SphereSnapshot(double r, double lift) {
  recon::Ellipsoid e;
  e.centre = Vector3d(0, 0, r + lift);
  e.axes = Eigen::Matrix3d::Identity();
  e.semi_axes = Vector3d::Constant(r);
  recon::Snapshot s;
  s.grid.parallels = s.grid.meridians = 36;
  s.positions = recon::GridOnEllipsoid(s.grid, e);
  s.centre_of_mass = e.centre;
  s.normals = recon::GridNormals(s.grid, s.positions, e.centre);
  s.final = true;
  return s;
}

const std::vector<Vector3d> kAxes = {Vector3d::UnitX(), Vector3d::UnitY(), Vector3d::UnitZ()};
const Eigen::Vector4d kTable(0, 0, 1, 0);

// A segment through a 48-sided prism of radius 3 cm (a vertex on +x) meets it 7 cm in, where
// the side's normal is +x; one that stops short meets nothing; one from inside meets the wall
// with its normal along the way out.
TEST(MeshDistance, FirstHitOnASegment) {
  const mesh::MeshDistance prism(testing::Prism(0.03, 0.1));
  const Vector3d a(0.1, 0, 0.05);
  const mesh::RayHit h = prism.FirstHit(a, Vector3d(-0.1, 0, 0.05));
  ASSERT_TRUE(h.hit);
  EXPECT_NEAR(h.distance, 0.07, 1e-9);
  EXPECT_NEAR((h.point - Vector3d(0.03, 0, 0.05)).norm(), 0, 1e-9);
  EXPECT_GT(h.normal.x(), std::cos(M_PI / 48) - 1e-9);
  EXPECT_FALSE(prism.FirstHit(a, Vector3d(0.05, 0, 0.05)).hit);
  const mesh::RayHit out = prism.FirstHit(Vector3d(0, 0, 0.05), Vector3d(0, 0.1, 0.05));
  ASSERT_TRUE(out.hit);
  EXPECT_GT(out.normal.y(), 0.99);
  // A point segment meets nothing.
  EXPECT_FALSE(prism.FirstHit(a, a).hit);
}

// Points 0.3 mm off a 5 cm sphere (a fingertip at its contact) project onto its bilinear patches
// within their 0.25 mm chord error of the sphere (cells up to 10 x 3.1 degrees) and on the point's
// own ray to 0.6 mm; points 1 cm off, whose nearest patch point is often a grid node (the patches
// meet in creases), no farther than the node NearestContact gives. Away from the grid's poles (on
// the major axis, here x): the caps within 19 degrees of them have no grid coordinates.
TEST(Planner, ProjectContactLandsOnTheSurfaceUnderThePoint) {
  const recon::Snapshot s = SphereSnapshot(0.05, 0);
  const Vector3d c = s.centre_of_mass;
  int tested = 0;
  for (int k = 0; k < 60; ++k) {
    const double z = -0.95 + 1.9 * (k + 0.5) / 60, phi = 2.4 * k;
    const Vector3d d(std::sqrt(1 - z * z) * std::cos(phi), std::sqrt(1 - z * z) * std::sin(phi), z);
    if (std::abs(d.x()) > std::cos(25 * M_PI / 180)) continue;
    ++tested;
    const Vector3d near = c + 0.0497 * d;
    const ContactFrame f = EvaluateContact(s, ProjectContact(s, near));
    EXPECT_NEAR((f.position - c).norm(), 0.05, 0.00025) << k;
    EXPECT_LT((f.position - c - 0.05 * d).norm(), 0.0006) << k;
    const Vector3d far = c + 0.06 * d;
    EXPECT_LE((EvaluateContact(s, ProjectContact(s, far)).position - far).norm(),
              (EvaluateContact(s, NearestContact(s, far)).position - far).norm())
        << k;
  }
  EXPECT_GT(tested, 40);
}

// radial3's fingers close from open to closed with their fingertips curling back towards the
// palm: each closed fingertip nearer the palm box's centre than its open one, every posture
// inside the joint limits, the path's fingertips the forward kinematics of its postures.
TEST(HandFirst, ClosingPathsCurlTowardsThePalm) {
  const hand::HandModel h = hand::LoadHandByName("radial3");
  const std::vector<int> fingers = hand::ChooseFingers(h, 3);
  const std::vector<FingerClosingPath> paths = FingerClosingPaths(h, fingers, 16);
  ASSERT_EQ(paths.size(), 3u);
  hand::HandData d(h);
  for (const FingerClosingPath& p : paths) {
    const hand::Finger& f = h.fingers[static_cast<size_t>(p.finger)];
    ASSERT_EQ(p.tips.size(), 17u);
    EXPECT_LT((p.tips.back() - h.palm.centre).norm(), (p.tips.front() - h.palm.centre).norm());
    for (int j = 0; j < f.dofs(); ++j) {
      EXPECT_GE(std::min(p.q_open[j], p.q_closed[j]), f.Lower()[j] - 1e-12);
      EXPECT_LE(std::max(p.q_open[j], p.q_closed[j]), f.Upper()[j] + 1e-12);
    }
    EXPECT_NEAR((hand::FingertipPosition(h, d, p.finger, p.At(0.5)) - p.tips[8]).norm(), 0, 1e-12);
  }
}

// Three one-joint fingers (hinges 4.5 cm from the palm's centre, 7 cm links) closed around a
// 3 cm sphere on the table: every grasp's fingertips land on the sphere (within the patches'
// 0.25 mm chord error) at the postures found (to 0.2 mm), above the table, each finger on its
// own arc; the best is in force closure with the cones narrowed and passes the hand's whole
// check at its placement, which no floating contact of the paper's planner would (a one-joint
// fingertip reaches only its arc). The same grasps with one thread and with three (a *Threads
// suite: ThreadSanitizer runs it, make tsan).
TEST(HandFirstThreads, OneJointFingersCloseOntoASphere) {
  std::string xml =
      "<robot name='claw'><link name='palm'><collision><origin xyz='0 0 -0.005'/><geometry>"
      "<box size='0.1 0.1 0.01'/></geometry></collision></link>";
  for (int k = 0; k < 3; ++k) {
    const double a = 2 * M_PI * k / 3;
    const std::string n = std::string("f").append(std::to_string(k));
    xml += "<link name='" + n + "1'><collision><origin xyz='0 0 0.035'/><geometry>" +
           "<cylinder radius='0.006' length='0.06'/></geometry></collision></link>" +
           "<link name='" + n + "tip'><collision><geometry><sphere radius='0.007'/></geometry>" +
           "</collision></link><joint name='" + n +
           "j' type='revolute'><parent link='palm'/><child link='" + n + "1'/><origin xyz='" +
           std::to_string(0.045 * std::cos(a)) + " " + std::to_string(0.045 * std::sin(a)) +
           " 0' rpy='0 0 " + std::to_string(a) +
           "'/><axis xyz='0 1 0'/><limit lower='-1.2' upper='0.3' effort='1' velocity='1'/>" +
           "</joint><joint name='" + n + "t' type='fixed'><parent link='" + n +
           "1'/><child link='" + n + "tip'/><origin xyz='0 0 0.07'/></joint>";
  }
  xml += "</robot>";
  const hand::HandModel h = hand::LoadHandFromString(xml, "claw.urdf");
  ASSERT_EQ(h.size(), 3u);
  const double r = 0.03;
  const recon::Snapshot s = SphereSnapshot(r, 0.001);
  const mesh::MeshDistance object(recon::GridMesh(s.grid, s.positions));
  SearchOptions search;
  search.threads = 1;
  const std::vector<ClosedGrasp> one =
      CloseHandGrasps(s, object, h, 3, kAxes, kTable, nullptr, {}, search, {}, {});
  search.threads = 3;
  const std::vector<ClosedGrasp> three =
      CloseHandGrasps(s, object, h, 3, kAxes, kTable, nullptr, {}, search, {}, {});
  ASSERT_FALSE(one.empty());
  ASSERT_EQ(one.size(), three.size());
  hand::HandData d(h);
  for (size_t g = 0; g < one.size(); ++g) {
    const ClosedGrasp& c = one[g];
    ASSERT_EQ(c.points.size(), 3u);
    for (size_t k = 0; k < 3; ++k) {
      EXPECT_EQ(c.points[k], three[g].points[k]) << g;
      EXPECT_NEAR((c.points[k] - s.centre_of_mass).norm(), r, 0.00025) << g << " " << k;
      EXPECT_GT(c.normals[k].dot((c.points[k] - s.centre_of_mass).normalized()), 0.99);
      const int f = c.placement.fingers[k];
      const Vector3d tip = c.placement.T_world_palm * hand::FingertipPosition(h, d, f, c.q[k]);
      EXPECT_LT((tip - c.points[k]).norm(), 2e-4) << g << " " << k;
      // On its arc: 7 cm from its hinge.
      const Vector3d hinge = c.placement.T_world_palm * h.fingers[static_cast<size_t>(f)].base_palm;
      EXPECT_NEAR((c.points[k] - hinge).norm(), 0.07, 2e-4) << g << " " << k;
      EXPECT_GE(c.points[k].z(), SearchOptions{}.table_clearance_m);
    }
  }
  EXPECT_TRUE(one.front().score.force_closure);
  // The fit traces the approach and the close on past the contact as the hand check does, so
  // every grasp kept passes the whole check at its placement, from its own postures, and the
  // check reaches each contact at the posture the closing found (to the IK's tolerance, 1 mm).
  for (size_t g = 0; g < one.size(); ++g) {
    const ClosedGrasp& c = one[g];
    HandBarrier b(h, 3, {}, kTable);
    b.SetPlacement(c.placement, &c.q);
    const HandCheck check = b.Check(c.points, c.normals, &object);
    EXPECT_TRUE(check.ok()) << g << ": reachable " << check.reachable << " limits "
                            << check.within_limits << " free " << check.collision_free << " closes "
                            << check.closes << " object " << check.object_penetration_m << " "
                            << check.object_penetration_part << " table "
                            << check.min_table_clearance_m << " palm " << check.min_palm_distance_m;
    ASSERT_EQ(check.closing.size(), 3u);
    for (size_t k = 0; k < 3; ++k) {
      ASSERT_TRUE(check.closing[k].contact_reached) << g << " " << k;
      const int f = c.placement.fingers[k];
      const Vector3d tip =
          c.placement.T_world_palm * hand::FingertipPosition(h, d, f, check.closing[k].q_contact);
      EXPECT_LT((tip - c.points[k]).norm(), 1e-3) << g << " " << k;
      EXPECT_GE(check.closing[k].approach_m, HandBarrierOptions{}.delta_f - 1e-3) << g << " " << k;
      EXPECT_GE(check.closing[k].overshoot_m, HandBarrierOptions{}.min_overshoot - 1e-4)
          << g << " " << k;
    }
  }
}

// Bad closing options are named.
TEST(HandFirst, BadOptionsAreNamed) {
  ClosingOptions o;
  o.rotations = 0;
  VISGRASP_EXPECT_ERROR(o.Validate(), core::ErrorKind::kInvalidInput, "rotations");
  o = {};
  o.standoff_m = -0.01;
  VISGRASP_EXPECT_ERROR(o.Validate(), core::ErrorKind::kInvalidInput, "standoff_m");
  o = {};
  o.closing_segments = 1;
  VISGRASP_EXPECT_ERROR(o.Validate(), core::ErrorKind::kInvalidInput, "closing_segments");
  o = {};
  o.postures = 0;
  VISGRASP_EXPECT_ERROR(o.Validate(), core::ErrorKind::kInvalidInput, "postures");
  o = {};
  o.screened = -1;
  VISGRASP_EXPECT_ERROR(o.Validate(), core::ErrorKind::kInvalidInput, "screened");
}

}  // namespace
}  // namespace visgrasp::grasp
