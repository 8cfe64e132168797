// visgrasp render (a synthetic view set of an object) and visgrasp views (print a view set).
#include <memory>

#include "commands.hpp"
#include "options.hpp"
#include "report.hpp"
#include "visgrasp/camera/view_set.hpp"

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

Command AddViewsCommand(CLI::App& app, const Globals&) {
  auto dir = std::make_shared<std::string>();
  auto* cmd = app.add_subcommand(
      "views", "read a view set (views.yaml folder or Middlebury folder) and print its cameras");
  cmd->add_option("--views", *dir, "folder with views.yaml, or a Middlebury folder")->required();
  return {cmd, [dir] {
            PrintViews(camera::ReadViewSet(*dir));
            return 0;
          }};
}

}  // namespace visgrasp::cli
