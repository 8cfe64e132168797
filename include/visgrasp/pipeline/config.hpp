// Options from a YAML config file (`--config FILE`): a map of option names (without the leading
// dashes) to values, turned into command-line arguments that the flags given on the command
// line then override. `serial: true` is the flag --serial; `fingers: 4` is --fingers 4; a list
// gives every item (for options that take several values).
#pragma once

#include <string>
#include <vector>

namespace visgrasp::pipeline {

/// The arguments of a config file, in file order. Throws core::Error (kIo for a missing file,
/// kParse for malformed YAML or a value that is not a scalar, a list of scalars or a boolean).
std::vector<std::string> ConfigArguments(const std::string& path);

}  // namespace visgrasp::pipeline
