// Progress reporting and cancellation for long operations: the library never prints progress,
// it calls back; the command-line tool turns the calls into a line on stderr.
#pragma once

#include <functional>
#include <string_view>

namespace visgrasp::core {

/// \brief Called with a stage name and a fraction in [0, 1]; returns false to cancel.
using ProgressCallback = std::function<bool(std::string_view stage, double fraction)>;

/// Calls `callback` when set; returns true to go on (also when no callback is set).
inline bool ReportProgress(const ProgressCallback& callback, std::string_view stage,
                           double fraction) {
  return !callback || callback(stage, fraction);
}

}  // namespace visgrasp::core
