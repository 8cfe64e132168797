#include "visgrasp/pipeline/scene_input.hpp"

#include "visgrasp/core/error.hpp"

namespace visgrasp::pipeline {

void SceneSource::Validate() const {
  core::Validator v("scene");
  v.Require(views_dir.empty() != object.empty(), "source",
            views_dir.empty() ? std::string("none") : std::string("both"),
            "give exactly one of --views DIR and --object NAME|MESH");
  v.Throw();
  if (!object.empty()) rig.Validate();
}

Scene LoadScene(const SceneSource& s) {
  s.Validate();
  Scene in;
  if (!s.views_dir.empty()) {
    in.views = camera::ReadViewSet(s.views_dir);
    return in;
  }
  scene::Object obj = scene::LoadObject(s.object, s.size, s.up);
  const auto cameras = scene::MakeEyeInHandCameras(obj.mesh, s.rig);
  in.views = scene::RenderViews(obj.mesh, cameras, s.shading);
  in.views.source = s.object;
  in.truth = std::move(obj);
  return in;
}

}  // namespace visgrasp::pipeline
