// What the benchmarks share: the default scene (procedural teddy, 13 views) and the stages'
// inputs computed by pipeline::Run itself, so that a stage's benchmark starts from what the
// pipeline hands it.
#pragma once

#include <map>

#include "visgrasp/hand/hand_model.hpp"
#include "visgrasp/pipeline/run.hpp"

namespace visgrasp::bench {

/// The default scene, or the teddy seen by `views` cameras.
inline const pipeline::Scene& Teddy(int views = 13) {
  static std::map<int, pipeline::Scene> cache;
  auto it = cache.find(views);
  if (it != cache.end()) return it->second;
  pipeline::SceneSource s;
  s.object = "teddy";
  s.rig.views = views;
  return cache.emplace(views, pipeline::LoadScene(s)).first->second;
}

/// The run of `scene` up to `stage` (no drawings, no evaluation), once per process and stage.
inline const pipeline::RunResult& RunUpTo(pipeline::Stage stage, int views = 13) {
  static std::map<std::pair<int, int>, pipeline::RunResult> cache;
  const std::pair<int, int> key{static_cast<int>(stage), views};
  auto it = cache.find(key);
  if (it != cache.end()) return it->second;
  pipeline::RunOptions o;
  o.hand = "radial3";
  o.last_stage = stage;
  o.evaluate = false;
  o.outputs.silhouette_overlays = false;
  o.planning.parallel = false;  // one fixed planner record
  return cache.emplace(key, pipeline::Run(Teddy(views), o)).first->second;
}

inline const hand::HandModel& Radial3() {
  static const hand::HandModel h = hand::LoadHandByName("radial3");
  return h;
}

}  // namespace visgrasp::bench
