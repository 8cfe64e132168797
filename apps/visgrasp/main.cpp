// The visgrasp command-line tool: a dispatcher. Each command (one file per command or group)
// binds its flags to the library's options and calls pipeline::Run; data goes to files and
// stdout, messages to stderr. Exit codes: 0 success, 1 valid input but no grasp (or no
// trajectory), 2 bad input or usage, 3 an internal error (a bug: please report it).
#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "commands.hpp"
#include "options.hpp"
#include "visgrasp/core/error.hpp"
#include "visgrasp/core/log.hpp"
#include "visgrasp/core/version.hpp"
#include "yaml_config.hpp"

namespace {

constexpr int kExitInternal = 3;

int BadInput(const std::string& message) {
  std::fprintf(stderr, "visgrasp: error: %s\n", message.c_str());
  return visgrasp::cli::kExitBadInput;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace visgrasp;
  CLI::App app{
      "visgrasp: plan a human-like fingertip grasp of an unknown object from calibrated images.\n"
      "Exit codes: 0 success, 1 no grasp found, 2 bad input or usage, 3 internal error."};
  app.set_version_flag("--version", std::string("visgrasp ") + kVersion);
  app.require_subcommand(1);
  app.fallthrough();  // global flags (-q, -v, --config) also after the subcommand
  cli::Globals globals;
  app.add_flag("-q,--quiet", globals.quiet, "only errors on stderr");
  app.add_flag("-v,--verbose", globals.verbose, "debug messages on stderr");
  auto config = std::make_shared<cli::YamlConfig>(app);
  app.config_formatter(config);
  app.set_config("--config", "",
                 "YAML file of the command's options (names without dashes, e.g. 'fingers: 4', "
                 "'serial: true'); options on the command line override it")
      ->check([](const std::string& path) -> std::string {
        std::error_code ec;
        if (!std::filesystem::exists(path, ec)) return path + ": no such config file";
        if (!std::filesystem::is_regular_file(path, ec)) return path + ": not a regular file";
        return {};
      });

  std::vector<cli::Command> commands;
  commands.push_back(cli::AddRenderCommand(app, globals));
  commands.push_back(cli::AddViewsCommand(app, globals));
  for (auto& c : cli::AddStageCommands(app, globals)) commands.push_back(std::move(c));
  commands.push_back(cli::AddHandCommand(app, globals));
  commands.push_back(cli::AddEvalCommand(app, globals));
  commands.push_back(cli::AddSimulateCommand(app, globals));
  commands.push_back(cli::AddViewCommand(app, globals));

  // Single-valued options take the last value given.
  for (CLI::App* sub : app.get_subcommands([](const CLI::App*) { return true; }))
    for (CLI::Option* opt : sub->get_options())
      if (opt->get_items_expected_max() == 1)
        opt->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    // A value from the config file that CLI11 refuses: name the file and the key.
    const std::string what = e.what();
    for (const auto& key : config->Keys()) {
      if (what.find("--" + key) != std::string::npos || what.find(" " + key) != std::string::npos)
        return BadInput(config->File() + ": " + key + ": " + what);
    }
    return BadInput(what + " (see visgrasp --help)");
  } catch (const core::Error& e) {
    return BadInput(e.what());
  }
  core::SetLogLevel(globals.quiet
                        ? core::LogLevel::kError
                        : (globals.verbose ? core::LogLevel::kDebug : core::LogLevel::kWarn));
  try {
    for (const auto& c : commands)
      if (*c.app) return c.run();
  } catch (const core::Error& e) {
    return BadInput(e.what());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "visgrasp: internal error: %s\n", e.what());
    return kExitInternal;
  }
  return cli::kExitBadInput;  // unreachable: a subcommand is required
}
