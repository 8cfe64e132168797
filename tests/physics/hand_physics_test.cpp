// The full hand model of the physics simulation (SimulateHandGrasp through pipeline::SimulateHand):
// the shipped radial3 hand around an upright cylinder, its grasp checked by the planner's own
// hand check, then simulated with its URDF geometry on joint servos.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>
#include <thread>

#include "test_support.hpp"
#include "visgrasp/core/error.hpp"
#include "visgrasp/grasp/hand_barrier.hpp"
#include "visgrasp/mesh/mesh.hpp"
#include "visgrasp/physics/physics.hpp"
#include "visgrasp/pipeline/run.hpp"

namespace visgrasp::physics {
namespace {

using Eigen::Vector3d;

struct CanGrasp {
  hand::HandModel hand;
  struct {
    mesh::TriangleMesh mesh;
  } can;
  grasp::HandCheck check;
  std::vector<Vector3d> normals;
  double radius = 0;
};

// Three contacts 120 deg apart around the can at 60 % of its height, inward normals through its
// axis: a grasp that holds in every direction (three 3 N squeezes, mu 0.5, against 1 N).
CanGrasp Grasp(const hand::HandModel& h = hand::LoadHandByName("radial3")) {
  CanGrasp g;
  g.hand = h;
  g.can.mesh = testing::Prism(0.03, 0.1);
  const mesh::Box box = mesh::BoundingBox(g.can.mesh);
  g.radius = 0.25 * (box.Size().x() + box.Size().y());
  const Vector3d centre(0, 0, box.min.z() + 0.6 * box.Size().z());
  std::vector<Vector3d> positions;
  for (int k = 0; k < 3; ++k) {
    const double a = 2 * M_PI * k / 3;
    const Vector3d n(std::cos(a), std::sin(a), 0);
    positions.push_back(centre + g.radius * n);
    g.normals.push_back(n);
  }
  grasp::HandBarrier barrier(g.hand, 3);
  barrier.Place(positions, g.normals, Vector3d::UnitZ(), centre, true);
  g.check = barrier.Check(positions, g.normals);
  return g;
}

TEST(HandPhysics, TheWholeHandHoldsACanItsCheckSaysItCanGrasp) {
  const CanGrasp g = Grasp();
  ASSERT_TRUE(g.check.ok());
  PhysicsOptions o;
  o.shake = true;  // and the lift-and-shake: gravity and the shake load it with 1.3 N at most
  const PhysicsResult r = pipeline::SimulateHand(g.can.mesh, g.hand, g.check, g.normals, o);
  EXPECT_EQ(r.model, HandModelKind::kFull);
  EXPECT_EQ(r.verdict, PhysicsVerdict::kHeld) << r.reason;
  ASSERT_EQ(r.directions.size(), 6u);
  for (const auto& d : r.directions) {
    // Three 3 N squeezes, each resisting up to mu 3 N = 1.5 N tangentially: 1 N moves the can
    // by the contacts' compliance only (servo stiffness 1000 N/m: about a millimetre).
    EXPECT_LT(d.translation_m, 0.005) << d.axis;
    EXPECT_LT(d.rotation_deg, 5.0) << d.axis;
  }
  // Each finger met the can with one of its links, and nothing starts inside it.
  ASSERT_EQ(r.touched_links.size(), 3u);
  for (const auto& t : r.touched_links)
    EXPECT_NE(t.find("the link after joint"), std::string::npos);
  EXPECT_LE(r.initial_penetration_m, 1e-3);
  EXPECT_LT(r.squeeze_translation_m, 0.005);
  ASSERT_TRUE(r.shake.has_value());
  EXPECT_TRUE(r.shake->held) << r.shake->failed_in;
  EXPECT_LT(r.shake->translation_m, 0.005);
  EXPECT_LT(r.shake->rotation_deg, 5.0);
}

TEST(HandPhysics, WithoutFrictionTheCanSlipsOut) {
  const CanGrasp g = Grasp();
  ASSERT_TRUE(g.check.ok());
  PhysicsOptions o;
  o.mu = 0;
  const PhysicsResult r = pipeline::SimulateHand(g.can.mesh, g.hand, g.check, g.normals, o);
  EXPECT_FALSE(r.success()) << r.reason;
  // Along the axis nothing but friction resists: 1 N for 1 s moves 0.1 kg by 5 m unopposed.
  bool z_lost = false;
  for (const auto& d : r.directions) z_lost = z_lost || (d.axis[1] == 'z' && !d.held);
  EXPECT_TRUE(z_lost || r.directions.empty()) << r.reason;
}

TEST(HandPhysics, APalmInsideTheObjectIsAPenetration) {
  CanGrasp g = Grasp();
  // The palm's centre at the can's axis, 1 cm under its top: the palm disc is inside it.
  const mesh::Box box = mesh::BoundingBox(g.can.mesh);
  g.check.T_world_palm.translation() = Vector3d(0, 0, box.max.z() - 0.01);
  const PhysicsResult r = pipeline::SimulateHand(g.can.mesh, g.hand, g.check, g.normals, {});
  EXPECT_EQ(r.verdict, PhysicsVerdict::kPenetration) << r.reason;
  EXPECT_GT(r.initial_penetration_m, 0.003);
}

TEST(HandPhysics, AFingerThatCannotReachIsNotSimulated) {
  CanGrasp g = Grasp();
  g.check.closing[1].contact_reached = false;
  const PhysicsResult r = pipeline::SimulateHand(g.can.mesh, g.hand, g.check, g.normals, {});
  EXPECT_FALSE(r.success());
  EXPECT_NE(r.reason.find("cannot reach its contact: no simulation"), std::string::npos)
      << r.reason;
  EXPECT_TRUE(r.directions.empty());
}

TEST(HandPhysics, TheSameGraspTwiceGivesTheSameNumbers) {
  const CanGrasp g = Grasp();
  const PhysicsResult a = pipeline::SimulateHand(g.can.mesh, g.hand, g.check, g.normals, {});
  const PhysicsResult b = pipeline::SimulateHand(g.can.mesh, g.hand, g.check, g.normals, {});
  EXPECT_EQ(a.verdict, b.verdict);
  ASSERT_EQ(a.directions.size(), b.directions.size());
  for (size_t k = 0; k < a.directions.size(); ++k) {
    EXPECT_EQ(a.directions[k].translation_m, b.directions[k].translation_m);
    EXPECT_EQ(a.directions[k].rotation_deg, b.directions[k].rotation_deg);
  }
}

// radial3 with each distal joint coupled to the middle one (q3 = 0.8 q2 + 0.1, as a tendon does):
// the coupling is an equality constraint in the simulation, and the hand still holds the can.
TEST(HandPhysics, AHandWithMimicJointsHoldsTheCanToo) {
  const std::string source = hand::LoadHandByName("radial3").source;
  std::ifstream in(source);
  std::stringstream text;
  text << in.rdbuf();
  std::string urdf = text.str();
  for (const char* f : {"f0", "f1", "f2"}) {
    const std::string limit = "<limit lower=\"0.0\" upper=\"1.2\" effort=\"2\" velocity=\"3\"/>";
    const std::string joint = std::string("<joint name=\"") + f + "_flexion3\"";
    const size_t at = urdf.find(limit, urdf.find(joint));
    ASSERT_NE(at, std::string::npos);
    urdf.insert(at + limit.size(), std::string("<mimic joint=\"") + f +
                                       "_flexion2\" multiplier=\"0.8\" offset=\"0.1\"/>");
  }
  const hand::HandModel h = hand::LoadHandFromString(urdf, source);
  ASSERT_EQ(h.fingers[0].dofs(), 3);
  const CanGrasp g = Grasp(h);
  ASSERT_TRUE(g.check.ok());
  const PhysicsResult r = pipeline::SimulateHand(g.can.mesh, g.hand, g.check, g.normals, {});
  EXPECT_EQ(r.verdict, PhysicsVerdict::kHeld) << r.reason;
  for (const auto& d : r.directions) EXPECT_LT(d.translation_m, 0.005) << d.axis;
}

// A batch simulates its cases in several threads: the MuJoCo compiler's lock, the decomposition
// cache, cddlib's lock (the balanced squeeze) and the mesh queries must let two run at once and
// give each the numbers it gets alone.
TEST(PhysicsThreads, TwoSimulationsAtOnceGiveTheSerialNumbers) {
  const CanGrasp g = Grasp();
  const mesh::TriangleMesh prism = testing::Prism(0.025, 0.08, 0, 7);  // heptagonal
  const std::vector<Vector3d> contacts = {Vector3d(0.025, 0, 0.04), Vector3d(-0.0125, 0.0217, 0.04),
                                          Vector3d(-0.0125, -0.0217, 0.04)};
  std::vector<Vector3d> normals;
  for (const auto& c : contacts) normals.push_back(Vector3d(c.x(), c.y(), 0).normalized());
  const PhysicsResult hand_alone =
      pipeline::SimulateHand(g.can.mesh, g.hand, g.check, g.normals, {});
  const PhysicsResult tips_alone = SimulateGrasp(prism, contacts, normals);
  PhysicsResult hand_threaded, tips_threaded;
  std::thread a(
      [&] { hand_threaded = pipeline::SimulateHand(g.can.mesh, g.hand, g.check, g.normals, {}); });
  std::thread b([&] { tips_threaded = SimulateGrasp(prism, contacts, normals); });
  a.join();
  b.join();
  EXPECT_EQ(hand_threaded.verdict, hand_alone.verdict);
  EXPECT_EQ(tips_threaded.verdict, tips_alone.verdict);
  ASSERT_EQ(hand_threaded.directions.size(), hand_alone.directions.size());
  for (size_t k = 0; k < hand_alone.directions.size(); ++k)
    EXPECT_EQ(hand_threaded.directions[k].translation_m, hand_alone.directions[k].translation_m);
  ASSERT_EQ(tips_threaded.directions.size(), tips_alone.directions.size());
  for (size_t k = 0; k < tips_alone.directions.size(); ++k)
    EXPECT_EQ(tips_threaded.directions[k].translation_m, tips_alone.directions[k].translation_m);
}

TEST(HandPhysics, BadInputIsNamed) {
  const CanGrasp g = Grasp();
  HandGrasp bad;
  VISGRASP_EXPECT_ERROR(SimulateHandGrasp(g.can.mesh, g.hand, bad), core::ErrorKind::kInvalidInput,
                        "SimulateHandGrasp.fingers = 0: must not be empty");
  bad.fingers.push_back({7, Eigen::VectorXd::Zero(4), {Vector3d::Zero()}, 0, Vector3d::UnitX()});
  VISGRASP_EXPECT_ERROR(SimulateHandGrasp(g.can.mesh, g.hand, bad), core::ErrorKind::kInvalidInput,
                        "SimulateHandGrasp.fingers = 7: must be distinct fingers of the hand");
}

}  // namespace
}  // namespace visgrasp::physics
