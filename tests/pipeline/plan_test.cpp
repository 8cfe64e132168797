#include "visgrasp/pipeline/plan.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <tuple>

#include "test_support.hpp"
#include "visgrasp/hand/hand_model.hpp"
#include "visgrasp/scene/cameras.hpp"
#include "visgrasp/scene/objects.hpp"
#include "visgrasp/scene/render.hpp"

namespace visgrasp::pipeline {
namespace {

struct Prepared {
  scene::Object object;
  camera::ViewSet views;
  std::vector<vision::Silhouette> silhouettes;
  recon::PreshapeResult pre;
};

Prepared Prepare(scene::Object object, int fingers) {
  Prepared p{std::move(object), {}, {}, {}};
  p.views = scene::RenderViews(p.object.mesh, scene::MakeEyeInHandCameras(p.object.mesh, {}));
  p.silhouettes = vision::ExtractSilhouettes(p.views);
  recon::PreshapeOptions po;
  po.fingers = fingers;
  p.pre = recon::Preshape(p.views, p.silhouettes, po);
  return p;
}

Prepared Prepare(const std::string& name, int fingers) {
  return Prepare(scene::MakeProceduralObject(name), fingers);
}

PlanningResult RunPlanning(const Prepared& p, double k_cm, bool parallel,
                           const hand::HandModel* hand = nullptr,
                           int queue = PlanningOptions{}.snapshot_queue, bool search = false) {
  const vision::SilhouetteLookup hull(p.views, p.silhouettes);
  PlanningOptions o;
  o.planner.k_cm = k_cm;
  o.search.enabled = search;
  o.parallel = parallel;
  o.snapshot_queue = queue;
  recon::ReconstructionOptions ro;
  ro.snapshot_every = 10;
  return ReconstructAndPlan(p.pre, hull, p.views.support_plane, hand, ro, o);
}

// The acceptance's kinematic criteria on a planned grasp with a hand.
void ExpectExecutable(const PlanningResult& r, const std::string& what) {
  ASSERT_TRUE(r.hand) << what;
  const grasp::HandCheck& h = *r.hand;
  EXPECT_TRUE(h.reachable) << what;
  EXPECT_TRUE(h.within_limits) << what;
  for (const auto& m : h.margins) EXPECT_LE(m.ik_residual_m, 1e-3) << what;
  const double safety = grasp::HandBarrierOptions{}.safety_distance;
  EXPECT_GE(h.min_finger_distance_m, safety) << what;
  EXPECT_GE(h.min_palm_distance_m, safety) << what;
  EXPECT_GE(h.min_table_clearance_m, 0.0) << what;  // no link, no palm corner under the table
  for (const auto& c : r.final_plan.positions) EXPECT_GE(c.z(), 0.0) << what;
}

// The paper's experiments: the teddy with 3 fingers (radial3), the bottle with 4 (radial4),
// k_cm = 1 and 0, with the hands' kinematic barrier and our default k_n.
TEST(Planning, TeddyAndBottleForBothCentreOfMassWeights) {
  for (const auto& [name, hand_name, fingers] :
       {std::tuple<std::string, std::string, int>{"teddy", "radial3", 3},
        {"bottle", "radial4", 4}}) {
    const Prepared p = Prepare(name, fingers);
    const hand::HandModel h = hand::LoadHandByName(hand_name);
    const PlanningResult with = RunPlanning(p, 1.0, false, &h);
    const PlanningResult without = RunPlanning(p, 0.0, false, &h);
    for (const auto* r : {&with, &without}) {
      const std::string what = name + " k_cm " + (r == &with ? "1" : "0");
      EXPECT_EQ(r->reconstruction.status, recon::ReconstructionStatus::kConverged) << what;
      EXPECT_TRUE(r->final_plan.converged) << what << " max force " << r->final_plan.max_force;
      EXPECT_LE(r->final_plan.metrics.equilateral_error_deg, 3.0) << what;
      ExpectExecutable(*r, what);
    }
    EXPECT_LE(with.final_plan.metrics.com_plane_distance_m, 0.003) << name;
    // k_cm = 0 frees the plane from the centre of mass: it moves away from it (the paper's
    // Fig. 7). The paper's reason, "to achieve a more extended area", is not a property of the
    // descent: the area force pushes each contact radially, which is not the polygon area's
    // gradient, so the two runs end in different local equilibria with no order between their
    // areas (on the teddy, 35.1 cm^2 without and 36.3 cm^2 with the centre of mass).
    EXPECT_GT(without.final_plan.metrics.com_plane_distance_m, 0.002) << name;
  }
}

// Mean length of the final surface's grid edges along the meridians and parallels.
double GridSpacing(const recon::Snapshot& s) {
  const recon::Grid& g = s.grid;
  double sum = 0;
  int count = 0;
  for (int j = 0; j < g.parallels; ++j)
    for (int i = 0; i < g.meridians; ++i) {
      const Eigen::Vector3d& x = s.positions[g.Index(j, i)];
      sum += (s.positions[g.Index(j, i + 1)] - x).norm();
      ++count;
      if (j + 1 < g.parallels) {
        sum += (s.positions[g.Index(j + 1, i)] - x).norm();
        ++count;
      }
    }
  return sum / count;
}

TEST(PlanningThreads, TwoThreadsGiveTheSerialResult) {
  // The default hand-over: the reconstruction waits at a snapshot until the planner has taken
  // the previous one, so the planner thread sees every snapshot, as the serial run does, and
  // ends on the same grasp (the acceptance asks for one grid spacing; the runs are identical).
  const Prepared p = Prepare("teddy", 3);
  const hand::HandModel radial3 = hand::LoadHandByName("radial3");
  const PlanningResult serial = RunPlanning(p, 1.0, false, &radial3);
  const PlanningResult par = RunPlanning(p, 1.0, true, &radial3);
  const PlanningResult queued = RunPlanning(p, 1.0, true, &radial3, 1);
  ASSERT_EQ(par.iterations_per_snapshot, serial.iterations_per_snapshot);
  ASSERT_EQ(queued.iterations_per_snapshot, serial.iterations_per_snapshot);
  const double spacing = GridSpacing(*serial.reconstruction.history.back());
  EXPECT_GT(spacing, 0.003);
  ASSERT_EQ(par.final_plan.positions.size(), 3u);
  for (size_t i = 0; i < 3; ++i) {
    EXPECT_LE((par.final_plan.positions[i] - serial.final_plan.positions[i]).norm(), 1e-12)
        << "finger " << i << ", grid spacing " << spacing;
    EXPECT_LE((queued.final_plan.positions[i] - serial.final_plan.positions[i]).norm(), 1e-12)
        << "finger " << i << ", queue of 1";
  }
  EXPECT_EQ(par.status, serial.status);
  ExpectExecutable(par, "teddy radial3, two threads");
}

TEST(PlanningThreads, ThePlannerCanSkipToTheNewestSnapshot) {
  // The newest-snapshot hand-over: the planner works on whichever snapshots it catches; it must
  // end converged on the final surface with a valid grasp (which grasp depends on timing).
  const Prepared p = Prepare("teddy", 3);
  const vision::SilhouetteLookup hull(p.views, p.silhouettes);
  PlanningOptions o;
  o.every_snapshot = false;
  recon::ReconstructionOptions ro;
  ro.snapshot_every = 10;
  const PlanningResult par = ReconstructAndPlan(p.pre, hull, p.views.support_plane, nullptr, ro, o);
  EXPECT_EQ(par.reconstruction.status, recon::ReconstructionStatus::kConverged);
  ASSERT_TRUE(par.final_plan.converged) << par.final_plan.max_force;
  EXPECT_GE(par.iterations_per_snapshot.size(), 2u);  // at least the first and the final one
  EXPECT_EQ(par.reconstruction_wait_ms, 0.0);         // the reconstruction never waited
  EXPECT_LE(par.final_plan.metrics.equilateral_error_deg, 3.0);
  EXPECT_LE(par.final_plan.metrics.com_plane_distance_m, 0.003);
  for (const auto& c : par.final_plan.positions) EXPECT_GE(c.z(), 0.0);
}

// With the hand's kinematic barrier the teddy becomes reachable by radial3 (without it the
// floating grasp was 2-3 mm out of reach) and the grasp keeps the geometric criteria.
TEST(Planning, TheBarrierMakesTheTeddyGraspExecutableByRadial3) {
  const Prepared p = Prepare("teddy", 3);
  const hand::HandModel radial3 = hand::LoadHandByName("radial3");
  const PlanningResult r = RunPlanning(p, 1.0, false, &radial3);
  EXPECT_NE(r.status, grasp::PlanStatus::kUnreachable);
  EXPECT_NE(r.status, grasp::PlanStatus::kNoReachableStart);
  ExpectExecutable(r, "teddy radial3");
  EXPECT_LE(r.final_plan.metrics.equilateral_error_deg, 3.0);
  EXPECT_LE(r.final_plan.metrics.com_plane_distance_m, 0.003);
  EXPECT_GT(r.ik_solves, 0);
}

TEST(Planning, SphereAndEllipsoidWithBothRadialHands) {
  for (const std::string name : {"sphere", "ellipsoid"}) {
    for (const auto& [hand_name, fingers] :
         {std::pair<std::string, int>{"radial3", 3}, {"radial4", 4}}) {
      const Prepared p = Prepare(name, fingers);
      const hand::HandModel h = hand::LoadHandByName(hand_name);
      const PlanningResult r = RunPlanning(p, 1.0, false, &h);
      const std::string what = name + " " + hand_name;
      EXPECT_TRUE(r.final_plan.converged) << what;
      ExpectExecutable(r, what);
      EXPECT_LE(r.final_plan.metrics.equilateral_error_deg, 1.0) << what;
      EXPECT_LE(r.final_plan.metrics.com_plane_distance_m, 0.001) << what;
    }
  }
}

// A hand far too small for the object: the outcome is a status with the reason, not a throw.
TEST(Planning, AHandThatCannotReachIsAStatus) {
  Prepared p{scene::MakeProceduralObject("box", 0.6), {}, {}, {}};
  p.views = scene::RenderViews(p.object.mesh, scene::MakeEyeInHandCameras(p.object.mesh, {}));
  p.silhouettes = vision::ExtractSilhouettes(p.views);
  recon::PreshapeOptions po;
  po.fingers = 3;
  p.pre = recon::Preshape(p.views, p.silhouettes, po);
  const hand::HandModel radial3 = hand::LoadHandByName("radial3");
  PlanningResult r;
  ASSERT_NO_THROW(r = RunPlanning(p, 1.0, false, &radial3));
  EXPECT_EQ(r.status, grasp::PlanStatus::kNoReachableStart) << grasp::ToString(r.status);
  ASSERT_TRUE(r.hand);
  EXPECT_FALSE(r.hand->reachable);
}

// The planner's own check and search: a grasp that is not executable or not force closure on
// the reconstruction is planned again on the final surface from the search's starts (and
// continued with a stronger normal alignment). On the YCB power drill with radial3 the first
// grasp fails the check.
TEST(Planning, ThePlannersOwnCheckTriesOtherStartsAndKeepsTheBest) {
  VISGRASP_REQUIRE_SHARED("objects/ycb_power_drill.obj");
  const Prepared p =
      Prepare(scene::LoadObject(testing::SharedData("objects/ycb_power_drill.obj")), 3);
  const hand::HandModel radial3 = hand::LoadHandByName("radial3");
  const vision::SilhouetteLookup hull(p.views, p.silhouettes);
  PlanningOptions o;
  o.search.enabled = false;
  const PlanningResult once =
      ReconstructAndPlan(p.pre, hull, p.views.support_plane, &radial3, {}, o);
  ASSERT_EQ(once.attempts.size(), 1u);
  EXPECT_FALSE(once.attempts[0].good());
  o.search.enabled = true;
  const PlanningResult r = ReconstructAndPlan(p.pre, hull, p.views.support_plane, &radial3, {}, o);
  ASSERT_GT(r.attempts.size(), 1u);
  // The first attempt is the same planning as without the fallback.
  EXPECT_EQ(r.attempts[0].status, once.attempts[0].status);
  EXPECT_EQ(r.attempts[0].quality.force_closure, once.attempts[0].quality.force_closure);
  const PlanningAttempt& kept = r.attempts[static_cast<size_t>(r.chosen_attempt)];
  EXPECT_TRUE(kept.good());
  for (const auto& a : r.attempts) EXPECT_FALSE(a.Better(kept));
  EXPECT_EQ(r.initial_plane, kept.plane);
  ExpectExecutable(r, "power drill radial3");
}

// The Ability hand's fingers have one joint each (and a coupled one), its thumb two: their
// fingertips reach only arcs and a surface, and with 3 fingers no floating contact on the
// 9 x 5 x 4 cm ellipsoid is one they all reach. Closed the hand's way, the grasp is executable,
// in force closure on the reconstruction, and closed onto the true ellipsoid by the same paths
// it holds it (force closure there too).
TEST(Planning, TheAbilityHandClosesOntoTheEllipsoid) {
  VISGRASP_REQUIRE_SHARED("hands/ability_hand/ability_hand_right.urdf");
  const hand::HandModel ability =
      hand::LoadHand(testing::SharedData("hands/ability_hand/ability_hand_right.urdf"));
  const Prepared p = Prepare("ellipsoid", 3);
  const vision::SilhouetteLookup hull(p.views, p.silhouettes);
  PlanningOptions o;
  o.closing.enabled = false;
  const PlanningResult without =
      ReconstructAndPlan(p.pre, hull, p.views.support_plane, &ability, {}, o);
  EXPECT_FALSE(without.attempts[static_cast<size_t>(without.chosen_attempt)].good());
  for (const auto& a : without.attempts) EXPECT_FALSE(a.closed);
  o.closing.enabled = true;
  const PlanningResult r = ReconstructAndPlan(p.pre, hull, p.views.support_plane, &ability, {}, o);
  const PlanningAttempt& kept = r.attempts[static_cast<size_t>(r.chosen_attempt)];
  EXPECT_TRUE(kept.closed);
  EXPECT_TRUE(kept.good());
  for (const auto& a : r.attempts) EXPECT_FALSE(a.Better(kept));
  ExpectExecutable(r, "ellipsoid ability 3");
  ASSERT_TRUE(r.hand);
  EXPECT_TRUE(r.hand->ok());
  const eval::TrueGrasp truth = EvaluatePlanOnTruth(r, p.object.mesh, o.quality);
  EXPECT_TRUE(truth.all_hit);
  EXPECT_TRUE(truth.quality.force_closure);
}

// The Ability hand with all 5 fingers on the ellipsoid at 8 cm (at its default 12 cm, and at
// 10 cm, five fingers fit): no grasp is both good and sure (its one-joint fingers reach only arcs,
// and five of them do not all reach one section of so small an object). With one finger fewer at a
// time (PlanningOptions::min_fingers) the planner finds one: good, with fewer fingers, the others
// parked clear of the reconstruction, the table, the palm and the used fingers; the trajectory
// holds them there, and the grasp closes onto the true ellipsoid.
TEST(Planning, AHandThatCannotUseAllItsFingersGraspsWithFewer) {
  VISGRASP_REQUIRE_SHARED("hands/ability_hand/ability_hand_right.urdf");
  const hand::HandModel ability =
      hand::LoadHand(testing::SharedData("hands/ability_hand/ability_hand_right.urdf"));
  const Prepared p = Prepare(scene::MakeProceduralObject("ellipsoid", 0.08), 5);
  const vision::SilhouetteLookup hull(p.views, p.silhouettes);
  PlanningOptions o;
  o.min_fingers = 5;
  const PlanningResult all =
      ReconstructAndPlan(p.pre, hull, p.views.support_plane, &ability, {}, o);
  EXPECT_LT(all.attempts[static_cast<size_t>(all.chosen_attempt)].tier(), 3);
  for (const auto& a : all.attempts) EXPECT_EQ(a.fingers, 5);
  o.min_fingers = 3;
  const PlanningResult r = ReconstructAndPlan(p.pre, hull, p.views.support_plane, &ability, {}, o);
  const PlanningAttempt& kept = r.attempts[static_cast<size_t>(r.chosen_attempt)];
  EXPECT_TRUE(kept.good());
  EXPECT_EQ(kept.tier(), 3);
  EXPECT_LT(kept.fingers, 5);
  EXPECT_GE(kept.fingers, 3);
  // The first pass is the one with every finger; fewer only after it, in decreasing counts.
  ASSERT_GT(r.attempts.size(), all.attempts.size());
  for (size_t k = 0; k < all.attempts.size(); ++k) EXPECT_EQ(r.attempts[k].fingers, 5) << k;
  for (size_t k = 1; k < r.attempts.size(); ++k)
    EXPECT_LE(r.attempts[k].fingers, r.attempts[k - 1].fingers) << k;
  ExpectExecutable(r, "ellipsoid ability 5 -> fewer");
  ASSERT_TRUE(r.hand);
  EXPECT_TRUE(r.hand->ok());
  ASSERT_EQ(r.final_plan.positions.size(), static_cast<size_t>(kept.fingers));
  ASSERT_EQ(r.hand->parked.size(), static_cast<size_t>(5 - kept.fingers));
  std::vector<bool> seen(5, false);
  for (const int f : r.hand->fingers) seen[static_cast<size_t>(f)] = true;
  for (const auto& pk : r.hand->parked) {
    EXPECT_FALSE(seen[static_cast<size_t>(pk.finger)]) << pk.finger;  // used or parked, once
    seen[static_cast<size_t>(pk.finger)] = true;
    EXPECT_GE(pk.object_clearance_m, 0.0) << pk.finger;
    EXPECT_GE(pk.table_clearance_m, 0.0) << pk.finger;
    EXPECT_GE(pk.finger_distance_m, 0.0) << pk.finger;
    EXPECT_EQ(pk.clearance_m, std::min({pk.object_clearance_m, pk.table_clearance_m,
                                        pk.palm_distance_m, pk.finger_distance_m}));
    const hand::Finger& fi = ability.fingers[static_cast<size_t>(pk.finger)];
    ASSERT_EQ(pk.q.size(), fi.dofs());
    for (int k = 0; k < fi.dofs(); ++k) {
      EXPECT_GE(pk.q[k], fi.Lower()[k]);
      EXPECT_LE(pk.q[k], fi.Upper()[k]);
    }
  }
  for (const bool s : seen) EXPECT_TRUE(s);
  const eval::TrueGrasp truth = EvaluatePlanOnTruth(r, p.object.mesh, o.quality);
  EXPECT_TRUE(truth.all_hit);
  EXPECT_TRUE(truth.quality.force_closure);
  // The trajectory: the used fingers' joints, then the parked ones', held still.
  traj::TrajectoryOptions to;
  to.default_joint_velocity = 2.0;
  const traj::Trajectory t = traj::PlanTrajectory(ability, MotionFromPlan(r), to);
  ASSERT_EQ(t.status, traj::TrajectoryStatus::kOk) << t.message;
  int used = 0, held = 0;
  for (const int f : r.hand->fingers) used += ability.fingers[static_cast<size_t>(f)].dofs();
  for (const auto& pk : r.hand->parked) held += pk.q.size();
  ASSERT_EQ(t.joint_names.size(), static_cast<size_t>(used + held));
  for (const auto& pt : t.points) {
    int col = used;
    for (const auto& pk : r.hand->parked)
      for (int k = 0; k < pk.q.size(); ++k, ++col) {
        EXPECT_EQ(pt.positions[static_cast<size_t>(col)], pk.q[k]);
        EXPECT_EQ(pt.velocities[static_cast<size_t>(col)], 0.0);
      }
  }
  PlanningOptions bad;
  bad.min_fingers = 1;
  VISGRASP_EXPECT_THROW_MESSAGE(bad.Validate(), "min_fingers = 1: must be >= 2");
}

TEST(Planning, AGoodFirstGraspIsTheOnlyAttempt) {
  const Prepared p = Prepare("sphere", 3);
  const hand::HandModel radial3 = hand::LoadHandByName("radial3");
  const vision::SilhouetteLookup hull(p.views, p.silhouettes);
  PlanningOptions o;
  o.parallel = false;
  // Full rim support for every contact: on a sphere the tangent segments (13-20 mm with 13
  // views) depend only on where a contact falls between the views, and the default thresholds
  // (1 to 15 mm, 0 from 30) would rank equally good grasps by that alone.
  o.search.rim_sure_m = 0.05;
  o.search.rim_doubtful_m = 0.06;
  recon::ReconstructionOptions ro;
  ro.snapshot_every = 10;
  const PlanningResult r = ReconstructAndPlan(p.pre, hull, p.views.support_plane, &radial3, ro, o);
  // On a sphere every equilateral grasp through the centre is as good: no start beats it.
  ASSERT_EQ(r.attempts.size(), 1u);
  EXPECT_TRUE(r.attempts[0].good());
  EXPECT_TRUE(r.attempts[0].quality.force_closure);
  EXPECT_GT(r.attempts[0].quality.epsilon, 0.1);  // three contacts 120 degrees apart on a sphere
  EXPECT_EQ(r.initial_plane, p.pre.grasp.plane);
}

}  // namespace
}  // namespace visgrasp::pipeline

namespace visgrasp::pipeline {
namespace {

// The robust score on a reconstructed sphere (radius R = 50 mm): the normal turns by r / R
// over a fingertip radius r, so the uncertainty is half that and the cone's half-angle shrinks
// by it; on a sphere's equator every rim ray leaves the hull's surface within about a hull
// facet (R tan(30 deg) each way for 13 views around), and the contacts are sure.
TEST(Search, RobustScoreOnASphere) {
  const Prepared p = Prepare("sphere", 3);
  const vision::SilhouetteLookup hull(p.views, p.silhouettes);
  PlanningOptions o;
  o.search.enabled = false;
  const PlanningResult r = ReconstructAndPlan(p.pre, hull, p.views.support_plane, nullptr, {}, o);
  const recon::Snapshot& s = r.reconstruction.surface;
  const double R = 0.05;
  std::vector<Eigen::Vector3d> x, n;
  for (int k = 0; k < 3; ++k) {
    const double a = 2 * M_PI * k / 3;
    const Eigen::Vector3d d(std::cos(a), std::sin(a), 0);
    const grasp::ContactFrame f =
        grasp::EvaluateContact(s, grasp::NearestContact(s, s.centre_of_mass + R * d));
    x.push_back(f.position);
    n.push_back(f.normal);
  }
  const grasp::SearchOptions so;
  const grasp::RobustScore score = grasp::ScoreGrasp(s, x, n, &hull, o.quality, so);
  const double spread = 0.5 * so.fingertip_radius_m / R;
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(score.normal_spread_deg[k] * M_PI / 180, spread, 0.3 * spread) << k;
    EXPECT_NEAR(score.mu[k],
                std::tan(std::atan(o.quality.mu) - score.normal_spread_deg[k] * M_PI / 180), 1e-12);
    EXPECT_GT(score.tangent_segment_m[k], 0.0) << k;
    EXPECT_LE(score.tangent_segment_m[k], 2 * R * std::tan(M_PI / 6)) << k;
  }
  EXPECT_TRUE(score.force_closure);
  EXPECT_FALSE(score.marginal());
  // The narrowed cones hold less than the nominal ones, more than none.
  const eval::WrenchQuality nominal = eval::QualityOfWrenches(
      eval::ContactWrenches(x, {-n[0], -n[1], -n[2]}, s.centre_of_mass,
                            eval::LargestDistance(s.positions, s.centre_of_mass), o.quality));
  EXPECT_LT(score.epsilon, nominal.epsilon);
  EXPECT_GT(score.epsilon, 0.5 * nominal.epsilon);
}

}  // namespace
}  // namespace visgrasp::pipeline

namespace visgrasp::pipeline {
namespace {

// The search's refinements run in worker threads: the kept grasp and every attempt are the
// same with 1, 2 and 3 workers (each start is refined alone; the choice is made in order). On
// the default teddy with radial3 the first grasp is not sure (its cones narrowed by the
// normal's uncertainty do not close), so the search refines several starts.
TEST(SearchThreads, TheResultDoesNotDependOnTheWorkers) {
  const Prepared p = Prepare("teddy", 3);
  const hand::HandModel radial3 = hand::LoadHandByName("radial3");
  const vision::SilhouetteLookup hull(p.views, p.silhouettes);
  std::vector<PlanningResult> results;
  for (const int threads : {1, 2, 3}) {
    PlanningOptions o;
    o.search.threads = threads;
    results.push_back(ReconstructAndPlan(p.pre, hull, p.views.support_plane, &radial3, {}, o));
  }
  const PlanningResult& r = results[0];
  ASSERT_GT(r.attempts.size(), 2u);
  for (size_t t = 1; t < results.size(); ++t) {
    const PlanningResult& q = results[t];
    ASSERT_EQ(q.attempts.size(), r.attempts.size()) << t;
    EXPECT_EQ(q.chosen_attempt, r.chosen_attempt) << t;
    EXPECT_EQ(q.ik_solves, r.ik_solves) << t;
    for (size_t k = 0; k < r.attempts.size(); ++k)
      EXPECT_EQ(q.attempts[k].robust.value(), r.attempts[k].robust.value()) << t << " " << k;
    for (size_t k = 0; k < r.final_plan.positions.size(); ++k)
      EXPECT_EQ(q.final_plan.positions[k], r.final_plan.positions[k]) << t;
  }
  const PlanningAttempt& kept = r.attempts[static_cast<size_t>(r.chosen_attempt)];
  for (const auto& a : r.attempts) EXPECT_FALSE(a.Better(kept));
}

}  // namespace
}  // namespace visgrasp::pipeline
