#include "mujoco_model.hpp"

#include <cmath>
#include <cstring>
#include <functional>
#include <iomanip>
#include <mutex>
#include <sstream>
#include <vector>

#include "visgrasp/core/error.hpp"
#include "visgrasp/core/log.hpp"

namespace visgrasp::physics::internal {
namespace {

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

}  // namespace

std::string Num(double x) {
  std::ostringstream s;
  s << std::setprecision(10) << x;
  return s.str();
}
std::string Vec(const Eigen::Vector3d& v) {
  return Num(v.x()) + " " + Num(v.y()) + " " + Num(v.z());
}
std::string Quat(const Eigen::Matrix3d& R) {
  const Eigen::Quaterniond q(R);
  return Num(q.w()) + " " + Num(q.x()) + " " + Num(q.y()) + " " + Num(q.z());
}

ModelPtr LoadModel(const std::string& xml) {
  InstallHandlers();
  // On the heap: mjVFS is 2 MB.
  auto vfs = std::make_unique<mjVFS>();
  mj_defaultVFS(vfs.get());
  if (mj_makeEmptyFileVFS(vfs.get(), "visgrasp.xml", static_cast<int>(xml.size())) != 0) {
    throw core::Error(core::ErrorKind::kInvalidInput, "", "mujoco", "visgrasp.xml",
                      "cannot make the model's virtual file");
  }
  const int f = mj_findFileVFS(vfs.get(), "visgrasp.xml");
  std::memcpy(vfs->filedata[f], xml.data(), xml.size());
  char error[1000] = "";
  ModelPtr model;
  {
    // MuJoCo's XML compiler keeps its last model in a global: one load at a time (a batch
    // simulates its cases in several threads).
    static std::mutex load_mutex;
    std::lock_guard<std::mutex> lock(load_mutex);
    model.reset(mj_loadXML("visgrasp.xml", vfs.get(), error, sizeof error));
  }
  mj_deleteVFS(vfs.get());
  if (!model) throw core::Error(core::ErrorKind::kInvalidInput, "", "mujoco", "model", error);
  return model;
}

std::string Header(const ConvexDecomposition& parts, const PhysicsOptions& o,
                   const std::string& extra_assets) {
  std::ostringstream x;
  const std::string friction = Num(o.mu) + " " + Num(o.torsional_m) + " 0.0001";
  x << "<mujoco model=\"visgrasp\">\n"
    << "  <compiler angle=\"radian\"/>\n"
    << "  <option timestep=\"" << Num(o.timestep_s)
    << "\" gravity=\"0 0 0\" cone=\"elliptic\" impratio=\"10\" noslip_iterations=\"2\"/>\n"
    << "  <default><geom condim=\"4\" friction=\"" << friction << "\"/></default>\n"
    << "  <asset>\n";
  for (size_t k = 0; k < parts.hulls.size(); ++k) {
    x << "    <mesh name=\"hull" << k << "\" vertex=\"";
    for (const auto& v : parts.hulls[k]) x << Vec(v) << " ";
    x << "\"/>\n";
  }
  x << extra_assets << "  </asset>\n";
  return x.str();
}

std::string ObjectBody(const mesh::TriangleMesh& object, const ConvexDecomposition& parts,
                       const PhysicsOptions& o, const std::string& geom_attrs) {
  const Eigen::Vector3d com = mesh::SolidCentreOfMass(object);
  const Eigen::Vector3d size = mesh::BoundingBox(object).Size();
  const Eigen::Vector3d inertia = o.mass_kg / 12 *
                                  Eigen::Vector3d(size.y() * size.y() + size.z() * size.z(),
                                                  size.x() * size.x() + size.z() * size.z(),
                                                  size.x() * size.x() + size.y() * size.y());
  std::ostringstream x;
  x << "    <body name=\"object\">\n      <freejoint name=\"object\"/>\n"
    << "      <inertial pos=\"" << Vec(com) << "\" mass=\"" << Num(o.mass_kg) << "\" diaginertia=\""
    << Vec(inertia) << "\"/>\n";
  for (size_t k = 0; k < parts.hulls.size(); ++k)
    x << "      <geom type=\"mesh\" mesh=\"hull" << k << "\"" << geom_attrs << "/>\n";
  x << "    </body>\n";
  return x.str();
}

ObjectHandle::ObjectHandle(const mjModel* m)
    : body(mj_name2id(m, mjOBJ_BODY, "object")),
      qpos(m->jnt_qposadr[mj_name2id(m, mjOBJ_JOINT, "object")]) {}

void ObjectHandle::Pose(const mjData* d, Eigen::Vector3d* p, Eigen::Quaterniond* q) const {
  const double* x = d->qpos + qpos;
  *p = Eigen::Vector3d(x[0], x[1], x[2]);
  *q = Eigen::Quaterniond(x[3], x[4], x[5], x[6]);
}

std::vector<int> ObjectHandle::TouchingBodies(const mjModel* m, const mjData* d) const {
  std::vector<int> out;
  for (int c = 0; c < d->ncon; ++c) {
    const mjContact& con = d->contact[c];
    const int b1 = m->geom_bodyid[con.geom1], b2 = m->geom_bodyid[con.geom2];
    const int other = b1 == body ? b2 : b2 == body ? b1 : -1;
    if (other >= 0 && con.dist <= 0) out.push_back(other);
  }
  return out;
}

namespace {

// A simulation's state (positions, velocities, actuator states, controls, time), to run several
// experiments from one squeezed state.
struct SimState {
  std::vector<double> qpos, qvel, act, ctrl;
  double time = 0;
  SimState(const mjModel* m, const mjData* d)
      : qpos(d->qpos, d->qpos + m->nq),
        qvel(d->qvel, d->qvel + m->nv),
        act(d->act, d->act + m->na),
        ctrl(d->ctrl, d->ctrl + m->nu),
        time(d->time) {}
  void Restore(const mjModel* m, mjData* d) const {
    mj_resetData(m, d);
    std::copy(qpos.begin(), qpos.end(), d->qpos);
    std::copy(qvel.begin(), qvel.end(), d->qvel);
    std::copy(act.begin(), act.end(), d->act);
    std::copy(ctrl.begin(), ctrl.end(), d->ctrl);
    d->time = time;
    mj_forward(m, d);
  }
};

}  // namespace

bool Diverged(const mjModel* m, const mjData* d) {
  for (int k = 0; k < m->nq; ++k)
    if (!std::isfinite(d->qpos[k])) return true;
  return d->warning[mjWARN_BADQACC].number > 0;
}

void Disturb(const mjModel* m, mjData* d, const ObjectHandle& object, const PhysicsOptions& o,
             PhysicsResult& r) {
  Eigen::Vector3d p0;
  Eigen::Quaterniond q0;
  object.Pose(d, &p0, &q0);
  const SimState squeezed(m, d);
  const double dt = m->opt.timestep;
  const char* names[6] = {"+x", "-x", "+y", "-y", "+z", "-z"};
  bool held = true;
  std::string worst;
  for (int a = 0; a < 6; ++a) {
    squeezed.Restore(m, d);
    Eigen::Vector3d axis = Eigen::Vector3d::Zero();
    axis[a / 2] = a % 2 == 0 ? 1.0 : -1.0;
    for (double t = 0; t < o.disturbance_s; t += dt) {
      for (int k = 0; k < 3; ++k) d->xfrc_applied[6 * object.body + k] = o.disturbance_n * axis[k];
      mj_step(m, d);
      if (Diverged(m, d)) {
        r.verdict = PhysicsVerdict::kDiverged;
        r.reason = std::string("the simulation diverged under the force along ") + names[a];
        return;
      }
    }
    Eigen::Vector3d p;
    Eigen::Quaterniond q;
    object.Pose(d, &p, &q);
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
}

std::vector<Eigen::Vector3d> SqueezeForces(const std::vector<Eigen::Vector3d>& contacts,
                                           const std::vector<Eigen::Vector3d>& normals,
                                           const PhysicsOptions& o, PhysicsResult& r) {
  if (o.balanced_squeeze) {
    // The narrowest cones that admit a balanced set: the fraction, halfway to the whole cone,
    // the whole cone.
    const double fractions[3] = {o.balance_mu_fraction, 0.5 * (1 + o.balance_mu_fraction), 1.0};
    for (int k = 0; k < 3; ++k) {
      if (k > 0 && fractions[k] <= fractions[k - 1]) continue;
      if (auto f = BalancedSqueeze(contacts, normals, fractions[k] * o.mu, o.squeeze_n)) {
        r.squeeze = "balanced (cones of " + core::ToText(fractions[k]) + " mu)";
        return *f;
      }
    }
  }
  r.squeeze = o.balanced_squeeze ? "equal (no balanced forces inside the cones)" : "equal";
  std::vector<Eigen::Vector3d> f;
  for (const auto& n : normals) f.push_back(-o.squeeze_n * n.normalized());
  return f;
}

PhysicsResult StartResult(const mesh::TriangleMesh& object, HandModelKind model,
                          const PhysicsOptions& o, ConvexDecomposition* parts) {
  PhysicsResult r;
  r.model = model;
  r.mu = o.mu;
  r.mass_kg = o.mass_kg;
  *parts = Decompose(object, o.decomposition);
  r.hulls = static_cast<int>(parts->hulls.size());
  r.hull_mean_distance_m = parts->mean_distance_m;
  r.decomposition_ms = parts->time_ms;
  return r;
}

void Shake(mjModel* m, mjData* d, const ObjectHandle& object, const PhysicsOptions& o,
           PhysicsResult& r) {
  Eigen::Vector3d p0;
  Eigen::Quaterniond q0;
  object.Pose(d, &p0, &q0);
  const double dt = m->opt.timestep;
  const Eigen::Vector3d g(0, 0, -o.gravity_mps2);
  const double w = 2 * M_PI * o.shake_hz;
  const double lift_a = 4 * o.lift_m / (o.lift_s * o.lift_s);  // up half the time, down half
  ShakeResult& s = r.shake.emplace();
  // The hand's acceleration at time t of a phase; in the hand's frame the object feels gravity
  // minus it (the palm and the fingers' servos are that frame).
  struct Phase {
    std::string name;
    double duration;
    std::function<Eigen::Vector3d(double)> hand_acceleration;
    double gravity_ramp = 0;  // gravity's share rises from 0 to 1 over this time
  };
  const double T_settle = 0.2;
  std::vector<Phase> phases;
  phases.push_back(
      {"hanging", 2 * T_settle, [](double) { return Eigen::Vector3d::Zero(); }, T_settle});
  phases.push_back({"lift", o.lift_s, [&](double t) {
                      return Eigen::Vector3d(0, 0, t < o.lift_s / 2 ? lift_a : -lift_a);
                    }});
  const char* axes[3] = {"x", "y", "z"};
  for (int a = 0; a < 3; ++a) {
    phases.push_back(
        {std::string("shake along ") + axes[a], o.shake_periods / o.shake_hz, [&, a](double t) {
           Eigen::Vector3d acc = Eigen::Vector3d::Zero();
           acc[a] = -o.shake_amplitude_m * w * w * std::sin(w * t);
           return acc;
         }});
  }
  for (const Phase& ph : phases) {
    for (double t = 0; t < ph.duration; t += dt) {
      const double share = ph.gravity_ramp > 0 ? std::min(1.0, t / ph.gravity_ramp) : 1.0;
      const Eigen::Vector3d field = share * g - ph.hand_acceleration(t);
      for (int k = 0; k < 3; ++k) m->opt.gravity[k] = field[k];
      mj_step(m, d);
      if (Diverged(m, d)) {
        for (int k = 0; k < 3; ++k) m->opt.gravity[k] = 0;
        r.verdict = PhysicsVerdict::kDiverged;
        r.reason = "the simulation diverged in the " + ph.name;
        return;
      }
      Eigen::Vector3d p;
      Eigen::Quaterniond q;
      object.Pose(d, &p, &q);
      const double moved = (p - p0).norm(), turned = q0.angularDistance(q) * 180 / M_PI;
      if (moved > s.translation_m || turned > s.rotation_deg) {
        if (!(moved < o.max_translation_m && turned < o.max_rotation_deg) && s.held) {
          s.held = false;
          s.failed_in = ph.name;
        }
        s.translation_m = std::max(s.translation_m, moved);
        s.rotation_deg = std::max(s.rotation_deg, turned);
      }
    }
  }
  for (int k = 0; k < 3; ++k) m->opt.gravity[k] = 0;
  if (!s.held && r.verdict == PhysicsVerdict::kHeld) {
    r.verdict = PhysicsVerdict::kDropped;
    r.reason = "in the " + s.failed_in + " (gravity on) the object moves " +
               core::ToText(s.translation_m) + " m and turns " + core::ToText(s.rotation_deg) +
               " deg (limits " + core::ToText(o.max_translation_m) + " m, " +
               core::ToText(o.max_rotation_deg) + " deg)";
  }
}

void FromSqueezed(mjModel* m, mjData* d, const ObjectHandle& object, const Eigen::Vector3d& p_start,
                  const PhysicsOptions& o, PhysicsResult& r) {
  Eigen::Vector3d p0;
  Eigen::Quaterniond q0;
  object.Pose(d, &p0, &q0);
  r.squeeze_translation_m = (p0 - p_start).norm();
  if (r.squeeze_translation_m >= o.max_translation_m) {
    r.verdict = PhysicsVerdict::kDropped;
    r.reason = "closing and squeezing push the object " + core::ToText(r.squeeze_translation_m) +
               " m away (limit " + core::ToText(o.max_translation_m) + " m)";
    return;
  }
  if (!o.shake) {
    Disturb(m, d, object, o, r);
    return;
  }
  // The disturbances restore the squeezed state before each direction; the shake starts from
  // it too.
  const SimState squeezed(m, d);
  Disturb(m, d, object, o, r);
  if (r.verdict == PhysicsVerdict::kDiverged) return;
  squeezed.Restore(m, d);
  Shake(m, d, object, o, r);
}

double MsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace visgrasp::physics::internal
