#include "visgrasp/traj/trajectory.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <iterator>

#include "test_support.hpp"
#include "visgrasp/core/error.hpp"
#include "visgrasp/hand/kinematics.hpp"

namespace visgrasp::traj {
namespace {

using Eigen::Vector3d;

// A planner-like record for `hand` with the wrist at the identity: each finger's floating point
// follows FK of a joint path from mid-range towards a second in-limit configuration (so it is
// reachable by construction, and curved), the contact delta_f inside along the outward
// direction from the palm centre.
GraspMotion SyntheticMotion(const hand::HandModel& h, int n_f, double delta_f, int iterations) {
  GraspMotion m;
  m.delta_f = delta_f;
  hand::HandData d(h);
  for (int i = 0; i < n_f; ++i) m.fingers.push_back(i);
  m.positions.resize(static_cast<size_t>(n_f));
  m.normals.resize(static_cast<size_t>(n_f));
  for (int k = 0; k < iterations; ++k) m.wrist.push_back(Eigen::Isometry3d::Identity());
  for (int i = 0; i < n_f; ++i) {
    const hand::Finger& f = h.fingers[static_cast<size_t>(i)];
    const Eigen::VectorXd a = f.MidRange();
    const Eigen::VectorXd b = f.Lower() + 0.3 * (f.Upper() - f.Lower());
    for (int k = 0; k <= iterations; ++k) {
      const double u = static_cast<double>(k) / iterations;
      const Eigen::VectorXd q = a + (0.5 - 0.5 * std::cos(M_PI * u)) * (b - a);
      const Vector3d tip = hand::FingertipPosition(h, d, i, q);
      const Vector3d n = (tip - h.palm.centre).normalized();
      if (k < iterations) {
        m.positions[static_cast<size_t>(i)].push_back(tip - delta_f * n);
        m.normals[static_cast<size_t>(i)].push_back(n);
      } else {
        m.final_positions.push_back(tip - delta_f * n);
        m.final_normals.push_back(n);
      }
    }
  }
  return m;
}

// The acceptance on one hand: ends at the contacts, perpendicular approach, continuous
// velocity, tracking, joint limits, and bit-identical repetition.
void ExpectGoodTrajectory(const hand::HandModel& h, int n_f, double delta_f) {
  const GraspMotion m = SyntheticMotion(h, n_f, delta_f, 200);
  TrajectoryOptions o;
  o.default_joint_velocity = 2.0;  // for URDFs without velocity limits
  const Trajectory t = PlanTrajectory(h, m, o);
  ASSERT_EQ(t.status, TrajectoryStatus::kOk) << h.name << ": " << t.message;
  ASSERT_EQ(t.tracking.size(), static_cast<size_t>(n_f));
  for (const auto& tr : t.tracking) {
    EXPECT_LE(tr.final_to_contact_m, 0.5e-3) << h.name;
    EXPECT_LE(tr.final_error_m, 0.5e-3) << h.name;
    EXPECT_LE(tr.rms_error_m, 1e-3) << h.name;
    EXPECT_LE(tr.approach_angle_deg, 2.0) << h.name;
  }
  // Continuous velocity: no change of the desired fingertip velocity larger than one control
  // step at the acceleration limit (the time law keeps |p''| s'^2 + |p'| s'' <= a_max).
  EXPECT_LE(t.max_velocity_jump, o.max_acceleration / o.control_rate * 1.01) << h.name;
  // Joint limits at every point; the last point at rest.
  size_t col = 0;
  for (int i = 0; i < n_f; ++i) {
    const hand::Finger& f = h.fingers[static_cast<size_t>(i)];
    for (int k = 0; k < f.dofs(); ++k, ++col) {
      for (const auto& p : t.points) {
        EXPECT_GE(p.positions[col], f.Lower()[k] - 1e-12) << h.name;
        EXPECT_LE(p.positions[col], f.Upper()[k] + 1e-12) << h.name;
      }
      EXPECT_EQ(t.points.back().velocities[col], 0.0);
    }
  }
  EXPECT_EQ(col, t.joint_names.size());
  EXPECT_NEAR(t.points.back().time_from_start, t.duration_s, 1e-9);
  EXPECT_NEAR(t.duration_s - t.approach_start_s, 0.0, 10.0);
  // Bit-identical repetition.
  const Trajectory again = PlanTrajectory(h, m, o);
  ASSERT_EQ(again.points.size(), t.points.size());
  for (size_t k = 0; k < t.points.size(); ++k) {
    EXPECT_EQ(again.points[k].positions, t.points[k].positions);
    EXPECT_EQ(again.points[k].velocities, t.points[k].velocities);
    EXPECT_EQ(again.points[k].time_from_start, t.points[k].time_from_start);
  }
}

TEST(Trajectory, ShippedHandsTrackTheirPaths) {
  ExpectGoodTrajectory(hand::LoadHandByName("radial3"), 3, 0.02);
  ExpectGoodTrajectory(hand::LoadHandByName("radial4"), 4, 0.02);
}

// The guarded close: after the approach, each fingertip goes on along the inward normal past
// its contact (a straight line for these 3- and 4-joint fingers) by the overshoot it can reach,
// at most guard_overshoot, at no more than the guard speed, and ends there.
TEST(Trajectory, TheGuardedCloseGoesOnPastTheContactAlongTheNormal) {
  const hand::HandModel h = hand::LoadHandByName("radial3");
  const GraspMotion m = SyntheticMotion(h, 3, 0.02, 100);
  TrajectoryOptions o;
  o.output_rate = o.control_rate;
  const Trajectory t = PlanTrajectory(h, m, o);
  ASSERT_EQ(t.status, TrajectoryStatus::kOk) << t.message;
  EXPECT_GT(t.guarded_close_start_s, t.approach_start_s);
  EXPECT_GT(t.duration_s, t.guarded_close_start_s);
  for (size_t i = 0; i < 3; ++i) {
    const Vector3d c = m.final_positions[i], n = m.final_normals[i].normalized();
    const double over = t.tracking[i].overshoot_m;
    EXPECT_GT(over, 0.005) << i;  // these contacts lie well inside the fingers' reach
    EXPECT_LE(over, m.guard_overshoot + 1e-9) << i;
    double travelled = -1, vmax = 0;
    for (size_t k = 0; k < t.points.size(); ++k) {
      if (t.points[k].time_from_start < t.guarded_close_start_s - 1e-9) continue;
      const Vector3d& p = t.desired[i][k];
      const double s = (p - c).dot(-n);
      EXPECT_LE(((p - c) + s * n).norm(), 1e-5) << i << " at " << k;  // on the line
      EXPECT_GE(s, travelled - 1e-9);                                 // monotone
      travelled = s;
      if (k > 0)
        vmax = std::max(vmax, (t.desired[i][k] - t.desired[i][k - 1]).norm() * o.control_rate);
    }
    EXPECT_NEAR(travelled, over, 1e-4) << i;  // the contact is reached within the IK tolerance
    EXPECT_LE(vmax, o.guard_speed * 1.02) << i;
    EXPECT_LE((t.actual[i].back() - t.desired[i].back()).norm(), 0.5e-3) << i;
  }
  // No guarded close: the trajectory ends at the contacts.
  GraspMotion none = m;
  none.guard_overshoot = 0;
  const Trajectory tn = PlanTrajectory(h, none, o);
  ASSERT_EQ(tn.status, TrajectoryStatus::kOk) << tn.message;
  EXPECT_NEAR(tn.duration_s, tn.guarded_close_start_s, 1e-12);
  for (size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(tn.tracking[i].overshoot_m, 0.0);
    EXPECT_LE((tn.actual[i].back() - m.final_positions[i]).norm(), 0.5e-3);
  }
}

TEST(Trajectory, AllegroTracksItsPaths) {
  VISGRASP_REQUIRE_SHARED("hands/allegro_hand/allegro_hand_right.urdf");
  const hand::HandModel h =
      hand::LoadHand(testing::SharedData("hands/allegro_hand/allegro_hand_right.urdf"));
  ExpectGoodTrajectory(h, 4, 0.01);
}

// Planner iterations out of the hand's reach (the leading ones, and a later one where the
// barrier's pull brought a contact back) are not via points: the path skips them and tracks.
TEST(Trajectory, ViaPointsOutOfReachAreSkipped) {
  const hand::HandModel h = hand::LoadHandByName("radial3");
  const GraspMotion clean = SyntheticMotion(h, 3, 0.02, 200);
  const Trajectory reference = PlanTrajectory(h, clean);
  ASSERT_EQ(reference.status, TrajectoryStatus::kOk) << reference.message;
  EXPECT_EQ(reference.skipped_via_points, 0);
  GraspMotion m = clean;
  // Finger 1 is 30 cm out (radial3 reaches 13 cm) at iterations 0-4 and 100-104.
  for (const int k : {0, 1, 2, 3, 4, 100, 101, 102, 103, 104})
    m.positions[1][static_cast<size_t>(k)] += Vector3d(0.3, 0.0, 0.0);
  const Trajectory t = PlanTrajectory(h, m);
  ASSERT_EQ(t.status, TrajectoryStatus::kOk) << t.message;
  // At least one via point in each stretch (the others are within via_spacing of a pick).
  EXPECT_GE(t.skipped_via_points, 2);
  EXPECT_EQ(t.via_points + t.skipped_via_points, reference.via_points + 2);
  for (const auto& tr : t.tracking) {
    EXPECT_LE(tr.final_to_contact_m, 0.5e-3);
    EXPECT_LE(tr.max_error_m, 10e-3);
  }
}

TEST(Trajectory, TheTimeLawRespectsSpeedAndAcceleration) {
  const hand::HandModel h = hand::LoadHandByName("radial3");
  const GraspMotion m = SyntheticMotion(h, 3, 0.02, 100);
  TrajectoryOptions o;
  o.max_speed = 0.05;
  o.output_rate = o.control_rate;  // every controller step
  const Trajectory t = PlanTrajectory(h, m, o);
  ASSERT_EQ(t.status, TrajectoryStatus::kOk);
  const double dt = 1.0 / o.control_rate;
  for (size_t i = 0; i < 3; ++i) {
    double vmax = 0;
    for (size_t k = 1; k < t.desired[i].size(); ++k)
      vmax = std::max(vmax, (t.desired[i][k] - t.desired[i][k - 1]).norm() / dt);
    EXPECT_LE(vmax, o.max_speed * 1.02);  // finite differences of the sampled path
    EXPECT_GT(vmax, o.max_speed * 0.5);   // and the law does use the speed it is given
  }
}

TEST(Trajectory, BadInputIsAStatusOrANamedError) {
  const hand::HandModel h = hand::LoadHandByName("radial3");
  // A final contact a metre away: the finger cannot close onto it (found before any motion).
  GraspMotion far = SyntheticMotion(h, 3, 0.02, 50);
  far.final_positions[0] += Vector3d(1.0, 0, 0);
  const Trajectory t = PlanTrajectory(h, far, {});
  EXPECT_EQ(t.status, TrajectoryStatus::kUnreachableContact) << t.message;
  EXPECT_NE(t.message.find("f0_tip"), std::string::npos) << t.message;
  EXPECT_TRUE(t.points.empty());
  // Every point out of reach, the last finger's contact too.
  GraspMotion nowhere = SyntheticMotion(h, 3, 0.02, 5);
  nowhere.final_positions[2] += Vector3d(0, 0, 1.0);
  for (auto& tr : nowhere.positions)
    for (auto& p : tr) p += Vector3d(0, 0, 1.0);
  const Trajectory tn = PlanTrajectory(h, nowhere, {});
  EXPECT_EQ(tn.status, TrajectoryStatus::kUnreachableContact);
  EXPECT_NE(tn.message.find("f2_tip"), std::string::npos) << tn.message;
  // A joint without a velocity limit, and no default.
  hand::HandModel slow = h;
  slow.fingers[1].joints[2].velocity = 0;
  const Trajectory nv = PlanTrajectory(slow, SyntheticMotion(h, 3, 0.02, 20), {});
  EXPECT_EQ(nv.status, TrajectoryStatus::kNoVelocityLimit);
  EXPECT_NE(nv.message.find("f1_flexion2"), std::string::npos) << nv.message;
  TrajectoryOptions with_default;
  with_default.default_joint_velocity = 1.0;
  EXPECT_EQ(PlanTrajectory(slow, SyntheticMotion(h, 3, 0.02, 20), with_default).status,
            TrajectoryStatus::kOk);
  // Parked fingers: a used one, an unknown one, the wrong joint count.
  const hand::HandModel h4 = hand::LoadHandByName("radial4");
  GraspMotion parked = SyntheticMotion(h4, 3, 0.02, 20);
  parked.parked = {{1, h4.fingers[1].MidRange()}};
  VISGRASP_EXPECT_THROW_MESSAGE(PlanTrajectory(h4, parked, {}), "parked = 1: is a used finger");
  parked.parked = {{7, h4.fingers[3].MidRange()}};
  VISGRASP_EXPECT_THROW_MESSAGE(PlanTrajectory(h4, parked, {}), "parked = 7: no such finger");
  parked.parked = {{3, Eigen::VectorXd::Zero(2)}};
  VISGRASP_EXPECT_THROW_MESSAGE(PlanTrajectory(h4, parked, {}),
                                "parked = 3: must give the finger's independent joints");
  // Held: its joints after the used fingers', the same position at every point, at rest.
  parked.parked = {{3, h4.fingers[3].Lower()}};
  const Trajectory held = PlanTrajectory(h4, parked, {});
  ASSERT_EQ(held.status, TrajectoryStatus::kOk) << held.message;
  ASSERT_EQ(held.joint_names.size(), 16u);
  EXPECT_EQ(held.joint_names[12], h4.fingers[3].joints[0].name);
  for (const auto& p : held.points)
    for (int k = 0; k < 4; ++k) {
      EXPECT_EQ(p.positions[static_cast<size_t>(12 + k)], h4.fingers[3].Lower()[k]);
      EXPECT_EQ(p.velocities[static_cast<size_t>(12 + k)], 0.0);
    }
  // Options: K T_s >= 2 is unstable.
  TrajectoryOptions unstable;
  unstable.gain = 2500;
  VISGRASP_EXPECT_THROW_MESSAGE(PlanTrajectory(h, SyntheticMotion(h, 3, 0.02, 20), unstable),
                                "gain = 2500");
}

TEST(Trajectory, FilesFollowTheRosTrajectoryLayout) {
  const hand::HandModel h = hand::LoadHandByName("radial3");
  const Trajectory t = PlanTrajectory(h, SyntheticMotion(h, 3, 0.02, 50), {});
  ASSERT_EQ(t.status, TrajectoryStatus::kOk);
  const std::string dir = testing::TempDir("traj_files");
  WriteTrajectoryJson(dir + "/t.json", t);
  WriteTrajectoryCsv(dir + "/t.csv", t);
  std::ifstream csv(dir + "/t.csv");
  std::string header;
  std::getline(csv, header);
  EXPECT_EQ(header.rfind("time_from_start,f0_abduction,f0_flexion1", 0), 0u) << header;
  size_t rows = 0;
  for (std::string line; std::getline(csv, line);) ++rows;
  EXPECT_EQ(rows, t.points.size());
  std::ifstream js(dir + "/t.json");
  const std::string text((std::istreambuf_iterator<char>(js)), {});
  EXPECT_NE(text.find("\"format\": \"visgrasp.trajectory/1\""), std::string::npos);
  EXPECT_NE(text.find("\"time_from_start\""), std::string::npos);
  VISGRASP_EXPECT_THROW_MESSAGE(WriteTrajectoryJson("/nonexistent/dir/t.json", t),
                                "/nonexistent/dir/t.json: cannot open for writing");
}

// issue 18: the trajectory as a ROS 2 trajectory_msgs/msg/JointTrajectory (YAML as `ros2 topic
// echo` prints it) reads back to the same joints, positions, velocities and times: the numbers
// are written in their shortest exact form, the times as whole nanoseconds.
TEST(Trajectory, TheRos2JointTrajectoryYamlReadsBack) {
  const hand::HandModel h = hand::LoadHandByName("radial3");
  const Trajectory t = PlanTrajectory(h, SyntheticMotion(h, 3, 0.02, 50), {});
  ASSERT_EQ(t.status, TrajectoryStatus::kOk);
  ASSERT_GT(t.points.size(), 10u);
  const std::string dir = testing::TempDir("traj_ros2");
  WriteJointTrajectoryYaml(dir + "/t.yaml", t, "palm");
  const Trajectory back = ReadJointTrajectoryYaml(dir + "/t.yaml");
  EXPECT_EQ(back.joint_names, t.joint_names);
  ASSERT_EQ(back.points.size(), t.points.size());
  for (size_t k = 0; k < t.points.size(); ++k) {
    EXPECT_EQ(back.points[k].positions, t.points[k].positions) << k;
    EXPECT_EQ(back.points[k].velocities, t.points[k].velocities) << k;
    EXPECT_NEAR(back.points[k].time_from_start, t.points[k].time_from_start, 0.5e-9) << k;
  }
  EXPECT_NEAR(back.duration_s, t.points.back().time_from_start, 0.5e-9);
  // The message's layout, as ROS prints it.
  std::ifstream in(dir + "/t.yaml");
  const std::string text((std::istreambuf_iterator<char>(in)), {});
  EXPECT_EQ(text.rfind("header:\n  stamp:\n    sec: 0\n    nanosec: 0\n  frame_id: 'palm'\n"
                       "joint_names:\n- 'f0_abduction'\n",
                       0),
            0u)
      << text.substr(0, 200);
  EXPECT_NE(text.find("  accelerations: []\n  effort: []\n  time_from_start:\n    sec: "),
            std::string::npos);
  // An echoed message ends with "---"; it reads the same.
  std::ofstream(dir + "/echoed.yaml") << text << "---\n";
  EXPECT_EQ(ReadJointTrajectoryYaml(dir + "/echoed.yaml").points.size(), t.points.size());
}

// The moveit_msgs/Grasp message reads back: every number in its shortest exact form (the pose's
// rotation through its quaternion: 1e-15), names and frames as written.
TEST(Trajectory, TheMoveItGraspYamlReadsBack) {
  MoveItGrasp g;
  g.id = "visgrasp teddy's";
  g.joint_names = {"j0", "j1", "j2"};
  g.pre_grasp_positions = {0.1, -1.0 / 3, 2e-17};
  g.grasp_positions = {0.2, 1.0 / 7, -0.5};
  g.pre_grasp_time_s = 0.25;
  g.grasp_time_s = 1.234567891;
  g.grasp_pose.linear() =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, -2, 3).normalized()).toRotationMatrix();
  g.grasp_pose.translation() = Eigen::Vector3d(0.01, -0.2, 1.0 / 3);
  g.grasp_quality = 0.0576;
  g.pre_grasp_approach = {"palm", Eigen::Vector3d(0, 0, 1), 0.1, 0.05};
  g.post_grasp_retreat = {"world", Eigen::Vector3d(0, 0.6, 0.8), 0.12, 0.04};
  g.post_place_retreat = {"palm", Eigen::Vector3d(0, 0, -1), 0.1, 0.05};
  g.allowed_touch_objects = {"teddy"};
  const std::string dir = testing::TempDir("moveit_grasp");
  WriteMoveItGraspYaml(dir + "/g.yaml", g);
  const MoveItGrasp b = ReadMoveItGraspYaml(dir + "/g.yaml");
  EXPECT_EQ(b.id, g.id);
  EXPECT_EQ(b.joint_names, g.joint_names);
  EXPECT_EQ(b.pre_grasp_positions, g.pre_grasp_positions);
  EXPECT_EQ(b.grasp_positions, g.grasp_positions);
  EXPECT_NEAR(b.pre_grasp_time_s, g.pre_grasp_time_s, 0.5e-9);
  EXPECT_NEAR(b.grasp_time_s, g.grasp_time_s, 0.5e-9);
  EXPECT_EQ(b.frame_id, "world");
  EXPECT_LT((b.grasp_pose.matrix() - g.grasp_pose.matrix()).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_EQ(b.grasp_quality, g.grasp_quality);
  for (const auto& [x, y] : {std::pair{&b.pre_grasp_approach, &g.pre_grasp_approach},
                             std::pair{&b.post_grasp_retreat, &g.post_grasp_retreat},
                             std::pair{&b.post_place_retreat, &g.post_place_retreat}}) {
    EXPECT_EQ(x->frame_id, y->frame_id);
    EXPECT_EQ(x->direction, y->direction);
    EXPECT_EQ(x->desired_distance, y->desired_distance);
    EXPECT_EQ(x->min_distance, y->min_distance);
  }
  EXPECT_EQ(b.allowed_touch_objects, g.allowed_touch_objects);
  // A posture that does not match its joint names, a missing field, a non-unit orientation.
  std::ifstream in(dir + "/g.yaml");
  const std::string text((std::istreambuf_iterator<char>(in)), {});
  auto bad = [&](const std::string& name, const std::string& from, const std::string& to) {
    std::string t = text;
    const size_t at = t.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    t.replace(at, from.size(), to);
    std::ofstream(dir + "/" + name + ".yaml") << t;
    return dir + "/" + name + ".yaml";
  };
  VISGRASP_EXPECT_THROW_MESSAGE(ReadMoveItGraspYaml(bad("short", "    - 2e-17\n", "")),
                                "pre_grasp_posture.points[0].positions = 2: must hold one value "
                                "per joint name (3)");
  VISGRASP_EXPECT_THROW_MESSAGE(ReadMoveItGraspYaml(bad("noquality", "grasp_quality:", "quality:")),
                                "grasp_quality: missing");
  VISGRASP_EXPECT_THROW_MESSAGE(ReadMoveItGraspYaml(bad("w", "      w: ", "      w: 3")),
                                "grasp_pose.pose.orientation");
}

TEST(Trajectory, BadRos2JointTrajectoriesAreNamed) {
  const std::string dir = testing::TempDir("traj_ros2_bad");
  auto bad = [&](const std::string& name, const std::string& text) {
    const std::string path = dir + "/" + name + ".yaml";
    std::ofstream(path) << text;
    return path;
  };
  const std::string head = "joint_names: [a, b]\npoints:\n";
  const std::string ok_time = "  time_from_start: {sec: 0, nanosec: 0}\n";
  VISGRASP_EXPECT_THROW_MESSAGE(ReadJointTrajectoryYaml(dir + "/none.yaml"), "no such file");
  VISGRASP_EXPECT_THROW_MESSAGE(ReadJointTrajectoryYaml(bad("list", "- 1\n- 2\n")),
                                "a mapping expected");
  VISGRASP_EXPECT_THROW_MESSAGE(ReadJointTrajectoryYaml(bad("nonames", "points: []\n")),
                                "joint_names: missing or not a list");
  VISGRASP_EXPECT_THROW_MESSAGE(
      ReadJointTrajectoryYaml(bad("short", head + "- positions: [1.0]\n" + ok_time)),
      "points[0].positions = 1: must hold one value per joint name (2)");
  VISGRASP_EXPECT_THROW_MESSAGE(
      ReadJointTrajectoryYaml(bad("nan", head + "- positions: [1.0, .nan]\n" + ok_time)),
      "points[0].positions[1] = .nan: must be finite");
  VISGRASP_EXPECT_THROW_MESSAGE(
      ReadJointTrajectoryYaml(bad("text", head + "- positions: [1.0, x]\n" + ok_time)),
      "points[0].positions[1] = x: not a number");
  VISGRASP_EXPECT_THROW_MESSAGE(
      ReadJointTrajectoryYaml(bad("ns", head +
                                            "- positions: [1.0, 2.0]\n"
                                            "  time_from_start: {sec: 0, nanosec: 1000000000}\n")),
      "nanosec = 1000000000: must be in [0, 1e9)");
  VISGRASP_EXPECT_THROW_MESSAGE(
      ReadJointTrajectoryYaml(bad("back", head + "- positions: [1.0, 2.0]\n"
                                                 "  time_from_start: {sec: 2, nanosec: 0}\n"
                                                 "- positions: [1.0, 2.0]\n"
                                                 "  time_from_start: {sec: 1, nanosec: 0}\n")),
      "points[1].time_from_start = 1: goes back in time (the point before is at 2 s)");
  VISGRASP_EXPECT_THROW_MESSAGE(ReadJointTrajectoryYaml(bad("yaml", "joint_names: [a\n")),
                                "malformed YAML at line");
  VISGRASP_EXPECT_THROW_MESSAGE(WriteJointTrajectoryYaml("/nonexistent/dir/t.yaml", Trajectory{}),
                                "/nonexistent/dir/t.yaml: cannot open for writing");
}

}  // namespace
}  // namespace visgrasp::traj
