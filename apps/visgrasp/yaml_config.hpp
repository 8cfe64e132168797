// --config FILE through CLI11's config mechanism, read with yaml-cpp (pipeline::ParseConfig):
// the file's keys are the options of the command being run, without dashes; options given on
// the command line win.
#pragma once

#include <CLI/CLI.hpp>
#include <string>
#include <vector>

namespace visgrasp::cli {

class YamlConfig : public CLI::Config {
 public:
  explicit YamlConfig(const CLI::App& app) : app_(app) {}
  std::string to_config(const CLI::App* app, bool default_also, bool write_description,
                        std::string prefix) const override;
  /// Throws core::Error naming the file and the key for an option the command does not have.
  std::vector<CLI::ConfigItem> from_config(std::istream& input) const override;

  /// The config file given (empty before parsing or when none).
  std::string File() const;
  /// The keys the file gave, in file order (to name one in a CLI11 conversion error).
  const std::vector<std::string>& Keys() const { return keys_; }

 private:
  const CLI::App& app_;
  mutable std::vector<std::string> keys_;
};

}  // namespace visgrasp::cli
