// The library's version.
#pragma once

namespace visgrasp {
inline constexpr const char* kVersion = "0.1.0";
}  // namespace visgrasp
