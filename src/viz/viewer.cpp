#include "visgrasp/viz/viewer.hpp"

#include <assimp/material.h>
#include <assimp/scene.h>
#include <assimp/Exporter.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>

#include "visgrasp/camera/view_set.hpp"
#include "visgrasp/core/error.hpp"
#include "visgrasp/hand/hand_model.hpp"
#include "visgrasp/mesh/mesh.hpp"
#include "visgrasp/recon/preshape.hpp"
#include "visgrasp/viz/hand_mesh.hpp"

namespace visgrasp::viz {
namespace {

namespace fs = std::filesystem;
using Eigen::Isometry3d;
using Eigen::Vector3d;
using nlohmann::json;

// Positions to 0.01 mm: the page's files stay small, far below what the eye or a screen resolves.
double Round(double x) { return std::round(x * 1e5) / 1e5; }

void Append(json& flat, const Vector3d& p) {
  for (int k = 0; k < 3; ++k) flat.push_back(Round(p[k]));
}

json MeshJson(const mesh::TriangleMesh& m, bool with_indices = true) {
  json positions = json::array(), indices = json::array();
  for (const auto& v : m.vertices) Append(positions, v);
  json out = {{"positions", std::move(positions)}};
  if (with_indices) {
    for (const auto& t : m.triangles)
      for (int k = 0; k < 3; ++k) indices.push_back(t[k]);
    out["indices"] = std::move(indices);
  }
  return out;
}

json ReadJson(const fs::path& path) {
  std::ifstream in(path);
  if (!in) core::ThrowIo(path.string(), "cannot open for reading");
  try {
    return json::parse(in);
  } catch (const json::exception& e) {
    core::ThrowParse(path.string(), "json", e.what());
  }
}

// j[key] when j is an object holding it, else nullptr.
const json* Child(const json* j, const char* key) {
  if (j == nullptr || !j->is_object()) return nullptr;
  const auto it = j->find(key);
  return it == j->end() || it->is_null() ? nullptr : &*it;
}

Vector3d Vec(const json& v, const std::string& file, const std::string& field) {
  if (!v.is_array() || v.size() != 3)
    core::ThrowInvalid(file, field, v.dump(), "expected [x, y, z]");
  Vector3d p;
  for (int k = 0; k < 3; ++k) {
    if (!v[static_cast<size_t>(k)].is_number() ||
        !std::isfinite(v[static_cast<size_t>(k)].get<double>()))
      core::ThrowInvalid(file, field, v.dump(), "expected three finite numbers");
    p[k] = v[static_cast<size_t>(k)].get<double>();
  }
  return p;
}

Isometry3d PoseOf(const json& p, const std::string& file, const std::string& field) {
  const json* t = Child(&p, "translation");
  const json* r = Child(&p, "rotation_xyzw");
  if (t == nullptr || r == nullptr || !r->is_array() || r->size() != 4)
    core::ThrowInvalid(file, field, p.dump().substr(0, 80),
                       "expected {translation: [x, y, z], rotation_xyzw: [x, y, z, w]}");
  double q[4];
  for (size_t k = 0; k < 4; ++k) {
    if (!(*r)[k].is_number() || !std::isfinite((*r)[k].get<double>()))
      core::ThrowInvalid(file, field + ".rotation_xyzw", r->dump(), "expected four finite numbers");
    q[k] = (*r)[k].get<double>();
  }
  Eigen::Quaterniond rot(q[3], q[0], q[1], q[2]);
  if (!(rot.norm() > 0.5))
    core::ThrowInvalid(file, field + ".rotation_xyzw", r->dump(), "not a unit quaternion");
  Isometry3d T = Isometry3d::Identity();
  T.linear() = rot.normalized().toRotationMatrix();
  T.translation() = Vec(*t, file, field + ".translation");
  return T;
}

std::vector<double> Numbers(const json& v, const std::string& file, const std::string& field) {
  if (!v.is_array()) core::ThrowInvalid(file, field, v.dump().substr(0, 80), "expected a list");
  std::vector<double> out;
  for (const auto& x : v) {
    if (!x.is_number() || !std::isfinite(x.get<double>()))
      core::ThrowInvalid(file, field, x.dump(), "expected a finite number");
    out.push_back(x.get<double>());
  }
  return out;
}

// A list of points ([[x, y, z], ...]) as one flat list.
json Polyline(const json& v, const std::string& file, const std::string& field) {
  json flat = json::array();
  if (!v.is_array()) core::ThrowInvalid(file, field, v.dump().substr(0, 80), "expected points");
  for (size_t i = 0; i < v.size(); ++i)
    Append(flat, Vec(v[i], file, field + "[" + std::to_string(i) + "]"));
  return flat;
}

// The step number in a snapshot's name (snapshots/step_00040.ply).
int StepOf(const fs::path& p) {
  const std::string s = p.stem().string();
  const size_t at = s.find_first_of("0123456789");
  return at == std::string::npos ? -1 : std::atoi(s.c_str() + at);
}

void WriteFile(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
  out.close();
  if (!out) core::ThrowIo(path.string(), "cannot write");
}

// The frustum of a camera: its centre and the four image corners at `depth` metres in front.
json Frustum(const std::string& name, const camera::Camera& c, double depth) {
  json corners = json::array();
  const Eigen::Matrix3d Kinv = c.K.inverse();
  const double w = c.width - 0.5, h = c.height - 0.5;
  for (const auto& uv : {Eigen::Vector2d(-0.5, -0.5), Eigen::Vector2d(w, -0.5),
                         Eigen::Vector2d(w, h), Eigen::Vector2d(-0.5, h)}) {
    const Vector3d ray = Kinv * Vector3d(uv.x(), uv.y(), 1.0);
    Append(corners, c.T_world_cam * (depth * ray / ray.z()));
  }
  json centre = json::array();
  Append(centre, c.Centre());
  return {{"name", name}, {"centre", centre}, {"corners", corners}};
}

// The run as the page's scene (scene.js's object; docs/viewer.md), everything read and checked.
json BuildScene(const std::string& run_dir, const ViewerOptions& options, ViewerReport& report) {
  const fs::path run(run_dir);
  const fs::path result_path = run / "result.json";
  const std::string rfile = result_path.string();
  std::error_code ec;
  if (!fs::is_regular_file(result_path, ec))
    core::ThrowIo(rfile, "no such file: not a run folder (visgrasp run --out DIR writes one)");
  const json r = ReadJson(result_path);
  if (!r.is_object() || r.value("format", "") != "visgrasp.result/1")
    core::ThrowInvalid(rfile, "format",
                       r.is_object() ? r.value("format", "missing") : "not an object",
                       "expected visgrasp.result/1");
  json scene = {{"format", "visgrasp.viewer/1"},
                {"title", fs::weakly_canonical(run, ec).filename().string()},
                {"status", r.value("status", "")},
                {"stage", r.value("stage", "")},
                {"source", r.value("source", "")}};
  const json* files = Child(&r, "files");
  auto file_of = [&](const char* role) -> std::optional<fs::path> {
    const json* f = Child(files, role);
    if (f == nullptr) return std::nullopt;
    if (!f->is_string())
      core::ThrowInvalid(rfile, std::string("files.") + role, f->dump(), "expected a file name");
    const fs::path p = run / f->get<std::string>();
    if (!fs::exists(p, ec))
      core::ThrowIo(p.string(), std::string("missing (result.json's files.") + role + " names it)");
    return p;
  };

  // The true object and the surfaces.
  Vector3d centre = Vector3d::Zero();
  double radius = 0;
  scene["object"] = nullptr;
  if (const auto p = file_of("object")) {
    const mesh::TriangleMesh m = mesh::LoadMesh(p->string());
    scene["object"] = MeshJson(m);
    report.truth = true;
  }
  std::vector<std::pair<int, fs::path>> surfaces;
  if (const auto dir = file_of("snapshots")) {
    for (const auto& e : fs::directory_iterator(*dir, ec))
      if (e.path().extension() == ".ply") surfaces.emplace_back(StepOf(e.path()), e.path());
    std::sort(surfaces.begin(), surfaces.end());
  }
  if (surfaces.empty()) {
    if (const auto p = file_of("reconstruction")) {
      const json* steps = Child(Child(&r, "reconstruction"), "steps");
      surfaces.emplace_back(steps != nullptr && steps->is_number_integer() ? steps->get<int>() : -1,
                            *p);
    }
  }
  json snaps = json::array();
  std::vector<Eigen::Vector3i> previous;
  mesh::TriangleMesh last;
  for (size_t i = 0; i < surfaces.size(); ++i) {
    last = mesh::LoadMesh(surfaces[i].second.string());
    const bool same = last.triangles == previous;
    json s = MeshJson(last, !same);
    s["step"] = surfaces[i].first;
    s["final"] = i + 1 == surfaces.size();
    snaps.push_back(std::move(s));
    previous = last.triangles;
  }
  scene["reconstruction"] = snaps;
  report.snapshots = static_cast<int>(snaps.size());
  scene["centre_of_mass"] = nullptr;
  if (const json* com = Child(Child(&r, "reconstruction"), "centre_of_mass")) {
    centre = Vec(*com, rfile, "reconstruction.centre_of_mass");
    json c = json::array();
    Append(c, centre);
    scene["centre_of_mass"] = c;
  } else if (!last.vertices.empty()) {
    centre = mesh::BoundingBox(last).Centre();
  }
  for (const auto& v : last.vertices) radius = std::max(radius, (v - centre).norm());
  scene["support_plane"] = nullptr;

  Vector3d home = Vector3d(1, -1.2, 0.7).normalized();  // the first view's side, from the target
  // The grasp.
  const json* g = Child(&r, "grasp");
  scene["grasp"] = nullptr;
  if (g != nullptr && Child(g, "contacts") != nullptr) {
    json grasp = {{"status", g->value("status", "")}};
    json contacts = json::array(), normals = json::array();
    const json& cs = *Child(g, "contacts");
    for (size_t i = 0; i < cs.size(); ++i) {
      const std::string f = "grasp.contacts[" + std::to_string(i) + "]";
      const json* p = Child(&cs[i], "position");
      const json* n = Child(&cs[i], "normal");
      if (p == nullptr || n == nullptr)
        core::ThrowInvalid(rfile, f, cs[i].dump(), "expected {position, normal}");
      Append(contacts, Vec(*p, rfile, f + ".position"));
      const Vector3d nn = Vec(*n, rfile, f + ".normal");
      Append(normals, nn.normalized());
    }
    grasp["contacts"] = contacts;
    grasp["normals"] = normals;
    grasp["plane_normal"] = nullptr;
    if (const json* pn = Child(g, "plane_normal")) {
      json n = json::array();
      Append(n, Vec(*pn, rfile, "grasp.plane_normal").normalized());
      grasp["plane_normal"] = n;
    }
    double mu = 0.5;  // the planner's check's default (docs/evaluation.md)
    const json* truth = Child(Child(&r, "evaluation"), "true_object");
    if (const json* m = Child(truth, "mu"); m != nullptr && m->is_number()) mu = m->get<double>();
    grasp["mu"] = mu;
    json traces = json::array();
    if (const json* fp = Child(g, "floating_points"); fp != nullptr && fp->is_array())
      for (size_t i = 0; i < fp->size(); ++i)
        traces.push_back(
            Polyline((*fp)[i], rfile, "grasp.floating_points[" + std::to_string(i) + "]"));
    grasp["traces"] = traces;
    json approach = json::array();
    if (const json* hf = Child(Child(g, "hand"), "fingers"); hf != nullptr && hf->is_array())
      for (size_t i = 0; i < hf->size(); ++i)
        if (const json* path = Child(Child(&(*hf)[i], "closing"), "path"))
          approach.push_back(
              Polyline(*path, rfile, "grasp.hand.fingers[" + std::to_string(i) + "].closing.path"));
    grasp["approach"] = approach;
    json true_contacts = json::array();
    if (const json* tc = Child(truth, "contacts"); tc != nullptr && tc->is_array())
      for (size_t i = 0; i < tc->size(); ++i) {
        const json* p = Child(&(*tc)[i], "position");
        if (p == nullptr) continue;
        json q = json::array();
        Append(q, Vec(*p, rfile,
                      "evaluation.true_object.contacts[" + std::to_string(i) + "].position"));
        true_contacts.push_back({{"position", q}, {"hit", (*tc)[i].value("hit", false)}});
      }
    grasp["true_contacts"] = true_contacts;
    if (const json* ft = Child(truth, "force_closure")) grasp["true_force_closure"] = *ft;
    if (const json* ep = Child(truth, "epsilon")) grasp["true_epsilon"] = *ep;
    scene["grasp"] = grasp;
  }

  // The cameras: result.json's (every run since the viewer came), else the run folder's
  // views.yaml, else the run's source when it is still there.
  scene["cameras"] = json::array();
  scene["cameras_note"] = "";
  {
    const double depth = std::max(0.25 * radius, 0.02);
    const json* cams = Child(&r, "cameras");
    std::optional<camera::ViewSet> views;
    camera::ReadViewsOptions vo;
    vo.load_images = vo.load_masks = false;
    const std::string source = r.value("source", "");
    if (cams != nullptr && cams->is_array() && !cams->empty()) {
      for (size_t i = 0; i < cams->size(); ++i) {
        const json& c = (*cams)[i];
        const std::string f = "cameras[" + std::to_string(i) + "]";
        camera::Camera cam;
        const json* K = Child(&c, "K");
        const json* T = Child(&c, "T_world_cam");
        if (K == nullptr || T == nullptr)
          core::ThrowInvalid(rfile, f, c.dump().substr(0, 80), "expected K and T_world_cam");
        const std::vector<double> k = Numbers(*K, rfile, f + ".K");
        if (k.size() != 9 || !(k[0] > 0) || !(k[4] > 0))
          core::ThrowInvalid(rfile, f + ".K", K->dump(),
                             "expected 9 numbers with positive focal lengths");
        cam.K = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(k.data());
        cam.width = c.value("width", 0);
        cam.height = c.value("height", 0);
        if (cam.width <= 0 || cam.height <= 0)
          core::ThrowInvalid(rfile, f + ".width",
                             std::to_string(cam.width) + " x " + std::to_string(cam.height),
                             "expected a positive image size");
        cam.T_world_cam = camera::Pose::FromIsometry(PoseOf(*T, rfile, f + ".T_world_cam"));
        scene["cameras"].push_back(Frustum(c.value("view", std::to_string(i)), cam, depth));
      }
      report.cameras = static_cast<int>(cams->size());
    } else if (fs::is_regular_file(run / "views.yaml", ec)) {
      views = camera::ReadViewSet((run / "views.yaml").string(), vo);
    } else if (!source.empty() && fs::exists(source, ec)) {
      views = camera::ReadViewSet(source, vo);
    } else {
      scene["cameras_note"] =
          "cameras unknown: result.json has none, the run folder no views.yaml, "
          "and the source (" +
          source + ") is not a view set here";
    }
    if (views) {
      for (const auto& v : views->views)
        scene["cameras"].push_back(Frustum(v.name, v.camera, depth));
      report.cameras = static_cast<int>(views->views.size());
    }
    // The table: the views' support plane, else z = 0 for a simulated scene.
    if (views && views->support_plane) {
      scene["support_plane"] = {views->support_plane->x(), views->support_plane->y(),
                                views->support_plane->z(), views->support_plane->w()};
    } else if (const json* sp = Child(&r, "support_plane");
               sp != nullptr && sp->is_array() && sp->size() == 4) {
      scene["support_plane"] = *sp;
    }
  }

  // The hand: its pieces, and their frames along the trajectory (else at the grasp).
  scene["hand"] = nullptr;
  const json* gh = Child(g, "hand");
  if (gh != nullptr && Child(gh, "fingers") != nullptr && Child(g, "wrist_pose") != nullptr) {
    std::string name = options.hand;
    if (name.empty()) {
      const json* u = Child(gh, "urdf");
      if (u == nullptr || !u->is_string())
        core::ThrowInvalid(rfile, "grasp.hand.urdf", "missing",
                           "give the hand (visgrasp view --hand)");
      name = u->get<std::string>();
    }
    const hand::HandModel hand = hand::LoadHandByName(name);
    if (const json* hn = Child(gh, "name");
        hn != nullptr && hn->is_string() && hn->get<std::string>() != hand.name)
      core::ThrowInvalid(
          rfile, "grasp.hand.name", hn->get<std::string>(),
          "the run was planned with another hand than " + name + " (" + hand.name + ")");
    const std::vector<HandPiece> pieces = HandPieces(hand);
    std::vector<double> piece_radius;  // of each piece about its frame's origin
    for (const auto& p : pieces) {
      double rr = 0;
      for (const auto& v : p.mesh.vertices) rr = std::max(rr, v.norm());
      piece_radius.push_back(rr);
    }
    json hj = {{"name", hand.name}, {"urdf", name}};
    json pj = json::array();
    for (const auto& p : pieces) {
      json m = MeshJson(p.mesh);
      m["finger"] = p.finger;
      m["link"] = p.link;
      m["label"] =
          p.finger < 0 ? std::string("palm") : hand.fingers[static_cast<size_t>(p.finger)].name;
      pj.push_back(std::move(m));
    }
    hj["pieces"] = pj;
    json frames = json::array();
    auto add_frame = [&](double t, const Isometry3d& T_world_palm,
                         const std::vector<Eigen::VectorXd>& q) {
      json m = json::array();
      const std::vector<Isometry3d> placed = PieceFrames(hand, pieces, T_world_palm, q);
      for (size_t k = 0; k < placed.size(); ++k) {
        const Isometry3d& T = placed[k];
        // Rotations to 1e-6, translations to 0.01 mm; 3 x 4, row by row.
        for (int row = 0; row < 3; ++row)
          for (int col = 0; col < 4; ++col)
            m.push_back(col < 3 ? std::round(T.matrix()(row, col) * 1e6) / 1e6
                                : Round(T.matrix()(row, col)));
        // The view frames the hand too.
        radius = std::max(radius, (T.translation() - centre).norm() + piece_radius[k]);
      }
      frames.push_back({{"t", t}, {"m", m}});
    };
    {
      // At the grasp (the GLB scene's hand, and the page's when there is no trajectory): each
      // contact's finger at its contact.
      const json& fingers = *Child(gh, "fingers");
      std::vector<Eigen::VectorXd> q(hand.fingers.size());
      for (size_t i = 0; i < fingers.size(); ++i) {
        const std::string f = "grasp.hand.fingers[" + std::to_string(i) + "]";
        const json* fi = Child(&fingers[i], "finger");
        const json* jp = Child(&fingers[i], "joint_positions");
        if (fi == nullptr || !fi->is_number_integer() || fi->get<int>() < 0 ||
            fi->get<int>() >= static_cast<int>(hand.size()))
          core::ThrowInvalid(rfile, f + ".finger", fi ? fi->dump() : "missing",
                             "not a finger of " + hand.source);
        // At the contact (closing.q_contact) when the finger reaches it, else at its floating
        // point (joint_positions, delta_f out along the normal).
        const json* qc = Child(Child(&fingers[i], "closing"), "q_contact");
        const bool at_contact = qc != nullptr && qc->is_array() && !qc->empty();
        if (at_contact) jp = qc;
        if (jp == nullptr) continue;
        const std::string qfield = f + (at_contact ? ".closing.q_contact" : ".joint_positions");
        const std::vector<double> v = Numbers(*jp, rfile, qfield);
        const hand::Finger& finger = hand.fingers[static_cast<size_t>(fi->get<int>())];
        if (static_cast<int>(v.size()) != finger.dofs())
          core::ThrowInvalid(rfile, qfield, std::to_string(v.size()) + " values",
                             "expected " + std::to_string(finger.dofs()) + " for " + finger.name);
        q[static_cast<size_t>(fi->get<int>())] =
            Eigen::Map<const Eigen::VectorXd>(v.data(), finger.dofs());
      }
      add_frame(0.0, PoseOf(*Child(g, "wrist_pose"), rfile, "grasp.wrist_pose"), q);
    }
    hj["at_grasp"] = frames.back()["m"];
    std::optional<fs::path> traj_path = file_of("trajectory");
    if (traj_path) {
      frames.clear();  // the trajectory's frames instead
      const std::string tfile = traj_path->string();
      const json t = ReadJson(*traj_path);
      const json* names = Child(&t, "joint_names");
      const json* points = Child(&t, "points");
      const json* wrist = Child(&t, "wrist");
      if (names == nullptr || points == nullptr || wrist == nullptr || !points->is_array() ||
          !wrist->is_array() || wrist->size() != points->size())
        core::ThrowInvalid(tfile, "points", "",
                           "expected joint_names, points and one wrist pose per point");
      // Each named joint's finger and index among that finger's independent joints.
      std::map<std::string, std::pair<int, int>> where;
      for (size_t f = 0; f < hand.fingers.size(); ++f) {
        const hand::Finger& finger = hand.fingers[f];
        for (size_t i = 0; i < finger.independent.size(); ++i)
          where[finger.joints[static_cast<size_t>(finger.independent[i])].name] = {
              static_cast<int>(f), static_cast<int>(i)};
      }
      std::vector<std::pair<int, int>> slot;
      for (const auto& n : *names) {
        const std::string s = n.is_string() ? n.get<std::string>() : "";
        const auto it = where.find(s);
        if (it == where.end())
          core::ThrowInvalid(tfile, "joint_names", s, "not an independent joint of " + hand.source);
        slot.push_back(it->second);
      }
      std::vector<bool> used(hand.fingers.size(), false);
      for (const auto& s : slot) used[static_cast<size_t>(s.first)] = true;
      for (size_t k = 0; k < points->size(); ++k) {
        const std::string f = "points[" + std::to_string(k) + "]";
        const json* pos = Child(&(*points)[k], "positions");
        if (pos == nullptr)
          core::ThrowInvalid(tfile, f + ".positions", "missing", "expected joint positions");
        const std::vector<double> v = Numbers(*pos, tfile, f + ".positions");
        if (v.size() != slot.size())
          core::ThrowInvalid(tfile, f + ".positions", std::to_string(v.size()) + " values",
                             "expected one per joint name (" + std::to_string(slot.size()) + ")");
        std::vector<Eigen::VectorXd> q(hand.fingers.size());
        for (size_t f2 = 0; f2 < hand.fingers.size(); ++f2)
          if (used[f2]) q[f2] = hand.fingers[f2].MidRange();
        for (size_t j = 0; j < v.size(); ++j)
          q[static_cast<size_t>(slot[j].first)][slot[j].second] = v[j];
        const json* tt = Child(&(*points)[k], "time_from_start");
        add_frame(tt != nullptr && tt->is_number() ? tt->get<double>() : 0.0,
                  PoseOf((*wrist)[k], tfile, "wrist[" + std::to_string(k) + "]"), q);
      }
      hj["approach_start_s"] = t.value("approach_start_s", 0.0);
      hj["guarded_close_start_s"] = t.value("guarded_close_start_s", 0.0);
    }
    hj["frames"] = frames;
    report.frames = static_cast<int>(frames.size());
    report.hand_pieces = static_cast<int>(pieces.size());
    scene["hand"] = hj;
    // The first view looks from the hand's side, as the grasp figure does (across the palm's
    // normal, a little from the palm's side and from above), so that the hand hides little.
    const Isometry3d T = PoseOf(*Child(g, "wrist_pose"), rfile, "grasp.wrist_pose");
    home = (HandSideDirection(-(T.linear() * hand.palm_normal)) + 0.3 * Vector3d::UnitZ())
               .normalized();
  }
  json target = json::array();
  Append(target, centre);
  json home_dir = json::array();
  Append(home_dir, home);
  scene["view"] = {
      {"target", target}, {"radius", Round(std::max(radius, 0.01))}, {"home", home_dir}};

  return scene;
}

}  // namespace

ViewerReport WriteViewer(const std::string& run_dir, const ViewerOptions& options) {
  ViewerReport report;
  const json scene = BuildScene(run_dir, options, report);
  // Everything read: write the page.
  std::error_code ec;
  const fs::path out = fs::path(run_dir) / "viewer";
  fs::create_directories(out, ec);
  if (ec) core::ThrowIo(out.string(), "cannot create the folder: " + ec.message());
  const std::string script = "window.visgraspScene = " + scene.dump() + ";\n";
  WriteFile(out / "scene.js", script);
  WriteFile(out / "three.min.js", ThreeJs());
  WriteFile(out / "viewer.js", ViewerScript());
  WriteFile(out / "index.html", ViewerHtml());
  report.index = (out / "index.html").string();
  report.scene_bytes = script.size();
  return report;
}

namespace {

// A mesh from scene.js's flat lists (positions, indices), with smooth normals.
aiMesh* GlbMesh(const json& positions, const json& indices, unsigned material) {
  mesh::TriangleMesh m;
  for (size_t i = 0; i + 2 < positions.size(); i += 3)
    m.vertices.emplace_back(positions[i].get<double>(), positions[i + 1].get<double>(),
                            positions[i + 2].get<double>());
  for (size_t i = 0; i + 2 < indices.size(); i += 3)
    m.triangles.emplace_back(indices[i].get<int>(), indices[i + 1].get<int>(),
                             indices[i + 2].get<int>());
  mesh::ComputeVertexNormals(m);
  auto* out = new aiMesh;
  out->mPrimitiveTypes = aiPrimitiveType_TRIANGLE;
  out->mMaterialIndex = material;
  out->mNumVertices = static_cast<unsigned>(m.vertices.size());
  out->mVertices = new aiVector3D[out->mNumVertices];
  out->mNormals = new aiVector3D[out->mNumVertices];
  for (unsigned i = 0; i < out->mNumVertices; ++i) {
    const Vector3d& v = m.vertices[i];
    const Vector3d& n = m.vertex_normals[i];
    out->mVertices[i] = aiVector3D(static_cast<ai_real>(v.x()), static_cast<ai_real>(v.y()),
                                   static_cast<ai_real>(v.z()));
    out->mNormals[i] = aiVector3D(static_cast<ai_real>(n.x()), static_cast<ai_real>(n.y()),
                                  static_cast<ai_real>(n.z()));
  }
  out->mNumFaces = static_cast<unsigned>(m.triangles.size());
  out->mFaces = new aiFace[out->mNumFaces];
  for (unsigned i = 0; i < out->mNumFaces; ++i) {
    aiFace& f = out->mFaces[i];
    f.mNumIndices = 3;
    f.mIndices = new unsigned[3];
    for (int k = 0; k < 3; ++k) f.mIndices[k] = static_cast<unsigned>(m.triangles[i][k]);
  }
  return out;
}

aiMaterial* GlbMaterial(const char* name, float r, float g, float b) {
  auto* m = new aiMaterial;
  const aiString n(name);
  m->AddProperty(&n, AI_MATKEY_NAME);
  const aiColor4D c(r, g, b, 1.0f);
  m->AddProperty(&c, 1, AI_MATKEY_BASE_COLOR);
  m->AddProperty(&c, 1, AI_MATKEY_COLOR_DIFFUSE);
  const float metallic = 0.0f, roughness = 0.8f;
  m->AddProperty(&metallic, 1, AI_MATKEY_METALLIC_FACTOR);
  m->AddProperty(&roughness, 1, AI_MATKEY_ROUGHNESS_FACTOR);
  return m;
}

}  // namespace

ViewerReport WriteGlb(const std::string& run_dir, const std::string& glb_path,
                      const ViewerOptions& options) {
  ViewerReport report;
  const json s = BuildScene(run_dir, options, report);
  enum : unsigned { kObject, kSurface, kHand, kContact, kMaterials };
  aiScene scene;
  scene.mNumMaterials = kMaterials;
  scene.mMaterials = new aiMaterial*[kMaterials];
  scene.mMaterials[kObject] = GlbMaterial("true object", 0.7f, 0.7f, 0.7f);
  scene.mMaterials[kSurface] = GlbMaterial("reconstruction", 0.31f, 0.55f, 0.95f);
  scene.mMaterials[kHand] = GlbMaterial("hand", 0.85f, 0.65f, 0.45f);
  scene.mMaterials[kContact] = GlbMaterial("contact", 1.0f, 0.0f, 0.0f);
  std::vector<aiMesh*> meshes;
  std::vector<aiNode*> children;
  auto node = [&](const std::string& name, aiMesh* m, const Isometry3d& T) {
    auto* n = new aiNode(name);
    if (m != nullptr) {
      n->mNumMeshes = 1;
      n->mMeshes = new unsigned[1]{static_cast<unsigned>(meshes.size())};
      meshes.push_back(m);
    }
    const Eigen::Matrix4d M = T.matrix();
    n->mTransformation = aiMatrix4x4(
        static_cast<ai_real>(M(0, 0)), static_cast<ai_real>(M(0, 1)), static_cast<ai_real>(M(0, 2)),
        static_cast<ai_real>(M(0, 3)), static_cast<ai_real>(M(1, 0)), static_cast<ai_real>(M(1, 1)),
        static_cast<ai_real>(M(1, 2)), static_cast<ai_real>(M(1, 3)), static_cast<ai_real>(M(2, 0)),
        static_cast<ai_real>(M(2, 1)), static_cast<ai_real>(M(2, 2)), static_cast<ai_real>(M(2, 3)),
        0, 0, 0, 1);
    return n;
  };
  const Isometry3d I = Isometry3d::Identity();
  if (s["object"].is_object())
    children.push_back(
        node("object", GlbMesh(s["object"]["positions"], s["object"]["indices"], kObject), I));
  const json& surfaces = s["reconstruction"];
  if (!surfaces.empty()) {
    const json* indices = nullptr;
    for (const auto& sf : surfaces)
      if (sf.contains("indices")) indices = &sf["indices"];
    children.push_back(
        node("reconstruction", GlbMesh(surfaces.back()["positions"], *indices, kSurface), I));
  }
  if (s["hand"].is_object()) {
    const json& h = s["hand"];
    auto* hand = new aiNode("hand");
    std::vector<aiNode*> parts;
    const json& m = h["at_grasp"];
    for (size_t k = 0; k < h["pieces"].size(); ++k) {
      const json& p = h["pieces"][k];
      Isometry3d T = Isometry3d::Identity();
      for (int i = 0; i < 12; ++i)
        T.matrix()(i / 4, i % 4) = m[12 * k + static_cast<size_t>(i)].get<double>();
      parts.push_back(node(p["label"].get<std::string>() + "_" + std::to_string(k),
                           GlbMesh(p["positions"], p["indices"], kHand), T));
    }
    hand->addChildren(static_cast<unsigned>(parts.size()), parts.data());
    children.push_back(hand);
  }
  if (s["grasp"].is_object()) {
    hand::CollisionShape ball;
    ball.kind = hand::CollisionShape::Kind::kSphere;
    ball.size.x() = 0.003;
    const mesh::TriangleMesh b = recon::ConvexHullMesh(hand::ShapeSurfacePoints(ball, 0.0015));
    json bp = json::array(), bi = json::array();
    for (const auto& v : b.vertices) Append(bp, v);
    for (const auto& t : b.triangles)
      for (int k = 0; k < 3; ++k) bi.push_back(t[k]);
    const json& c = s["grasp"]["contacts"];
    for (size_t i = 0; i + 2 < c.size(); i += 3) {
      Isometry3d T = Isometry3d::Identity();
      T.translation() =
          Vector3d(c[i].get<double>(), c[i + 1].get<double>(), c[i + 2].get<double>());
      children.push_back(node("contact_" + std::to_string(i / 3), GlbMesh(bp, bi, kContact), T));
    }
  }
  // glTF is y up: the root turns our z up into y up, (x, y, z) -> (x, z, -y).
  Isometry3d up = Isometry3d::Identity();
  up.linear() = Eigen::AngleAxisd(-M_PI / 2, Vector3d::UnitX()).toRotationMatrix();
  scene.mRootNode = node("visgrasp_run", nullptr, up);
  scene.mRootNode->addChildren(static_cast<unsigned>(children.size()), children.data());
  scene.mNumMeshes = static_cast<unsigned>(meshes.size());
  scene.mMeshes = new aiMesh*[meshes.size()];
  std::copy(meshes.begin(), meshes.end(), scene.mMeshes);
  Assimp::Exporter exporter;
  if (exporter.Export(&scene, "glb2", glb_path) != aiReturn_SUCCESS)
    core::ThrowIo(glb_path,
                  std::string("cannot write the GLB scene: ") + exporter.GetErrorString());
  report.index = glb_path;
  return report;
}

}  // namespace visgrasp::viz
