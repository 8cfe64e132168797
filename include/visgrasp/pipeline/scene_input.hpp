// Where a run's views come from: a view-set folder (our views.yaml or Middlebury), or a known
// object (procedural or a mesh file) whose views are simulated; then the truth is known too.
#pragma once

#include <optional>
#include <string>

#include "visgrasp/camera/view_set.hpp"
#include "visgrasp/scene/cameras.hpp"
#include "visgrasp/scene/objects.hpp"
#include "visgrasp/scene/render.hpp"

namespace visgrasp::pipeline {

struct SceneSource {
  std::string views_dir;  ///< --views DIR (exclusive with object)
  std::string object;     ///< --object NAME|MESH
  double size = 0;        ///< --size, m
  std::string up = "z";   ///< --up, for mesh files
  scene::CameraRigOptions rig;
  scene::ShadingOptions shading;

  void Validate() const;
};

/// What a run sees: the views, and the true object when it is known (a procedural object or a
/// mesh whose views were simulated).
struct Scene {
  camera::ViewSet views;
  std::optional<scene::Object> truth;  ///< when the object is known
};

/// Reads or renders the views. Throws core::Error on bad input.
Scene LoadScene(const SceneSource& source);

}  // namespace visgrasp::pipeline
