// What the command-line tool prints on stdout about a run: one short block per stage, from the
// run's result (the options it was computed with, never the defaults).
#pragma once

#include <string>

#include "visgrasp/camera/view_set.hpp"
#include "visgrasp/pipeline/run.hpp"

namespace visgrasp::cli {

void PrintViews(const camera::ViewSet& set);
void PrintSceneSummary(const std::string& dir, const pipeline::Scene& scene);
/// The blocks of every stage that ran, then the status when it is not ok.
void PrintRun(const std::string& dir, const pipeline::RunResult& r);

}  // namespace visgrasp::cli
