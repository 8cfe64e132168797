#include "visgrasp/hand/kinematics.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>

#include <cmath>
#include <filesystem>
#include <limits>
#include <random>

#include "visgrasp/core/error.hpp"

#include "test_support.hpp"

namespace visgrasp::hand {
namespace {

std::vector<std::pair<std::string, HandModel>> Hands() {
  std::vector<std::pair<std::string, HandModel>> out;
  out.emplace_back("radial3", LoadHandByName("radial3"));
  out.emplace_back("radial4", LoadHandByName("radial4"));
  const std::string allegro = testing::SharedData("hands/allegro_hand/allegro_hand_right.urdf");
  const std::string barrett = testing::SharedData("hands/barrett_hand/bhand_model.urdf");
  if (std::filesystem::exists(allegro)) out.emplace_back("allegro", LoadHand(allegro));
  if (std::filesystem::exists(barrett)) out.emplace_back("barrett", LoadHand(barrett));
  // Mimic joints: Shadow's distal joints, every Ability finger's second joint.
  const std::string shadow = testing::SharedData("hands/shadow_hand/shadow_hand_right.urdf");
  const std::string ability = testing::SharedData("hands/ability_hand/ability_hand_right.urdf");
  if (std::filesystem::exists(shadow)) out.emplace_back("shadow", LoadHand(shadow));
  if (std::filesystem::exists(ability)) out.emplace_back("ability", LoadHand(ability));
  return out;
}

double u01(std::mt19937& rng) { return std::uniform_real_distribution<double>(0, 1)(rng); }

Eigen::VectorXd RandomQ(const Finger& f, std::mt19937& rng) {
  Eigen::VectorXd q(f.dofs());
  const Eigen::VectorXd lo = f.Lower(), hi = f.Upper();
  for (int i = 0; i < f.dofs(); ++i)
    q[i] = std::uniform_real_distribution<double>(lo[i], hi[i])(rng);
  return q;
}

TEST(Kinematics, JacobianEqualsCentralDifferencesAndFkEqualsKdl) {
  std::mt19937 rng(7);
  for (const auto& [name, h] : Hands()) {
    HandData d(h);
    for (int f = 0; f < static_cast<int>(h.size()); ++f) {
      for (int trial = 0; trial < 20; ++trial) {
        const Eigen::VectorXd q = RandomQ(h.fingers[f], rng);
        const Eigen::Vector3d p = FingertipJacobian(h, d, f, q);
        const Eigen::Matrix<double, 3, Eigen::Dynamic> J = d.J;
        const double eps = 1e-6;
        for (int i = 0; i < q.size(); ++i) {
          Eigen::VectorXd a = q, b = q;
          a[i] += eps;
          b[i] -= eps;
          const Eigen::Vector3d fd =
              (FingertipPosition(h, d, f, a) - FingertipPosition(h, d, f, b)) / (2 * eps);
          EXPECT_LT((J.col(i) - fd).norm(), 1e-6) << name << " finger " << f << " joint " << i;
        }
        EXPECT_LT((p - FingertipPositionKdl(h, f, q)).norm(), 1e-12) << name << " finger " << f;
      }
    }
  }
}

TEST(Kinematics, IkReachesRandomReachableTargetsFromMidRange) {
  std::mt19937 rng(11);
  for (const auto& [name, h] : Hands()) {
    HandData d(h);
    int converged = 0, total = 0;
    double worst_converged = 0;
    for (int trial = 0; trial < 1000; ++trial) {
      const int f = trial % static_cast<int>(h.size());
      const Finger& finger = h.fingers[f];
      const Eigen::Vector3d target = FingertipPosition(h, d, f, RandomQ(finger, rng));
      const IkResult r = SolveIk(h, d, f, target, finger.MidRange());
      ++total;
      ASSERT_EQ(r.q.size(), finger.dofs());
      EXPECT_TRUE((r.q.array() >= finger.Lower().array() - 1e-12).all() &&
                  (r.q.array() <= finger.Upper().array() + 1e-12).all());
      EXPECT_NEAR((FingertipPosition(h, d, f, r.q) - target).norm(), r.residual_m, 1e-12);
      if (r.status == IkStatus::kConverged) {
        ++converged;
        worst_converged = std::max(worst_converged, r.residual_m);
      }
    }
    EXPECT_GE(converged, 995) << name << ": " << converged << " of " << total;
    EXPECT_LE(worst_converged, 1e-4) << name;
  }
}

// SolveIkClosest: a target the finger reaches is reached to the tight tolerance (a solve to the
// loose one alone may stop anywhere inside it); one 0.5 mm beyond the workspace's boundary is
// accepted within 1 mm at the closest point (0.5 mm); one 10 cm beyond is not.
TEST(Kinematics, IkClosestGoesAsCloseAsTheFingerCan) {
  const HandModel h = LoadHandByName("radial3");
  HandData d(h);
  const Finger& f = h.fingers[0];
  IkOptions tight;
  tight.tolerance = 1e-6;
  const Eigen::Vector3d on = FingertipPosition(h, d, 0, f.Lower() + 0.7 * (f.Upper() - f.Lower()));
  const IkResult a = SolveIkClosest(h, d, 0, on, f.MidRange(), tight, 1e-3);
  EXPECT_EQ(a.status, IkStatus::kConverged);
  EXPECT_LE(a.residual_m, 1e-6);
  // The boundary: the closest reachable point to a target far out along the base's direction.
  const Eigen::Vector3d out = f.base_palm + 0.5 * (on - f.base_palm).normalized();
  const IkResult edge = SolveIk(h, d, 0, out, f.MidRange(), tight);
  ASSERT_EQ(edge.status, IkStatus::kUnreachable);
  const Eigen::Vector3d p = FingertipPosition(h, d, 0, edge.q);
  const Eigen::Vector3d beyond = p + 0.0005 * (out - p).normalized();
  EXPECT_EQ(SolveIk(h, d, 0, beyond, edge.q, tight).status, IkStatus::kUnreachable);
  const IkResult b = SolveIkClosest(h, d, 0, beyond, edge.q, tight, 1e-3);
  EXPECT_EQ(b.status, IkStatus::kConverged);
  EXPECT_NEAR(b.residual_m, 0.0005, 5e-5);
  const IkResult c = SolveIkClosest(h, d, 0, out, f.MidRange(), tight, 1e-3);
  EXPECT_EQ(c.status, IkStatus::kUnreachable);
  EXPECT_GT(c.residual_m, 0.1);
}

TEST(Kinematics, UnreachableTargetIsAStatus) {
  const HandModel h = LoadHandByName("radial4");
  HandData d(h);
  const IkResult r = SolveIk(h, d, 0, Eigen::Vector3d(1.0, 0, 0), h.fingers[0].MidRange());
  EXPECT_EQ(r.status, IkStatus::kUnreachable);
  EXPECT_GT(r.residual_m, 0.5);
  EXPECT_STREQ(ToString(r.status), "unreachable");
}

TEST(Kinematics, ANonFiniteTargetIsUnreachableWithAConfigurationOfTheFingersSize) {
  // The planner once handed IK a target at infinity (an option of 1e308): the result held no
  // configuration and the joint-limit margin read past its end.
  const HandModel h = LoadHandByName("radial4");
  HandData d(h);
  for (const double bad : {std::numeric_limits<double>::infinity(), std::nan("")}) {
    const IkResult r = SolveIk(h, d, 0, Eigen::Vector3d(bad, 0, 0.1), h.fingers[0].MidRange());
    EXPECT_EQ(r.status, IkStatus::kUnreachable);
    ASSERT_EQ(r.q.size(), h.fingers[0].dofs());
    EXPECT_TRUE(r.q.allFinite());
    EXPECT_GE(JointLimitMargin(h.fingers[0], r.q), 0.0);
  }
}

TEST(Kinematics, MarginsAndSingularity) {
  const HandModel h = LoadHandByName("radial4");
  HandData d(h);
  const Finger& f = h.fingers[0];
  EXPECT_DOUBLE_EQ(JointLimitMargin(f, f.MidRange()), 1.0);
  EXPECT_DOUBLE_EQ(JointLimitMargin(f, f.Lower()), 0.0);
  // A straight finger (all flexions 0) is singular: it cannot extend.
  Eigen::VectorXd straight = Eigen::VectorXd::Zero(4);
  FingertipJacobian(h, d, 0, straight);
  // From the eigenvalues of J J^T: the floor is sqrt(machine epsilon), 1.5e-8.
  EXPECT_LT(InverseConditionNumber(d.J), 1e-7);
  // Against the SVD on a generic configuration.
  Eigen::VectorXd q(4);
  q << 0.1, -0.3, 0.7, 0.4;
  FingertipJacobian(h, d, 0, q);
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(d.J);
  EXPECT_NEAR(InverseConditionNumber(d.J), svd.singularValues()[2] / svd.singularValues()[0],
              1e-12);
  FingertipJacobian(h, d, 0, f.MidRange());
  EXPECT_GT(InverseConditionNumber(d.J), 0.05);
}

TEST(Kinematics, InverseConditionNumberOfFingersWithOneOrTwoJointsIsTheSvdsRatio) {
  // Fingers with fewer joints than 3 have rank <= 2: the ratio is of their own singular values.
  Eigen::Matrix<double, 3, Eigen::Dynamic> J(3, 2);
  J << 0.03, -0.01, 0.02, 0.05, -0.04, 0.005;
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(J);
  EXPECT_NEAR(InverseConditionNumber(J), svd.singularValues()[1] / svd.singularValues()[0], 1e-12);
  // Two parallel columns: singular, to the square root of machine epsilon.
  J.col(1) = -2 * J.col(0);
  EXPECT_LT(InverseConditionNumber(J), 1e-7);
  // One column is always perfectly conditioned; a zero column is singular.
  Eigen::Matrix<double, 3, Eigen::Dynamic> one(3, 1);
  one << 0.01, 0.02, -0.03;
  EXPECT_DOUBLE_EQ(InverseConditionNumber(one), 1.0);
  one.setZero();
  EXPECT_EQ(InverseConditionNumber(one), 0.0);
}

TEST(Kinematics, SegmentAndCollisionDistances) {
  EXPECT_NEAR(SegmentDistance({0, 0, 0}, {1, 0, 0}, {0.5, 1, 0}, {0.5, 2, 0}), 1.0, 1e-15);
  EXPECT_NEAR(SegmentDistance({0, 0, 0}, {1, 0, 0}, {2, 0, 1}, {3, 0, 1}), std::sqrt(2.0), 1e-15);
  EXPECT_NEAR(SegmentDistance({0, 0, 0}, {0, 0, 0}, {0, 3, 0}, {0, 3, 0}), 3.0, 1e-15);
  const HandModel h = LoadHandByName("radial4");
  HandData d(h);
  const auto a = PlaceCapsules(h, d, 0, h.fingers[0].MidRange());
  const auto b = PlaceCapsules(h, d, 2, h.fingers[2].MidRange());
  // Opposite fingers at mid-range lean slightly inward: apart by the tips' distance less radii.
  EXPECT_GT(FingerFingerDistance(a, b), 0.0);
  EXPECT_GT(FingerPalmDistance(h, a), 0.0);
  // Curled fully, a finger's distal link comes down towards the palm.
  const auto curled = PlaceCapsules(h, d, 0, h.fingers[0].Upper());
  EXPECT_LT(FingerPalmDistance(h, curled), FingerPalmDistance(h, a));
}

// FingerFingerDistance skips the capsule pairs whose bounding spheres are farther apart than the
// smallest distance so far: the minimum must be the brute force's, to the last bit, whether the
// capsules overlap (negative distances), touch or lie far apart.
TEST(Kinematics, FingerDistanceSkipsOnlyPairsThatCannotBeCloser) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-0.05, 0.05), r(0.001, 0.02);
  int multi_pair_cases = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    const double spread = trial % 3 == 0 ? 0.2 : 1.0;  // crowded sets overlap
    auto capsules = [&](int n, const Eigen::Vector3d& at) {
      std::vector<PlacedCapsule> out;
      for (int i = 0; i < n; ++i) {
        const Eigen::Vector3d a = at + spread * Eigen::Vector3d(u(rng), u(rng), u(rng));
        const Eigen::Vector3d b =
            trial % 7 == 0 ? a : Eigen::Vector3d(a + Eigen::Vector3d(u(rng), u(rng), u(rng)));
        out.push_back({a, b, r(rng), i, false});
      }
      return out;
    };
    const auto a = capsules(1 + trial % 5, Eigen::Vector3d::Zero());
    const auto b = capsules(1 + trial % 4, Eigen::Vector3d(0.08 * (trial % 2), 0, 0));
    double brute = std::numeric_limits<double>::infinity();
    for (const auto& x : a)
      for (const auto& y : b)
        brute = std::min(brute, SegmentDistance(x.a, x.b, y.a, y.b) - x.radius - y.radius);
    EXPECT_EQ(FingerFingerDistance(a, b), brute) << "trial " << trial;
    if (a.size() * b.size() > 1) ++multi_pair_cases;
  }
  EXPECT_GT(multi_pair_cases, 1000);
}

// SolveIk remembers the fingertip and Jacobian of the configuration its last descent started
// from (the barrier's ring warm-starts eight solves from one): a solve with that memo must equal,
// to the last bit, the same solve on fresh scratch data.
TEST(Kinematics, IkFromARememberedStartEqualsAFreshSolve) {
  std::mt19937 rng(13);
  for (const auto& [name, h] : Hands()) {
    HandData warm(h);
    for (int trial = 0; trial < 200; ++trial) {
      const int f = trial % static_cast<int>(h.size());
      const Finger& finger = h.fingers[f];
      const Eigen::VectorXd q0 = RandomQ(finger, rng);
      for (int k = 0; k < 3; ++k) {  // three targets from the same start
        const Eigen::Vector3d target =
            FingertipPosition(h, warm, f, RandomQ(finger, rng)) +
            Eigen::Vector3d(u01(rng), u01(rng), u01(rng)) * (k == 2 ? 0.05 : 0.0);
        IkOptions o;
        o.restarts = k;
        const IkResult a = SolveIk(h, warm, f, target, q0, o);
        HandData fresh(h);
        const IkResult b = SolveIk(h, fresh, f, target, q0, o);
        EXPECT_EQ(a.q, b.q) << name << " finger " << f << " trial " << trial;
        EXPECT_EQ(a.residual_m, b.residual_m);
        EXPECT_EQ(a.iterations, b.iterations);
      }
    }
  }
}

TEST(Kinematics, ChooseFingersSpreadsThem) {
  const HandModel h = LoadHandByName("radial4");
  EXPECT_EQ(ChooseFingers(h, 4).size(), 4u);
  const auto three = ChooseFingers(h, 3);
  EXPECT_EQ(three.size(), 3u);
  VISGRASP_EXPECT_THROW_MESSAGE(ChooseFingers(h, 5), "fingers = 5: the hand has 4 fingers");
}

TEST(Kinematics, PlacementPutsTheContactsWithinReach) {
  const HandModel h = LoadHandByName("radial3");
  // Three contacts 120 degrees apart on a 4.5 cm circle in the plane z = 0.1, normal +z.
  const Eigen::Vector3d c(0.01, -0.02, 0.1), n(0, 0, 1);
  std::vector<Eigen::Vector3d> contacts;
  for (int i = 0; i < 3; ++i) {
    const double a = 0.3 + 2 * M_PI * i / 3;
    contacts.push_back(c + 0.045 * Eigen::Vector3d(std::cos(a), std::sin(a), 0));
  }
  const Placement p = PlaceHand(h, contacts, n, c);
  // The palm faces the plane from above: its normal points down, its centre above the plane.
  EXPECT_NEAR((p.T_world_palm.linear() * h.palm_normal).dot(n), -1.0, 1e-9);
  EXPECT_GT((p.T_world_palm * h.palm.centre - c).dot(n), 0.02);
  HandData d(h);
  for (int i = 0; i < 3; ++i) {
    const Eigen::Vector3d target_palm = p.T_world_palm.inverse() * contacts[i];
    const IkResult r = SolveIk(h, d, p.fingers[i], target_palm, h.fingers[p.fingers[i]].MidRange());
    EXPECT_EQ(r.status, IkStatus::kConverged)
        << "contact " << i << " residual " << r.residual_m << " target " << target_palm.transpose()
        << " standoff " << p.standoff_m;
  }
}

}  // namespace
}  // namespace visgrasp::hand
