#include <chrono>
#include <cmath>
#include <sstream>
#include <string>
#include <utility>

#include "mujoco_model.hpp"
#include "visgrasp/core/error.hpp"
#include "visgrasp/mesh/distance.hpp"
#include "visgrasp/physics/physics.hpp"

namespace visgrasp::physics {
namespace {

using Eigen::Vector3d;
using namespace internal;  // NOLINT: the module's own helpers

// The MJCF of the object (its convex pieces, a free body with the given mass) and one fingertip
// sphere per contact on three slide joints with position servos, its body at the pregrasp.
std::string ModelXml(const mesh::TriangleMesh& object, const ConvexDecomposition& parts,
                     const std::vector<Vector3d>& pregrasp, const std::vector<double>& radii,
                     const PhysicsOptions& o) {
  std::ostringstream x;
  x << Header(parts, o) << "  <worldbody>\n" << ObjectBody(object, parts, o);
  for (size_t i = 0; i < pregrasp.size(); ++i) {
    x << "    <body name=\"tip" << i << "\" pos=\"" << Vec(pregrasp[i]) << "\">\n";
    const char* axes[3] = {"1 0 0", "0 1 0", "0 0 1"};
    for (int k = 0; k < 3; ++k)
      x << "      <joint name=\"tip" << i << "_" << k << "\" type=\"slide\" axis=\"" << axes[k]
        << "\" damping=\"10\" armature=\"0.01\"/>\n";
    x << "      <geom type=\"sphere\" size=\"" << Num(radii[i]) << "\" mass=\"0.05\"/>\n"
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
      .Require(positive(mass_kg), "mass_kg", mass_kg, "must be > 0")
      .Require(std::isfinite(mu) && mu >= 0, "mu", mu, "must be >= 0")
      .Require(std::isfinite(torsional_m) && torsional_m >= 0, "torsional_m", torsional_m,
               "must be >= 0")
      .Require(positive(timestep_s) && timestep_s <= 0.01, "timestep_s", timestep_s,
               "must be in (0, 0.01] s")
      .Require(positive(tip_radius_m), "tip_radius_m", tip_radius_m, "must be > 0")
      .Require(positive(approach_m), "approach_m", approach_m, "must be > 0")
      .Require(positive(approach_s), "approach_s", approach_s, "must be > 0")
      .Require(std::isfinite(close_overshoot_m) && close_overshoot_m >= 0, "close_overshoot_m",
               close_overshoot_m, "must be >= 0")
      .Require(std::isfinite(squeeze_n) && squeeze_n >= 0, "squeeze_n", squeeze_n, "must be >= 0")
      .Require(positive(squeeze_s), "squeeze_s", squeeze_s, "must be > 0")
      .Require(std::isfinite(settle_s) && settle_s >= 0, "settle_s", settle_s, "must be >= 0")
      .Require(positive(servo_kp), "servo_kp", servo_kp, "must be > 0")
      .Require(std::isfinite(balance_mu_fraction) && balance_mu_fraction >= 0 &&
                   balance_mu_fraction <= 1,
               "balance_mu_fraction", balance_mu_fraction, "must be in [0, 1]")
      .Require(std::isfinite(disturbance_n) && disturbance_n >= 0, "disturbance_n", disturbance_n,
               "must be >= 0")
      .Require(positive(disturbance_s), "disturbance_s", disturbance_s, "must be > 0")
      .Require(positive(max_translation_m), "max_translation_m", max_translation_m, "must be > 0")
      .Require(positive(max_rotation_deg), "max_rotation_deg", max_rotation_deg, "must be > 0")
      .Require(std::isfinite(max_penetration_m) && max_penetration_m >= 0, "max_penetration_m",
               max_penetration_m, "must be >= 0")
      .Require(std::isfinite(gravity_mps2) && gravity_mps2 >= 0, "gravity_mps2", gravity_mps2,
               "must be >= 0")
      .Require(std::isfinite(lift_m) && lift_m >= 0, "lift_m", lift_m, "must be >= 0")
      .Require(positive(lift_s), "lift_s", lift_s, "must be > 0")
      .Require(std::isfinite(shake_amplitude_m) && shake_amplitude_m >= 0, "shake_amplitude_m",
               shake_amplitude_m, "must be >= 0")
      .Require(positive(shake_hz), "shake_hz", shake_hz, "must be > 0")
      .Require(positive(shake_periods) && shake_periods / shake_hz <= 60, "shake_periods",
               shake_periods, "must be > 0 (and at most 60 s of shaking)")
      .Throw();
  // Bounded work (docs/cli.md, "How long each command takes"): every phase at most a minute of
  // simulated time, and the whole simulation (six disturbance directions) at most 1e7 steps.
  core::Validator v("PhysicsOptions");
  for (const auto& [name, seconds] : {std::pair{"approach_s", approach_s},
                                      {"squeeze_s", squeeze_s},
                                      {"settle_s", settle_s},
                                      {"disturbance_s", disturbance_s},
                                      {"lift_s", lift_s}})
    v.Require(seconds <= 60, name, seconds, "must be at most 60 s of simulated time");
  v.Throw();
  const double simulated =
      approach_s + squeeze_s + settle_s + 6 * disturbance_s + lift_s + shake_periods / shake_hz;
  v.Require(simulated / timestep_s <= 1e7, "timestep_s", timestep_s,
            "gives more than 1e7 steps over the " + core::ToText(simulated) +
                " s simulated (bounded work)");
  v.Throw();
}

PhysicsResult SimulateGrasp(const mesh::TriangleMesh& object, const std::vector<Vector3d>& contacts,
                            const std::vector<Vector3d>& normals, const PhysicsOptions& o,
                            const std::vector<double>& tip_radii) {
  o.Validate();
  core::Validator v("SimulateGrasp");
  v.Require(!contacts.empty(), "contacts", contacts.size(), "must not be empty")
      .Require(normals.size() == contacts.size(), "normals", normals.size(),
               "must be one per contact");
  for (size_t i = 0; i < contacts.size() && i < normals.size(); ++i)
    v.Require(contacts[i].allFinite() && normals[i].allFinite() && normals[i].norm() > 1e-9,
              "contacts", i, "must be finite, with a nonzero normal");
  v.Require(tip_radii.empty() || tip_radii.size() == contacts.size(), "tip_radii", tip_radii.size(),
            "must be empty or one per contact");
  for (size_t i = 0; i < tip_radii.size(); ++i)
    v.Require(std::isfinite(tip_radii[i]) && tip_radii[i] > 0, "tip_radii", tip_radii[i],
              "must be > 0 m");
  v.Throw();
  ConvexDecomposition parts;
  PhysicsResult r = StartResult(object, HandModelKind::kFingertips, o, &parts);
  const auto t0 = std::chrono::steady_clock::now();

  const size_t n = contacts.size();
  r.tip_radii_m = tip_radii.empty() ? std::vector<double>(n, o.tip_radius_m) : tip_radii;
  const std::vector<double>& radius = r.tip_radii_m;
  std::vector<Vector3d> unit(n), grasp(n), pregrasp(n);
  for (size_t i = 0; i < n; ++i) {
    unit[i] = normals[i].normalized();
    grasp[i] = contacts[i] + radius[i] * unit[i];  // the sphere touching at the contact
    pregrasp[i] = grasp[i] + o.approach_m * unit[i];
  }
  const ModelPtr model = LoadModel(ModelXml(object, parts, pregrasp, radius, o));
  mjModel* m = model.get();
  const DataPtr data(mj_makeData(m));
  mjData* d = data.get();
  const ObjectHandle object_handle(m);
  // Fingertip i's servos are actuators 3 i .. 3 i + 2.
  auto set_targets = [&](const std::vector<Vector3d>& world) {
    for (size_t i = 0; i < n; ++i)
      for (int k = 0; k < 3; ++k)
        d->ctrl[3 * i + static_cast<size_t>(k)] = world[i][k] - pregrasp[i][k];
  };
  auto fail = [&](PhysicsVerdict verdict, std::string reason) {
    r.verdict = verdict;
    r.reason = std::move(reason);
    r.sim_time_ms = MsSince(t0);
    return r;
  };

  // The initial penetration: the spheres at the planned grasp against the object's mesh itself
  // (its convex pieces stand out of it by up to millimetres where it is not convex; the
  // approach, from 2 cm out, meets them there).
  {
    const mesh::MeshDistance distance(object);
    for (size_t i = 0; i < n; ++i) {
      const double e = distance.Distance(grasp[i]);
      const double depth = distance.Contains(grasp[i]) ? radius[i] + e : radius[i] - e;
      r.initial_penetration_m = std::max(r.initial_penetration_m, depth);
    }
  }
  if (r.initial_penetration_m > o.max_penetration_m) {
    return fail(PhysicsVerdict::kPenetration,
                "a fingertip starts " + core::ToText(r.initial_penetration_m) +
                    " m inside the object (more than " + core::ToText(o.max_penetration_m) + " m)");
  }

  // The guarded close, as the full hand's: each sphere's target moves from the pregrasp along
  // its inward normal at approach_m / approach_s, past the planned grasp by up to
  // close_overshoot_m; a sphere stops where it touches the object and holds there. Then the
  // squeeze (targets past the held positions by the servo offset of the ramped force) and a
  // settle.
  mj_resetData(m, d);
  mj_forward(m, d);
  Vector3d p_start;
  Eigen::Quaterniond q_start;
  object_handle.Pose(d, &p_start, &q_start);
  const double dt = m->opt.timestep;
  std::vector<int> body(n);
  for (size_t i = 0; i < n; ++i)
    body[i] = mj_name2id(m, mjOBJ_BODY, ("tip" + std::to_string(i)).c_str());
  const double speed = o.approach_m / o.approach_s;
  const double travel = o.approach_m + o.close_overshoot_m;
  std::vector<Vector3d> target = pregrasp, hold(n);
  std::vector<bool> touched(n, false);
  size_t closed = 0;
  for (double t = 0; closed < n; t += dt) {
    for (const int other : object_handle.TouchingBodies(m, d)) {
      for (size_t i = 0; i < n; ++i) {
        if (body[i] != other || touched[i]) continue;
        touched[i] = true;
        hold[i] = Vector3d(d->xpos[3 * other], d->xpos[3 * other + 1], d->xpos[3 * other + 2]);
        target[i] = hold[i];
        ++closed;
      }
    }
    const double s = std::min(travel, speed * t);
    for (size_t i = 0; i < n; ++i)
      if (!touched[i]) target[i] = pregrasp[i] - s * unit[i];
    if (speed * t > travel + 0.005) break;  // 5 mm of lag for the servos to catch up
    set_targets(target);
    mj_step(m, d);
    if (Diverged(m, d))
      return fail(PhysicsVerdict::kDiverged, "the simulation diverged while closing");
  }
  for (size_t i = 0; i < n; ++i) {
    if (touched[i]) continue;
    return fail(PhysicsVerdict::kDropped, "fingertip " + std::to_string(i) + " closes " +
                                              core::ToText(o.close_overshoot_m) +
                                              " m past its contact without touching the object");
  }
  const std::vector<Vector3d> force = SqueezeForces(contacts, unit, o, r);
  for (double t = 0; t < o.squeeze_s + o.settle_s; t += dt) {
    const double ramp = std::min(1.0, t / o.squeeze_s);
    for (size_t i = 0; i < n; ++i) target[i] = hold[i] + (ramp / o.servo_kp) * force[i];
    set_targets(target);
    mj_step(m, d);
    if (Diverged(m, d))
      return fail(PhysicsVerdict::kDiverged, "the simulation diverged while squeezing");
  }
  FromSqueezed(m, d, object_handle, p_start, o, r);
  r.sim_time_ms = MsSince(t0);
  return r;
}

}  // namespace visgrasp::physics
