// The pipeline's commands: preshape, reconstruct, plan and run stop after their stage; demo runs
// the default scene end to end. Each is pipeline::Run with the command's last stage, then
// pipeline::WriteRunDirectory.
#include <cstdio>
#include <memory>

#include "commands.hpp"
#include "options.hpp"
#include "report.hpp"
#include "visgrasp/hand/hand_model.hpp"

namespace visgrasp::cli {
namespace {

using pipeline::Stage;

// Bad input fails before any work: options, then the hand, then the views.
int RunStage(const StageFlags& f, Stage stage, const Globals& g) {
  const pipeline::RunOptions o = f.Finish(stage);
  o.Validate();
  std::optional<hand::HandModel> hand;
  if (stage >= Stage::kPlan) hand = hand::LoadHandByName(o.hand, o.hand_options);
  const pipeline::Scene scene = pipeline::LoadScene(f.scene.Source());
  const pipeline::RunResult r = pipeline::Run(scene, hand ? &*hand : nullptr, o);
  pipeline::WriteRunDirectory(f.out, r);
  if (!g.quiet) PrintRun(f.out, r);
  if (r.ExitCode() != 0) std::fprintf(stderr, "visgrasp: %s\n", r.message.c_str());
  return r.ExitCode();
}

CLI::App* AddStage(CLI::App& app, const std::string& name, const std::string& help, StageFlags& f,
                   Stage stage) {
  auto* cmd = app.add_subcommand(name, help);
  AddStageOptions(cmd, f, stage);
  cmd->add_option("--out", f.out, "output folder")->required();
  cmd->footer("Options can also come from a YAML file: visgrasp " + name +
              " --config FILE (option names without dashes; flags override; docs/cli.md).");
  return cmd;
}

}  // namespace

std::vector<Command> AddStageCommands(CLI::App& app, const Globals& g) {
  std::vector<Command> commands;
  auto pre = std::make_shared<StageFlags>();
  auto* preshape = AddStage(app, "preshape",
                            "silhouettes, centroid, bounding polyhedron, ellipsoid and initial "
                            "grasp: writes polyhedron.ply, ellipsoid.ply, silhouettes/*.png and "
                            "result.json",
                            *pre, Stage::kPreshape);
  preshape
      ->add_option("--margin", pre->options.preshape.margin, "ellipsoid enlargement (0.1 = 10 %)")
      ->capture_default_str();
  commands.push_back({preshape, [pre, &g] { return RunStage(*pre, Stage::kPreshape, g); }});

  auto rec = std::make_shared<StageFlags>();
  commands.push_back(
      {AddStage(app, "reconstruct",
                "preshape, then shrink the elastic surface onto the visual hull: writes "
                "reconstruction.ply, the preshape files, optional snapshots/ and result.json",
                *rec, Stage::kReconstruction),
       [rec, &g] { return RunStage(*rec, Stage::kReconstruction, g); }});

  auto pl = std::make_shared<StageFlags>();
  commands.push_back(
      {AddStage(app, "plan",
                "preshape, then reconstruction and grasp planning in parallel: writes the "
                "reconstruction files and result.json with the grasp (contacts, metrics, wrist "
                "pose, floating points)",
                *pl, Stage::kPlan),
       [pl, &g] { return RunStage(*pl, Stage::kPlan, g); }});

  auto rn = std::make_shared<StageFlags>();
  auto* run = AddStage(app, "run",
                       "end to end: preshape, reconstruction and planning in parallel, finger "
                       "trajectories tracked by CLIK: writes the files of plan, trajectory.json, "
                       "trajectory.csv, the figures and result.json",
                       *rn, Stage::kTrajectory);
  AddRunOnlyOptions(run, *rn);
  commands.push_back({run, [rn, &g] { return RunStage(*rn, Stage::kTrajectory, g); }});

  auto demo_out = std::make_shared<std::string>("out/demo");
  auto* demo = app.add_subcommand(
      "demo",
      "the default scene (procedural teddy bear, 13 views, radial3) end to end: render, "
      "preshape, reconstruction and planning, trajectories, figures");
  demo->add_option("--out", *demo_out, "output folder")->capture_default_str();
  commands.push_back({demo, [demo_out, &g] {
                        StageFlags f;
                        f.scene.source.object = "teddy";
                        f.options.hand = "radial3";
                        // Keep the snapshots (written, and the evolution figure).
                        f.snapshots_every = recon::ReconstructionOptions{}.snapshot_every;
                        const pipeline::RunOptions o = f.Finish(Stage::kTrajectory);
                        const pipeline::Scene scene = pipeline::LoadScene(f.scene.Source());
                        const pipeline::RunResult r = pipeline::Run(scene, o);
                        pipeline::WriteScene(*demo_out, scene);
                        pipeline::WriteRunDirectory(*demo_out, r);
                        if (!g.quiet) {
                          PrintSceneSummary(*demo_out, scene);
                          PrintRun(*demo_out, r);
                          if (r.status != pipeline::RunStatus::kOk)
                            std::printf("result: %s\n", r.message.c_str());
                          std::printf(
                              "figures: %s/fig_evolution.png, fig_grasp.png, fig_silhouettes.png\n",
                              demo_out->c_str());
                        }
                        return r.ExitCode();
                      }});
  return commands;
}

}  // namespace visgrasp::cli
