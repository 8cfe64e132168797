// Finger trajectories and kinematic control (the paper's section V-C): the planner's sequence of
// floating configurations become via points, smoothed by a spatial low-pass filter (one-step
// delay), joined by a C1 path at the safety distance delta_f along the surface normal that ends
// exactly at the final floating configuration, then an approach along the inward normal with
// delta_f ramped to zero, then a guarded close on past the contact (up to guard_overshoot; the
// executor stops each finger on contact). A finger with fewer than 3 joints approaches and closes
// along the nearest path its reachable surface allows (hand::TraceClosing). A time law bounds
// fingertip speed and acceleration; one closed-loop IK controller per finger at 1 kHz (q' = J+
// (p'_d + K e), damped near singularities, joint position and velocity limits) tracks the paths
// while the wrist follows its planned pose.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <Eigen/StdVector>
#include <string>
#include <utility>
#include <vector>

#include "visgrasp/hand/hand_model.hpp"

namespace visgrasp::traj {

using Isometries = std::vector<Eigen::Isometry3d, Eigen::aligned_allocator<Eigen::Isometry3d>>;

/// What the planner produced, in the world frame.
struct GraspMotion {
  std::vector<int> fingers;  ///< hand finger index per contact
  /// Per contact: the contact position and outward normal at each planner iteration.
  std::vector<std::vector<Eigen::Vector3d>> positions, normals;
  Isometries wrist;  ///< the wrist (palm) pose at each iteration (size = positions[i].size())
  std::vector<Eigen::Vector3d> final_positions, final_normals;
  Eigen::Isometry3d final_wrist = Eigen::Isometry3d::Identity();
  double delta_f = 0.02;  ///< m
  /// m: the guarded close goes on past each contact along the finger's closing path by up to
  /// this (grasp::HandBarrierOptions::guard_overshoot); 0: no guarded close.
  double guard_overshoot = 0.02;
  /// Optional, per finger: a configuration at (or near) its final contact, the warm start of the
  /// contact's IK (grasp::FingerClosing::q_contact), so that the trajectory closes along the
  /// same path as the hand check traced.
  std::vector<Eigen::VectorXd> contact_q;
  /// Fingers the grasp does not use (grasp::HandCheck::parked): each held at its posture
  /// (independent joints) through the whole trajectory, its joints after the used fingers'.
  std::vector<std::pair<int, Eigen::VectorXd>> parked;
};

struct TrajectoryOptions {
  double via_spacing = 0.01;  ///< m; via points at least this far apart (the largest finger move)
  double filter_alpha = 0.3;  ///< low-pass y_k = a x_k + (1 - a) y_{k-1}
  double max_speed = 0.1;     ///< m/s, fingertip
  double max_acceleration = 0.5;     ///< m/s^2, fingertip
  double control_rate = 1000;        ///< Hz
  double gain = 50;                  ///< K (1/s); K / rate must be < 2
  double damping = 0.01;             ///< lambda_max of the damped pseudo-inverse (m)
  double singular_threshold = 0.02;  ///< inverse condition number below which damping starts
  double output_rate = 100;          ///< Hz of the written points (the last point always)
  double guard_speed = 0.02;         ///< m/s, fingertip speed of the guarded close
  /// Joint speed for joints whose URDF gives none (0: such a joint is an error).
  double default_joint_velocity = 0;
  /// A finger with fewer than 3 joints reaches a surface, not a volume: its path's first point
  /// counts as reached within this distance (m), as in the planner's barrier
  /// (HandBarrierOptions::underactuated_tolerance).
  double underactuated_tolerance = 1e-3;

  void Validate() const;
};

enum class TrajectoryStatus {
  kOk,
  kUnreachableStart,    ///< IK fails at the path's first point
  kLeavesWorkspace,     ///< the tracking error exceeded its bound (the path left the workspace)
  kNoVelocityLimit,     ///< a joint has no velocity limit and no default was given
  kUnreachableContact,  ///< IK fails at a final contact (the finger cannot close onto it)
};
const char* ToString(TrajectoryStatus s);

struct JointPoint {
  std::vector<double> positions, velocities;
  double time_from_start = 0;  ///< s
};

struct FingerTracking {
  double rms_error_m = 0, max_error_m = 0, final_error_m = 0;
  /// The actual fingertip when the approach ends (guarded_close_start_s) to the final contact.
  double final_to_contact_m = 0;
  double approach_angle_deg = 0;  ///< last 5 mm of the actual approach to the inward normal
  /// How far past the contact the guarded close's path goes (<= guard_overshoot; less where a
  /// joint limit stops the finger first).
  double overshoot_m = 0;
};

struct Trajectory {
  TrajectoryStatus status = TrajectoryStatus::kOk;
  std::string message;
  /// Independent joints of the used fingers, in order, then the parked fingers' (held still).
  std::vector<std::string> joint_names;
  std::vector<JointPoint> points;  ///< at output_rate, as ROS JointTrajectory points
  Isometries wrist;                ///< wrist pose at each output point (world)
  /// Per finger, desired and actual fingertip paths at each output point (world).
  std::vector<std::vector<Eigen::Vector3d>> desired, actual;
  std::vector<FingerTracking> tracking;
  double duration_s = 0;
  double approach_start_s = 0;  ///< time at which the approach along the normal starts
  /// From here each finger closes on past its planned contact (guarded_close: an executor stops
  /// each finger where it meets the object, e.g. on a force or current threshold).
  double guarded_close_start_s = 0;
  int via_points = 0;
  int skipped_via_points = 0;  ///< ones out of the hand's reach at their wrist pose
  double max_tracking_error_m = 0;
  double max_velocity_jump = 0;  ///< m/s: largest change of desired fingertip speed per step
};

/// \brief Builds the fingertip paths from `motion` and tracks them with CLIK on `hand`. Bad
/// options throw core::Error; an untrackable path is a status with a message.
Trajectory PlanTrajectory(const hand::HandModel& hand, const GraspMotion& motion,
                          const TrajectoryOptions& options = {});

/// Writes trajectory JSON (format "visgrasp.trajectory/1") and CSV (time, positions,
/// velocities). Throws core::Error on I/O failure.
void WriteTrajectoryJson(const std::string& path, const Trajectory& t);
void WriteTrajectoryCsv(const std::string& path, const Trajectory& t);

/// \brief Writes the hand's joint trajectory as a ROS 2 `trajectory_msgs/msg/JointTrajectory`
/// message in YAML, as `ros2 topic echo` prints it: header (stamp 0, `frame_id`), joint_names,
/// and per point positions, velocities, empty accelerations and effort, and time_from_start as
/// {sec, nanosec}. `ros2 topic pub TOPIC trajectory_msgs/msg/JointTrajectory "$(cat FILE)"`
/// sends it to a JointTrajectoryController. The wrist's motion is the arm's and is not in it
/// (trajectory.json has it). Throws core::Error on I/O failure.
void WriteJointTrajectoryYaml(const std::string& path, const Trajectory& t,
                              const std::string& frame_id = "");
/// Reads such a message (also one `ros2 topic echo` saved, with its closing `---`): the joint
/// names and the points (positions, velocities, time_from_start; duration_s from the last).
/// Throws core::Error naming the file and the field for a missing or malformed field, a point
/// whose positions do not match the joint names, a non-finite number or time going back.
Trajectory ReadJointTrajectoryYaml(const std::string& path);

/// moveit_msgs/msg/GripperTranslation: a straight motion of the hand, `direction` (unit) in
/// `frame_id`, `desired_distance` wished, `min_distance` needed.
struct GripperTranslation {
  std::string frame_id;
  Eigen::Vector3d direction = Eigen::Vector3d::UnitZ();
  double desired_distance = 0, min_distance = 0;
};

/// \brief A grasp as moveit_msgs/msg/Grasp (docs/formats.md, "MoveIt grasp"): the hand's pre-grasp
/// posture (open, at the approach start) and grasp posture (closed: the guarded close's end), each
/// one JointTrajectory point, the palm link's pose at the grasp, the approach and the retreats.
struct MoveItGrasp {
  std::string id;
  std::vector<std::string> joint_names;  ///< the hand's independent joints of the used fingers
  std::vector<double> pre_grasp_positions, grasp_positions;
  double pre_grasp_time_s = 0, grasp_time_s = 0;  ///< each posture's time_from_start
  std::string frame_id = "world";                 ///< grasp_pose's frame
  Eigen::Isometry3d grasp_pose = Eigen::Isometry3d::Identity();
  double grasp_quality = 0;
  GripperTranslation pre_grasp_approach, post_grasp_retreat, post_place_retreat;
  double max_contact_force = 0;  ///< N; 0: not limited
  std::vector<std::string> allowed_touch_objects;
};

/// Writes `grasp` as a moveit_msgs/msg/Grasp message in YAML (as `ros2 topic echo` prints it).
/// Throws core::Error on I/O failure.
void WriteMoveItGraspYaml(const std::string& path, const MoveItGrasp& grasp);
/// Reads such a message back. Throws core::Error naming the file and field of a missing or
/// malformed field, postures that do not match their joint names, a non-finite number.
MoveItGrasp ReadMoveItGraspYaml(const std::string& path);

}  // namespace visgrasp::traj
