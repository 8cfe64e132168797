// The visgrasp command-line tool: wires options to library calls. Data goes to files and stdout,
// messages to stderr. Exit codes: 0 success, 1 valid input but no grasp, 2 bad input or usage.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <string>

#include "visgrasp/camera/view_set.hpp"
#include "visgrasp/core/error.hpp"
#include "visgrasp/core/log.hpp"
#include "visgrasp/core/version.hpp"
#include "visgrasp/mesh/mesh.hpp"
#include "visgrasp/scene/cameras.hpp"
#include "visgrasp/scene/objects.hpp"
#include "visgrasp/scene/render.hpp"

namespace fs = std::filesystem;
using namespace visgrasp;

namespace {

constexpr int kExitBadInput = 2;

struct SceneOptions {
  std::string object;
  double size = 0;
  std::string up = "z";
  scene::CameraRigOptions rig;
  std::string background = "plain";
  double noise = 0;
};

void AddSceneOptions(CLI::App* cmd, SceneOptions& s, bool object_required) {
  std::string names;
  for (const auto& n : scene::ProceduralObjectNames()) names += (names.empty() ? "" : ", ") + n;
  auto* opt = cmd->add_option("--object", s.object,
                              "procedural object (" + names + ") or a mesh file (OBJ/PLY/STL/OFF)");
  if (object_required) opt->required();
  cmd->add_option("--size", s.size,
                  "rescale the object so its longest side is METRES (0: natural size; a mesh "
                  "whose longest side is not within 1 cm..1 m is rescaled to 0.2 m)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--up", s.up, "which axis of the mesh file points up: x, y, z, -x, -y, -z")
      ->capture_default_str();
  cmd->add_option("--views", s.rig.views, "number of camera views")->capture_default_str();
  cmd->add_option("--seed", s.rig.seed, "seed of the camera jitter and image noise")
      ->capture_default_str();
  cmd->add_option("--distance", s.rig.distance,
                  "camera distance from the object centre, m (0: fit the object in the frame)")
      ->capture_default_str();
  cmd->add_option("--elevation-min", s.rig.elevation_min_deg, "lowest camera elevation, degrees")
      ->capture_default_str();
  cmd->add_option("--elevation-max", s.rig.elevation_max_deg, "highest camera elevation, degrees")
      ->capture_default_str();
  cmd->add_option("--azimuth-range", s.rig.azimuth_range_deg,
                  "azimuth coverage of the cameras, degrees")
      ->capture_default_str();
  cmd->add_option("--jitter", s.rig.jitter, "relative jitter of camera poses")->capture_default_str();
  cmd->add_option("--width", s.rig.width, "image width, pixels")->capture_default_str();
  cmd->add_option("--height", s.rig.height, "image height, pixels")->capture_default_str();
  cmd->add_option("--hfov", s.rig.hfov_deg, "horizontal field of view, degrees")->capture_default_str();
  cmd->add_option("--background", s.background, "background of the shaded images: plain or table")
      ->check(CLI::IsMember({"plain", "table"}))
      ->capture_default_str();
  cmd->add_option("--noise", s.noise, "Gaussian image noise, grey levels")->check(CLI::NonNegativeNumber);
}

struct RenderedScene {
  scene::Object object;
  camera::ViewSet views;
};

RenderedScene RenderScene(const SceneOptions& s) {
  s.rig.Validate();
  RenderedScene out;
  out.object = scene::LoadObject(s.object, s.size, s.up);
  const auto cameras = scene::MakeEyeInHandCameras(out.object.mesh, s.rig);
  scene::ShadingOptions shading;
  shading.background = s.background == "table" ? scene::Background::kTable : scene::Background::kPlain;
  shading.noise_sigma = s.noise;
  shading.seed = s.rig.seed;
  out.views = scene::RenderViews(out.object.mesh, cameras, shading);
  return out;
}

void WriteScene(const std::string& dir, const RenderedScene& scene) {
  camera::WriteViewSet(dir, scene.views);
  mesh::WritePly((fs::path(dir) / "object.ply").string(), scene.object.mesh);
}

void PrintSceneSummary(const std::string& dir, const RenderedScene& scene) {
  const mesh::Box box = mesh::BoundingBox(scene.object.mesh);
  std::printf("object %s: %zu triangles, %.1f x %.1f x %.1f cm, volume %.1f cm^3\n",
              scene.object.name.c_str(), scene.object.mesh.triangles.size(), 100 * box.Size().x(),
              100 * box.Size().y(), 100 * box.Size().z(), 1e6 * mesh::Volume(scene.object.mesh));
  std::printf("wrote %zu views (images, masks, views.yaml) and object.ply to %s\n",
              scene.views.size(), dir.c_str());
}

void PrintViews(const camera::ViewSet& set) {
  std::printf("%zu views from %s\n", set.size(), set.source.c_str());
  if (set.support_plane) {
    const auto& p = *set.support_plane;
    std::printf("support plane: %.6g x + %.6g y + %.6g z + %.6g >= 0\n", p[0], p[1], p[2], p[3]);
  } else {
    std::printf("support plane: none\n");
  }
  std::printf("%-16s %9s %10s %10s %8s %8s %6s %28s %s\n", "name", "size", "fx", "fy", "cx", "cy",
              "dist", "centre (m)", "data");
  for (const auto& v : set.views) {
    const auto& c = v.camera;
    const Eigen::Vector3d o = c.Centre();
    std::string data;
    if (!v.image.empty()) data += "image";
    if (!v.mask.empty()) data += data.empty() ? "mask" : "+mask";
    std::printf("%-16s %4dx%-4d %10.3f %10.3f %8.2f %8.2f %6s %9.4f %9.4f %9.4f %s\n",
                v.name.c_str(), c.width, c.height, c.K(0, 0), c.K(1, 1), c.K(0, 2), c.K(1, 2),
                c.HasDistortion() ? "yes" : "no", o.x(), o.y(), o.z(), data.c_str());
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "visgrasp: plan a human-like fingertip grasp of an unknown object from calibrated images.\n"
      "Exit codes: 0 success, 1 no grasp found, 2 bad input or usage."};
  app.set_version_flag("--version", std::string("visgrasp ") + kVersion);
  app.require_subcommand(1);
  app.fallthrough();  // global flags (-q, -v) also after the subcommand
  bool quiet = false, verbose = false;
  app.add_flag("-q,--quiet", quiet, "only errors on stderr");
  app.add_flag("-v,--verbose", verbose, "debug messages on stderr");

  SceneOptions render_opts;
  std::string render_out;
  auto* render = app.add_subcommand(
      "render", "render a synthetic view set of an object: images, masks, views.yaml, object.ply");
  AddSceneOptions(render, render_opts, true);
  render->add_option("--out", render_out, "output folder")->required();

  SceneOptions demo_opts;
  demo_opts.object = "teddy";
  std::string demo_out = "out/demo";
  auto* demo = app.add_subcommand(
      "demo", "the default scene (procedural teddy bear, 13 views): renders it into --out");
  demo->add_option("--out", demo_out, "output folder")->capture_default_str();

  std::string views_in;
  auto* views = app.add_subcommand(
      "views", "read a view set (views.yaml folder or Middlebury folder) and print its cameras");
  views->add_option("--views", views_in, "folder with views.yaml, or a Middlebury folder")->required();

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "visgrasp: error: %s (see visgrasp --help)\n", e.what());
    return kExitBadInput;
  }
  core::SetLogLevel(quiet ? core::LogLevel::kError
                          : (verbose ? core::LogLevel::kDebug : core::LogLevel::kWarn));

  try {
    if (*render) {
      RenderedScene scene = RenderScene(render_opts);
      WriteScene(render_out, scene);
      if (!quiet) PrintSceneSummary(render_out, scene);
    } else if (*views) {
      const camera::ViewSet set = camera::ReadViewSet(views_in);
      PrintViews(set);
    } else if (*demo) {
      RenderedScene scene = RenderScene(demo_opts);
      WriteScene(demo_out, scene);
      if (!quiet) {
        PrintSceneSummary(demo_out, scene);
        std::printf("note: the demo renders the default scene; reconstruction and grasp planning "
                    "are not implemented yet\n");
      }
    }
  } catch (const core::Error& e) {
    std::fprintf(stderr, "visgrasp: error: %s\n", e.what());
    return kExitBadInput;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "visgrasp: internal error: %s\n", e.what());
    return 3;
  }
  return 0;
}
