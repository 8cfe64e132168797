// Reading a YAML file with our one-line errors (internal to the library): the camera files
// (views.yaml, OpenCV and ROS calibration) and the ROS message files.
#pragma once

#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "visgrasp/core/error.hpp"

namespace visgrasp::internal {

/// The file's first YAML document. Throws core::Error naming the file for a missing or unreadable
/// file and for malformed YAML (with its line). OpenCV's "%YAML:1.0" directive, which YAML 1.2
/// parsers reject, is skipped.
inline YAML::Node LoadYamlFile(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) core::ThrowIo(path, "no such file");
  std::ifstream in(path);
  if (!in) core::ThrowIo(path, "cannot open for reading");
  std::stringstream buffer;
  buffer << in.rdbuf();
  std::string text = buffer.str();
  if (text.rfind("%YAML:1.0", 0) == 0 || text.rfind("%YAML 1.0", 0) == 0) {
    text.erase(0, text.find('\n') == std::string::npos ? text.size() : text.find('\n') + 1);
  }
  try {
    return YAML::Load(text);
  } catch (const YAML::Exception& e) {
    core::ThrowParse(path, "",
                     "malformed YAML at line " + core::ToText(e.mark.line + 1) + ": " + e.msg);
  }
}

/// A scalar read as a number: core::Error naming the file and field when it is missing, not a
/// scalar, or not a number (with its text).
inline double YamlDouble(const YAML::Node& node, const std::string& file,
                         const std::string& field) {
  if (!node || !node.IsScalar()) core::ThrowParse(file, field, "missing or not a number");
  try {
    return node.as<double>();
  } catch (const YAML::Exception&) {
    core::ThrowInvalid(file, field, node.Scalar(), "not a number");
  }
}

/// Runs a reader of `path`, turning a yaml-cpp exception that escapes it (operator[] on a
/// scalar, a conversion of a map) into the one-line core::Error naming the file and the line:
/// every YAML reader's outermost call goes through it.
template <typename Read>
auto WithYamlErrors(const std::string& path, Read&& read) -> decltype(read()) {
  try {
    return read();
  } catch (const YAML::Exception& e) {
    core::ThrowParse(path, e.mark.is_null() ? "" : "line " + core::ToText(e.mark.line + 1),
                     "unexpected YAML structure: " + e.msg);
  }
}

}  // namespace visgrasp::internal
