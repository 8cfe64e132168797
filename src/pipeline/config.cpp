#include "visgrasp/pipeline/config.hpp"

#include <yaml-cpp/yaml.h>

#include <filesystem>

#include "visgrasp/core/error.hpp"

namespace visgrasp::pipeline {

std::vector<std::string> ConfigArguments(const std::string& path) {
  if (!std::filesystem::exists(path)) core::ThrowIo(path, "no such config file");
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::Exception& e) {
    throw core::Error(core::ErrorKind::kParse, path, "yaml",
                      "line " + std::to_string(e.mark.line + 1), e.msg);
  }
  std::vector<std::string> args;
  if (root.IsNull()) return args;  // an empty file
  if (!root.IsMap()) {
    throw core::Error(core::ErrorKind::kParse, path, "top level", "not a map",
                      "a config file maps option names to values");
  }
  for (const auto& kv : root) {
    const std::string key = kv.first.as<std::string>();
    const YAML::Node& v = kv.second;
    if (key.empty() || key[0] == '-' || key == "config") {
      throw core::Error(core::ErrorKind::kParse, path, "option", key,
                        "names are given without dashes, and a config cannot name another");
    }
    const std::string flag = (key.size() == 1 ? "-" : "--") + key;
    if (v.IsScalar()) {
      const std::string s = v.as<std::string>();
      bool b = false;
      if (YAML::convert<bool>::decode(v, b) && s != "0" && s != "1") {
        if (b) args.push_back(flag);  // a flag; false leaves it out
      } else {
        args.push_back(flag);
        args.push_back(s);
      }
    } else if (v.IsSequence()) {
      args.push_back(flag);
      for (const auto& item : v) {
        if (!item.IsScalar()) {
          throw core::Error(core::ErrorKind::kParse, path, key, "nested list",
                            "list items must be plain values");
        }
        args.push_back(item.as<std::string>());
      }
    } else {
      throw core::Error(core::ErrorKind::kParse, path, key, v.IsMap() ? "a map" : "empty",
                        "an option takes a value, a list of values or true/false");
    }
  }
  return args;
}

}  // namespace visgrasp::pipeline
