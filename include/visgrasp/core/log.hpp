// Logging to stderr (spdlog behind our own three calls): data goes to files or stdout, logs to
// stderr, so piping the tool's output stays clean.
#pragma once

#include <string_view>

namespace visgrasp::core {

enum class LogLevel { kDebug, kInfo, kWarn, kError, kOff };

void SetLogLevel(LogLevel level);
void LogDebug(std::string_view message);
void LogInfo(std::string_view message);
void LogWarn(std::string_view message);
void LogError(std::string_view message);

}  // namespace visgrasp::core
