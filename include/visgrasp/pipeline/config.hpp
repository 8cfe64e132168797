// Options from a YAML config file (`--config FILE`): a map of option names (without the leading
// dashes) to values. `serial: true` is the flag --serial (false leaves it out); `fingers: 4` is
// --fingers 4; a list gives every item (for options that take several values). The command-line
// tool hands the entries to CLI11's config mechanism, so flags on the command line win.
#pragma once

#include <string>
#include <vector>

namespace visgrasp::pipeline {

struct ConfigEntry {
  std::string key;                  ///< the option's name without dashes
  std::vector<std::string> values;  ///< empty for a flag
  bool flag = false;                ///< a true/false value: the flag is given when true
};

/// The entries of a config file's text, in file order; `path` names the file in messages.
/// Throws core::Error (kParse) for malformed YAML, a top level that is not a map, a key with
/// dashes or naming another config, or a value that is not a scalar, a list of scalars or a
/// boolean.
std::vector<ConfigEntry> ParseConfig(const std::string& text, const std::string& path);

/// As ParseConfig on the file's content; kIo when the file is missing or not a regular file.
std::vector<ConfigEntry> ReadConfig(const std::string& path);

}  // namespace visgrasp::pipeline
