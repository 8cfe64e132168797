// The joint trajectory as a ROS 2 trajectory_msgs/msg/JointTrajectory message in YAML (the form
// `ros2 topic echo` prints and `ros2 topic pub` reads), the grasp as a moveit_msgs/msg/Grasp, and
// back.
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>

#include "internal/yaml.hpp"
#include "visgrasp/core/error.hpp"
#include "visgrasp/traj/trajectory.hpp"

namespace visgrasp::traj {
namespace {

using core::ThrowInvalid;
using core::ThrowParse;
using core::ToText;

// A float64 field: always with a point or an exponent, as ROS prints them (0.0, not 0).
std::string Float(double x) {
  std::string s = ToText(x);
  if (s.find_first_of(".eEin") == std::string::npos) s += ".0";
  return s;
}

// A float64[] field of a point, `lead` before its key ("- " for the point's first field).
void WriteList(std::ostream& f, const char* lead, const char* key, const std::vector<double>& xs) {
  f << lead << key << ":";
  if (xs.empty()) {
    f << " []\n";
    return;
  }
  f << "\n";
  for (const double x : xs) f << "  - " << Float(x) << "\n";
}

// A YAML string scalar, single-quoted (as ROS quotes frame_id), so that no name reads as another
// type.
std::string Quoted(const std::string& s) {
  std::string out = "'";
  for (const char c : s) out += c == '\'' ? std::string("''") : std::string(1, c);
  return out + "'";
}

// builtin_interfaces/Duration: whole seconds and nanoseconds in [0, 1e9), at `indent`.
void WriteDuration(std::ostream& f, const std::string& indent, double seconds) {
  long long ns = std::llround(seconds * 1e9);
  if (ns < 0) ns = 0;
  f << indent << "sec: " << ns / 1000000000LL << "\n"
    << indent << "nanosec: " << ns % 1000000000LL << "\n";
}

double Number(const YAML::Node& node, const std::string& file, const std::string& field) {
  const double x = internal::YamlDouble(node, file, field);
  if (!std::isfinite(x)) ThrowInvalid(file, field, node.Scalar(), "must be finite");
  return x;
}

std::vector<double> Numbers(const YAML::Node& node, const std::string& file,
                            const std::string& field) {
  std::vector<double> out;
  if (!node || node.IsNull()) return out;
  if (!node.IsSequence()) ThrowParse(file, field, "not a list");
  for (size_t k = 0; k < node.size(); ++k)
    out.push_back(Number(node[k], file, field + "[" + std::to_string(k) + "]"));
  return out;
}

}  // namespace

void WriteJointTrajectoryYaml(const std::string& path, const Trajectory& t,
                              const std::string& frame_id) {
  std::ofstream f(path);
  if (!f) core::ThrowIo(path, "cannot open for writing");
  f << "header:\n  stamp:\n    sec: 0\n    nanosec: 0\n  frame_id: " << Quoted(frame_id) << "\n";
  f << "joint_names:";
  if (t.joint_names.empty()) f << " []";
  f << "\n";
  for (const auto& n : t.joint_names) f << "- " << Quoted(n) << "\n";
  f << "points:";
  if (t.points.empty()) f << " []";
  f << "\n";
  for (const auto& p : t.points) {
    WriteList(f, "- ", "positions", p.positions);
    WriteList(f, "  ", "velocities", p.velocities);
    WriteList(f, "  ", "accelerations", {});
    WriteList(f, "  ", "effort", {});
    f << "  time_from_start:\n";
    WriteDuration(f, "    ", p.time_from_start);
  }
  if (!f) core::ThrowIo(path, "write failed");
}

namespace {
Trajectory ReadJointTrajectoryYamlUnchecked(const std::string& path) {
  const YAML::Node root = internal::LoadYamlFile(path);
  if (!root.IsMap()) ThrowParse(path, "", "not a JointTrajectory message (a mapping expected)");
  Trajectory t;
  const YAML::Node names = root["joint_names"];
  if (!names || !names.IsSequence()) ThrowParse(path, "joint_names", "missing or not a list");
  for (size_t k = 0; k < names.size(); ++k) {
    if (!names[k].IsScalar() || names[k].Scalar().empty())
      ThrowParse(path, "joint_names[" + std::to_string(k) + "]", "not a joint name");
    t.joint_names.push_back(names[k].Scalar());
  }
  const YAML::Node points = root["points"];
  if (!points || !points.IsSequence()) ThrowParse(path, "points", "missing or not a list");
  double last = -1;
  for (size_t k = 0; k < points.size(); ++k) {
    const std::string at = "points[" + std::to_string(k) + "]";
    const YAML::Node p = points[k];
    if (!p.IsMap()) ThrowParse(path, at, "not a JointTrajectoryPoint");
    JointPoint jp;
    jp.positions = Numbers(p["positions"], path, at + ".positions");
    jp.velocities = Numbers(p["velocities"], path, at + ".velocities");
    if (jp.positions.size() != t.joint_names.size())
      ThrowInvalid(
          path, at + ".positions", ToText(jp.positions.size()),
          "must hold one value per joint name (" + std::to_string(t.joint_names.size()) + ")");
    if (!jp.velocities.empty() && jp.velocities.size() != t.joint_names.size())
      ThrowInvalid(path, at + ".velocities", ToText(jp.velocities.size()),
                   "must be empty or hold one value per joint name (" +
                       std::to_string(t.joint_names.size()) + ")");
    const YAML::Node d = p["time_from_start"];
    if (!d || !d.IsMap()) ThrowParse(path, at + ".time_from_start", "missing or not a Duration");
    const double sec = Number(d["sec"], path, at + ".time_from_start.sec");
    const double nsec = Number(d["nanosec"], path, at + ".time_from_start.nanosec");
    if (nsec < 0 || nsec >= 1e9)
      ThrowInvalid(path, at + ".time_from_start.nanosec", d["nanosec"].Scalar(),
                   "must be in [0, 1e9)");
    jp.time_from_start = sec + nsec * 1e-9;
    if (jp.time_from_start < last)
      ThrowInvalid(path, at + ".time_from_start", ToText(jp.time_from_start),
                   "goes back in time (the point before is at " + ToText(last) + " s)");
    last = jp.time_from_start;
    t.points.push_back(std::move(jp));
  }
  if (!t.points.empty()) t.duration_s = t.points.back().time_from_start;
  return t;
}
}  // namespace

Trajectory ReadJointTrajectoryYaml(const std::string& path) {
  return internal::WithYamlErrors(path, [&] { return ReadJointTrajectoryYamlUnchecked(path); });
}

namespace {

// A JointTrajectory of one point, at `indent` spaces.
void WritePosture(std::ostream& f, const std::string& key, const std::vector<std::string>& names,
                  const std::vector<double>& q, double t) {
  f << key << ":\n  header:\n    stamp:\n      sec: 0\n      nanosec: 0\n    frame_id: ''\n";
  f << "  joint_names:" << (names.empty() ? " []" : "") << "\n";
  for (const auto& n : names) f << "  - " << Quoted(n) << "\n";
  f << "  points:\n  - positions:\n";
  for (const double x : q) f << "    - " << Float(x) << "\n";
  f << "    velocities: []\n    accelerations: []\n    effort: []\n    time_from_start:\n";
  WriteDuration(f, "      ", t);
}

void WriteTranslation(std::ostream& f, const std::string& key, const GripperTranslation& g) {
  f << key << ":\n  direction:\n    header:\n      stamp:\n        sec: 0\n        nanosec: 0\n"
    << "      frame_id: " << Quoted(g.frame_id) << "\n    vector:\n"
    << "      x: " << Float(g.direction.x()) << "\n      y: " << Float(g.direction.y())
    << "\n      z: " << Float(g.direction.z()) << "\n"
    << "  desired_distance: " << Float(g.desired_distance) << "\n"
    << "  min_distance: " << Float(g.min_distance) << "\n";
}

YAML::Node Field(const YAML::Node& parent, const char* key, const std::string& file,
                 const std::string& at) {
  const YAML::Node n = parent[key];
  if (!n) ThrowParse(file, at + key, "missing");
  return n;
}

void ReadPosture(const YAML::Node& root, const char* key, const std::string& file,
                 std::vector<std::string>* names, std::vector<double>* q, double* t) {
  const std::string at = std::string(key) + ".";
  const YAML::Node p = Field(root, key, file, "");
  const YAML::Node jn = Field(p, "joint_names", file, at);
  if (!jn.IsSequence()) ThrowParse(file, at + "joint_names", "not a list");
  names->clear();
  for (size_t k = 0; k < jn.size(); ++k) names->push_back(jn[k].Scalar());
  const YAML::Node pts = Field(p, "points", file, at);
  if (!pts.IsSequence() || pts.size() != 1)
    ThrowInvalid(file, at + "points", pts.IsSequence() ? ToText(pts.size()) : "not a list",
                 "expected one point");
  *q = Numbers(pts[0]["positions"], file, at + "points[0].positions");
  if (q->size() != names->size())
    ThrowInvalid(file, at + "points[0].positions", ToText(q->size()),
                 "must hold one value per joint name (" + ToText(names->size()) + ")");
  const YAML::Node d = Field(pts[0], "time_from_start", file, at + "points[0].");
  *t = Number(d["sec"], file, at + "points[0].time_from_start.sec") +
       1e-9 * Number(d["nanosec"], file, at + "points[0].time_from_start.nanosec");
}

GripperTranslation ReadTranslation(const YAML::Node& root, const char* key,
                                   const std::string& file) {
  const std::string at = std::string(key) + ".";
  const YAML::Node g = Field(root, key, file, "");
  GripperTranslation out;
  const YAML::Node dir = Field(g, "direction", file, at);
  const YAML::Node header = Field(dir, "header", file, at + "direction.");
  out.frame_id = Field(header, "frame_id", file, at + "direction.header.").Scalar();
  const YAML::Node v = Field(dir, "vector", file, at + "direction.");
  out.direction = Eigen::Vector3d(Number(v["x"], file, at + "direction.vector.x"),
                                  Number(v["y"], file, at + "direction.vector.y"),
                                  Number(v["z"], file, at + "direction.vector.z"));
  out.desired_distance = Number(g["desired_distance"], file, at + "desired_distance");
  out.min_distance = Number(g["min_distance"], file, at + "min_distance");
  return out;
}

}  // namespace

void WriteMoveItGraspYaml(const std::string& path, const MoveItGrasp& g) {
  std::ofstream f(path);
  if (!f) core::ThrowIo(path, "cannot open for writing");
  f << "id: " << Quoted(g.id) << "\n";
  WritePosture(f, "pre_grasp_posture", g.joint_names, g.pre_grasp_positions, g.pre_grasp_time_s);
  WritePosture(f, "grasp_posture", g.joint_names, g.grasp_positions, g.grasp_time_s);
  const Eigen::Vector3d t = g.grasp_pose.translation();
  const Eigen::Quaterniond q(g.grasp_pose.linear());
  f << "grasp_pose:\n  header:\n    stamp:\n      sec: 0\n      nanosec: 0\n    frame_id: "
    << Quoted(g.frame_id) << "\n  pose:\n    position:\n      x: " << Float(t.x())
    << "\n      y: " << Float(t.y()) << "\n      z: " << Float(t.z())
    << "\n    orientation:\n      x: " << Float(q.x()) << "\n      y: " << Float(q.y())
    << "\n      z: " << Float(q.z()) << "\n      w: " << Float(q.w()) << "\n";
  f << "grasp_quality: " << Float(g.grasp_quality) << "\n";
  WriteTranslation(f, "pre_grasp_approach", g.pre_grasp_approach);
  WriteTranslation(f, "post_grasp_retreat", g.post_grasp_retreat);
  WriteTranslation(f, "post_place_retreat", g.post_place_retreat);
  f << "max_contact_force: " << Float(g.max_contact_force) << "\n";
  f << "allowed_touch_objects:" << (g.allowed_touch_objects.empty() ? " []" : "") << "\n";
  for (const auto& o : g.allowed_touch_objects) f << "- " << Quoted(o) << "\n";
  if (!f) core::ThrowIo(path, "write failed");
}

namespace {
MoveItGrasp ReadMoveItGraspYamlUnchecked(const std::string& path) {
  const YAML::Node root = internal::LoadYamlFile(path);
  if (!root.IsMap()) ThrowParse(path, "", "not a moveit_msgs/Grasp message (a mapping expected)");
  MoveItGrasp g;
  g.id = Field(root, "id", path, "").Scalar();
  std::vector<std::string> names2;
  ReadPosture(root, "pre_grasp_posture", path, &g.joint_names, &g.pre_grasp_positions,
              &g.pre_grasp_time_s);
  ReadPosture(root, "grasp_posture", path, &names2, &g.grasp_positions, &g.grasp_time_s);
  if (names2 != g.joint_names)
    ThrowInvalid(path, "grasp_posture.joint_names", ToText(names2.size()) + " names",
                 "must be pre_grasp_posture's");
  const YAML::Node pose = Field(root, "grasp_pose", path, "");
  g.frame_id =
      Field(Field(pose, "header", path, "grasp_pose."), "frame_id", path, "grasp_pose.header.")
          .Scalar();
  const YAML::Node pp =
      Field(Field(pose, "pose", path, "grasp_pose."), "position", path, "grasp_pose.pose.");
  const YAML::Node po = Field(pose["pose"], "orientation", path, "grasp_pose.pose.");
  const Eigen::Vector3d t(Number(pp["x"], path, "grasp_pose.pose.position.x"),
                          Number(pp["y"], path, "grasp_pose.pose.position.y"),
                          Number(pp["z"], path, "grasp_pose.pose.position.z"));
  Eigen::Quaterniond q(Number(po["w"], path, "grasp_pose.pose.orientation.w"),
                       Number(po["x"], path, "grasp_pose.pose.orientation.x"),
                       Number(po["y"], path, "grasp_pose.pose.orientation.y"),
                       Number(po["z"], path, "grasp_pose.pose.orientation.z"));
  if (std::abs(q.norm() - 1) > 1e-6)
    ThrowInvalid(path, "grasp_pose.pose.orientation", ToText(q.norm()), "not a unit quaternion");
  g.grasp_pose = Eigen::Isometry3d::Identity();
  g.grasp_pose.linear() = q.normalized().toRotationMatrix();
  g.grasp_pose.translation() = t;
  g.grasp_quality = Number(Field(root, "grasp_quality", path, ""), path, "grasp_quality");
  g.pre_grasp_approach = ReadTranslation(root, "pre_grasp_approach", path);
  g.post_grasp_retreat = ReadTranslation(root, "post_grasp_retreat", path);
  g.post_place_retreat = ReadTranslation(root, "post_place_retreat", path);
  g.max_contact_force =
      Number(Field(root, "max_contact_force", path, ""), path, "max_contact_force");
  const YAML::Node ato = root["allowed_touch_objects"];
  if (ato && ato.IsSequence())
    for (size_t k = 0; k < ato.size(); ++k) g.allowed_touch_objects.push_back(ato[k].Scalar());
  return g;
}
}  // namespace

MoveItGrasp ReadMoveItGraspYaml(const std::string& path) {
  return internal::WithYamlErrors(path, [&] { return ReadMoveItGraspYamlUnchecked(path); });
}

}  // namespace visgrasp::traj
