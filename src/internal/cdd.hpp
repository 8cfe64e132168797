// cddlib for the library's modules (internal): its headers in the order they need, and the one
// lock every user takes (cddlib keeps global state), its constants set once.
#pragma once

#include <mutex>

extern "C" {
// setoper.h must come before cdd.h (kept apart so include sorting leaves the order alone).
#include <cdd/setoper.h>

#include <cdd/cdd.h>
}

namespace visgrasp::internal {

inline std::mutex& CddMutex() {
  static std::mutex m;
  static std::once_flag once;
  std::call_once(once, [] { dd_set_global_constants(); });
  return m;
}

}  // namespace visgrasp::internal
