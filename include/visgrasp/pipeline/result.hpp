// result.json, the contract other tools read (format "visgrasp.result/1", see DESIGN and
// docs/results.md): written by pipeline::WriteRunDirectory from a RunResult (run.hpp), filled
// up to the last stage that ran.
#pragma once

namespace visgrasp::pipeline {

inline constexpr const char* kResultFormat = "visgrasp.result/1";

}  // namespace visgrasp::pipeline
