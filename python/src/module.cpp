// visgrasp's Python module (_visgrasp): the pipeline (pipeline::Run), scenes from disk, from a
// procedural object or from numpy arrays, and hands. The options are the command line's own
// (apps/visgrasp/options.cpp), given as a list of arguments by the pure-Python layer
// (python/visgrasp/__init__.py), so that a keyword has the CLI's name and a bad value the CLI's
// message. docs/python.md.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <cmath>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "options.hpp"
#include "visgrasp/camera/view_set.hpp"
#include "visgrasp/core/error.hpp"
#include "visgrasp/hand/hand_model.hpp"
#include "visgrasp/hand/kinematics.hpp"
#include "visgrasp/pipeline/run.hpp"
#include "visgrasp/pipeline/scene_input.hpp"

namespace py = pybind11;
using namespace visgrasp;  // NOLINT: the module binds the library

namespace {

using pipeline::Stage;

// A core::Error as Python sees it: bad input is a ValueError, a file that cannot be read an
// OSError; the message is the library's one line.
// OSError (translated where the GIL is held again: Raise may run without it).
struct OsError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

[[noreturn]] void Raise(const core::Error& e) {
  if (e.kind() == core::ErrorKind::kIo) throw OsError(e.what());
  throw py::value_error(e.what());
}

template <typename F>
auto Guarded(F&& f) -> decltype(f()) {
  try {
    return f();
  } catch (const core::Error& e) {
    Raise(e);
  }
}

// Parses the CLI's arguments of `run` (without --out) into `flags`; a parse error raises
// ValueError with CLI11's message.
void Parse(CLI::App& app, std::vector<std::string> args) {
  std::reverse(args.begin(), args.end());  // CLI11 takes them last first
  try {
    app.parse(args);
  } catch (const CLI::ParseError& e) {
    throw py::value_error(std::string(e.what()));
  }
}

struct PyScene {
  pipeline::Scene scene;
};

// The scene of `args` (--views DIR or --object NAME and the rig's options).
PyScene LoadScene(const std::vector<std::string>& args) {
  CLI::App app("scene");
  cli::SceneFlags flags;
  app.add_option("--views", flags.source.views_dir,
                 "folder with views.yaml, or a Middlebury folder");
  cli::AddObjectOptions(&app, flags, false);
  Parse(app, args);
  return Guarded([&] { return PyScene{pipeline::LoadScene(flags.Source())}; });
}

// An HxW or HxWx3 uint8 array as an image (the array's bytes, row-major).
core::Image ToImage(const py::array& a, const std::string& field, int index) {
  const std::string where = "views[" + std::to_string(index) + "]." + field;
  if (a.dtype().kind() != 'u' || a.itemsize() != 1)
    throw py::value_error(where + ": expected dtype uint8, got " + std::string(py::str(a.dtype())));
  if (!(a.ndim() == 2 || (a.ndim() == 3 && (a.shape(2) == 3 || a.shape(2) == 1))))
    throw py::value_error(where + ": expected shape (H, W) or (H, W, 3), got ndim " +
                          std::to_string(a.ndim()));
  const auto c = py::array_t<std::uint8_t, py::array::c_style | py::array::forcecast>::ensure(a);
  core::Image img(static_cast<int>(a.shape(1)), static_cast<int>(a.shape(0)),
                  a.ndim() == 3 ? static_cast<int>(a.shape(2)) : 1);
  std::copy(c.data(), c.data() + img.pixels.size(), img.pixels.begin());
  return img;
}

template <int R, int C>
Eigen::Matrix<double, R, C> ToMatrix(const py::handle& h, const std::string& where) {
  py::array_t<double, py::array::c_style | py::array::forcecast> a;
  try {
    a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(h);
  } catch (const py::error_already_set&) {
  }
  const bool vector = C == 1 && a && a.ndim() == 1 && a.shape(0) == R;
  if (!a || !(vector || (a.ndim() == 2 && a.shape(0) == R && a.shape(1) == C))) {
    if (R == 4 && C == 4)
      throw py::value_error(
          where + ": expected a 4x4 array of numbers or a pose [x, y, z, qx, qy, qz, qw]");
    throw py::value_error(where + ": expected a " + std::to_string(R) +
                          (C == 1 ? "-vector" : "x" + std::to_string(C) + " array of numbers"));
  }
  Eigen::Matrix<double, R, C> m;
  for (int r = 0; r < R; ++r)
    for (int c = 0; c < C; ++c) m(r, c) = a.data()[r * C + c];
  if (!m.allFinite()) throw py::value_error(where + ": not finite");
  return m;
}

// Views from numpy: each a dict {image or mask, K, T_world_cam, dist (optional), name}.
PyScene MakeScene(const py::list& views, const py::object& support_plane) {
  PyScene s;
  s.scene.views.source = "numpy";
  int index = 0;
  for (const py::handle& item : views) {
    const py::dict v = py::reinterpret_borrow<py::dict>(item);
    const std::string where = "views[" + std::to_string(index) + "]";
    camera::View view;
    view.name = v.contains("name") && !v["name"].is_none() ? py::str(v["name"]).cast<std::string>()
                                                           : "view" + std::to_string(index);
    if (v.contains("image") && !v["image"].is_none())
      view.image = ToImage(py::array::ensure(v["image"]), "image", index);
    if (v.contains("mask") && !v["mask"].is_none())
      view.mask = ToImage(py::array::ensure(v["mask"]), "mask", index);
    if (view.image.empty() && view.mask.empty())
      throw py::value_error(where + ": give an image or a mask");
    if (!view.image.empty() && !view.mask.empty() &&
        (view.image.width != view.mask.width || view.image.height != view.mask.height))
      throw py::value_error(where + ": the image and the mask differ in size");
    const core::Image& any = view.image.empty() ? view.mask : view.image;
    view.camera.width = any.width;
    view.camera.height = any.height;
    view.camera.K = ToMatrix<3, 3>(v["K"], where + ".K");
    // A 4x4 matrix, or the pose as [x, y, z, qx, qy, qz, qw] (ROS's order): the quaternion is
    // kept as given when unit to 1e-12, as views.yaml's reader does (bit-exact round trips).
    py::array pose = py::array::ensure(v["T_world_cam"]);
    if (pose && pose.size() == 7) {
      const Eigen::Matrix<double, 7, 1> x =
          ToMatrix<7, 1>(pose.reshape({7}), where + ".T_world_cam");
      view.camera.T_world_cam.translation = x.head<3>();
      view.camera.T_world_cam.rotation = Eigen::Quaterniond(x[6], x[3], x[4], x[5]);
      const double norm = view.camera.T_world_cam.rotation.norm();
      if (!(std::abs(norm - 1.0) <= 1e-6))
        throw py::value_error(where + ".T_world_cam: the quaternion's norm is " +
                              std::to_string(norm) + ", not 1");
      if (std::abs(norm - 1.0) > 1e-12) view.camera.T_world_cam.rotation.normalize();
    } else {
      const Eigen::Matrix4d T = ToMatrix<4, 4>(v["T_world_cam"], where + ".T_world_cam");
      view.camera.T_world_cam =
          camera::Pose::FromRt(T.topLeftCorner<3, 3>(), T.topRightCorner<3, 1>());
    }
    if (v.contains("dist") && !v["dist"].is_none())
      view.camera.distortion = ToMatrix<5, 1>(v["dist"], where + ".dist");
    Guarded([&] {
      camera::ValidateCamera(view.camera, "numpy", where);
      return 0;
    });
    s.scene.views.views.push_back(std::move(view));
    ++index;
  }
  if (s.scene.views.views.empty()) throw py::value_error("views: empty (give at least one view)");
  if (!support_plane.is_none())
    s.scene.views.support_plane = ToMatrix<4, 1>(support_plane, "support_plane");
  return s;
}

py::object ImageArray(const core::Image& img) {
  if (img.empty()) return py::none();
  std::vector<py::ssize_t> shape = {img.height, img.width};
  if (img.channels > 1) shape.push_back(img.channels);
  py::array_t<std::uint8_t> a(shape);
  std::copy(img.pixels.begin(), img.pixels.end(), a.mutable_data());
  return a;
}

py::dict ViewDict(const camera::View& v) {
  py::dict d;
  d["name"] = v.name;
  d["image"] = ImageArray(v.image);
  d["mask"] = ImageArray(v.mask);
  d["K"] = v.camera.K;
  d["T_world_cam"] = Eigen::Matrix4d(v.camera.T_world_cam.Isometry().matrix());
  const Eigen::Quaterniond& q = v.camera.T_world_cam.rotation;
  const Eigen::Vector3d& t = v.camera.T_world_cam.translation;
  Eigen::Matrix<double, 7, 1> pose;
  pose << t.x(), t.y(), t.z(), q.x(), q.y(), q.z(), q.w();
  d["pose"] = Eigen::VectorXd(pose);
  d["dist"] = Eigen::VectorXd(v.camera.distortion);
  return d;
}

// The run's options from the CLI's arguments of `run` (no --views, --object or --out).
pipeline::RunOptions RunOptionsFrom(const std::vector<std::string>& args) {
  CLI::App app("run");
  cli::StageFlags flags;
  cli::AddStageOptions(&app, flags, Stage::kTrajectory);
  cli::AddRunOnlyOptions(&app, flags);
  Parse(app, args);
  if (!flags.scene.source.views_dir.empty() || !flags.scene.source.object.empty())
    throw py::value_error(
        "views/object: give the scene as run's first argument (load_views, render_object)");
  return Guarded([&] {
    pipeline::RunOptions o = flags.Finish(Stage::kTrajectory);
    o.Validate();
    return o;
  });
}

struct PyHand {
  hand::HandModel model;
};

// The given hand, else the options' hand loaded into `loaded`.
const hand::HandModel& HandOrLoad(const PyHand* hand, const pipeline::RunOptions& o,
                                  std::optional<hand::HandModel>* loaded) {
  if (hand != nullptr) return hand->model;
  *loaded = Guarded([&] { return hand::LoadHandByName(o.hand, o.hand_options); });
  return **loaded;
}

py::dict ResultArrays(const pipeline::RunResult& r) {
  py::dict d;
  if (r.planning && !r.planning->final_plan.positions.empty()) {
    const auto& p = r.planning->final_plan;
    Eigen::MatrixXd c(static_cast<Eigen::Index>(p.positions.size()), 3),
        n(static_cast<Eigen::Index>(p.normals.size()), 3);
    for (size_t i = 0; i < p.positions.size(); ++i)
      c.row(static_cast<Eigen::Index>(i)) = p.positions[i];
    for (size_t i = 0; i < p.normals.size(); ++i)
      n.row(static_cast<Eigen::Index>(i)) = p.normals[i];
    d["contacts"] = c;
    d["normals"] = n;
  }
  if (r.planning && r.planning->hand) {
    d["wrist"] = Eigen::Matrix4d(r.planning->hand->T_world_palm.matrix());
    d["fingers"] = r.planning->hand->fingers;
  }
  if (r.trajectory && !r.trajectory->points.empty()) {
    const auto& pts = r.trajectory->points;
    const Eigen::Index dof = static_cast<Eigen::Index>(pts.front().positions.size());
    Eigen::VectorXd t(static_cast<Eigen::Index>(pts.size()));
    Eigen::MatrixXd q(static_cast<Eigen::Index>(pts.size()), dof);
    for (size_t k = 0; k < pts.size(); ++k) {
      t[static_cast<Eigen::Index>(k)] = pts[k].time_from_start;
      for (Eigen::Index j = 0; j < dof; ++j)
        q(static_cast<Eigen::Index>(k), j) = pts[k].positions[static_cast<size_t>(j)];
    }
    d["t"] = t;
    d["q"] = q;
    d["joint_names"] = r.trajectory->joint_names;
  }
  return d;
}

// eval's options from its CLI arguments (without --out).
cli::EvalFlags EvalFlagsFrom(const std::vector<std::string>& args) {
  CLI::App app("eval");
  cli::EvalFlags flags;
  cli::AddEvalOptions(&app, flags);
  Parse(app, args);
  return flags;
}

// A BatchRow as a tuple (pickling: rows travel from the batch's workers to its driver).
py::tuple RowState(const pipeline::BatchRow& r) {
  const pipeline::RunTimings& t = r.timing;
  return py::make_tuple(
      py::make_tuple(r.c.object, r.c.hand, r.c.fingers), r.error, r.status, r.reconstruction_steps,
      py::make_tuple(t.silhouettes_ms, t.preshape_ms, t.reconstruction_ms, t.planning_ms,
                     t.reconstruction_and_planning_wall_ms, t.trajectory_ms, t.evaluation_ms,
                     t.figures_ms, t.physics_ms, t.total_ms),
      py::make_tuple(r.equilateral_error_deg, r.com_plane_distance_m, r.polygon_area_m2,
                     r.force_closure, r.closes_on_nothing, r.epsilon, r.oracle, r.epsilon_star,
                     r.epsilon_ratio, r.hull_mean_px, r.true_surface_mean_mm, r.mu, r.cone_edges,
                     r.hull),
      py::make_tuple(r.physics, r.physics_held, r.physics_verdict, r.physics_model),
      r.fingers_used);
}

pipeline::BatchRow RowFromState(const py::tuple& s) {
  if (s.size() != 8) throw py::value_error("not a visgrasp batch row");
  pipeline::BatchRow r;
  const py::tuple c = s[0], t = s[4], q = s[5], ph = s[6];
  r.c = {c[0].cast<std::string>(), c[1].cast<std::string>(), c[2].cast<int>()};
  r.error = s[1].cast<bool>();
  r.status = s[2].cast<std::string>();
  r.reconstruction_steps = s[3].cast<int>();
  r.fingers_used = s[7].cast<int>();
  double* times[] = {&r.timing.silhouettes_ms,
                     &r.timing.preshape_ms,
                     &r.timing.reconstruction_ms,
                     &r.timing.planning_ms,
                     &r.timing.reconstruction_and_planning_wall_ms,
                     &r.timing.trajectory_ms,
                     &r.timing.evaluation_ms,
                     &r.timing.figures_ms,
                     &r.timing.physics_ms,
                     &r.timing.total_ms};
  for (size_t k = 0; k < 10; ++k) *times[k] = t[k].cast<double>();
  r.equilateral_error_deg = q[0].cast<double>();
  r.com_plane_distance_m = q[1].cast<double>();
  r.polygon_area_m2 = q[2].cast<double>();
  r.force_closure = q[3].cast<bool>();
  r.closes_on_nothing = q[4].cast<int>();
  r.epsilon = q[5].cast<double>();
  r.oracle = q[6].cast<bool>();
  r.epsilon_star = q[7].cast<double>();
  r.epsilon_ratio = q[8].cast<double>();
  r.hull_mean_px = q[9].cast<double>();
  r.true_surface_mean_mm = q[10].cast<double>();
  r.mu = q[11].cast<double>();
  r.cone_edges = q[12].cast<int>();
  r.hull = q[13].cast<bool>();
  r.physics = ph[0].cast<bool>();
  r.physics_held = ph[1].cast<bool>();
  r.physics_verdict = ph[2].cast<std::string>();
  r.physics_model = ph[3].cast<std::string>();
  return r;
}

}  // namespace

PYBIND11_MODULE(_visgrasp, m) {
  m.doc() = "visgrasp: grasp an unseen object from calibrated views (docs/python.md)";
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const OsError& e) {
      PyErr_SetString(PyExc_OSError, e.what());
    }
  });

  py::class_<PyScene>(m, "Scene")
      .def("__len__", [](const PyScene& s) { return s.scene.views.size(); })
      .def_property_readonly("truth_known",
                             [](const PyScene& s) { return s.scene.truth.has_value(); })
      .def_property_readonly("source", [](const PyScene& s) { return s.scene.views.source; })
      .def_property_readonly("support_plane",
                             [](const PyScene& s) -> py::object {
                               if (!s.scene.views.support_plane) return py::none();
                               return py::cast(Eigen::Vector4d(*s.scene.views.support_plane));
                             })
      .def(
          "view",
          [](const PyScene& s, int i) {
            if (i < 0 || static_cast<size_t>(i) >= s.scene.views.size())
              throw py::index_error("view " + std::to_string(i) + " of " +
                                    std::to_string(s.scene.views.size()));
            return ViewDict(s.scene.views.views[static_cast<size_t>(i)]);
          },
          py::arg("i"));
  m.def("load_scene", &LoadScene, py::arg("args"),
        "the scene of the CLI's scene arguments (--views DIR or --object NAME ...)");
  m.def("make_scene", &MakeScene, py::arg("views"), py::arg("support_plane") = py::none(),
        "a scene from numpy views: dicts {image or mask, K, T_world_cam, dist, name}");
  m.def(
      "check_run_options", [](const std::vector<std::string>& args) { RunOptionsFrom(args); },
      py::arg("args"), "raises ValueError, with the CLI's message, for bad run options");

  py::class_<PyHand>(m, "Hand")
      .def(py::init([](const std::string& name) {
             return Guarded([&] { return PyHand{hand::LoadHandByName(name)}; });
           }),
           py::arg("name_or_urdf"))
      .def_property_readonly("name", [](const PyHand& h) { return h.model.name; })
      .def_property_readonly("source", [](const PyHand& h) { return h.model.source; })
      .def_property_readonly("fingers",
                             [](const PyHand& h) {
                               std::vector<std::string> names;
                               for (const auto& f : h.model.fingers) names.push_back(f.name);
                               return names;
                             })
      .def_property_readonly("joint_names",
                             [](const PyHand& h) {
                               std::vector<std::vector<std::string>> names;
                               for (const auto& f : h.model.fingers) {
                                 names.emplace_back();
                                 for (int j : f.independent)
                                   names.back().push_back(f.joints[static_cast<size_t>(j)].name);
                               }
                               return names;
                             })
      .def_property_readonly("mid_range",
                             [](const PyHand& h) {
                               std::vector<Eigen::VectorXd> q;
                               for (const auto& f : h.model.fingers) q.push_back(f.MidRange());
                               return q;
                             })
      .def_property_readonly("tip_radii",
                             [](const PyHand& h) {
                               std::vector<double> r;
                               for (const auto& f : h.model.fingers) r.push_back(f.tip_radius);
                               return r;
                             })
      .def(
          "fk",
          [](const PyHand& h, int f, const Eigen::VectorXd& q) {
            if (f < 0 || static_cast<size_t>(f) >= h.model.size())
              throw py::index_error("finger " + std::to_string(f) + " of " +
                                    std::to_string(h.model.size()));
            const auto& fi = h.model.fingers[static_cast<size_t>(f)];
            if (q.size() != fi.dofs() || !q.allFinite())
              throw py::value_error("q: expected " + std::to_string(fi.dofs()) +
                                    " finite joint values for finger " + fi.name);
            hand::HandData data(h.model);
            return Eigen::Vector3d(hand::FingertipPosition(h.model, data, f, q));
          },
          py::arg("finger"), py::arg("q"), "the fingertip (palm frame, m) at joints q")
      .def(
          "ik",
          [](const PyHand& h, int f, const Eigen::Vector3d& target,
             std::optional<Eigen::VectorXd> q0) {
            if (f < 0 || static_cast<size_t>(f) >= h.model.size())
              throw py::index_error("finger " + std::to_string(f) + " of " +
                                    std::to_string(h.model.size()));
            const auto& fi = h.model.fingers[static_cast<size_t>(f)];
            if (!target.allFinite()) throw py::value_error("target: not finite");
            const Eigen::VectorXd start = q0 ? *q0 : fi.MidRange();
            if (start.size() != fi.dofs())
              throw py::value_error("q0: expected " + std::to_string(fi.dofs()) + " joint values");
            hand::HandData data(h.model);
            const hand::IkResult r = hand::SolveIk(h.model, data, f, target, start);
            py::dict d;
            d["q"] = r.q;
            d["residual_m"] = r.residual_m;
            d["status"] = std::string(hand::ToString(r.status));
            d["iterations"] = r.iterations;
            return d;
          },
          py::arg("finger"), py::arg("target"), py::arg("q0") = py::none(),
          "position IK to a palm-frame target: {q, residual_m, status, iterations}");

  py::class_<pipeline::RunResult>(m, "RunResult")
      .def_property_readonly(
          "status", [](const pipeline::RunResult& r) { return std::string(ToString(r.status)); })
      .def_property_readonly("message", [](const pipeline::RunResult& r) { return r.message; })
      .def_property_readonly("exit_code", &pipeline::RunResult::ExitCode)
      .def("arrays", &ResultArrays)
      .def("to_json", [](const pipeline::RunResult& r) { return pipeline::ResultJson(r); })
      .def(
          "write",
          [](const pipeline::RunResult& r, const std::string& dir) {
            py::gil_scoped_release release;
            Guarded([&] {
              pipeline::WriteRunDirectory(dir, r);
              return 0;
            });
          },
          py::arg("dir"));

  py::class_<pipeline::BatchRow>(m, "BatchRow")
      .def_property_readonly("object", [](const pipeline::BatchRow& r) { return r.c.object; })
      .def_property_readonly("hand", [](const pipeline::BatchRow& r) { return r.c.hand; })
      .def_property_readonly("fingers", [](const pipeline::BatchRow& r) { return r.c.fingers; })
      .def_readonly("fingers_used", &pipeline::BatchRow::fingers_used)
      .def_property_readonly("name", [](const pipeline::BatchRow& r) { return r.c.Name(); })
      .def_readonly("status", &pipeline::BatchRow::status)
      .def_readonly("error", &pipeline::BatchRow::error)
      .def_readonly("force_closure", &pipeline::BatchRow::force_closure)
      .def_readonly("epsilon", &pipeline::BatchRow::epsilon)
      .def(py::pickle(&RowState, &RowFromState));
  m.def(
      "eval_cases",
      [](const std::vector<std::string>& args) {
        const cli::EvalFlags f = EvalFlagsFrom(args);
        std::vector<py::tuple> out;
        for (const auto& c : Guarded([&] { return cli::EvalCases(f); }))
          out.push_back(py::make_tuple(c.object, c.hand, c.fingers));
        return out;
      },
      py::arg("args"),
      "visgrasp eval's cases (object, hand, fingers) for its arguments (without --out)");
  m.def(
      "eval_case",
      [](const std::vector<std::string>& args, const std::string& object, const std::string& hand,
         int fingers, const std::string& out_dir) {
        const cli::EvalFlags f = EvalFlagsFrom(args);
        const pipeline::RunOptions options = Guarded([&] { return cli::EvalRunOptions(f); });
        pipeline::BatchOptions batch;
        batch.threads = 1;
        batch.scene = cli::EvalScene();
        if (!out_dir.empty())
          batch.on_result = [&](size_t, const pipeline::BatchCase& c, pipeline::RunResult& r) {
            pipeline::WriteRunDirectory(out_dir + "/" + c.Name(), r);
          };
        py::gil_scoped_release release;
        return Guarded([&] {
          return pipeline::RunBatch({{object, hand, fingers}}, options, batch).front();
        });
      },
      py::arg("args"), py::arg("object"), py::arg("hand"), py::arg("fingers"),
      py::arg("out_dir") = "",
      "one case as visgrasp eval runs it (its folder written under out_dir): its row");
  m.def(
      "batch_tables",
      [](const std::vector<pipeline::BatchRow>& rows) {
        return py::make_tuple(pipeline::BatchCsv(rows), pipeline::BatchMarkdown(rows));
      },
      py::arg("rows"), "eval.csv's and eval.md's text for the rows, in their order");
  m.def(
      "simulate",
      [](const pipeline::RunResult& r, const PyHand* hand, const std::vector<std::string>& args) {
        CLI::App app("simulate");
        physics::PhysicsOptions o;
        cli::AddPhysicsOptions(&app, o);
        Parse(app, args);
        Guarded([&] {
          o.Validate();
          return 0;
        });
        std::optional<hand::HandModel> loaded;
        const hand::HandModel& h = HandOrLoad(hand, r.options, &loaded);
        py::gil_scoped_release release;
        return Guarded([&] {
          std::string object;
          const physics::PhysicsResult p = pipeline::SimulateRun(r, h, o, &object);
          return pipeline::PhysicsJson(p, object);
        });
      },
      py::arg("result"), py::arg("hand"), py::arg("args"),
      "a run's grasp in MuJoCo (physics.json's content as JSON text); the GIL is released");
  m.def(
      "run",
      [](const PyScene& scene, const PyHand* hand, const std::vector<std::string>& args) {
        const pipeline::RunOptions o = RunOptionsFrom(args);
        std::optional<hand::HandModel> loaded;
        const hand::HandModel& h = HandOrLoad(hand, o, &loaded);
        py::gil_scoped_release release;
        return Guarded([&] { return pipeline::Run(scene.scene, &h, o); });
      },
      py::arg("scene"), py::arg("hand"), py::arg("args"),
      "pipeline::Run with the CLI's run arguments; the GIL is released while it runs");
}
