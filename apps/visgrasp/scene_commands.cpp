// visgrasp render (a synthetic view set of an object) and visgrasp views (print a view set, write
// it as a COLMAP text model or ROS camera_info files).
#include <cstdio>
#include <filesystem>
#include <memory>

#include "commands.hpp"
#include "options.hpp"
#include "report.hpp"
#include "visgrasp/camera/view_set.hpp"
#include "visgrasp/core/error.hpp"

namespace visgrasp::cli {

Command AddRenderCommand(CLI::App& app, const Globals& g) {
  struct Flags {
    SceneFlags scene;
    std::string out;
  };
  auto f = std::make_shared<Flags>();
  auto* cmd = app.add_subcommand(
      "render", "render a synthetic view set of an object: images, masks, views.yaml, object.ply");
  AddObjectOptions(cmd, f->scene, true);
  cmd->add_option("--views", f->scene.source.rig.views, "number of camera views (as --num-views)")
      ->capture_default_str();
  cmd->add_option("--out", f->out, "output folder")->required();
  return {cmd, [f, &g] {
            const pipeline::Scene scene = pipeline::LoadScene(f->scene.Source());
            pipeline::WriteScene(f->out, scene);
            if (!g.quiet) PrintSceneSummary(f->out, scene);
            return 0;
          }};
}

Command AddViewsCommand(CLI::App& app, const Globals& g) {
  struct Flags {
    std::string dir, colmap, camera_info;
  };
  auto f = std::make_shared<Flags>();
  auto* cmd = app.add_subcommand(
      "views",
      "read a view set (views.yaml, Middlebury or COLMAP text folder), print its cameras, and "
      "write them as a COLMAP text model or ROS camera_info files");
  cmd->add_option("--views", f->dir,
                  "folder with views.yaml, a Middlebury folder or a COLMAP text model")
      ->required();
  cmd->add_option("--colmap", f->colmap,
                  "write the cameras as a COLMAP text model (cameras.txt, images.txt, "
                  "points3D.txt) into this folder");
  cmd->add_option("--camera-info", f->camera_info,
                  "write each view's intrinsics as a ROS camera_info YAML (VIEW.yaml) into this "
                  "folder");
  return {cmd, [f, &g] {
            camera::ReadViewsOptions o;
            o.load_images = o.load_masks = f->colmap.empty() && f->camera_info.empty();
            const camera::ViewSet views = camera::ReadViewSet(f->dir, o);
            if (!g.quiet) PrintViews(views);
            if (!f->colmap.empty()) {
              camera::WriteColmapText(f->colmap, views);
              if (!g.quiet)
                std::printf("wrote a COLMAP text model of %zu views to %s\n", views.size(),
                            f->colmap.c_str());
            }
            if (!f->camera_info.empty()) {
              std::error_code ec;
              std::filesystem::create_directories(f->camera_info, ec);
              if (ec) core::ThrowIo(f->camera_info, "cannot create folder: " + ec.message());
              for (const auto& v : views.views)
                camera::WriteCameraInfoYaml(
                    (std::filesystem::path(f->camera_info) / (v.name + ".yaml")).string(), v.camera,
                    v.name);
              if (!g.quiet)
                std::printf("wrote %zu camera_info files to %s\n", views.size(),
                            f->camera_info.c_str());
            }
            return 0;
          }};
}

}  // namespace visgrasp::cli
