#include "yaml_config.hpp"

#include <sstream>

#include "visgrasp/core/error.hpp"
#include "visgrasp/pipeline/config.hpp"

namespace visgrasp::cli {

std::string YamlConfig::File() const {
  const CLI::Option* opt = app_.get_config_ptr();
  if (opt == nullptr || opt->results().empty()) return {};
  return opt->results().back();
}

std::vector<CLI::ConfigItem> YamlConfig::from_config(std::istream& input) const {
  std::stringstream text;
  text << input.rdbuf();
  const std::string path = File();
  const std::vector<pipeline::ConfigEntry> entries = pipeline::ParseConfig(text.str(), path);
  const auto parsed = app_.get_subcommands();
  const CLI::App* sub = parsed.empty() ? nullptr : parsed.front();
  std::vector<CLI::ConfigItem> items;
  for (const auto& e : entries) {
    keys_.push_back(e.key);
    const std::string dashed = (e.key.size() == 1 ? "-" : "--") + e.key;
    CLI::ConfigItem item;
    item.name = e.key;
    item.inputs = e.flag ? std::vector<std::string>{"true"} : e.values;
    if (sub != nullptr && sub->get_option_no_throw(dashed) != nullptr) {
      item.parents = {sub->get_name()};
    } else if (app_.get_option_no_throw(dashed) == nullptr) {
      const std::string name = sub != nullptr ? sub->get_name() : std::string();
      core::ThrowParse(path, e.key,
                       "not an option of visgrasp " + name + " (see visgrasp " + name + " --help)");
    }
    items.push_back(std::move(item));
  }
  return items;
}

std::string YamlConfig::to_config(const CLI::App* app, bool default_also, bool, std::string) const {
  std::string out;
  for (const CLI::Option* opt : app->get_options()) {
    if (!opt->get_configurable() || opt->get_lnames().empty()) continue;
    std::vector<std::string> values = opt->results();
    if (values.empty() && default_also && !opt->get_default_str().empty())
      values = {opt->get_default_str()};
    if (values.empty()) continue;
    out += opt->get_lnames().front() + ":";
    if (values.size() == 1) {
      out += " " + values.front() + "\n";
    } else {
      out += "\n";
      for (const auto& v : values) out += "  - " + v + "\n";
    }
  }
  return out;
}

}  // namespace visgrasp::cli
