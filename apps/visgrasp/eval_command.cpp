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

struct EvalFlags {
  std::vector<std::string> objects{"sphere", "ellipsoid", "box", "cylinder", "bottle", "teddy"};
  std::vector<std::string> hands{"radial3", "radial4"};
  std::vector<int> fingers;  ///< empty: each hand's own finger count
  double k_n = grasp::PlannerOptions{}.k_n;
  double guard_overshoot = grasp::HandBarrierOptions{}.guard_overshoot;
  double min_overshoot = grasp::HandBarrierOptions{}.min_overshoot;
  int threads = 0;
  bool no_oracle = false;
  bool physics = false;
  physics::PhysicsOptions physics_options;
  std::string out;
};

// The object list with the development set's names expanded: dev:N (the first N generated
// objects), dev-tuning:N and dev-held-out:N (the first N of each half).
std::vector<std::string> ExpandObjects(const std::vector<std::string>& objects) {
  std::vector<std::string> out;
  for (const auto& o : objects) {
    const size_t colon = o.find(':');
    const std::string prefix = o.substr(0, colon);
    if (colon == std::string::npos ||
        (prefix != "dev" && prefix != "dev-tuning" && prefix != "dev-held-out")) {
      out.push_back(o);
      continue;
    }
    const std::string count = o.substr(colon + 1);
    int n = 0;
    try {
      size_t used = 0;
      n = std::stoi(count, &used);
      if (used != count.size()) n = 0;
    } catch (const std::exception&) {
      n = 0;
    }
    if (n < 1 || n > 10000)
      core::ThrowInvalid("", "--objects " + o, count, "give a count of objects in 1..10000");
    const scene::DevelopmentHalf half = prefix == "dev"          ? scene::DevelopmentHalf::kAll
                                        : prefix == "dev-tuning" ? scene::DevelopmentHalf::kTuning
                                                                 : scene::DevelopmentHalf::kHeldOut;
    for (const auto& name : scene::DevelopmentSet(n, half)) out.push_back(name);
  }
  return out;
}

int RunEval(const EvalFlags& ef, const Globals& g) {
  for (int n : ef.fingers)
    if (n < 2) core::ThrowInvalid("", "--fingers", std::to_string(n), "must be >= 2");
  std::vector<int> own;  // each hand's finger count (a bad hand: exit 2 before any work)
  for (const auto& h : ef.hands) own.push_back(static_cast<int>(hand::LoadHandByName(h).size()));
  std::vector<pipeline::BatchCase> cases;
  for (const auto& o : ExpandObjects(ef.objects))
    for (size_t h = 0; h < ef.hands.size(); ++h) {
      std::vector<int> counts = ef.fingers;
      if (counts.empty()) counts.push_back(own[h]);
      for (int n : counts)
        if (n <= own[h]) cases.push_back({o, ef.hands[h], n});
    }
  StageFlags f;
  f.k_n = ef.k_n;
  f.no_figures = true;
  pipeline::RunOptions options = f.Finish(pipeline::Stage::kTrajectory);
  options.oracle = !ef.no_oracle;
  options.physics = ef.physics;
  options.physics_options = ef.physics_options;
  options.planning.barrier.guard_overshoot = ef.guard_overshoot;
  options.planning.barrier.min_overshoot = ef.min_overshoot;
  pipeline::BatchOptions batch;
  batch.threads = ef.threads;
  batch.scene = f.scene.Source();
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
  cmd->add_option("--objects", f->objects,
                  "procedural objects, gen:N (generated object N), dev:N, dev-tuning:N, "
                  "dev-held-out:N (the first N of the development set or of its tuning or held-out "
                  "half), or mesh files")
      ->delimiter(',')
      ->capture_default_str();
  cmd->add_option("--hands", f->hands, "shipped hands or URDF files")
      ->delimiter(',')
      ->capture_default_str();
  cmd->add_option("--fingers", f->fingers, "finger counts (default: each hand's own count)")
      ->delimiter(',');
  cmd->add_option("--kn", f->k_n, "normal-alignment weight k_n (as plan --kn)")
      ->capture_default_str();
  cmd->add_option("--guard-overshoot", f->guard_overshoot, "as plan --guard-overshoot (m)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 0.1));
  cmd->add_option("--min-overshoot", f->min_overshoot, "as plan --min-overshoot (m)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 0.1));
  cmd->add_option("--threads", f->threads,
                  "cases run at once (0: one per core); the tables are the same for any number")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd->add_flag("--no-oracle", f->no_oracle,
                "skip the oracle (the best equilateral grasp on the true mesh, epsilon*) and the "
                "epsilon / epsilon* columns");
  cmd->add_flag("--physics", f->physics,
                "simulate each case's grasp in MuJoCo (docs/physics.md): a physics column and the "
                "summary's physics success rate");
  AddPhysicsOptions(cmd, f->physics_options);
  cmd->add_option("--out", f->out, "output folder")->required();
  cmd->footer("Options can also come from a YAML file: visgrasp eval --config FILE.");
  return {cmd, [f, &g] { return RunEval(*f, g); }};
}

}  // namespace visgrasp::cli
