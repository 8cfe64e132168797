#include "visgrasp/hand/hand_model.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <limits>
#include <map>
#include <random>
#include <set>

#include "test_support.hpp"
#include "visgrasp/core/error.hpp"
#include "visgrasp/hand/kinematics.hpp"
#include "visgrasp/mesh/distance.hpp"
#include "visgrasp/mesh/mesh.hpp"

namespace visgrasp::hand {
namespace {

std::string Allegro() { return testing::SharedData("hands/allegro_hand/allegro_hand_right.urdf"); }
std::string Barrett() { return testing::SharedData("hands/barrett_hand/bhand_model.urdf"); }

TEST(HandModel, ShippedRadialHandsLoad) {
  for (int n : {3, 4}) {
    const HandModel h = LoadHandByName("radial" + std::to_string(n));
    ASSERT_EQ(h.size(), static_cast<size_t>(n));
    EXPECT_EQ(h.palm_link, "palm");
    for (size_t i = 0; i < h.size(); ++i) {
      const Finger& f = h.fingers[i];
      EXPECT_EQ(f.joints.size(), 4u);
      EXPECT_EQ(f.dofs(), 4);
      EXPECT_EQ(f.tip_link, std::string("f").append(std::to_string(i)).append("_tip"));
      EXPECT_NEAR(f.joints[0].lower, -0.4, 1e-12);
      // Bases on a circle of 6.5 cm, evenly spaced.
      EXPECT_NEAR(f.base_palm.head<2>().norm(), 0.065, 1e-9);
      EXPECT_NEAR(std::atan2(f.base_palm.y(), f.base_palm.x()),
                  std::remainder(2 * M_PI * i / n, 2 * M_PI), 1e-9);
      // The tip is the centre of the tip link's collision sphere (its origin here).
      EXPECT_LT(f.tip_point.norm(), 1e-12);
      EXPECT_DOUBLE_EQ(f.tip_radius, 0.009);  // the sphere's radius in the URDF
    }
    EXPECT_NEAR(h.palm_normal.z(), 1.0, 1e-9);  // fingers rise from the palm along +z
    EXPECT_TRUE(h.palm.valid);
    EXPECT_NEAR(h.palm.half_extents.x(), 0.075, 1e-9);
  }
}

TEST(HandModel, AllegroHasFourFingersWithTheFilesLimits) {
  VISGRASP_REQUIRE_SHARED("hands/allegro_hand/allegro_hand_right.urdf");
  const HandModel h = LoadHand(Allegro());
  ASSERT_EQ(h.size(), 4u);
  int joints = 0;
  for (const auto& f : h.fingers) {
    EXPECT_EQ(f.joints.size(), 4u) << f.name;
    joints += static_cast<int>(f.joints.size());
  }
  EXPECT_EQ(joints, 16);
  // As in the file: joint_0.0 [-0.47, 0.47], joint_1.0 [-0.196, 1.61].
  EXPECT_EQ(h.fingers[0].joints[0].name, "joint_0.0");
  EXPECT_DOUBLE_EQ(h.fingers[0].joints[0].lower, -0.47);
  EXPECT_DOUBLE_EQ(h.fingers[0].joints[0].upper, 0.47);
  EXPECT_DOUBLE_EQ(h.fingers[0].joints[1].lower, -0.196);
  EXPECT_DOUBLE_EQ(h.fingers[0].joints[1].upper, 1.61);
  EXPECT_DOUBLE_EQ(h.fingers[0].joints[0].velocity, 3.14);
  for (const auto& f : h.fingers)
    EXPECT_NE(f.tip_link.find("_tip"), std::string::npos) << f.tip_link;
}

TEST(HandModel, BarrettHasThreeFingersAndEightJoints) {
  VISGRASP_REQUIRE_SHARED("hands/barrett_hand/bhand_model.urdf");
  const HandModel h = LoadHand(Barrett());
  ASSERT_EQ(h.size(), 3u);
  int joints = 0;
  for (const auto& f : h.fingers) joints += static_cast<int>(f.joints.size());
  EXPECT_EQ(joints, 8);
  EXPECT_EQ(h.fingers[0].joints.size(), 3u);
  EXPECT_EQ(h.fingers[2].joints.size(), 2u);  // the thumb has no spread joint
  EXPECT_DOUBLE_EQ(h.fingers[0].joints[0].lower, -3.14);
  EXPECT_DOUBLE_EQ(h.fingers[0].joints[1].lower, -2.44);
  // The distal links have no sphere: the tip is the collision box centre farthest out.
  EXPECT_GT(h.fingers[0].tip_point.norm(), 0.04);
  // Its radius is half that box's smallest side (0.012 x 0.012 x 0.02 m in the file).
  for (const auto& f : h.fingers) EXPECT_DOUBLE_EQ(f.tip_radius, 0.006) << f.name;
}

// The Shadow hand's URDF hangs the palm from a forearm through two wrist joints, and has an
// end-effector frame and an IMU on the palm: 5 fingers from the palm, the wrist left to the arm.
TEST(HandModel, ShadowHasFiveFingersFromItsPalm) {
  VISGRASP_REQUIRE_SHARED("hands/shadow_hand/shadow_hand_right.urdf");
  const HandModel h = LoadHand(testing::SharedData("hands/shadow_hand/shadow_hand_right.urdf"));
  EXPECT_EQ(h.palm_link, "palm");
  ASSERT_EQ(h.size(), 5u);
  std::map<std::string, size_t> joints;
  for (const auto& f : h.fingers) {
    joints[f.tip_link] = f.joints.size();
    for (const auto& j : f.joints) EXPECT_EQ(j.name.rfind("WR", 0), std::string::npos) << j.name;
  }
  const std::map<std::string, size_t> expected = {
      {"fftip", 4}, {"mftip", 4}, {"rftip", 4}, {"lftip", 5}, {"thtip", 5}};
  EXPECT_EQ(joints, expected);
  ASSERT_EQ(h.leaves.size(), 7u);
  for (const auto& leaf : h.leaves) {
    if (leaf.link == "ee_link" || leaf.link == "imu") {
      EXPECT_FALSE(leaf.finger) << leaf.link;
      EXPECT_NE(leaf.reason.find("WRJ1 also moves"), std::string::npos) << leaf.reason;
    } else {
      EXPECT_TRUE(leaf.finger) << leaf.link << ": " << leaf.reason;
    }
  }
}

TEST(HandModel, AbilityHasFiveFingers) {
  VISGRASP_REQUIRE_SHARED("hands/ability_hand/ability_hand_right.urdf");
  const HandModel h = LoadHand(testing::SharedData("hands/ability_hand/ability_hand_right.urdf"));
  EXPECT_EQ(h.palm_link, "base_link");  // the fingers branch below it through fixed joints
  ASSERT_EQ(h.size(), 5u);
  for (const auto& f : h.fingers) EXPECT_GE(f.joints.size(), 2u) << f.tip_link;
  // Adjacent fingers turn about parallel hinges, their hulls' slabs overlapping by at most
  // 0.4 mm: they slide past each other (never touch), as do the middle and little fingers; the
  // index's hinge is turned too far from the ring and little fingers' (over 10 degrees), and the
  // thumb is no hinge finger.
  auto finger = [&](const std::string& tip) {
    for (size_t f = 0; f < h.size(); ++f)
      if (h.fingers[f].tip_link == tip) return static_cast<int>(f);
    return -1;
  };
  const std::vector<std::string> tips = {"index_tip", "middle_tip", "ring_tip", "pinky_tip",
                                         "thumb_tip"};
  const std::set<std::pair<std::string, std::string>> separate = {{"index_tip", "middle_tip"},
                                                                  {"middle_tip", "ring_tip"},
                                                                  {"ring_tip", "pinky_tip"},
                                                                  {"middle_tip", "pinky_tip"}};
  for (size_t a = 0; a < tips.size(); ++a)
    for (size_t b = a + 1; b < tips.size(); ++b)
      EXPECT_EQ(h.Separate(finger(tips[a]), finger(tips[b])),
                separate.count({tips[a], tips[b]}) > 0)
          << tips[a] << " " << tips[b];
}

// A finger that ends in two leaves (its tip and a sensor frame), a camera on the palm, and a
// wrist joint above the palm: two fingers, the palm found below the wrist.
TEST(HandModel, LeavesThatAreNotFingertipsAreReportedWithTheReason) {
  const std::string limit = R"(<limit lower="-1" upper="1" effort="1" velocity="1"/>)";
  auto joint = [&](const std::string& name, const std::string& type, const std::string& parent,
                   const std::string& child, const std::string& xyz) {
    return "<joint name='" + name + "' type='" + type + "'><parent link='" + parent +
           "'/><child link='" + child + "'/><origin xyz='" + xyz + "'/><axis xyz='0 1 0'/>" +
           (type == "fixed" ? "" : limit) + "</joint>";
  };
  const std::string xml =
      "<robot name='h'><link name='forearm'/><link name='palm'/><link name='a1'/>"
      "<link name='a2'/><link name='a_tip'><collision><geometry><sphere radius='0.01'/>"
      "</geometry></collision></link><link name='a_sensor'/><link name='b1'/>"
      "<link name='b_tip'/><link name='camera'/>" +
      joint("wrist", "revolute", "forearm", "palm", "0 0 0.1") +
      joint("a_j1", "revolute", "palm", "a1", "0.03 0 0") +
      joint("a_j2", "revolute", "a1", "a2", "0 0 0.04") +
      joint("a_fix", "fixed", "a2", "a_tip", "0 0 0.03") +
      joint("a_sens", "fixed", "a2", "a_sensor", "0 0 0.01") +
      joint("b_j1", "revolute", "palm", "b1", "-0.03 0 0") +
      joint("b_fix", "fixed", "b1", "b_tip", "0 0 0.05") +
      joint("cam", "fixed", "palm", "camera", "0 0.02 0") + "</robot>";
  const HandModel h = LoadHandFromString(xml, "h.urdf");
  EXPECT_EQ(h.palm_link, "palm");
  ASSERT_EQ(h.size(), 2u);
  EXPECT_EQ(h.fingers[0].tip_link, "a_tip");
  EXPECT_EQ(h.fingers[0].joints.size(), 2u);  // a_j1, a_j2: not the wrist
  EXPECT_EQ(h.fingers[1].tip_link, "b_tip");
  std::map<std::string, std::string> why;
  for (const auto& leaf : h.leaves) why[leaf.link] = (leaf.finger ? "yes: " : "no: ") + leaf.reason;
  EXPECT_EQ(why.size(), 4u);
  EXPECT_EQ(why["a_sensor"].rfind("no: ends the same chain (after a_j2) as the fingertip a_tip", 0),
            0u)
      << why["a_sensor"];
  EXPECT_EQ(why["camera"].rfind("no: its last movable joint wrist also moves", 0), 0u)
      << why["camera"];
  EXPECT_EQ(why["a_tip"].rfind("yes: fingertip", 0), 0u) << why["a_tip"];
}

std::string ErrorOf(const std::string& xml, const HandOptions& o = {}) {
  try {
    LoadHandFromString(xml, "hand.urdf", o);
  } catch (const core::Error& e) {
    return e.what();
  }
  return "no error";
}

const char* kTwoLink = R"(<robot name="two">
  <link name="palm"/><link name="l1"/><link name="tip"/>
  <joint name="j1" type="revolute"><parent link="palm"/><child link="l1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="tip"/>
    <origin xyz="0 0 0.05" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/>
    MIMIC</joint>
</robot>)";

std::string TwoLink(const std::string& mimic = "") {
  std::string s = kTwoLink;
  s.replace(s.find("MIMIC"), 5, mimic);
  return s;
}

TEST(HandModel, BadUrdfsAreNamed) {
  EXPECT_NE(
      ErrorOf("<robot name='x'><link name='a'></robot>").find("hand.urdf: urdf: malformed URDF"),
      std::string::npos);
  EXPECT_EQ(ErrorOf("<robot name='x'><link name='a'/></robot>"),
            "hand.urdf: fingers = 0: no finger found: no leaf link is reached from a through a "
            "movable joint");
  HandOptions named;
  named.finger_tips = {"nope"};
  EXPECT_EQ(ErrorOf(TwoLink(), named),
            "hand.urdf: fingertip link = nope: no such link in the URDF");
  std::string no_limits = TwoLink();
  no_limits.replace(no_limits.find("<limit lower=\"-1\""),
                    std::string("<limit lower=\"-1\" upper=\"1\"").size(),
                    "<limit lower=\"0\" upper=\"0\"");
  EXPECT_EQ(ErrorOf(no_limits),
            "hand.urdf: joint j1 limits = 0 .. 0: a movable joint needs lower < upper limits");
}

// Numbers and sizes that would make a later stage crash, hang or give NaN are refused when the
// hand loads, naming the element and the value (issue 20's URDF class; docs/hands.md "Limits").
TEST(HandModel, NonsenseNumbersAndShapesAreRefused) {
  const std::string radial3 = [] {
    std::ifstream in(std::string(VISGRASP_SOURCE_DIR) + "/data/hands/radial3.urdf");
    return std::string((std::istreambuf_iterator<char>(in)), {});
  }();
  auto with = [&](const std::string& from, const std::string& to) {
    std::string s = radial3;
    const size_t at = s.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    return at == std::string::npos ? s : s.replace(at, from.size(), to);
  };
  struct Case {
    std::string xml, expect;
  };
  const Case cases[] = {
      {with("<sphere radius=\"0.009\"/>", "<sphere radius=\"-0.009\"/>"),
       "link f0_tip collision sphere radius = -0.009: must be a finite length in (0, 10] m"},
      {with("<sphere radius=\"0.009\"/>", "<sphere radius=\"1e308\"/>"),
       "sphere radius = 1e+308: must be a finite length in (0, 10] m"},
      {with("<sphere radius=\"0.009\"/>", "<sphere radius=\"nan\"/>"),
       "malformed URDF: radius [nan] is not a valid float"},
      {with("length=\"0.05\"", "length=\"0\""), "cylinder length = 0"},
      {with("<origin xyz=\"0.065000000000", "<origin xyz=\"1e308"),
       "joint f0_abduction origin.xyz = 1e+308: must be finite and at most 10 m in size"},
      {with("velocity=\"3\"", "velocity=\"-2\""), "limit velocity = -2: must be in [0, 10000]"},
      {with("effort=\"2\"", "effort=\"-1\""), "limit effort = -1: must be finite and >= 0"},
      {with("velocity=\"3\"", "velocity=\"1e308\""),
       "limit velocity = 1e+308: must be in [0, 10000]"},
      {with("<limit lower=\"-0.4\" upper=\"0.4\"", "<limit lower=\"-1e300\" upper=\"0.4\""),
       "limit = -1e+300: must be finite, at most 1000"},
      // A second parent for a link, and a cycle of two joints.
      {with("</robot>",
            "<joint name=\"extra\" type=\"fixed\"><parent link=\"palm\"/><child "
            "link=\"f0_tip\"/></joint></robot>"),
       "child = f0_tip: the link already has a parent"},
      {with("</robot>",
            "<link name=\"c1\"/><link name=\"c2\"/><joint name=\"a\" type=\"fixed\"><parent "
            "link=\"c1\"/><child link=\"c2\"/></joint><joint name=\"b\" type=\"fixed\"><parent "
            "link=\"c2\"/><child link=\"c1\"/></joint></robot>"),
       "the joints form a cycle: a URDF is a tree"},
      // A joint whose parent is its own child, and a cycle that leaves two root links: urdfdom
      // gives up on both after linking the links in a loop of shared pointers, which then never
      // freed (fuzz_urdf: LeakSanitizer); they are refused before urdfdom reads the file.
      {with("<parent link=\"f0_middle\"/><child link=\"f0_distal\"/>",
            "<parent link=\"f0_middle\"/><child link=\"f0_middle\"/>"),
       "joint f0_flexion3 child = f0_middle: the joint's parent and child are the same link"},
      {with("<parent link=\"f0_knuckle\"/><child link=\"f0_proximal\"/>",
            "<parent link=\"f0_distal\"/><child link=\"f0_proximal\"/>"),
       "the joints form a cycle: a URDF is a tree"},
  };
  for (const Case& c : cases) {
    const std::string e = ErrorOf(c.xml);
    EXPECT_NE(e.find(c.expect), std::string::npos) << e;
  }
  // Nesting the parser would recurse into 100 000 deep: refused before parsing, at once.
  std::string deep = "<robot name='x'>";
  for (int k = 0; k < 100000; ++k) deep += "<a>";
  EXPECT_EQ(ErrorOf(deep),
            "hand.urdf: xml = nesting depth 100001: elements nested too deep (at most 64)");
  // A 5000-joint finger: refused (a chain of 33 already is).
  auto chain = [](int joints) {
    std::string s = "<robot name='chain'><link name='l0'/>";
    for (int k = 1; k <= joints; ++k)
      s += "<link name='l" + std::to_string(k) + "'/><joint name='j" + std::to_string(k) +
           "' type='revolute'><parent link='l" + std::to_string(k - 1) + "'/><child link='l" +
           std::to_string(k) +
           "'/><origin xyz='0 0 0.001'/><axis xyz='0 1 0'/><limit "
           "lower='-1' upper='1' effort='1' velocity='1'/></joint>";
    return s + "</robot>";
  };
  EXPECT_NE(ErrorOf(chain(5000)).find("too many links (at most 2048)"), std::string::npos);
  EXPECT_EQ(ErrorOf(chain(33)),
            "hand.urdf: finger l33 = 33 movable joints: too many (at most 32 from the palm to a "
            "tip)");
}

TEST(HandModel, MimicJointsAreCoupled) {
  const HandModel h = LoadHandFromString(
      TwoLink("<mimic joint=\"j1\" multiplier=\"0.5\" offset=\"0.1\"/>"), "two.urdf");
  ASSERT_EQ(h.size(), 1u);
  const Finger& f = h.fingers[0];
  EXPECT_EQ(f.joints.size(), 2u);
  EXPECT_EQ(f.dofs(), 1);
  const Eigen::VectorXd full = f.Expand(Eigen::VectorXd::Constant(1, 0.4));
  EXPECT_DOUBLE_EQ(full[1], 0.5 * 0.4 + 0.1);
  // Jacobian of the single dof folds in the mimic: equals central differences.
  HandData d(h);
  const Eigen::VectorXd q = Eigen::VectorXd::Constant(1, 0.3);
  FingertipJacobian(h, d, 0, q);
  const double eps = 1e-6;
  const Eigen::Vector3d fd = (FingertipPosition(h, d, 0, q + Eigen::VectorXd::Constant(1, eps)) -
                              FingertipPosition(h, d, 0, q - Eigen::VectorXd::Constant(1, eps))) /
                             (2 * eps);
  EXPECT_LT((d.J.col(0) - fd).norm(), 1e-8);
}

TEST(HandModel, MissingFileAndUnknownName) {
  VISGRASP_EXPECT_THROW_MESSAGE(LoadHandByName("/no/such.urdf"),
                                "/no/such.urdf: no such URDF file");
  VISGRASP_EXPECT_THROW_MESSAGE(LoadHandByName("octopus"),
                                "octopus: no such URDF file, nor a shipped hand");
}

// An opposed thumb makes the hand asymmetric: its natural fingertip polygon is used, and 3
// contacts go to the thumb and the two fingertips nearest to it. The knuckles inside the palm
// box touch it in every configuration: not a collision (MoveIt's "always in collision" rule),
// so that the hand is not always colliding at its natural posture.
TEST(HandModel, ShadowIsAsymmetricWithAThumbAndItsKnucklesAreAttached) {
  VISGRASP_REQUIRE_SHARED("hands/shadow_hand/shadow_hand_right.urdf");
  const HandModel h = LoadHand(testing::SharedData("hands/shadow_hand/shadow_hand_right.urdf"));
  const FingertipPolygon all = HandPolygon(h, {0, 1, 2, 3, 4});
  EXPECT_FALSE(all.symmetric);
  ASSERT_GE(all.thumb, 0);
  EXPECT_EQ(h.fingers[static_cast<size_t>(all.thumb)].tip_link, "thtip");
  std::set<std::string> chosen;
  for (int f : ChooseFingers(h, 3)) chosen.insert(h.fingers[static_cast<size_t>(f)].tip_link);
  EXPECT_EQ(chosen, (std::set<std::string>{"thtip", "fftip", "mftip"}));
  HandData data(h);
  int attached = 0;
  for (int f = 0; f < static_cast<int>(h.size()); ++f) {
    for (const auto& c : h.fingers[static_cast<size_t>(f)].capsules) attached += c.palm_attached;
    const auto caps = PlaceCapsules(h, data, f, h.fingers[static_cast<size_t>(f)].MidRange());
    EXPECT_GT(FingerPalmDistance(h, caps), 0.0) << h.fingers[static_cast<size_t>(f)].tip_link;
  }
  EXPECT_GT(attached, 0);
}

// Side by side fingers whose knuckle plates overlap in every configuration (the Ability hand's
// 2 mm plates at +-7 mm, 19 mm apart): those capsule pairs are the hand's build, not a collision,
// and the model's finger-finger distance skips them; fingers apart have no such pair, nor do the
// shipped hands.
TEST(HandModel, CapsulePairsTouchingInEveryConfigurationAreNotACollision) {
  VISGRASP_REQUIRE_SHARED("hands/ability_hand/ability_hand_right.urdf");
  const HandModel h = LoadHand(testing::SharedData("hands/ability_hand/ability_hand_right.urdf"));
  auto finger = [&](const std::string& tip) {
    for (size_t f = 0; f < h.size(); ++f)
      if (h.fingers[f].tip_link == tip) return static_cast<int>(f);
    return -1;
  };
  const int index = finger("index_tip"), middle = finger("middle_tip"), pinky = finger("pinky_tip");
  ASSERT_GE(index, 0);
  ASSERT_GE(middle, 0);
  ASSERT_GE(pinky, 0);
  int index_middle = 0, index_pinky = 0;
  HandData data(h);
  for (const CapsulePair& p : h.touching_pairs) {
    EXPECT_LT(p.finger_a, p.finger_b);
    const std::set<int> pair{p.finger_a, p.finger_b};
    index_middle += pair == std::set<int>{index, middle};
    index_pinky += pair == std::set<int>{index, pinky};
    // Overlapping at mid-range, as everywhere.
    const auto a =
        PlaceCapsules(h, data, p.finger_a, h.fingers[static_cast<size_t>(p.finger_a)].MidRange());
    const auto b =
        PlaceCapsules(h, data, p.finger_b, h.fingers[static_cast<size_t>(p.finger_b)].MidRange());
    const auto& ca = a[static_cast<size_t>(p.capsule_a)];
    const auto& cb = b[static_cast<size_t>(p.capsule_b)];
    EXPECT_LT(SegmentDistance(ca.a, ca.b, cb.a, cb.b) - ca.radius - cb.radius, 0.0);
    EXPECT_TRUE(h.Touching(p.finger_b, p.capsule_b, p.finger_a, p.capsule_a));
  }
  EXPECT_GE(index_middle, 1);
  EXPECT_EQ(index_pinky, 0);
  // Every remaining pair of the two fingers at mid-range, and no more: the model's distance is
  // the smallest over the pairs that are not touching ones.
  const auto a = PlaceCapsules(h, data, index, h.fingers[static_cast<size_t>(index)].MidRange());
  const auto b = PlaceCapsules(h, data, middle, h.fingers[static_cast<size_t>(middle)].MidRange());
  double expected = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < a.size(); ++i)
    for (size_t j = 0; j < b.size(); ++j)
      if (!h.Touching(index, static_cast<int>(i), middle, static_cast<int>(j)))
        expected = std::min(
            expected, SegmentDistance(a[i].a, a[i].b, b[j].a, b[j].b) - a[i].radius - b[j].radius);
  // The two fingers are also side by side fingers that never touch (separate_fingers, their
  // slabs overlapping by 0.4 mm): the model's distance between them is infinite. Without that,
  // it skips the touching pairs.
  EXPECT_TRUE(h.Separate(index, middle));
  EXPECT_EQ(FingerFingerDistance(h, index, a, middle, b), std::numeric_limits<double>::infinity());
  HandModel unseparated = h;
  unseparated.separate_fingers.clear();
  EXPECT_DOUBLE_EQ(FingerFingerDistance(unseparated, index, a, middle, b), expected);
  EXPECT_GE(FingerFingerDistance(unseparated, index, a, middle, b), FingerFingerDistance(a, b));
  for (const std::string name : {"radial3", "radial4"})
    EXPECT_TRUE(LoadHandByName(name).touching_pairs.empty()) << name;
}

// A mesh link is fitted by a capsule along its own principal axis: a 40 x 10 x 6 mm box mesh
// turned 30 degrees about z gets radius 5 mm and a 30 mm segment along the turned x (its
// axis-aligned box, 39.6 x 28.7 mm, would give 14.3 mm).
TEST(HandModel, AMeshLinkIsFittedAlongItsOwnAxis) {
  const std::string dir = testing::TempDir("mesh_capsule");
  {
    std::ofstream obj(dir + "/bar.obj");
    obj.precision(17);
    const double c = std::cos(M_PI / 6), s = std::sin(M_PI / 6);
    for (int k = 0; k < 8; ++k) {
      const double x = (k & 1 ? 0.02 : -0.02), y = (k & 2 ? 0.005 : -0.005),
                   z = (k & 4 ? 0.003 : -0.003);
      obj << "v " << c * x - s * y << " " << s * x + c * y << " " << z << "\n";
    }
    for (const char* f : {"1 2 4", "1 4 3", "5 7 8", "5 8 6", "1 5 6", "1 6 2", "3 4 8", "3 8 7",
                          "1 3 7", "1 7 5", "2 6 8", "2 8 4"})
      obj << "f " << f << "\n";
  }
  const std::string xml =
      "<robot name='bar'><link name='palm'/><link name='l1'><collision><geometry>"
      "<mesh filename='bar.obj'/></geometry></collision></link><link name='tip'/>"
      "<joint name='j' type='revolute'><parent link='palm'/><child link='l1'/>"
      "<axis xyz='0 0 1'/><limit lower='-1' upper='1' effort='1' velocity='1'/></joint>"
      "<joint name='t' type='fixed'><parent link='l1'/><child link='tip'/>"
      "<origin xyz='0.03 0 0'/></joint></robot>";
  {
    std::ofstream urdf(dir + "/bar.urdf");
    urdf << xml;
  }
  const HandModel h = LoadHand(dir + "/bar.urdf");
  ASSERT_EQ(h.size(), 1u);
  const Finger& f = h.fingers[0];
  ASSERT_FALSE(f.capsules.empty());
  const Capsule& cap = f.capsules[0];
  EXPECT_NEAR(cap.radius, 0.005, 1e-9);
  const Eigen::Vector3d axis = cap.b - cap.a;
  EXPECT_NEAR(axis.norm(), 0.03, 1e-9);
  EXPECT_NEAR(
      std::abs(axis.normalized().dot(Eigen::Vector3d(std::cos(M_PI / 6), std::sin(M_PI / 6), 0))),
      1.0, 1e-9);
  EXPECT_NEAR((0.5 * (cap.a + cap.b)).norm(), 0.0, 1e-9);
}

// Two fingers side by side, each a hinge about y with a 30 x 16 x 50 mm box link 2-7 cm out
// (a capsule of radius 15 mm, wider than the link across y), hinges 19 mm apart: the links'
// slabs along y are 3 mm apart, so the fingers never touch, though their capsules overlap when
// the fingers are bent alike. Slabs that overlap by 0.8 mm (hinges 15.2 mm apart) still only
// rub; overlapping by 1.2 mm (14.8 mm), or with one hinge turned 20 degrees, they may jam.
TEST(HandModel, SideBySideFingersWithoutASpreadJointNeverTouch) {
  auto hand = [](double half_spacing, double tilt_deg) {
    auto finger = [&](const std::string& n, double y, double tilt) {
      return "<link name='" + n +
             "1'><collision><origin xyz='0 0 0.045'/><geometry>"
             "<box size='0.03 0.016 0.05'/></geometry></collision></link><link name='" +
             n + "tip'/><joint name='" + n +
             "j' type='revolute'><parent link='palm'/><child link='" + n + "1'/><origin xyz='0 " +
             std::to_string(y) + " 0' rpy='" + std::to_string(tilt * M_PI / 180) +
             " 0 0'/><axis xyz='0 1 0'/><limit lower='-1' upper='1' effort='1' velocity='1'/>"
             "</joint><joint name='" +
             n + "t' type='fixed'><parent link='" + n + "1'/><child link='" + n +
             "tip'/><origin xyz='0 0 0.04'/></joint>";
    };
    return LoadHandFromString("<robot name='pair'><link name='palm'/>" +
                                  finger("a", half_spacing, 0) +
                                  finger("b", -half_spacing, tilt_deg) + "</robot>",
                              "pair.urdf");
  };
  const HandModel apart = hand(0.0095, 0);
  ASSERT_EQ(apart.size(), 2u);
  EXPECT_TRUE(apart.Separate(0, 1));
  EXPECT_TRUE(apart.Separate(1, 0));
  HandData d(apart);
  Eigen::VectorXd bent(1);
  bent << 0.5;
  const auto a = PlaceCapsules(apart, d, 0, bent), b = PlaceCapsules(apart, d, 1, bent);
  EXPECT_NEAR(FingerFingerDistance(a, b), 0.019 - 0.03, 1e-9);  // the capsules overlap
  EXPECT_TRUE(apart.touching_pairs.empty());                    // not in every configuration
  EXPECT_EQ(FingerFingerDistance(apart, 0, a, 1, b), std::numeric_limits<double>::infinity());
  EXPECT_TRUE(hand(0.0076, 0).Separate(0, 1));
  EXPECT_FALSE(hand(0.0074, 0).Separate(0, 1));
  EXPECT_FALSE(hand(0.0095, 20).Separate(0, 1));
}

// The radial hands are symmetric: the paper's regular polygon, no thumb, the palm box's centre.
TEST(HandModel, RadialHandsAreSymmetric) {
  for (const std::string name : {"radial3", "radial4"}) {
    const HandModel h = LoadHandByName(name);
    const FingertipPolygon p = HandPolygon(h, ChooseFingers(h, 3));
    EXPECT_TRUE(p.symmetric) << name;
    EXPECT_EQ(p.thumb, -1) << name;
    EXPECT_LT((p.centre_palm - h.palm.centre).norm(), 1e-12) << name;
  }
}

// The palm the checks measure is the convex hull of its collision shapes, not their bounding box:
// radial3's palm is a cylinder (r 7.5 cm, 2 cm thick) and fills 80 % of its box (the 16-gon
// circumscribing the circle: 16 tan(pi / 16) / 4 = 0.796). Its distance is a lower bound on the
// hull's (exact by the triangles), never below the box's, and beside the cylinder's side where
// the box's corner is, it sees the gap the box hides.
TEST(HandModel, ThePalmIsItsShapesHullNotItsBox) {
  const HandModel h = LoadHandByName("radial3");
  const PalmBox& p = h.palm;
  ASSERT_TRUE(p.has_hull());
  const double r = 0.075, out = r / std::cos(M_PI / 16);
  EXPECT_EQ(p.dop_normals.rows(), PalmBox::kDopDirections);
  EXPECT_LT((p.dop_normals.rowwise().norm().array() - 1).abs().maxCoeff(), 1e-12);
  for (const auto& v : p.hull_vertices) {
    EXPECT_LE(((v - p.centre).cwiseAbs() - p.half_extents).maxCoeff(), 1e-12);  // in the box
    const double radial = std::hypot(v.x(), v.y());
    EXPECT_GE(radial, r - 1e-9);  // holds the cylinder
    EXPECT_LE(radial, out + 1e-9);
  }
  mesh::TriangleMesh m;
  m.vertices = p.hull_vertices;
  for (const auto& t : p.hull_triangles) m.triangles.emplace_back(t[0], t[1], t[2]);
  EXPECT_NEAR(p.HullVolume() / (8 * p.half_extents.prod()), 16 * std::tan(M_PI / 16) / 4, 1e-6);
  const mesh::MeshDistance exact(m);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-0.15, 0.15);
  for (int k = 0; k < 2000; ++k) {
    const Eigen::Vector3d x(u(rng), u(rng), u(rng));
    const double d = p.SignedDistance(x);
    const double truth = exact.Contains(x) ? -exact.Distance(x) : exact.Distance(x);
    if (truth > 0) {
      EXPECT_LE(d, truth + 1e-9) << x.transpose();
    }
    const double box = ((x - p.centre).cwiseAbs() - p.half_extents).cwiseMax(0.0).norm();
    EXPECT_GE(d, box - 1e-12) << x.transpose();
  }
  // 1 cm beside the side at 45 degrees, mid-thickness: inside the box (its distance is 0); at
  // least 1 cm - (out - r) = 8.6 mm from the hull, of which the k-DOP sees at least 7 mm.
  const Eigen::Vector3d beside((r + 0.01) * M_SQRT1_2, (r + 0.01) * M_SQRT1_2, p.centre.z());
  EXPECT_EQ(((beside - p.centre).cwiseAbs() - p.half_extents).cwiseMax(0.0).norm(), 0.0);
  const double truth = exact.Distance(beside);
  EXPECT_GE(truth, 0.01 - (out - r) - 1e-9);
  EXPECT_GE(p.SignedDistance(beside), 0.007);
  EXPECT_LE(p.SignedDistance(beside), truth + 1e-9);
  // Its surface points lie on the hull, its corners are its vertices.
  for (const auto& x : p.SurfacePoints(0.005)) EXPECT_LT(exact.Distance(x), 1e-9);
  EXPECT_EQ(p.Corners().size(), p.hull_vertices.size());
}

// A palm whose only collision shape is flat (a mesh of one square, 6 x 4 cm, no thickness) has no
// hull: the box stands in (a 6 x 4 cm box of no thickness), and the checks measure against it.
TEST(HandModel, AFlatPalmFallsBackToItsBox) {
  const std::string dir = testing::TempDir("flat_palm");
  {
    std::ofstream obj(dir + "/plate.obj");
    obj << "v -0.03 -0.02 0\nv 0.03 -0.02 0\nv 0.03 0.02 0\nv -0.03 0.02 0\nf 1 2 3\nf 1 3 4\n";
  }
  {
    std::ofstream urdf(dir + "/flat.urdf");
    urdf << "<robot name='flat'><link name='palm'><collision><geometry>"
            "<mesh filename='plate.obj'/></geometry></collision></link><link name='l1'/>"
            "<link name='tip'/><joint name='j' type='revolute'><parent link='palm'/>"
            "<child link='l1'/><origin xyz='0 0 0.01'/><axis xyz='0 1 0'/>"
            "<limit lower='-1' upper='1' effort='1' velocity='1'/></joint>"
            "<joint name='t' type='fixed'><parent link='l1'/><child link='tip'/>"
            "<origin xyz='0 0 0.05'/></joint></robot>";
  }
  const HandModel h = LoadHand(dir + "/flat.urdf");
  ASSERT_TRUE(h.palm.valid);
  EXPECT_FALSE(h.palm.has_hull());
  EXPECT_NEAR(h.palm.half_extents.x(), 0.03, 1e-12);
  EXPECT_NEAR(h.palm.half_extents.z(), 0.0, 1e-12);
  EXPECT_EQ(h.palm.Corners().size(), 8u);
  // The box's distance: 1 cm above its middle, 1 cm beyond its corner in x and y.
  EXPECT_NEAR(h.palm.SignedDistance(Eigen::Vector3d(0, 0, 0.01)), 0.01, 1e-12);
  EXPECT_NEAR(h.palm.SignedDistance(Eigen::Vector3d(0.04, 0.03, 0)), std::sqrt(2) * 0.01, 1e-12);
  EXPECT_FALSE(h.palm.SurfacePoints(0.01).empty());
}

// The Barrett hand's palm, a round mesh, fills under two thirds of its box.
TEST(HandModel, TheBarrettPalmIsRound) {
  VISGRASP_REQUIRE_SHARED("hands/barrett_hand/bhand_model.urdf");
  const HandModel h = LoadHand(Barrett());
  ASSERT_TRUE(h.palm.has_hull());
  const double volume = h.palm.HullVolume();
  EXPECT_GT(volume, 0.5 * 8 * h.palm.half_extents.prod());
  EXPECT_LT(volume, 0.7 * 8 * h.palm.half_extents.prod());
  // Finger 0 spread 52 degrees towards a corner of the box and bent (a posture a grasp of the
  // tuning half's gen:0 needed): 3.7 mm from the box, less than the 5 mm safety distance, but
  // clear of the palm itself.
  HandData data(h);
  Eigen::VectorXd q(3);
  q << -0.916, -1.147, -0.439;
  const std::vector<PlacedCapsule> caps = PlaceCapsules(h, data, 0, q);
  // FingerPalmDistance's rule, against the box alone.
  auto to_box = [&](const Eigen::Vector3d& x) {
    return ((x - h.palm.centre).cwiseAbs() - h.palm.half_extents).cwiseMax(0.0).norm();
  };
  double box = std::numeric_limits<double>::infinity();
  for (const auto& c : caps) {
    if (c.palm_attached) continue;
    if (c.link <= 1 && std::min(to_box(c.a), to_box(c.b)) <= c.radius + 0.002) continue;
    for (int k = 0; k <= 8; ++k) {
      const Eigen::Vector3d x = c.a + (c.b - c.a) * (k / 8.0);
      box = std::min(box, to_box(x) - c.radius);
    }
  }
  EXPECT_NEAR(box, 0.0037, 2e-4);
  EXPECT_GT(FingerPalmDistance(h, caps), 0.005);
}

}  // namespace
}  // namespace visgrasp::hand
