#include <mujoco/mujoco.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <iomanip>
#include <memory>
#include <mutex>
#include <sstream>

#include "visgrasp/core/error.hpp"
#include "visgrasp/core/log.hpp"
#include "visgrasp/mesh/distance.hpp"
#include "visgrasp/physics/physics.hpp"

namespace visgrasp::physics {
namespace {

using Eigen::Vector3d;

// MuJoCo's default error handler exits the process: ours throws instead (MuJoCo is C compiled
// with unwind tables on Debian's amd64 and arm64), and its warnings go to our log.
void ThrowMujocoError(const char* message) {
  throw core::Error(core::ErrorKind::kInvalidInput, "", "mujoco", "", message);
}
void LogMujocoWarning(const char* message) { core::LogWarn(std::string("mujoco: ") + message); }
void InstallHandlers() {
  static std::once_flag once;
  std::call_once(once, [] {
    mju_user_error = ThrowMujocoError;
    mju_user_warning = LogMujocoWarning;
  });
}

struct ModelDeleter {
  void operator()(mjModel* m) const { mj_deleteModel(m); }
};
struct DataDeleter {
  void operator()(mjData* d) const { mj_deleteData(d); }
};

std::string Num(double x) {
  std::ostringstream s;
  s << std::setprecision(10) << x;
  return s.str();
}
std::string Vec(const Vector3d& v) { return Num(v.x()) + " " + Num(v.y()) + " " + Num(v.z()); }

// The MJCF of the object (its convex pieces, a free body with the given mass) and one fingertip
// sphere per contact on three slide joints with position servos, its body at the pregrasp.
std::string ModelXml(const ConvexDecomposition& parts, const Vector3d& com, const Vector3d& inertia,
                     const std::vector<Vector3d>& pregrasp, const PhysicsOptions& o) {
  std::ostringstream x;
  const std::string friction = Num(o.mu) + " " + Num(o.torsional_m) + " 0.0001";
  x << "<mujoco model=\"visgrasp\">\n"
    << "  <option timestep=\"" << Num(o.timestep_s)
    << "\" gravity=\"0 0 0\" cone=\"elliptic\" impratio=\"10\" noslip_iterations=\"2\"/>\n"
    << "  <default><geom condim=\"4\" friction=\"" << friction << "\"/></default>\n"
    << "  <asset>\n";
  for (size_t k = 0; k < parts.hulls.size(); ++k) {
    x << "    <mesh name=\"hull" << k << "\" vertex=\"";
    for (const auto& v : parts.hulls[k]) x << Vec(v) << " ";
    x << "\"/>\n";
  }
  x << "  </asset>\n  <worldbody>\n    <body name=\"object\">\n      <freejoint name=\"object\"/>\n"
    << "      <inertial pos=\"" << Vec(com) << "\" mass=\"" << Num(o.mass_kg) << "\" diaginertia=\""
    << Vec(inertia) << "\"/>\n";
  for (size_t k = 0; k < parts.hulls.size(); ++k)
    x << "      <geom type=\"mesh\" mesh=\"hull" << k << "\"/>\n";
  x << "    </body>\n";
  for (size_t i = 0; i < pregrasp.size(); ++i) {
    x << "    <body name=\"tip" << i << "\" pos=\"" << Vec(pregrasp[i]) << "\">\n";
    const char* axes[3] = {"1 0 0", "0 1 0", "0 0 1"};
    for (int k = 0; k < 3; ++k)
      x << "      <joint name=\"tip" << i << "_" << k << "\" type=\"slide\" axis=\"" << axes[k]
        << "\" damping=\"10\" armature=\"0.01\"/>\n";
    x << "      <geom type=\"sphere\" size=\"" << Num(o.tip_radius_m) << "\" mass=\"0.05\"/>\n"
      << "    </body>\n";
  }
  x << "  </worldbody>\n  <actuator>\n";
  for (size_t i = 0; i < pregrasp.size(); ++i)
    for (int k = 0; k < 3; ++k)
      x << "    <position joint=\"tip" << i << "_" << k << "\" kp=\"" << Num(o.servo_kp)
        << "\"/>\n";
  x << "  </actuator>\n</mujoco>\n";
  return x.str();
}

}  // namespace

const char* ToString(HandModelKind k) {
  return k == HandModelKind::kFingertips ? "fingertips" : "full";
}

const char* ToString(PhysicsVerdict v) {
  switch (v) {
    case PhysicsVerdict::kHeld:
      return "held";
    case PhysicsVerdict::kDropped:
      return "dropped";
    case PhysicsVerdict::kPenetration:
      return "initial penetration";
    case PhysicsVerdict::kDiverged:
      return "simulation diverged";
  }
  return "?";
}

void PhysicsOptions::Validate() const {
  decomposition.Validate();
  auto positive = [](double v) { return std::isfinite(v) && v > 0; };
  core::Validator("PhysicsOptions")
      .Require(model == HandModelKind::kFingertips, "model", ToString(model),
               "the full hand model is not implemented yet (use fingertips)")
      .Require(positive(mass_kg), "mass_kg", mass_kg, "must be > 0")
      .Require(std::isfinite(mu) && mu >= 0, "mu", mu, "must be >= 0")
      .Require(std::isfinite(torsional_m) && torsional_m >= 0, "torsional_m", torsional_m,
               "must be >= 0")
      .Require(positive(timestep_s) && timestep_s <= 0.01, "timestep_s", timestep_s,
               "must be in (0, 0.01] s")
      .Require(positive(tip_radius_m), "tip_radius_m", tip_radius_m, "must be > 0")
      .Require(positive(approach_m), "approach_m", approach_m, "must be > 0")
      .Require(positive(approach_s), "approach_s", approach_s, "must be > 0")
      .Require(std::isfinite(squeeze_n) && squeeze_n >= 0, "squeeze_n", squeeze_n, "must be >= 0")
      .Require(positive(squeeze_s), "squeeze_s", squeeze_s, "must be > 0")
      .Require(std::isfinite(settle_s) && settle_s >= 0, "settle_s", settle_s, "must be >= 0")
      .Require(positive(servo_kp), "servo_kp", servo_kp, "must be > 0")
      .Require(std::isfinite(disturbance_n) && disturbance_n >= 0, "disturbance_n", disturbance_n,
               "must be >= 0")
      .Require(positive(disturbance_s), "disturbance_s", disturbance_s, "must be > 0")
      .Require(positive(max_translation_m), "max_translation_m", max_translation_m, "must be > 0")
      .Require(positive(max_rotation_deg), "max_rotation_deg", max_rotation_deg, "must be > 0")
      .Require(std::isfinite(max_penetration_m) && max_penetration_m >= 0, "max_penetration_m",
               max_penetration_m, "must be >= 0")
      .Throw();
}

PhysicsResult SimulateGrasp(const mesh::TriangleMesh& object, const std::vector<Vector3d>& contacts,
                            const std::vector<Vector3d>& normals, const PhysicsOptions& o) {
  o.Validate();
  core::Validator v("SimulateGrasp");
  v.Require(!contacts.empty(), "contacts", contacts.size(), "must not be empty")
      .Require(normals.size() == contacts.size(), "normals", normals.size(),
               "must be one per contact");
  for (size_t i = 0; i < contacts.size() && i < normals.size(); ++i)
    v.Require(contacts[i].allFinite() && normals[i].allFinite() && normals[i].norm() > 1e-9,
              "contacts", i, "must be finite, with a nonzero normal");
  v.Throw();
  InstallHandlers();
  PhysicsResult r;
  r.model = o.model;
  r.mu = o.mu;
  r.mass_kg = o.mass_kg;
  const ConvexDecomposition parts = Decompose(object, o.decomposition);
  r.hulls = static_cast<int>(parts.hulls.size());
  r.hull_mean_distance_m = parts.mean_distance_m;
  r.decomposition_ms = parts.time_ms;
  const auto t0 = std::chrono::steady_clock::now();

  const size_t n = contacts.size();
  std::vector<Vector3d> unit(n), grasp(n), pregrasp(n);
  for (size_t i = 0; i < n; ++i) {
    unit[i] = normals[i].normalized();
    grasp[i] = contacts[i] + o.tip_radius_m * unit[i];  // the sphere touching at the contact
    pregrasp[i] = grasp[i] + o.approach_m * unit[i];
  }
  const Vector3d com = mesh::SolidCentreOfMass(object);
  const Vector3d size = mesh::BoundingBox(object).Size();
  const Vector3d inertia =
      o.mass_kg / 12 *
      Vector3d(size.y() * size.y() + size.z() * size.z(), size.x() * size.x() + size.z() * size.z(),
               size.x() * size.x() + size.y() * size.y());
  const std::string xml = ModelXml(parts, com, inertia, pregrasp, o);

  // The model from the MJCF text in a virtual file system (on the heap: mjVFS is 2 MB).
  std::unique_ptr<mjModel, ModelDeleter> model;
  {
    auto vfs = std::make_unique<mjVFS>();
    mj_defaultVFS(vfs.get());
    if (mj_makeEmptyFileVFS(vfs.get(), "visgrasp.xml", static_cast<int>(xml.size())) != 0) {
      throw core::Error(core::ErrorKind::kInvalidInput, "", "mujoco", "visgrasp.xml",
                        "cannot make the model's virtual file");
    }
    const int f = mj_findFileVFS(vfs.get(), "visgrasp.xml");
    std::memcpy(vfs->filedata[f], xml.data(), xml.size());
    char error[1000] = "";
    {
      // MuJoCo's XML compiler keeps its last model in a global: one load at a time (a batch
      // simulates its cases in several threads).
      static std::mutex load_mutex;
      std::lock_guard<std::mutex> lock(load_mutex);
      model.reset(mj_loadXML("visgrasp.xml", vfs.get(), error, sizeof error));
    }
    mj_deleteVFS(vfs.get());
    if (!model) {
      throw core::Error(core::ErrorKind::kInvalidInput, "", "mujoco", "model", error);
    }
  }
  mjModel* m = model.get();
  std::unique_ptr<mjData, DataDeleter> data(mj_makeData(m));
  mjData* d = data.get();
  const int object_body = mj_name2id(m, mjOBJ_BODY, "object");
  const int object_qpos = m->jnt_qposadr[mj_name2id(m, mjOBJ_JOINT, "object")];
  // Fingertip i's servos are actuators 3 i .. 3 i + 2.
  auto set_targets = [&](const std::vector<Vector3d>& world) {
    for (size_t i = 0; i < n; ++i)
      for (int k = 0; k < 3; ++k)
        d->ctrl[3 * i + static_cast<size_t>(k)] = world[i][k] - pregrasp[i][k];
  };
  auto object_pose = [&](Vector3d* p, Eigen::Quaterniond* q) {
    const double* x = d->qpos + object_qpos;
    *p = Vector3d(x[0], x[1], x[2]);
    *q = Eigen::Quaterniond(x[3], x[4], x[5], x[6]);
  };
  auto diverged = [&]() {
    for (int k = 0; k < m->nq; ++k)
      if (!std::isfinite(d->qpos[k])) return true;
    return d->warning[mjWARN_BADQACC].number > 0;
  };
  auto fail = [&](PhysicsVerdict verdict, std::string reason) {
    r.verdict = verdict;
    r.reason = std::move(reason);
    r.sim_time_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    return r;
  };

  // The initial penetration: the spheres at the planned grasp against the object's mesh itself
  // (its convex pieces stand out of it by up to millimetres where it is not convex; the
  // approach, from 2 cm out, meets them there).
  {
    const mesh::MeshDistance distance(object);
    for (size_t i = 0; i < n; ++i) {
      const double e = distance.Distance(grasp[i]);
      const double depth =
          mesh::Contains(object, grasp[i]) ? o.tip_radius_m + e : o.tip_radius_m - e;
      r.initial_penetration_m = std::max(r.initial_penetration_m, depth);
    }
  }
  if (r.initial_penetration_m > o.max_penetration_m) {
    return fail(PhysicsVerdict::kPenetration,
                "a fingertip starts " + core::ToText(r.initial_penetration_m) +
                    " m inside the object (more than " + core::ToText(o.max_penetration_m) + " m)");
  }

  // Pregrasp -> grasp along each normal, then the squeeze (targets past the contacts by the
  // servo offset of the ramped force), then a settle.
  mj_resetData(m, d);
  mj_forward(m, d);
  Vector3d p_start;
  Eigen::Quaterniond q_start;
  object_pose(&p_start, &q_start);
  const double dt = m->opt.timestep;
  std::vector<Vector3d> target(n);
  for (double t = 0; t < o.approach_s + o.squeeze_s + o.settle_s; t += dt) {
    for (size_t i = 0; i < n; ++i) {
      if (t < o.approach_s) {
        target[i] = pregrasp[i] + (t / o.approach_s) * (grasp[i] - pregrasp[i]);
      } else {
        const double f = o.squeeze_n * std::min(1.0, (t - o.approach_s) / o.squeeze_s);
        target[i] = grasp[i] - (f / o.servo_kp) * unit[i];
      }
    }
    set_targets(target);
    mj_step(m, d);
    if (diverged()) return fail(PhysicsVerdict::kDiverged, "the simulation diverged while closing");
  }
  Vector3d p0;
  Eigen::Quaterniond q0;
  object_pose(&p0, &q0);
  r.squeeze_translation_m = (p0 - p_start).norm();
  if (r.squeeze_translation_m >= o.max_translation_m) {
    return fail(PhysicsVerdict::kDropped,
                "closing and squeezing push the object " + core::ToText(r.squeeze_translation_m) +
                    " m away (limit " + core::ToText(o.max_translation_m) + " m)");
  }
  // The squeezed state, restored before each disturbance.
  const std::vector<double> qpos(d->qpos, d->qpos + m->nq), qvel(d->qvel, d->qvel + m->nv),
      act(d->act, d->act + m->na), ctrl(d->ctrl, d->ctrl + m->nu);
  const double time = d->time;
  const char* names[6] = {"+x", "-x", "+y", "-y", "+z", "-z"};
  bool held = true;
  std::string worst;
  for (int a = 0; a < 6; ++a) {
    mj_resetData(m, d);
    std::copy(qpos.begin(), qpos.end(), d->qpos);
    std::copy(qvel.begin(), qvel.end(), d->qvel);
    std::copy(act.begin(), act.end(), d->act);
    std::copy(ctrl.begin(), ctrl.end(), d->ctrl);
    d->time = time;
    mj_forward(m, d);
    Vector3d axis = Vector3d::Zero();
    axis[a / 2] = a % 2 == 0 ? 1.0 : -1.0;
    for (double t = 0; t < o.disturbance_s; t += dt) {
      for (int k = 0; k < 3; ++k) d->xfrc_applied[6 * object_body + k] = o.disturbance_n * axis[k];
      mj_step(m, d);
      if (diverged()) {
        return fail(PhysicsVerdict::kDiverged,
                    std::string("the simulation diverged under the force along ") + names[a]);
      }
    }
    Vector3d p;
    Eigen::Quaterniond q;
    object_pose(&p, &q);
    DirectionResult dr;
    dr.axis = names[a];
    // From the squeezed state's pose.
    dr.translation_m = (p - p0).norm();
    dr.rotation_deg = q0.angularDistance(q) * 180 / M_PI;
    dr.held = dr.translation_m < o.max_translation_m && dr.rotation_deg < o.max_rotation_deg;
    if (!dr.held && held) {
      worst = std::string("along ") + names[a] + " the object moves " +
              core::ToText(dr.translation_m) + " m and turns " + core::ToText(dr.rotation_deg) +
              " deg (limits " + core::ToText(o.max_translation_m) + " m, " +
              core::ToText(o.max_rotation_deg) + " deg)";
    }
    held = held && dr.held;
    r.directions.push_back(dr);
  }
  r.verdict = held ? PhysicsVerdict::kHeld : PhysicsVerdict::kDropped;
  r.reason = worst;
  r.sim_time_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace visgrasp::physics
