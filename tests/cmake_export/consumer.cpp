// Runs the pipeline on a procedural sphere with a shipped hand through the installed library:
// exit 0 when the grasp is executable end to end and force closure on the true sphere, and
// the shipped hand came from the install's own data folder (argv[1]).
#include <cstdio>
#include <string>

#include "visgrasp/pipeline/run.hpp"

int main(int argc, char** argv) {
  using namespace visgrasp;
  pipeline::SceneSource source;
  source.object = "sphere";
  source.rig.views = 8;
  const pipeline::Scene scene = pipeline::LoadScene(source);
  const hand::HandModel hand = hand::LoadHandByName("radial3");
  pipeline::RunOptions options;
  const pipeline::RunResult r = pipeline::Run(scene, &hand, options);
  const bool closure = r.true_grasp && r.true_grasp->quality.force_closure;
  const std::string data = argc > 1 ? argv[1] : "";
  const bool installed_data = !data.empty() && hand.source.rfind(data, 0) == 0;
  std::printf("status %s, force closure %s, epsilon %.4f, hand from %s\n",
              pipeline::ToString(r.status), closure ? "yes" : "no",
              r.true_grasp ? r.true_grasp->quality.epsilon : 0.0, hand.source.c_str());
  return r.status == pipeline::RunStatus::kOk && closure && installed_data ? 0 : 1;
}
