// result.json, the contract other tools read (format "visgrasp.result/1", see DESIGN and
// docs/results.md): written by every stage command, filled up to its stage.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "visgrasp/eval/grasp_quality.hpp"
#include "visgrasp/eval/reconstruction.hpp"
#include "visgrasp/pipeline/plan.hpp"
#include "visgrasp/recon/preshape.hpp"
#include "visgrasp/recon/surface.hpp"
#include "visgrasp/traj/trajectory.hpp"
#include "visgrasp/vision/silhouette.hpp"

namespace visgrasp::pipeline {

inline constexpr const char* kResultFormat = "visgrasp.result/1";

/// What a run has produced so far.
struct RunRecord {
  std::string status = "ok";  ///< "ok", or why not
  std::string stage;          ///< the last stage run: "preshape", "reconstruct", "plan", "run"
  std::string source;         ///< views folder or object
  std::map<std::string, double> timing_ms;
  std::vector<std::string> view_names;
  std::vector<vision::Silhouette> silhouettes;  ///< masks are not written, only statistics
  std::optional<recon::PreshapeResult> preshape;
  std::optional<recon::ReconstructionResult> reconstruction;
  std::optional<eval::ReconstructionAccuracy> reconstruction_accuracy;
  std::optional<PlanningResult>
      planning;  ///< when planning ran (its reconstruction is `reconstruction`)
  std::string planner_mode = "continuous";
  std::optional<traj::Trajectory> trajectory;  ///< when `run` made one
  std::optional<eval::TrueGrasp> true_grasp;   ///< the grasp closed onto the true object
  std::map<std::string, std::string> files;    ///< role -> file name relative to the run folder
  bool truth_known = false;
};

/// Writes `record` as JSON to `path`. Throws core::Error on I/O failure.
void WriteResultJson(const std::string& path, const RunRecord& record);

}  // namespace visgrasp::pipeline
