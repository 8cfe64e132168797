// visgrasp eval: a batch over objects x hands x finger counts (pipeline::RunBatch), each case
// run end to end without figures into its own folder, then DIR/eval.csv and DIR/eval.md, with a
// progress line on stderr.
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>

#include "commands.hpp"
#include "options.hpp"
#include "visgrasp/core/error.hpp"
#include "visgrasp/hand/hand_model.hpp"
#include "visgrasp/scene/objects.hpp"

namespace visgrasp::cli {
namespace {

namespace fs = std::filesystem;

int RunEval(const EvalFlags& ef, const Globals& g) {
  const std::vector<pipeline::BatchCase> cases = EvalCases(ef);
  const pipeline::RunOptions options = EvalRunOptions(ef);
  pipeline::BatchOptions batch;
  batch.threads = ef.threads;
  batch.scene = EvalScene();
  const bool tty = isatty(fileno(stderr)) != 0;
  int started = 0;
  batch.on_start = [&](size_t, const pipeline::BatchCase& c) {
    if (g.quiet) return;
    std::fprintf(stderr, "%s[%d/%zu] %s, %s, %d fingers%s", tty ? "\r\033[K" : "", ++started,
                 cases.size(), c.object.c_str(), c.hand.c_str(), c.fingers, tty ? "" : "\n");
    std::fflush(stderr);
  };
  bool created = false;
  auto create = [&] {
    if (created) return;
    std::error_code ec;
    fs::create_directories(ef.out, ec);
    if (ec) core::ThrowIo(ef.out, "cannot create folder: " + ec.message());
    created = true;
  };
  batch.on_result = [&](size_t, const pipeline::BatchCase& c, pipeline::RunResult& r) {
    create();
    pipeline::WriteRunDirectory((fs::path(ef.out) / c.Name()).string(), r);
  };
  const std::vector<pipeline::BatchRow> rows = pipeline::RunBatch(cases, options, batch);
  if (!g.quiet && tty) std::fprintf(stderr, "\n");
  create();
  WriteText((fs::path(ef.out) / "eval.csv").string(), pipeline::BatchCsv(rows));
  const std::string md = pipeline::BatchMarkdown(rows);
  WriteText((fs::path(ef.out) / "eval.md").string(), md);
  if (!g.quiet) std::printf("%s", md.c_str());
  return 0;
}

}  // namespace

Command AddEvalCommand(CLI::App& app, const Globals& g) {
  auto f = std::make_shared<EvalFlags>();
  auto* cmd = app.add_subcommand(
      "eval",
      "a batch over objects x hands x finger counts, each run end to end (no figures): writes "
      "eval.csv, eval.md and one folder per case");
  AddEvalOptions(cmd, *f);
  cmd->add_option("--out", f->out, "output folder")->required();
  cmd->footer("Options can also come from a YAML file: visgrasp eval --config FILE.");
  return {cmd, [f, &g] { return RunEval(*f, g); }};
}

}  // namespace visgrasp::cli
