// visgrasp simulate RUN_DIR: the run folder's grasp in the physics simulator (docs/physics.md),
// written to RUN_DIR/physics.json; exit 0 when the grasp holds, 1 when it does not, 2 for bad
// input.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>

#include "commands.hpp"
#include "options.hpp"
#include "visgrasp/core/error.hpp"
#include "visgrasp/core/image.hpp"
#include "visgrasp/mesh/mesh.hpp"
#include "visgrasp/pipeline/run.hpp"
#include "visgrasp/viz/figures.hpp"

namespace visgrasp::cli {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

struct SimulateFlags {
  std::string dir;
  std::string hand;  // the full hand model's hand; empty: the one result.json names
  physics::PhysicsOptions options;
};

Eigen::Vector3d Vec3(const json& v, const std::string& file, const std::string& field) {
  if (!v.is_array() || v.size() != 3 || !v[0].is_number() || !v[1].is_number() || !v[2].is_number())
    throw core::Error(core::ErrorKind::kParse, file, field, v.dump(), "expected [x, y, z]");
  return {v[0].get<double>(), v[1].get<double>(), v[2].get<double>()};
}

const json& Field(const json& j, const std::string& key, const std::string& file,
                  const std::string& field) {
  if (!j.is_object() || !j.contains(key))
    throw core::Error(core::ErrorKind::kParse, file, field, "missing",
                      "the full hand model needs the plan's hand check (visgrasp plan or run)");
  return j[key];
}

// The plan's kinematic check as result.json records it (grasp.wrist_pose, grasp.hand.fingers).
grasp::HandCheck ReadHandCheck(const json& j, const std::string& path, const hand::HandModel& hand,
                               std::vector<Eigen::Vector3d>* normals) {
  grasp::HandCheck c;
  const json& g = Field(j, "grasp", path, "grasp");
  const json& wrist = Field(g, "wrist_pose", path, "grasp.wrist_pose");
  const json& rot = Field(wrist, "rotation_xyzw", path, "grasp.wrist_pose.rotation_xyzw");
  if (!rot.is_array() || rot.size() != 4 || !rot[0].is_number() || !rot[1].is_number() ||
      !rot[2].is_number() || !rot[3].is_number())
    throw core::Error(core::ErrorKind::kParse, path, "grasp.wrist_pose.rotation_xyzw", rot.dump(),
                      "expected [x, y, z, w]");
  const Eigen::Quaterniond q(rot[3].get<double>(), rot[0].get<double>(), rot[1].get<double>(),
                             rot[2].get<double>());
  if (!(q.norm() > 1e-9))
    throw core::Error(core::ErrorKind::kParse, path, "grasp.wrist_pose.rotation_xyzw", rot.dump(),
                      "not a rotation");
  c.T_world_palm.linear() = q.normalized().toRotationMatrix();
  c.T_world_palm.translation() =
      Vec3(Field(wrist, "translation", path, "grasp.wrist_pose.translation"), path,
           "grasp.wrist_pose.translation");
  const json& fingers =
      Field(Field(g, "hand", path, "grasp.hand"), "fingers", path, "grasp.hand.fingers");
  const json& contacts = Field(g, "contacts", path, "grasp.contacts");
  if (!fingers.is_array() || !contacts.is_array() || fingers.size() != contacts.size())
    throw core::Error(core::ErrorKind::kParse, path, "grasp.hand.fingers",
                      fingers.dump().substr(0, 80), "expected one per contact");
  for (size_t i = 0; i < fingers.size(); ++i) {
    const std::string field = "grasp.hand.fingers[" + std::to_string(i) + "]";
    const json& f = fingers[i];
    const json& fi = Field(f, "finger", path, field + ".finger");
    if (!fi.is_number_integer() || fi.get<int>() < 0 ||
        fi.get<int>() >= static_cast<int>(hand.size()))
      throw core::Error(core::ErrorKind::kParse, path, field + ".finger", fi.dump(),
                        "not a finger of " + hand.source);
    c.fingers.push_back(fi.get<int>());
    const json& cl = f.is_object() && f.contains("closing") ? f["closing"] : json();
    grasp::FingerClosing closing;
    closing.contact_reached = cl.is_object() && cl.value("contact_reached", false);
    if (closing.contact_reached) {
      for (const auto& p : Field(cl, "path", path, field + ".closing.path"))
        closing.path.push_back(Vec3(p, path, field + ".closing.path"));
      closing.contact_index =
          Field(cl, "contact_index", path, field + ".closing.contact_index").get<size_t>();
      const json& qc = Field(cl, "q_contact", path, field + ".closing.q_contact");
      const int dofs = hand.fingers[static_cast<size_t>(c.fingers.back())].dofs();
      if (!qc.is_array() || static_cast<int>(qc.size()) != dofs ||
          closing.contact_index >= closing.path.size())
        throw core::Error(
            core::ErrorKind::kParse, path, field + ".closing.q_contact", qc.dump(),
            "expected " + std::to_string(dofs) + " joint values and a contact on the path");
      closing.q_contact.resize(dofs);
      for (int k = 0; k < dofs; ++k)
        closing.q_contact[k] = qc[static_cast<size_t>(k)].get<double>();
    }
    c.closing.push_back(closing);
    normals->push_back(
        Vec3(Field(contacts[i], "normal", path, "grasp.contacts[" + std::to_string(i) + "].normal"),
             path, "grasp.contacts[" + std::to_string(i) + "].normal"));
  }
  // The fingers not used, where the plan parked them (optional: older plans have none).
  const json& h = Field(g, "hand", path, "grasp.hand");
  if (h.contains("parked")) {
    const json& parked = h["parked"];
    if (!parked.is_array())
      throw core::Error(core::ErrorKind::kParse, path, "grasp.hand.parked",
                        parked.dump().substr(0, 80), "expected a list");
    for (size_t i = 0; i < parked.size(); ++i) {
      const std::string field = "grasp.hand.parked[" + std::to_string(i) + "]";
      const json& fi = Field(parked[i], "finger", path, field + ".finger");
      if (!fi.is_number_integer() || fi.get<int>() < 0 ||
          fi.get<int>() >= static_cast<int>(hand.size()))
        throw core::Error(core::ErrorKind::kParse, path, field + ".finger", fi.dump(),
                          "not a finger of " + hand.source);
      const int dofs = hand.fingers[static_cast<size_t>(fi.get<int>())].dofs();
      const json& q = Field(parked[i], "joint_positions", path, field + ".joint_positions");
      bool numbers = q.is_array() && static_cast<int>(q.size()) == dofs;
      for (size_t k = 0; numbers && k < q.size(); ++k) numbers = q[k].is_number();
      if (!numbers)
        throw core::Error(core::ErrorKind::kParse, path, field + ".joint_positions",
                          q.dump().substr(0, 80),
                          "expected " + std::to_string(dofs) + " joint values");
      grasp::ParkedFinger p;
      p.finger = fi.get<int>();
      p.q.resize(dofs);
      for (int k = 0; k < dofs; ++k) p.q[k] = q[static_cast<size_t>(k)].get<double>();
      c.parked.push_back(std::move(p));
    }
  }
  return c;
}

int RunSimulate(const SimulateFlags& f, const Globals& g) {
  f.options.Validate();
  const std::string path = (fs::path(f.dir) / "result.json").string();
  std::ifstream in(path);
  if (!in) core::ThrowIo(path, "no such file (the folder of a plan or run)");
  json j;
  try {
    in >> j;
  } catch (const json::exception& e) {
    core::ThrowParse(path, "json", e.what());
  }
  // On the true object where the run closed the fingers onto it, else on the reconstruction at
  // the planned contacts.
  const json* contacts = nullptr;
  std::string object, mesh_file;
  const bool truth = j.contains("evaluation") && j["evaluation"].contains("true_object") &&
                     fs::exists(fs::path(f.dir) / "object.ply");
  if (truth) {
    contacts = &j["evaluation"]["true_object"]["contacts"];
    object = "true object";
    mesh_file = (fs::path(f.dir) / "object.ply").string();
  } else {
    if (!j.contains("grasp") || !j["grasp"].contains("contacts"))
      throw core::Error(core::ErrorKind::kParse, path, "grasp", "missing",
                        "the run has no planned grasp (visgrasp plan or run)");
    contacts = &j["grasp"]["contacts"];
    object = "reconstruction";
    mesh_file = (fs::path(f.dir) / "reconstruction.ply").string();
  }
  if (!contacts->is_array() || contacts->empty())
    throw core::Error(core::ErrorKind::kParse, path,
                      truth ? "evaluation.true_object.contacts" : "grasp.contacts",
                      contacts->dump(), "expected a list of contacts");
  std::vector<Eigen::Vector3d> positions, normals;
  std::vector<bool> hit;
  for (size_t i = 0; i < contacts->size(); ++i) {
    const json& c = (*contacts)[i];
    const std::string field = "contacts[" + std::to_string(i) + "]";
    if (!c.is_object() || !c.contains("position") || !c.contains("normal"))
      throw core::Error(core::ErrorKind::kParse, path, field, c.dump(),
                        "expected {position, normal}");
    positions.push_back(Vec3(c["position"], path, field + ".position"));
    normals.push_back(Vec3(c["normal"], path, field + ".normal"));
    hit.push_back(!c.contains("hit") || c["hit"].get<bool>());
  }
  // The fingertip spheres: each finger's tip radius as the plan recorded it (else the default).
  std::vector<double> tip_radii;
  if (j.contains("grasp") && j["grasp"].contains("hand") &&
      j["grasp"]["hand"].contains("fingers")) {
    const json& fingers = j["grasp"]["hand"]["fingers"];
    for (size_t i = 0;
         fingers.is_array() && fingers.size() == positions.size() && i < fingers.size(); ++i) {
      const json& r = fingers[i].is_object() ? fingers[i].value("tip_radius_m", json()) : json();
      if (!r.is_number() || !std::isfinite(r.get<double>()) || r.get<double>() < 0)
        throw core::Error(core::ErrorKind::kParse, path,
                          "grasp.hand.fingers[" + std::to_string(i) + "].tip_radius_m", r.dump(),
                          "expected a radius >= 0 m");
      tip_radii.push_back(r.get<double>());
    }
  }
  // The full hand model's hand and the plan's check, read before the mesh (bad JSON first).
  std::optional<hand::HandModel> hand;
  grasp::HandCheck check;
  std::vector<Eigen::Vector3d> planned_normals;
  if (f.options.model == physics::HandModelKind::kFull) {
    std::string name = f.hand;
    const json& planned = Field(Field(j, "grasp", path, "grasp"), "hand", path, "grasp.hand");
    if (name.empty()) {
      if (!planned.contains("urdf") || !planned["urdf"].is_string())
        throw core::Error(core::ErrorKind::kParse, path, "grasp.hand.urdf", "missing",
                          "give the hand with --hand");
      name = planned["urdf"].get<std::string>();
    }
    hand = hand::LoadHandByName(name);
    if (planned.contains("name") && planned["name"].is_string() &&
        planned["name"].get<std::string>() != hand->name)
      throw core::Error(
          core::ErrorKind::kInvalidInput, path, "grasp.hand.name",
          planned["name"].get<std::string>(),
          "the run was planned with another hand than " + name + " (" + hand->name + ")");
    check = ReadHandCheck(j, path, *hand, &planned_normals);
  }
  if (!fs::exists(mesh_file)) core::ThrowIo(mesh_file, "no such file (the object to simulate)");
  const mesh::TriangleMesh mesh = mesh::LoadMesh(mesh_file);
  const physics::PhysicsResult r =
      hand ? pipeline::SimulateHand(mesh, *hand, check, planned_normals, f.options)
           : pipeline::SimulateContacts(mesh, positions, normals, hit, f.options, tip_radii);
  const std::string out = (fs::path(f.dir) / "physics.json").string();
  WriteText(out, json::parse(pipeline::PhysicsJson(r, object)).dump(2) + "\n");
  const std::string figure = (fs::path(f.dir) / "fig_physics.png").string();
  core::WriteImage(figure, viz::PhysicsFigure(r));
  if (!g.quiet) {
    std::printf("physics (%s, %s, mu %.2g, %.3g kg, %d hull%s %.1f mm out of it): %s%s%s\n",
                physics::ToString(r.model), object.c_str(), r.mu, r.mass_kg, r.hulls,
                r.hulls == 1 ? "" : "s", 1e3 * r.hull_mean_distance_m, physics::ToString(r.verdict),
                r.reason.empty() ? "" : ": ", r.reason.c_str());
    for (size_t i = 0; i < r.touched_links.size(); ++i)
      std::printf("  finger %zu met the object with %s\n", i,
                  r.touched_links[i].empty() ? "nothing" : r.touched_links[i].c_str());
    if (!r.unused_fingers.empty())
      std::printf("  unused fingers parked: %s\n", r.unused_fingers.c_str());
    if (!r.squeeze.empty()) std::printf("  squeeze: %s\n", r.squeeze.c_str());
    for (const auto& d : r.directions)
      std::printf("  force along %s: moves %.1f mm, turns %.1f deg: %s\n", d.axis.c_str(),
                  1e3 * d.translation_m, d.rotation_deg, d.held ? "held" : "NOT held");
    std::printf("wrote %s and %s (%.0f ms of simulation, %.0f ms of decomposition)\n", out.c_str(),
                figure.c_str(), r.sim_time_ms, r.decomposition_ms);
  }
  return r.success() ? 0 : 1;
}

}  // namespace

Command AddSimulateCommand(CLI::App& app, const Globals& g) {
  auto f = std::make_shared<SimulateFlags>();
  auto* cmd = app.add_subcommand(
      "simulate",
      "a run folder's grasp in the MuJoCo simulator (docs/physics.md): on object.ply at the "
      "contacts where the fingers closed onto it, else on reconstruction.ply at the planned "
      "contacts; writes RUN_DIR/physics.json; exit 0 held, 1 not held, 2 bad input");
  cmd->add_option("RUN_DIR", f->dir, "the folder of a plan or run (its result.json)")->required();
  cmd->add_option("--hand", f->hand,
                  "with --hand-model full: the hand (shipped name or URDF; default: the one the "
                  "run's result.json names)");
  AddPhysicsOptions(cmd, f->options);
  return {cmd, [f, &g] { return RunSimulate(*f, g); }};
}

}  // namespace visgrasp::cli
