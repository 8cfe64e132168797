// The tool's commands, one file per command or group: each adds its subcommand with its flags
// and returns what to run once the command line is parsed (an exit code; bad input throws
// core::Error, exit code 2).
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <vector>

namespace visgrasp::cli {

struct Command {
  CLI::App* app = nullptr;
  std::function<int()> run;
};

/// Global flags every command reads.
struct Globals {
  bool quiet = false;
  bool verbose = false;
};

// scene_commands.cpp
Command AddRenderCommand(CLI::App& app, const Globals& g);
Command AddViewsCommand(CLI::App& app, const Globals& g);
// stage_commands.cpp: preshape, reconstruct, plan, run, demo
std::vector<Command> AddStageCommands(CLI::App& app, const Globals& g);
// hand_command.cpp
Command AddHandCommand(CLI::App& app, const Globals& g);
// eval_command.cpp
Command AddEvalCommand(CLI::App& app, const Globals& g);
// simulate_command.cpp
Command AddSimulateCommand(CLI::App& app, const Globals& g);
// view_command.cpp
Command AddViewCommand(CLI::App& app, const Globals& g);

}  // namespace visgrasp::cli
