// The full hand model of the physics simulation (physics.hpp, docs/physics.md): the URDF's
// collision geometry on its kinematic tree, palm welded at the planned wrist, a position servo per
// independent joint, mimics as equality constraints; a guarded close along the planned paths,
// the squeeze, the disturbances.
#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>

#include "mujoco_model.hpp"
#include "visgrasp/core/error.hpp"
#include "visgrasp/hand/kinematics.hpp"
#include "visgrasp/mesh/distance.hpp"
#include "visgrasp/physics/physics.hpp"

namespace visgrasp::physics {
namespace {

using Eigen::Isometry3d;
using Eigen::Vector3d;
using Eigen::VectorXd;
using hand::CollisionShape;
using namespace internal;  // NOLINT: the module's own helpers

// The servos' time constant: armature = kp tau^2 (the joint's own natural period about 2 pi tau),
// damping = 1.6 kp tau (damping ratio 0.8), whatever the joint's stiffness.
constexpr double kServoTau = 0.03;
constexpr double kLinkMass = 0.02;  // kg per finger link, inertia of a 2 cm sphere
// A used finger's tip point: how far from its joint axes sets the joint servos' stiffness.
constexpr double kMinLever = 0.02;

std::string FingerJointName(int f, size_t k) {
  return "f" + std::to_string(f) + "j" + std::to_string(k);
}

std::string ShapeGeom(const CollisionShape& s, const std::string& mesh_name,
                      const std::string& attrs) {
  std::ostringstream x;
  x << "<geom";
  switch (s.kind) {
    case CollisionShape::Kind::kSphere:
      x << " type=\"sphere\" size=\"" << Num(s.size.x()) << "\"";
      break;
    case CollisionShape::Kind::kCylinder:
      x << " type=\"cylinder\" size=\"" << Num(s.size.x()) << " " << Num(0.5 * s.size.y()) << "\"";
      break;
    case CollisionShape::Kind::kBox:
      x << " type=\"box\" size=\"" << Vec(0.5 * s.size) << "\"";
      break;
    case CollisionShape::Kind::kMesh:
      x << " type=\"mesh\" mesh=\"" << mesh_name << "\"";
      break;
  }
  x << " pos=\"" << Vec(s.origin.translation()) << "\" quat=\"" << Quat(s.origin.linear()) << "\""
    << attrs << "/>";
  return x.str();
}

// A mesh MuJoCo can take: at least 4 vertices not in one plane.
bool UsableHull(const CollisionShape& s) {
  if (s.kind != CollisionShape::Kind::kMesh) return true;
  if (s.hull.size() < 4) return false;
  Eigen::Vector3d lo = s.hull[0], hi = s.hull[0];
  for (const auto& v : s.hull) lo = lo.cwiseMin(v), hi = hi.cwiseMax(v);
  return (hi - lo).minCoeff() > 1e-5;
}

struct Built {
  std::string xml;
  std::vector<std::vector<int>> actuator;  // per finger, per independent joint: actuator id
};

// The MJCF: object, palm body at the wrist pose (no joint: welded), the fingers' link bodies.
// Hand geoms collide with the object only (contype 2 / conaffinity 1 against the object's 1 / 2).
Built HandXml(const mesh::TriangleMesh& object, const ConvexDecomposition& parts,
              const hand::HandModel& hand, const Isometry3d& T_world_palm,
              const std::vector<double>& kp, const PhysicsOptions& o) {
  std::ostringstream assets;
  auto mesh_name = [](int f, size_t k) {
    return "h" + std::to_string(f) + "_" + std::to_string(k);
  };
  auto add_mesh = [&](const CollisionShape& s, const std::string& name) {
    if (s.kind != CollisionShape::Kind::kMesh) return;
    assets << "    <mesh name=\"" << name << "\" vertex=\"";
    for (const auto& v : s.hull) assets << Vec(v) << " ";
    assets << "\"/>\n";
  };
  for (size_t k = 0; k < hand.palm_shapes.size(); ++k)
    if (UsableHull(hand.palm_shapes[k])) add_mesh(hand.palm_shapes[k], mesh_name(-1, k));
  for (size_t f = 0; f < hand.fingers.size(); ++f)
    for (size_t k = 0; k < hand.fingers[f].shapes.size(); ++k)
      if (UsableHull(hand.fingers[f].shapes[k]))
        add_mesh(hand.fingers[f].shapes[k], mesh_name(static_cast<int>(f), k));
  const std::string hand_geom = " contype=\"2\" conaffinity=\"1\"";
  std::ostringstream x;
  x << Header(parts, o, assets.str()) << "  <worldbody>\n"
    << ObjectBody(object, parts, o, " contype=\"1\" conaffinity=\"2\"")
    << "    <body name=\"palm\" pos=\"" << Vec(T_world_palm.translation()) << "\" quat=\""
    << Quat(T_world_palm.linear()) << "\">\n";
  bool palm_geometry = false;
  for (size_t k = 0; k < hand.palm_shapes.size(); ++k) {
    if (!UsableHull(hand.palm_shapes[k])) continue;
    x << "      " << ShapeGeom(hand.palm_shapes[k], mesh_name(-1, k), hand_geom) << "\n";
    palm_geometry = true;
  }
  if (!palm_geometry && hand.palm.valid) {
    // The palm box the planner uses, where the URDF gives the palm no geometry.
    x << "      <geom type=\"box\" pos=\"" << Vec(hand.palm.centre) << "\" size=\""
      << Vec(hand.palm.half_extents) << "\"" << hand_geom << "/>\n";
  }
  Built b;
  std::ostringstream equality, actuators;
  int n_act = 0;
  size_t kp_index = 0;
  for (size_t f = 0; f < hand.fingers.size(); ++f) {
    const hand::Finger& finger = hand.fingers[f];
    const int fi = static_cast<int>(f);
    std::string indent = "      ";
    for (size_t k = 0; k < finger.joints.size(); ++k) {
      const hand::Joint& j = finger.joints[k];
      x << indent << "<body name=\"" << FingerJointName(fi, k) << "\" pos=\""
        << Vec(j.origin.translation()) << "\" quat=\"" << Quat(j.origin.linear()) << "\">\n";
      indent += "  ";
      const double r = 0.01;
      x << indent << "<inertial pos=\"0 0 0\" mass=\"" << Num(kLinkMass) << "\" diaginertia=\""
        << Vec(Vector3d::Constant(0.4 * kLinkMass * r * r)) << "\"/>\n";
      const double k_joint = j.mimic_of < 0 ? kp[kp_index++] : 1.0;
      x << indent << "<joint name=\"" << FingerJointName(fi, k) << "\" type=\""
        << (j.type == hand::JointType::kPrismatic ? "slide" : "hinge") << "\" axis=\""
        << Vec(j.axis) << "\"";
      if (j.type != hand::JointType::kContinuous)
        x << " limited=\"true\" range=\"" << Num(j.lower) << " " << Num(j.upper) << "\"";
      x << " damping=\"" << Num(1.6 * k_joint * kServoTau) << "\" armature=\""
        << Num(k_joint * kServoTau * kServoTau) << "\"/>\n";
      for (size_t s = 0; s < finger.shapes.size(); ++s) {
        const CollisionShape& sh = finger.shapes[s];
        if (sh.link != static_cast<int>(k) || !UsableHull(sh)) continue;
        x << indent << ShapeGeom(sh, mesh_name(fi, s), hand_geom) << "\n";
      }
      if (j.mimic_of >= 0) {
        equality << "    <joint joint1=\"" << FingerJointName(fi, k) << "\" joint2=\""
                 << FingerJointName(fi, static_cast<size_t>(j.mimic_of)) << "\" polycoef=\""
                 << Num(j.offset) << " " << Num(j.multiplier) << " 0 0 0\"/>\n";
      }
    }
    for (size_t k = finger.joints.size(); k > 0; --k) {
      indent.resize(indent.size() - 2);
      x << indent << "</body>\n";
    }
    b.actuator.emplace_back();
    for (int idx : finger.independent) {
      actuators << "    <position joint=\"" << FingerJointName(fi, static_cast<size_t>(idx))
                << "\" kp=\"" << Num(kp[static_cast<size_t>(n_act)]) << "\"/>\n";
      b.actuator.back().push_back(n_act++);
    }
  }
  x << "    </body>\n  </worldbody>\n";
  if (!equality.str().empty()) x << "  <equality>\n" << equality.str() << "  </equality>\n";
  x << "  <actuator>\n" << actuators.str() << "  </actuator>\n</mujoco>\n";
  b.xml = x.str();
  return b;
}

// The configurations along a finger's path (palm frame targets), by IK from the contact outwards;
// the path ends where IK stops converging (within 1 mm).
std::vector<VectorXd> PathConfigurations(const hand::HandModel& hand, hand::HandData& data,
                                         const FingerGrasp& g, const Isometry3d& T_palm_world,
                                         size_t* contact_index) {
  const size_t n = g.path.size();
  std::vector<VectorXd> q(n);
  std::vector<bool> ok(n, false);
  q[g.contact_index] = g.q_contact;
  ok[g.contact_index] = true;
  hand::IkOptions io;
  io.restarts = 0;
  for (size_t i = g.contact_index + 1; i < n; ++i) {
    const auto r = hand::SolveIk(hand, data, g.finger, T_palm_world * g.path[i], q[i - 1], io);
    if (r.residual_m > 1e-3) break;
    q[i] = r.q;
    ok[i] = true;
  }
  for (size_t i = g.contact_index; i-- > 0;) {
    const auto r = hand::SolveIk(hand, data, g.finger, T_palm_world * g.path[i], q[i + 1], io);
    if (r.residual_m > 1e-3) break;
    q[i] = r.q;
    ok[i] = true;
  }
  std::vector<VectorXd> out;
  *contact_index = 0;
  for (size_t i = 0; i < n; ++i) {
    if (!ok[i]) continue;
    if (i == g.contact_index) *contact_index = out.size();
    out.push_back(q[i]);
  }
  return out;
}

// The deepest a set of world points lies inside the object's mesh (0 when none is inside).
double Depth(const mesh::MeshDistance& distance, const std::vector<Vector3d>& points) {
  double depth = 0;
  for (const auto& p : points)
    if (distance.Contains(p)) depth = std::max(depth, distance.Distance(p));
  return depth;
}

}  // namespace

PhysicsResult SimulateHandGrasp(const mesh::TriangleMesh& object, const hand::HandModel& hand,
                                const HandGrasp& grasp, const PhysicsOptions& o) {
  o.Validate();
  const int nf = static_cast<int>(hand.fingers.size());
  core::Validator v("SimulateHandGrasp");
  v.Require(!grasp.fingers.empty(), "fingers", grasp.fingers.size(), "must not be empty");
  std::vector<int> used(static_cast<size_t>(nf), -1);
  for (size_t i = 0; i < grasp.fingers.size(); ++i) {
    const FingerGrasp& g = grasp.fingers[i];
    const bool known = g.finger >= 0 && g.finger < nf;
    v.Require(known && used[static_cast<size_t>(g.finger)] < 0, "fingers", g.finger,
              "must be distinct fingers of the hand");
    if (!known) continue;
    used[static_cast<size_t>(g.finger)] = static_cast<int>(i);
    v.Require(g.q_contact.size() == hand.fingers[static_cast<size_t>(g.finger)].dofs() &&
                  g.q_contact.allFinite(),
              "q_contact", i, "must be the finger's independent joints")
        .Require(g.contact_index < g.path.size(), "contact_index", g.contact_index,
                 "must index the path")
        .Require(g.normal.allFinite() && g.normal.norm() > 1e-9, "normal", i,
                 "must be finite and nonzero");
  }
  v.Require(grasp.T_world_palm.matrix().allFinite(), "T_world_palm", "", "must be finite");
  v.Throw();

  ConvexDecomposition parts;
  PhysicsResult r = StartResult(object, HandModelKind::kFull, o, &parts);
  const auto t0 = std::chrono::steady_clock::now();
  auto fail = [&](PhysicsVerdict verdict, std::string reason) {
    r.verdict = verdict;
    r.reason = std::move(reason);
    r.sim_time_ms = MsSince(t0);
    return r;
  };

  hand::HandData data(hand);
  const Isometry3d T_palm_world = grasp.T_world_palm.inverse();
  const mesh::MeshDistance distance(object);
  // The world points of a finger's shapes at q.
  auto finger_points = [&](int f, const VectorXd& q) {
    hand::FingertipPosition(hand, data, f, q);
    std::vector<Vector3d> pts;
    for (const auto& s : hand.fingers[static_cast<size_t>(f)].shapes)
      for (const auto& p : hand::ShapeSurfacePoints(s))
        pts.push_back(grasp.T_world_palm * (data.frames[static_cast<size_t>(s.link)] * p));
    return pts;
  };

  // Each used finger's configurations along its path; the rest parked.
  std::vector<std::vector<VectorXd>> path_q(static_cast<size_t>(nf));
  std::vector<size_t> contact_at(static_cast<size_t>(nf), 0);
  std::vector<VectorXd> q_start(static_cast<size_t>(nf));
  std::vector<std::string> parked;
  for (int f = 0; f < nf; ++f) {
    const hand::Finger& finger = hand.fingers[static_cast<size_t>(f)];
    if (used[static_cast<size_t>(f)] >= 0) {
      const FingerGrasp& g = grasp.fingers[static_cast<size_t>(used[static_cast<size_t>(f)])];
      path_q[static_cast<size_t>(f)] =
          PathConfigurations(hand, data, g, T_palm_world, &contact_at[static_cast<size_t>(f)]);
      q_start[static_cast<size_t>(f)] = path_q[static_cast<size_t>(f)].front();
      continue;
    }
    // Parked where the planner parked it (the trajectory holds it there), else: of its limits,
    // mid-range and its zero pose, the posture farthest from the object.
    bool planned = false;
    for (const auto& [g, q] : grasp.parked) {
      if (g != f || q.size() != finger.dofs()) continue;
      q_start[static_cast<size_t>(f)] = q;
      planned = true;
    }
    if (planned) {
      parked.push_back(finger.name + ": as planned");
      continue;
    }
    double best = -1e9;
    std::string chosen;
    for (const auto& [name, q] : finger.ParkingPostures()) {
      double clearance = 1e9;
      for (const auto& p : finger_points(f, q)) {
        const double e = distance.Distance(p);
        clearance = std::min(clearance, distance.Contains(p) ? -e : e);
      }
      if (clearance > best + 1e-9) {
        best = clearance;
        chosen = name;
        q_start[static_cast<size_t>(f)] = q;
      }
    }
    parked.push_back(finger.name + ": " + chosen);
  }
  for (size_t k = 0; k < parked.size(); ++k) r.unused_fingers += (k ? ", " : "") + parked[k];

  // The initial penetration: the hand's geometry at the approach start against the mesh.
  std::string deepest;
  {
    std::vector<Vector3d> pts;
    for (const auto& s : hand.palm_shapes)
      for (const auto& p : hand::ShapeSurfacePoints(s)) pts.push_back(grasp.T_world_palm * p);
    r.initial_penetration_m = Depth(distance, pts);
    if (r.initial_penetration_m > 0) deepest = "the palm";
    for (int f = 0; f < nf; ++f) {
      const double depth = Depth(distance, finger_points(f, q_start[static_cast<size_t>(f)]));
      if (depth > r.initial_penetration_m) {
        r.initial_penetration_m = depth;
        deepest = "finger " + hand.fingers[static_cast<size_t>(f)].name +
                  (used[static_cast<size_t>(f)] < 0 ? " (unused)" : "");
      }
    }
  }
  if (r.initial_penetration_m > o.max_penetration_m) {
    return fail(PhysicsVerdict::kPenetration,
                deepest + " starts " + core::ToText(r.initial_penetration_m) +
                    " m inside the object at the approach (more than " +
                    core::ToText(o.max_penetration_m) + " m)");
  }

  // Joint servo stiffness: servo_kp at the fingertip (at its contact configuration).
  std::vector<double> kp;
  for (int f = 0; f < nf; ++f) {
    const hand::Finger& finger = hand.fingers[static_cast<size_t>(f)];
    const VectorXd& q = used[static_cast<size_t>(f)] >= 0
                            ? path_q[static_cast<size_t>(f)][contact_at[static_cast<size_t>(f)]]
                            : q_start[static_cast<size_t>(f)];
    const Vector3d tip = hand::FingertipPosition(hand, data, f, q);
    for (int idx : finger.independent) {
      const hand::Joint& j = finger.joints[static_cast<size_t>(idx)];
      if (j.type == hand::JointType::kPrismatic) {
        kp.push_back(o.servo_kp);
        continue;
      }
      const Isometry3d& F = data.frames[static_cast<size_t>(idx)];
      const Vector3d axis = F.linear() * j.axis, d = tip - F.translation();
      const double lever = std::max(kMinLever, (d - d.dot(axis) * axis).norm());
      kp.push_back(o.servo_kp * lever * lever);
    }
  }
  const Built built = HandXml(object, parts, hand, grasp.T_world_palm, kp, o);
  const ModelPtr model = LoadModel(built.xml);
  mjModel* m = model.get();
  const DataPtr data_ptr(mj_makeData(m));
  mjData* d = data_ptr.get();
  const ObjectHandle object_handle(m);
  // qpos addresses of each finger's joints; the finger of each body.
  std::vector<std::vector<int>> qadr(static_cast<size_t>(nf));
  std::vector<int> body_finger(static_cast<size_t>(m->nbody), -1);
  std::vector<std::string> body_joint(static_cast<size_t>(m->nbody));
  for (int f = 0; f < nf; ++f) {
    for (size_t k = 0; k < hand.fingers[static_cast<size_t>(f)].joints.size(); ++k) {
      const int jid = mj_name2id(m, mjOBJ_JOINT, FingerJointName(f, k).c_str());
      qadr[static_cast<size_t>(f)].push_back(m->jnt_qposadr[jid]);
      body_finger[static_cast<size_t>(m->jnt_bodyid[jid])] = f;
      body_joint[static_cast<size_t>(m->jnt_bodyid[jid])] =
          hand.fingers[static_cast<size_t>(f)].joints[k].name;
    }
  }
  auto set_q = [&](int f, const VectorXd& q) {  // independent joints -> ctrl
    const auto& act = built.actuator[static_cast<size_t>(f)];
    for (size_t i = 0; i < act.size(); ++i) d->ctrl[act[i]] = q[static_cast<int>(i)];
  };
  auto actual_q = [&](int f) {
    const hand::Finger& finger = hand.fingers[static_cast<size_t>(f)];
    VectorXd q(finger.dofs());
    for (int i = 0; i < finger.dofs(); ++i)
      q[i] = d->qpos[qadr[static_cast<size_t>(f)][static_cast<size_t>(finger.independent[i])]];
    return q;
  };

  // The start: every finger at its first configuration, at rest.
  mj_resetData(m, d);
  for (int f = 0; f < nf; ++f) {
    const VectorXd full =
        hand.fingers[static_cast<size_t>(f)].Expand(q_start[static_cast<size_t>(f)]);
    for (int k = 0; k < full.size(); ++k)
      d->qpos[qadr[static_cast<size_t>(f)][static_cast<size_t>(k)]] = full[k];
    set_q(f, q_start[static_cast<size_t>(f)]);
  }
  mj_forward(m, d);
  Vector3d p_start;
  Eigen::Quaterniond q_rot_start;
  object_handle.Pose(d, &p_start, &q_rot_start);
  const double dt = m->opt.timestep;

  // The guarded close: each used finger's target moves along its path (1 mm apart) at
  // approach_m / approach_s; it stops where one of its links touches the object.
  const double points_per_step = o.approach_m / o.approach_s * dt / 1e-3;
  std::vector<double> s(static_cast<size_t>(nf), 0);
  std::vector<bool> touched(static_cast<size_t>(nf), false), done(static_cast<size_t>(nf), true);
  std::vector<VectorXd> hold(static_cast<size_t>(nf));
  r.touched_links.assign(grasp.fingers.size(), "");
  for (int f = 0; f < nf; ++f) done[static_cast<size_t>(f)] = used[static_cast<size_t>(f)] < 0;
  size_t longest = 0;
  for (const auto& p : path_q) longest = std::max(longest, p.size());
  const double close_limit_s = 2.0 * static_cast<double>(longest) / points_per_step * dt + 0.5;
  for (double t = 0; t < close_limit_s; t += dt) {
    // Which fingers touch the object now.
    for (const int other : object_handle.TouchingBodies(m, d)) {
      const int f = body_finger[static_cast<size_t>(other)];
      if (f < 0 || done[static_cast<size_t>(f)]) continue;
      touched[static_cast<size_t>(f)] = done[static_cast<size_t>(f)] = true;
      hold[static_cast<size_t>(f)] = actual_q(f);
      r.touched_links[static_cast<size_t>(used[static_cast<size_t>(f)])] =
          "the link after joint " + body_joint[static_cast<size_t>(other)];
    }
    bool all = true;
    for (int f = 0; f < nf; ++f) {
      if (used[static_cast<size_t>(f)] < 0) continue;
      const auto& path = path_q[static_cast<size_t>(f)];
      if (!done[static_cast<size_t>(f)]) {
        s[static_cast<size_t>(f)] += points_per_step;
        const double last = static_cast<double>(path.size() - 1);
        if (s[static_cast<size_t>(f)] >= last + 10) done[static_cast<size_t>(f)] = true;
        const double sc = std::min(s[static_cast<size_t>(f)], last);
        const size_t i = static_cast<size_t>(sc);
        const double w = sc - static_cast<double>(i);
        set_q(f, i + 1 < path.size() ? VectorXd((1 - w) * path[i] + w * path[i + 1]) : path[i]);
      } else if (touched[static_cast<size_t>(f)]) {
        set_q(f, hold[static_cast<size_t>(f)]);
      }
      all = all && done[static_cast<size_t>(f)];
    }
    if (all) break;
    mj_step(m, d);
    if (Diverged(m, d))
      return fail(PhysicsVerdict::kDiverged, "the simulation diverged while closing");
  }
  for (size_t i = 0; i < grasp.fingers.size(); ++i) {
    const int f = grasp.fingers[i].finger;
    if (touched[static_cast<size_t>(f)]) continue;
    return fail(PhysicsVerdict::kDropped, "finger " + hand.fingers[static_cast<size_t>(f)].name +
                                              " closes to the end of its path without touching "
                                              "the object");
  }
  // The squeeze: squeeze_n at each fingertip along its contact's inward normal, as joint targets
  // past the held configuration (tau = J^T f over the servo stiffness), ramped; then a settle.
  std::vector<Vector3d> contacts, normals;
  for (const FingerGrasp& g : grasp.fingers) {
    contacts.push_back(g.path[g.contact_index]);
    normals.push_back(g.normal.normalized());
  }
  const std::vector<Vector3d> force = SqueezeForces(contacts, normals, o, r);
  std::vector<VectorXd> offset(static_cast<size_t>(nf));
  for (size_t c = 0; c < grasp.fingers.size(); ++c) {
    const FingerGrasp& g = grasp.fingers[c];
    const VectorXd& q = hold[static_cast<size_t>(g.finger)];
    hand::FingertipJacobian(hand, data, g.finger, q);
    const VectorXd tau = data.J.transpose() * (T_palm_world.linear() * force[c]);
    VectorXd dq(tau.size());
    const auto& act = built.actuator[static_cast<size_t>(g.finger)];
    for (int i = 0; i < tau.size(); ++i)
      dq[i] = tau[i] / m->actuator_gainprm[act[static_cast<size_t>(i)] * mjNGAIN];
    offset[static_cast<size_t>(g.finger)] = dq;
  }
  for (double t = 0; t < o.squeeze_s + o.settle_s; t += dt) {
    const double ramp = std::min(1.0, t / o.squeeze_s);
    for (const FingerGrasp& g : grasp.fingers)
      set_q(g.finger,
            hold[static_cast<size_t>(g.finger)] + ramp * offset[static_cast<size_t>(g.finger)]);
    mj_step(m, d);
    if (Diverged(m, d))
      return fail(PhysicsVerdict::kDiverged, "the simulation diverged while squeezing");
  }
  FromSqueezed(m, d, object_handle, p_start, o, r);
  r.sim_time_ms = MsSince(t0);
  return r;
}

}  // namespace visgrasp::physics
