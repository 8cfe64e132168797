#include "visgrasp/pipeline/config.hpp"

#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "internal/yaml.hpp"
#include "visgrasp/core/error.hpp"

namespace visgrasp::pipeline {

namespace {
std::vector<ConfigEntry> ParseConfigUnchecked(const std::string& text, const std::string& path) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw core::Error(core::ErrorKind::kParse, path, "yaml",
                      "line " + std::to_string(e.mark.line + 1), e.msg);
  }
  std::vector<ConfigEntry> entries;
  if (root.IsNull()) return entries;  // an empty file
  if (!root.IsMap()) {
    throw core::Error(core::ErrorKind::kParse, path, "top level", "not a map",
                      "a config file maps option names to values");
  }
  for (const auto& kv : root) {
    if (!kv.first.IsScalar()) {
      throw core::Error(core::ErrorKind::kParse, path, "option", "a complex key",
                        "option names are plain words");
    }
    ConfigEntry e;
    e.key = kv.first.as<std::string>();
    const YAML::Node& v = kv.second;
    if (e.key.empty() || e.key[0] == '-' || e.key == "config") {
      throw core::Error(core::ErrorKind::kParse, path, "option", e.key,
                        "names are given without dashes, and a config cannot name another");
    }
    if (v.IsScalar()) {
      const std::string s = v.as<std::string>();
      bool b = false;
      if (YAML::convert<bool>::decode(v, b) && s != "0" && s != "1") {
        if (!b) continue;  // a flag set to false: left out
        e.flag = true;
      } else {
        e.values.push_back(s);
      }
    } else if (v.IsSequence()) {
      for (const auto& item : v) {
        if (!item.IsScalar()) {
          throw core::Error(core::ErrorKind::kParse, path, e.key, "nested list",
                            "list items must be plain values");
        }
        e.values.push_back(item.as<std::string>());
      }
    } else {
      throw core::Error(core::ErrorKind::kParse, path, e.key, v.IsMap() ? "a map" : "empty",
                        "an option takes a value, a list of values or true/false");
    }
    entries.push_back(std::move(e));
  }
  return entries;
}
}  // namespace

std::vector<ConfigEntry> ParseConfig(const std::string& text, const std::string& path) {
  return internal::WithYamlErrors(path, [&] { return ParseConfigUnchecked(text, path); });
}

std::vector<ConfigEntry> ReadConfig(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) core::ThrowIo(path, "no such config file");
  if (!std::filesystem::is_regular_file(path, ec)) core::ThrowIo(path, "not a regular file");
  std::ifstream in(path);
  if (!in) core::ThrowIo(path, "cannot open for reading");
  std::stringstream text;
  text << in.rdbuf();
  return ParseConfig(text.str(), path);
}

}  // namespace visgrasp::pipeline
