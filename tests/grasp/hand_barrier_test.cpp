#include "visgrasp/grasp/hand_barrier.hpp"

#include <gtest/gtest.h>

#include <limits>

#include "test_support.hpp"

#include "visgrasp/core/error.hpp"
#include "visgrasp/hand/kinematics.hpp"
#include "visgrasp/mesh/distance.hpp"
#include "visgrasp/mesh/mesh.hpp"

namespace visgrasp::grasp {
namespace {

using Eigen::Vector3d;

hand::Placement Identity(int n_f) {
  hand::Placement p;
  for (int i = 0; i < n_f; ++i) p.fingers.push_back(i);
  return p;  // palm frame = world frame
}

// Three contacts 120 deg apart on a can of radius r, in the horizontal plane through `centre`,
// outward normals.
void CanContacts(double r, const Vector3d& centre, std::vector<Vector3d>* positions,
                 std::vector<Vector3d>* normals) {
  for (int k = 0; k < 3; ++k) {
    const double a = 2 * M_PI * k / 3;
    normals->emplace_back(std::cos(a), std::sin(a), 0);
    positions->push_back(centre + r * normals->back());
  }
}

// The hand check against the object: radial3 around a can (three contacts 120 deg apart at
// 60 % of its height) is clear of it at the approach start; a can 12 cm taller puts its top
// where the palm is.
TEST(HandBarrier, TheCheckFindsTheHandInsideTheObject) {
  const hand::HandModel h = hand::LoadHandByName("radial3");
  const double r = 0.03, height = 0.1;
  const Vector3d centre(0, 0, 0.6 * height);
  std::vector<Vector3d> positions, normals;
  CanContacts(r, centre, &positions, &normals);
  HandBarrier b(h, 3);
  b.Place(positions, normals, Vector3d::UnitZ(), centre, true);
  const mesh::MeshDistance can(testing::Prism(r, height));
  const HandCheck clear = b.Check(positions, normals, &can);
  EXPECT_TRUE(clear.ok());
  EXPECT_EQ(clear.shortfall, "");
  EXPECT_LE(clear.object_penetration_m, 0.003);
  // The palm's underside is the standoff above the grasp plane: a can reaching 12 cm higher
  // holds the palm's box inside it, as deep as it reaches above the palm's underside (at most
  // the palm box's own thickness, 2 cm, or the capsules' radii when a finger is deeper).
  const mesh::MeshDistance tall(testing::Prism(r, height + 0.12));
  const HandCheck inside = b.Check(positions, normals, &tall);
  EXPECT_FALSE(inside.collision_free);
  EXPECT_FALSE(inside.ok());
  EXPECT_GT(inside.object_penetration_m, 0.003);
  EXPECT_FALSE(inside.object_penetration_part.empty());
  // The reason in words, with the part and its depth.
  EXPECT_EQ(inside.shortfall, "goes into the object (" + inside.object_penetration_part + ", " +
                                  core::ToText(inside.object_penetration_m) + " m deep)");
  // Without an object nothing is measured.
  EXPECT_EQ(b.Check(positions, normals).object_penetration_m, 0.0);
}

// A 5 mm bump on the can 2 mm beside the first contact: radial3's 9 mm tip sphere touching at
// that contact (its centre 9 mm out) comes within sqrt(2^2 + 4^2) = 4.5 mm of the bump's corner,
// 4.5 mm deep, so the finger cannot touch there; at the approach start (2 cm out) the hand is
// clear of it.
TEST(HandBarrier, AFingertipThatDoesNotFitAtItsContactIsACollision) {
  const hand::HandModel h = hand::LoadHandByName("radial3");
  ASSERT_DOUBLE_EQ(h.fingers[0].tip_radius, 0.009);
  const double r = 0.03, height = 0.1;
  const Vector3d centre(0, 0, 0.6 * height);
  std::vector<Vector3d> positions, normals;
  CanContacts(r, centre, &positions, &normals);
  HandBarrier b(h, 3);
  b.Place(positions, normals, Vector3d::UnitZ(), centre, true);
  mesh::TriangleMesh bumped = testing::Prism(r, height);
  const mesh::TriangleMesh bump =
      testing::BoxMesh(Vector3d(0.00225, 0.005, 0.004), Vector3d(r + 0.00275, 0.007, centre.z()));
  const int base = static_cast<int>(bumped.vertices.size());
  bumped.vertices.insert(bumped.vertices.end(), bump.vertices.begin(), bump.vertices.end());
  for (const auto& t : bump.triangles)
    bumped.triangles.push_back(t + Eigen::Vector3i::Constant(base));
  const mesh::MeshDistance distance(bumped);
  const HandCheck c = b.Check(positions, normals, &distance);
  EXPECT_FALSE(c.collision_free);
  EXPECT_NEAR(c.object_penetration_m, 0.009 - std::sqrt(0.002 * 0.002 + 0.004 * 0.004), 5e-4);
  ASSERT_EQ(c.tip_radii.size(), 3u);
  EXPECT_EQ(c.object_penetration_part,
            "the tip of " + h.fingers[static_cast<size_t>(c.fingers[0])].name + " at its contact");
  EXPECT_DOUBLE_EQ(c.tip_radii[0], 0.009);
}

TEST(HandBarrier, BarrierFunction) {
  const hand::HandModel h = hand::LoadHandByName("radial3");
  HandBarrierOptions o;
  o.k_b = 2;
  o.g_max = 10;
  HandBarrier b(h, 3, o);
  EXPECT_EQ(b.Barrier(1.0), 0.0);
  EXPECT_EQ(b.Barrier(3.0), 0.0);
  EXPECT_DOUBLE_EQ(b.Barrier(0.5), 2.0);    // k_b (1/s - 1)
  EXPECT_DOUBLE_EQ(b.Barrier(0.1), 10.0);   // 18, capped
  EXPECT_DOUBLE_EQ(b.Barrier(0.0), 10.0);   // IK failure
  EXPECT_DOUBLE_EQ(b.Barrier(-0.3), 10.0);  // a collision
}

TEST(HandBarrier, MarginsOfReachableAndUnreachableTargets) {
  const hand::HandModel h = hand::LoadHandByName("radial3");
  HandBarrier b(h, 3);
  b.SetPlacement(Identity(3));
  hand::HandData d(h);
  // Finger 0's tip at mid-range is reachable with margins from the model's own functions.
  const Vector3d mid = hand::FingertipPosition(h, d, 0, h.fingers[0].MidRange());
  const FingerMargins m = b.Evaluate(0, mid, true);
  EXPECT_TRUE(m.ik_converged);
  EXPECT_LE(m.ik_residual_m, 1e-4);
  EXPECT_GT(m.margin, 0.5);
  EXPECT_GT(m.palm_distance_m, 0.0);
  // 30 cm out is beyond the 13 cm reach: margin 0.
  const FingerMargins far = b.Evaluate(0, Vector3d(0.35, 0, 0.05), false);
  EXPECT_FALSE(far.ik_converged);
  EXPECT_EQ(far.margin, 0.0);
}

// Near the edge of the workspace the barrier pushes the contact back inside: its force along the
// outward radial direction is negative, and far inside it is zero.
TEST(HandBarrier, ForcePointsBackIntoTheWorkspace) {
  const hand::HandModel h = hand::LoadHandByName("radial3");
  HandBarrierOptions o;
  o.delta_f = 0;  // the target is the contact itself
  HandBarrier b(h, 3, o);
  b.SetPlacement(Identity(3));
  // From finger 0's tip at mid-range, scan outward along +x for the edge of its workspace.
  hand::HandData d(h);
  const Vector3d mid = hand::FingertipPosition(h, d, 0, h.fingers[0].MidRange());
  const Vector3d normal = Vector3d::UnitZ(), t1 = Vector3d::UnitX(), t2 = Vector3d::UnitY();
  double edge = 0;
  for (double x = mid.x(); x < mid.x() + 0.1; x += 0.001) {
    if (!b.Evaluate(0, Vector3d(x, 0, mid.z()), true).ik_converged) break;
    edge = x;
  }
  ASSERT_GT(edge, mid.x() + 0.01);
  const Vector3d near_edge = b.Force(0, Vector3d(edge - 0.001, 0, mid.z()), normal, t1, t2, 0.003);
  EXPECT_LT(near_edge.x(), -1.0) << near_edge.transpose();
  EXPECT_NEAR(near_edge.y(), 0.0, 0.5);  // the finger's plane is y = 0: symmetric
  b.SetPlacement(Identity(3));           // back to the mid-range warm start
  EXPECT_GE(b.Evaluate(0, mid, true).margin, 1.5);
  EXPECT_EQ(b.Force(0, mid, normal, t1, t2, 0.003), Vector3d::Zero());
}

// A target out of reach by more than the ring radius: the ring cannot tell a direction (every
// ring point is out of reach), so the pull takes the contact towards the fingertip's nearest
// reachable position, with the pull's magnitude; without the pull there is no force.
TEST(HandBarrier, AnUnreachableContactIsPulledTowardsTheReachableFingertip) {
  const hand::HandModel h = hand::LoadHandByName("radial3");
  HandBarrierOptions o;
  o.delta_f = 0;
  o.reach_pull = 7;
  HandBarrier b(h, 3, o);
  b.SetPlacement(Identity(3));
  const Vector3d far(0.35, 0.02, 0.05);  // beyond radial3's 13 cm reach
  const Vector3d normal = Vector3d::UnitZ(), t1 = Vector3d::UnitX(), t2 = Vector3d::UnitY();
  const Vector3d f = b.Force(0, far, normal, t1, t2, 0.003);
  EXPECT_NEAR(f.norm(), 7.0, 1e-9);
  // The direction is that from the target to the IK's best fingertip, which is nearer the palm.
  hand::HandData d(h);
  const FingerMargins m = b.Evaluate(0, far, true);
  ASSERT_FALSE(m.ik_converged);
  const Eigen::VectorXd q = hand::SolveIk(h, d, 0, far, h.fingers[0].MidRange(), o.ik).q;
  const Vector3d tip = hand::FingertipPosition(h, d, 0, q);
  EXPECT_GT(f.normalized().dot((tip - far).normalized()), 0.99) << f.transpose();
  EXPECT_NEAR((tip - far).norm(), m.ik_residual_m, 1e-3);
  EXPECT_LT(f.x(), -6.0);  // back towards the hand (+x is away from it here)
  o.reach_pull = 0;
  HandBarrier none(h, 3, o);
  none.SetPlacement(Identity(3));
  EXPECT_EQ(none.Force(0, far, normal, t1, t2, 0.003), Vector3d::Zero());
}

// Contacts fingers 0 .. n-1 reach at the identity placement: each fingertip at 0.3 of its
// joint range is a floating target, its contact delta_f inside along the direction from the palm
// centre (the outward normal).
void ReachableContacts(const hand::HandModel& h, int n, double delta_f,
                       std::vector<Vector3d>* contacts, std::vector<Vector3d>* normals) {
  hand::HandData d(h);
  for (int i = 0; i < n; ++i) {
    const hand::Finger& f = h.fingers[static_cast<size_t>(i)];
    const Vector3d target =
        hand::FingertipPosition(h, d, i, f.Lower() + 0.3 * (f.Upper() - f.Lower()));
    const Vector3d n_i = (target - h.palm.centre).normalized();
    contacts->push_back(target - delta_f * n_i);
    normals->push_back(n_i);
  }
}

// A barrier for fingers 0 .. n-1 at the identity placement, with delta_f, and their reachable
// contacts (ReachableContacts).
HandBarrier PlacedBarrier(const hand::HandModel& h, int n, double delta_f,
                          std::vector<Vector3d>* contacts, std::vector<Vector3d>* normals) {
  ReachableContacts(h, n, delta_f, contacts, normals);
  HandBarrierOptions o;
  o.delta_f = delta_f;
  HandBarrier b(h, n, o);
  b.SetPlacement(Identity(n));
  return b;
}

// The check traces how each finger closes: from the contact back along the outward normal for
// delta_f (the approach) and on past it (the guarded close). radial3's fingers have 3 joints:
// straight lines along the normal.
TEST(HandBarrier, TheCheckTracesEachFingersClosing) {
  const hand::HandModel h = hand::LoadHandByName("radial3");
  const double delta_f = 0.02;
  std::vector<Vector3d> contacts, normals;
  HandBarrier b = PlacedBarrier(h, 3, delta_f, &contacts, &normals);
  const HandBarrierOptions& o = b.options();
  const HandCheck c = b.Check(contacts, normals);
  ASSERT_EQ(c.closing.size(), 3u);
  EXPECT_TRUE(c.closes);
  for (size_t i = 0; i < 3; ++i) {
    const FingerClosing& cl = c.closing[i];
    EXPECT_TRUE(cl.contact_reached) << i;
    EXPECT_LE(cl.contact_residual_m, 1e-4) << i;
    EXPECT_NEAR(cl.approach_m, delta_f, 1e-6) << i;  // the floating target is reachable
    EXPECT_GT(cl.overshoot_m, 0.005) << i;
    EXPECT_LE(cl.overshoot_m, o.guard_overshoot + 1e-9) << i;
    EXPECT_LE(cl.approach_angle_deg, 0.1) << i;
    ASSERT_LT(cl.contact_index, cl.path.size());
    EXPECT_LE((cl.path[cl.contact_index] - contacts[i]).norm(), 1e-4) << i;
    // Every point on the normal's line through the contact (to the IK tolerance), in order.
    double s_prev = 1;
    for (const Vector3d& p : cl.path) {
      const double s = (p - contacts[i]).dot(normals[i]);
      EXPECT_LE(((p - contacts[i]) - s * normals[i]).norm(), 1e-4) << i;
      EXPECT_LT(s, s_prev) << i;
      s_prev = s;
    }
    EXPECT_NEAR((cl.path.front() - contacts[i]).dot(normals[i]), delta_f, 1e-4) << i;
    EXPECT_NEAR((cl.path.back() - contacts[i]).dot(-normals[i]), cl.overshoot_m, 1e-4) << i;
  }
  // Finger 0's floating target reachable but its contact 30 cm out: reachable, yet the finger
  // cannot close onto its contact, so the grasp is not executable.
  HandBarrierOptions deep = o;
  const Vector3d far(0.35, 0, 0.05);
  const Vector3d target0 = contacts[0] + delta_f * normals[0];
  deep.delta_f = (target0 - far).norm();
  std::vector<Vector3d> c2 = contacts, n2 = normals;
  c2[0] = far;
  n2[0] = (target0 - far).normalized();
  for (size_t i = 1; i < 3; ++i) c2[i] = contacts[i] + (delta_f - deep.delta_f) * normals[i];
  HandBarrier b2(h, 3, deep);
  b2.SetPlacement(Identity(3));
  const HandCheck c3 = b2.Check(c2, n2);
  EXPECT_TRUE(c3.reachable);
  EXPECT_FALSE(c3.closing[0].contact_reached);
  EXPECT_GT(c3.closing[0].contact_residual_m, 0.1);
  EXPECT_FALSE(c3.closes);
  EXPECT_FALSE(c3.ok());
  EXPECT_EQ(c3.shortfall, "cannot close finger " +
                              h.fingers[static_cast<size_t>(c3.fingers[0])].name +
                              " onto its contact (IK residual " +
                              core::ToText(c3.closing[0].contact_residual_m) + " m)");
}

// radial4 with 3 contacts: its fourth finger is parked at the clearest of its four postures,
// and the check measures it. In free space its clearance is the smallest of the palm's and the
// used fingers' distances (no object, no table); inside a box that holds it in every posture it
// is a collision named after it.
TEST(HandBarrier, TheFingerNotUsedIsParkedClearOfTheObject) {
  const hand::HandModel h = hand::LoadHandByName("radial4");
  hand::HandData d(h);
  const double delta_f = 0.02;
  std::vector<Vector3d> contacts, normals;
  HandBarrier b = PlacedBarrier(h, 3, delta_f, &contacts, &normals);
  const HandBarrierOptions& o = b.options();
  const HandCheck free = b.Check(contacts, normals);
  EXPECT_TRUE(free.ok());
  ASSERT_EQ(free.parked.size(), 1u);
  const ParkedFinger& p = free.parked[0];
  EXPECT_EQ(p.finger, 3);
  const std::string base = p.posture.substr(0, p.posture.find(','));
  EXPECT_TRUE(base == "zero" || base == "lower" || base == "upper" || base == "mid") << p.posture;
  for (int k = 0; k < p.q.size(); ++k) {
    EXPECT_GE(p.q[k], h.fingers[3].Lower()[k]);
    EXPECT_LE(p.q[k], h.fingers[3].Upper()[k]);
  }
  EXPECT_EQ(p.object_clearance_m, std::numeric_limits<double>::infinity());
  EXPECT_EQ(p.table_clearance_m, std::numeric_limits<double>::infinity());
  EXPECT_GT(p.finger_distance_m, 0.0);
  EXPECT_EQ(p.clearance_m, std::min(p.palm_distance_m, p.finger_distance_m));
  // A box around finger 3's links in every posture parking can give (each joint at its lower or
  // upper limit, zero or mid-range: their capsules' ends and radii, 5 mm more): the parked
  // finger is inside whatever its posture.
  const hand::Finger& f3 = h.fingers[3];
  Vector3d lo = Vector3d::Constant(1e9), hi = -lo;
  const Eigen::VectorXd zero =
      Eigen::VectorXd::Zero(f3.dofs()).cwiseMax(f3.Lower()).cwiseMin(f3.Upper());
  std::vector<Eigen::VectorXd> postures;
  for (int code = 0; code < (1 << (2 * f3.dofs())); ++code) {
    Eigen::VectorXd q(f3.dofs());
    for (int k = 0; k < f3.dofs(); ++k) {
      const int c = (code >> (2 * k)) & 3;
      q[k] = c == 0 ? f3.Lower()[k] : c == 1 ? f3.Upper()[k] : c == 2 ? zero[k] : f3.MidRange()[k];
    }
    postures.push_back(q);
  }
  for (const Eigen::VectorXd& q : postures)
    for (const auto& cap : hand::PlaceCapsules(h, d, 3, q)) {
      if (cap.palm_attached) continue;
      for (const Vector3d& e : {cap.a, cap.b}) {
        lo = lo.cwiseMin(e - Vector3d::Constant(cap.radius + 0.005));
        hi = hi.cwiseMax(e + Vector3d::Constant(cap.radius + 0.005));
      }
    }
  const mesh::MeshDistance box(testing::BoxMesh(0.5 * (hi - lo), 0.5 * (hi + lo)));
  const HandCheck inside = b.Check(contacts, normals, &box);
  ASSERT_EQ(inside.parked.size(), 1u);
  EXPECT_LT(inside.parked[0].object_clearance_m, -0.005);
  EXPECT_FALSE(inside.collision_free);
  EXPECT_FALSE(inside.ok());
  EXPECT_NE(inside.object_penetration_part.find("f3_tip (not used, parked"), std::string::npos)
      << inside.object_penetration_part;
  EXPECT_GE(inside.object_penetration_m, -inside.parked[0].object_clearance_m);
  // With every finger used nothing is parked.
  HandBarrier all(h, 4, o);
  all.SetPlacement(Identity(4));
  std::vector<Vector3d> c4, n4;
  ReachableContacts(h, 4, delta_f, &c4, &n4);
  EXPECT_TRUE(all.Check(c4, n4).parked.empty());
}

// A finger with one joint moves its tip on an arc: it cannot back off along a normal, so its
// approach is its own arc. Two fingers (a hinge each, 5 cm links) with contacts on their arcs,
// the normals 0 and 20 degrees off the arc's tangent: both reach, close delta_f of advance along
// the normal and on past the contact (a 5 cm arc starting 20 degrees off advances 26 mm along
// the normal before it turns 60 degrees away, where hand::TraceClosing stops), and approach at
// the angle between arc and normal.
TEST(HandBarrier, AOneJointFingerApproachesAlongItsOwnArc) {
  auto finger = [](const std::string& n, double y) {
    return "<link name='" + n + "1'/><link name='" + n + "tip'>" +
           "<collision><origin xyz='0 0 0'/><geometry><sphere radius='0.008'/></geometry>"
           "</collision></link>"
           "<joint name='" +
           n + "j' type='revolute'><parent link='palm'/><child link='" + n + "1'/><origin xyz='0 " +
           std::to_string(y) +
           " 0'/><axis xyz='0 1 0'/><limit lower='-1.5' upper='1.5' effort='1' velocity='1'/>"
           "</joint><joint name='" +
           n + "t' type='fixed'><parent link='" + n + "1'/><child link='" + n +
           "tip'/><origin xyz='0 0 0.05'/></joint>";
  };
  const std::string xml =
      "<robot name='hinges'><link name='palm'><collision><geometry><box size='0.04 0.08 0.01'/>"
      "</geometry></collision></link>" +
      finger("a", 0.03) + finger("b", -0.03) + "</robot>";
  const hand::HandModel h = hand::LoadHandFromString(xml, "hinges.urdf");
  ASSERT_EQ(h.size(), 2u);
  hand::HandData d(h);
  const double theta[2] = {0.0, 20.0};
  std::vector<Vector3d> contacts, normals;
  for (int i = 0; i < 2; ++i) {
    Eigen::VectorXd q(1), q1(1);
    q << 0.3;
    q1 << 0.3 + 1e-6;
    const Vector3d p = hand::FingertipPosition(h, d, i, q);
    const Vector3d t = (hand::FingertipPosition(h, d, i, q1) - p).normalized();  // closing way
    // The inward normal -n is the tangent turned by theta about the hinge (y): in the arc's
    // plane, as a surface the finger presses on.
    const Vector3d inward =
        Eigen::AngleAxisd(theta[i] * M_PI / 180, Vector3d::UnitY()).toRotationMatrix() * t;
    contacts.push_back(p);
    normals.push_back(-inward);
  }
  HandBarrier b(h, 2);
  b.SetPlacement(Identity(2));
  const HandCheck c = b.Check(contacts, normals);
  EXPECT_TRUE(c.reachable);
  EXPECT_TRUE(c.closes);
  for (size_t i = 0; i < 2; ++i) {
    const FingerClosing& cl = c.closing[i];
    EXPECT_TRUE(cl.contact_reached) << i;
    EXPECT_NEAR(cl.approach_m, HandBarrierOptions{}.delta_f, 1e-3) << i;
    EXPECT_GE(cl.overshoot_m, HandBarrierOptions{}.min_overshoot) << i;
    EXPECT_NEAR(cl.approach_angle_deg, theta[i], 2.0) << i;
    // Every point of the approach on the arc: 5 cm from the hinge.
    const Vector3d hinge = h.fingers[i].base_palm;
    for (const Vector3d& p : cl.path) {
      const Vector3d r = p - hinge;
      EXPECT_NEAR(std::hypot(r.x(), r.z()), 0.05, 1e-3) << i;
    }
  }
}

// reach_contact: a floating target the finger reaches, but a contact (delta_f further in) it
// cannot: the contact is pulled, with the reach pull's magnitude, towards the fingertip's nearest
// position to min_overshoot past it; the paper's barrier (reach_contact off) does not do that.
TEST(HandBarrier, AContactItsFingerCannotReachIsPulledTowardsWhereItCan) {
  const hand::HandModel h = hand::LoadHandByName("radial3");
  hand::HandData d(h);
  const hand::Finger& f0 = h.fingers[0];
  const Vector3d target =
      hand::FingertipPosition(h, d, 0, f0.Lower() + 0.3 * (f0.Upper() - f0.Lower()));
  const Vector3d far(0.35, 0.0, 0.05);  // beyond radial3's 13 cm reach
  const Vector3d n = (target - far).normalized();
  HandBarrierOptions o;
  o.delta_f = (target - far).norm();
  o.reach_pull = 7;
  Vector3d t1, t2;
  mesh::PlaneBasis(n, &t1, &t2);
  HandBarrier b(h, 3, o);
  b.SetPlacement(Identity(3));
  const FingerMargins m = b.Evaluate(0, target, false, o.ik, &n);
  EXPECT_TRUE(m.ik_converged);
  EXPECT_FALSE(m.contact_reached);
  EXPECT_EQ(m.margin, 0.0);
  EXPECT_GT(m.contact_residual_m, 0.1);
  const Vector3d f = b.Force(0, far, n, t1, t2, 0.003);
  EXPECT_NEAR(f.norm(), 7.0, 1e-9);
  const Vector3d towards = m.contact_tip_world + o.min_overshoot * n - far;
  EXPECT_GT(f.normalized().dot(towards.normalized()), 0.999) << f.transpose();
  o.reach_contact = false;
  HandBarrier paper(h, 3, o);
  paper.SetPlacement(Identity(3));
  EXPECT_TRUE(paper.Evaluate(0, target, false, o.ik, &n).contact_reached);  // not looked at
  EXPECT_GT((paper.Force(0, far, n, t1, t2, 0.003) - f).norm(), 1.0);
}

TEST(HandBarrier, BadOptionsAndPlacementAreNamed) {
  const hand::HandModel h = hand::LoadHandByName("radial3");
  HandBarrierOptions o;
  o.ring_cells = 0;
  VISGRASP_EXPECT_THROW_MESSAGE(HandBarrier b(h, 3, o), "ring_cells = 0");
  o = HandBarrierOptions{};
  o.reach_pull = -1;
  VISGRASP_EXPECT_THROW_MESSAGE(HandBarrier b(h, 3, o), "reach_pull = -1");
  VISGRASP_EXPECT_THROW_MESSAGE(HandBarrier(h, 5),
                                "fingers = 5: the hand has 3 fingers");  // radial3 has 3 fingers
  HandBarrier b(h, 3);
  hand::Placement p = Identity(3);
  p.fingers[1] = 7;
  VISGRASP_EXPECT_THROW_MESSAGE(b.SetPlacement(p), "Placement.finger = 7: no such finger");
  // Warm starts: one per contact, each of its finger's joint count.
  const std::vector<Eigen::VectorXd> two(2, h.fingers[0].MidRange());
  VISGRASP_EXPECT_THROW_MESSAGE(b.SetPlacement(Identity(3), &two),
                                "Placement.q = 2: must hold one configuration per contact");
  std::vector<Eigen::VectorXd> q(3, h.fingers[0].MidRange());
  q[2] = Eigen::VectorXd::Zero(h.fingers[2].dofs() + 1);
  VISGRASP_EXPECT_THROW_MESSAGE(b.SetPlacement(Identity(3), &q),
                                "must have the finger's joint count");
}

}  // namespace
}  // namespace visgrasp::grasp

namespace visgrasp::grasp {
namespace {

// The hand-shaped polygon of thumb, index and middle: the two fingers beside each other keep
// at least their natural fingertip chord c at the floating targets' radius r + delta_f (angle
// 2 asin(c / 2 (r + delta_f))), and the thumb's two angles share the rest of 2 pi equally.
TEST(HandBarrier, ShadowsPolygonKeepsTheFingersChordAndOpposesTheThumb) {
  VISGRASP_REQUIRE_SHARED("hands/shadow_hand/shadow_hand_right.urdf");
  const hand::HandModel h =
      hand::LoadHand(testing::SharedData("hands/shadow_hand/shadow_hand_right.urdf"));
  const HandBarrier b(h, 3);
  ASSERT_TRUE(b.hand_shaped());
  const std::vector<int> fingers = hand::ChooseFingers(h, 3);
  const hand::FingertipPolygon poly = hand::HandPolygon(h, fingers);
  const double r = 0.05, delta_f = b.options().delta_f;
  const std::vector<double> a = b.StartAngles(r);
  ASSERT_EQ(a.size(), 3u);
  EXPECT_EQ(a[0], 0.0);
  // Slots 1 and 2 are the fingers beside each other (slot 0 is the thumb).
  ASSERT_EQ(fingers[0], poly.thumb);
  // At least the natural chord (wider where the natural posture leaves the capsules closer
  // than the barrier wants), and under the thumb's share.
  const double chord = (poly.points[1] - poly.points[2]).norm();
  const double between = std::abs(std::remainder(a[1] - a[2], 2 * M_PI));
  EXPECT_GE(between, 2 * std::asin(chord / (2 * (r + delta_f))) - 1e-9);
  EXPECT_LE(between, 2 * M_PI / 3 + 1e-9);
  // The thumb opposite their midpoint.
  for (const double x : {a[1], a[2]})
    EXPECT_NEAR(std::abs(std::remainder(x, 2 * M_PI)), M_PI - between / 2, 1e-9);
}

}  // namespace
}  // namespace visgrasp::grasp
