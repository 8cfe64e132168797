// The joint trajectory as a ROS 2 trajectory_msgs/msg/JointTrajectory message in YAML (the form
// `ros2 topic echo` prints and `ros2 topic pub` reads), and back.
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
    // builtin_interfaces/Duration: whole seconds and nanoseconds in [0, 1e9).
    long long ns = std::llround(p.time_from_start * 1e9);
    if (ns < 0) ns = 0;
    f << "  time_from_start:\n    sec: " << ns / 1000000000LL
      << "\n    nanosec: " << ns % 1000000000LL << "\n";
  }
  if (!f) core::ThrowIo(path, "write failed");
}

Trajectory ReadJointTrajectoryYaml(const std::string& path) {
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

}  // namespace visgrasp::traj
