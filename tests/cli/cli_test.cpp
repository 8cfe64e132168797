// The command-line contract: files written, exit codes, one-line errors naming the file.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "test_support.hpp"
#include "visgrasp/camera/view_set.hpp"
#include "visgrasp/core/image.hpp"
#include "visgrasp/mesh/mesh.hpp"
#include "visgrasp/pipeline/run.hpp"
#include "visgrasp/traj/trajectory.hpp"

namespace visgrasp {
namespace {

namespace fs = std::filesystem;

struct Outcome {
  int code = -1;
  std::string out;  // stdout and stderr together
};

Outcome RunCli(const std::string& args) {
  const std::string cmd = std::string(VISGRASP_CLI) + " " + args + " 2>&1";
  Outcome o;
  FILE* p = popen(cmd.c_str(), "r");
  if (p == nullptr) return o;
  std::array<char, 4096> buf;
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) o.out.append(buf.data(), n);
  const int status = pclose(p);
  o.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return o;
}

int Lines(const std::string& s) {
  int n = 0;
  for (char c : s) n += c == '\n' ? 1 : 0;
  return n;
}

TEST(Cli, HelpAndVersion) {
  Outcome help = RunCli("--help");
  EXPECT_EQ(help.code, 0);
  for (const char* word : {"render", "demo", "views"}) {
    EXPECT_NE(help.out.find(word), std::string::npos) << word;
  }
  Outcome render_help = RunCli("render --help");
  EXPECT_EQ(render_help.code, 0);
  for (const char* opt :
       {"--object", "--size", "--views", "--seed", "--out", "--up", "--background"}) {
    EXPECT_NE(render_help.out.find(opt), std::string::npos) << opt;
  }
  Outcome version = RunCli("--version");
  EXPECT_EQ(version.code, 0);
  EXPECT_NE(version.out.find("visgrasp 0."), std::string::npos);
}

TEST(Cli, RenderWritesAViewSetThatReadsBack) {
  const std::string dir = testing::TempDir("cli_render");
  Outcome o = RunCli("render --object sphere --views 4 --seed 3 --out " + dir + "/scene");
  ASSERT_EQ(o.code, 0) << o.out;
  const camera::ViewSet set = camera::ReadViewSet(dir + "/scene");
  ASSERT_EQ(set.size(), 4u);
  for (const auto& v : set.views) {
    EXPECT_EQ(v.image.width, 640);
    EXPECT_EQ(v.mask.height, 480);
  }
  const mesh::TriangleMesh object = mesh::LoadMesh(dir + "/scene/object.ply");
  EXPECT_EQ(mesh::CountBoundaryOrNonManifoldEdges(object), 0u);
  EXPECT_NEAR(mesh::Volume(object), 4.0 / 3.0 * M_PI * 0.05 * 0.05 * 0.05, 0.005 * 5.3e-4);
  Outcome views = RunCli("views --views " + dir + "/scene");
  EXPECT_EQ(views.code, 0) << views.out;
  EXPECT_NE(views.out.find("4 views"), std::string::npos) << views.out;
}

TEST(Cli, BadInputExitsTwoWithOneLineNamingTheFile) {
  const std::string dir = testing::TempDir("cli_bad");
  struct Case {
    std::string args, expect;
  };
  { std::ofstream(dir + "/empty.obj") << "v 0 0 0\n"; }
  fs::create_directories(dir + "/bad_yaml");
  { std::ofstream(dir + "/bad_yaml/views.yaml") << "format: [unclosed\n"; }
  const Case cases[] = {
      {"render --object " + dir + "/nope.obj --out " + dir + "/o1",
       dir + "/nope.obj: no such mesh file"},
      {"render --object " + dir + "/empty.obj --out " + dir + "/o2", dir + "/empty.obj"},
      {"render --object sphere --views 0 --out " + dir + "/o3", "CameraRigOptions.views = 0"},
      {"views --views " + dir + "/bad_yaml", dir + "/bad_yaml/views.yaml: malformed YAML"},
      {"views --views " + dir + "/missing", dir + "/missing: no such file or folder"},
      {"render --out " + dir + "/o4", "--object is required"},
      // Bounded work, and images ReadImage reads back (docs/cli.md, "How long").
      {"render --object sphere --width 16384 --height 16384 --out " + dir + "/o5",
       "CameraRigOptions.width = 16384: times height 16384 must be at most 1e+08 pixels"},
      {"render --object sphere --width 3840 --height 2160 --num-views 40 --out " + dir + "/o6",
       "CameraRigOptions.views = 40: times 3840 x 2160 pixels must be at most 2.5e+08 pixels"},
  };
  for (const Case& c : cases) {
    Outcome o = RunCli(c.args);
    EXPECT_EQ(o.code, 2) << c.args << "\n" << o.out;
    EXPECT_EQ(Lines(o.out), 1) << c.args << "\n" << o.out;
    EXPECT_NE(o.out.find(c.expect), std::string::npos) << c.args << "\n" << o.out;
  }
  // No partial output: the failed renders created nothing.
  EXPECT_FALSE(fs::exists(dir + "/o1"));
  EXPECT_FALSE(fs::exists(dir + "/o2"));
  EXPECT_FALSE(fs::exists(dir + "/o3"));
}

std::string Slurp(const std::string& path);

TEST(Cli, DemoWritesThirteenImagesMasksAndViewsYaml) {
  const std::string dir = testing::TempDir("cli_demo");
  Outcome o = RunCli("demo --out " + dir + "/demo");
  ASSERT_EQ(o.code, 0) << o.out;
  int images = 0, masks = 0;
  for (const auto& e : fs::directory_iterator(dir + "/demo/images"))
    images += e.path().extension() == ".png";
  for (const auto& e : fs::directory_iterator(dir + "/demo/masks"))
    masks += e.path().extension() == ".png";
  EXPECT_EQ(images, 13);
  EXPECT_EQ(masks, 13);
  EXPECT_TRUE(fs::exists(dir + "/demo/views.yaml"));
  EXPECT_TRUE(fs::exists(dir + "/demo/object.ply"));
  // End to end: trajectories, figures, and the grasp on the true bear with its parameters.
  for (const char* f : {"trajectory.json", "fig_grasp.png", "fig_evolution.png"})
    EXPECT_TRUE(fs::exists(dir + "/demo/" + f)) << f;
  const nlohmann::json r = nlohmann::json::parse(Slurp(dir + "/demo/result.json"));
  ASSERT_TRUE(r["evaluation"].contains("true_object"));
  // README: the demo's grasp is force closure on the true bear (mu = 0.5).
  EXPECT_EQ(r["status"], "ok");
  EXPECT_EQ(r["evaluation"]["true_object"]["force_closure"], true);
  EXPECT_EQ(r["evaluation"]["true_object"]["mu"], 0.5);
  // The grasp as moveit_msgs/Grasp: the trajectory's joints, the open posture at the approach
  // start, the closed one at the guarded close's end, the palm at the final wrist pose.
  ASSERT_EQ(r["files"]["grasp_moveit"], "grasp_moveit.yaml");
  const traj::MoveItGrasp g = traj::ReadMoveItGraspYaml(dir + "/demo/grasp_moveit.yaml");
  const nlohmann::json t = nlohmann::json::parse(Slurp(dir + "/demo/trajectory.json"));
  EXPECT_EQ(g.joint_names, t["joint_names"].get<std::vector<std::string>>());
  EXPECT_EQ(g.grasp_positions, t["points"].back()["positions"].get<std::vector<double>>());
  size_t pre = 0;
  while (t["points"][pre]["time_from_start"].get<double>() < t["approach_start_s"].get<double>())
    ++pre;
  EXPECT_EQ(g.pre_grasp_positions, t["points"][pre]["positions"].get<std::vector<double>>());
  for (int k = 0; k < 3; ++k)
    EXPECT_EQ(g.grasp_pose.translation()[k],
              t["wrist"].back()["translation"][static_cast<size_t>(k)].get<double>());
  EXPECT_EQ(g.pre_grasp_approach.frame_id, "palm");
  EXPECT_EQ(g.post_grasp_retreat.direction, Eigen::Vector3d::UnitZ());
}

// A view set of the sphere on disk (written in-process: only the command under test runs as a
// process) whose masks or cameras a test then spoils. `aside`: cameras that do not surround it.
std::string RenderSet(const std::string& dir, bool aside = false, int views = 8) {
  pipeline::SceneSource s;
  s.object = "sphere";
  s.rig.views = views;
  s.rig.distance = 0.5;
  if (aside) {
    s.rig.jitter = 0;
    s.rig.azimuth_range_deg = 2;
    s.rig.elevation_min_deg = s.rig.elevation_max_deg = 0;
  }
  pipeline::WriteScene(dir, pipeline::LoadScene(s));
  return dir;
}

void SetMask(const std::string& path, std::uint8_t value) {
  core::Image m = core::ReadImage(path);
  std::fill(m.pixels.begin(), m.pixels.end(), value);
  core::WriteImage(path, m);
}

TEST(Cli, PreshapeWritesItsFilesAndResult) {
  const std::string dir = testing::TempDir("cli_preshape");
  const Outcome o =
      RunCli("preshape --object sphere --num-views 8 --distance 0.5 --out " + dir + "/p");
  ASSERT_EQ(o.code, 0) << o.out;
  for (const char* f : {"polyhedron.ply", "ellipsoid.ply", "result.json", "object.ply",
                        "silhouettes/view_000.png", "silhouettes/view_007.png"}) {
    EXPECT_TRUE(fs::exists(dir + "/p/" + f)) << f;
  }
  std::ifstream in(dir + "/p/result.json");
  std::stringstream text;
  text << in.rdbuf();
  EXPECT_NE(text.str().find("\"format\": \"visgrasp.result/1\""), std::string::npos);
  EXPECT_NE(text.str().find("\"initial_grasp\""), std::string::npos);
  const mesh::TriangleMesh poly = mesh::LoadMesh(dir + "/p/polyhedron.ply");
  EXPECT_EQ(mesh::CountBoundaryOrNonManifoldEdges(poly), 0u);
  EXPECT_GT(mesh::Volume(poly), 4.0 / 3.0 * M_PI * 0.05 * 0.05 * 0.05);  // it holds the sphere
}

TEST(Cli, PreshapeBadInputExitsTwo) {
  const std::string dir = testing::TempDir("cli_preshape_bad");
  struct Case {
    std::string name, expect;
  };
  const std::string empty = RenderSet(dir + "/empty");
  SetMask(empty + "/masks/view_002.png", 0);
  const std::string full = RenderSet(dir + "/full");
  SetMask(full + "/masks/view_005.png", 255);
  const std::string single = RenderSet(dir + "/single", false, 1);
  const std::string aside = RenderSet(dir + "/aside", true, 3);
  const std::string wrong = RenderSet(dir + "/wrong");
  {  // one camera moved 30 cm up: inconsistent calibration
    std::ifstream in(wrong + "/views.yaml");
    std::stringstream t;
    t << in.rdbuf();
    std::string s = t.str();
    const size_t at = s.find("translation: [", s.find("name: view_003")) + 14;
    const size_t z = s.find(',', s.find(',', at) + 1) + 2;
    const size_t end = s.find(']', z);
    const double old = std::stod(s.substr(z, end - z));
    s.replace(z, end - z, std::to_string(old + 0.3));
    std::ofstream(wrong + "/views.yaml") << s;
  }
  const Case cases[] = {
      {empty, "view_002.png: view view_002 = 0 pixels: empty silhouette"},
      {full, "view_005.png: view view_005"},
      {single, "at least 2 views"},
      {aside, "bounding polyhedron = unbounded"},
      {wrong, "bounding polyhedron = empty"},
  };
  for (const Case& c : cases) {
    const Outcome o = RunCli("preshape --views " + c.name + " --out " + c.name + "/out");
    EXPECT_EQ(o.code, 2) << c.name << "\n" << o.out;
    EXPECT_EQ(Lines(o.out), 1) << o.out;
    EXPECT_NE(o.out.find(c.expect), std::string::npos) << o.out;
    EXPECT_FALSE(fs::exists(c.name + "/out/result.json")) << "no partial result";
  }
}

TEST(Cli, BadCalibrationExitsTwoNamingFileFieldAndValue) {
  const std::string dir = testing::TempDir("cli_calib");
  const std::string set = RenderSet(dir + "/set", false, 2);
  std::ifstream in(set + "/views.yaml");
  std::stringstream t;
  t << in.rdbuf();
  const std::string good = t.str();
  const std::string yaml = set + "/views.yaml";
  struct Case {
    std::string from, to, expect;
  };
  const Case cases[] = {
      {"K: [", "K: [1, ", yaml + ": views[0].K = 10 numbers: wrong size: expected 9"},
      {"K: [554", "K: [-554", yaml + ": views[0].K.fx = -554"},
      {"width: 640", "width: 800",
       yaml + ": views[0].image = " + set +
           "/images/view_000.png (640x480): image size disagrees with "
           "the calibration 800x480"},
  };
  for (const Case& c : cases) {
    std::string s = good;
    s.replace(s.find(c.from), c.from.size(), c.to);
    std::ofstream(yaml) << s;
    const Outcome o = RunCli("views --views " + set);
    EXPECT_EQ(o.code, 2) << o.out;
    EXPECT_EQ(Lines(o.out), 1) << o.out;
    EXPECT_NE(o.out.find(c.expect), std::string::npos) << o.out;
  }
}

std::string Slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream t;
  t << in.rdbuf();
  return t.str();
}

TEST(Cli, ReconstructWritesTheSurfaceSnapshotsAndResult) {
  const std::string dir = testing::TempDir("cli_recon");
  const Outcome o =
      RunCli("reconstruct --object sphere --num-views 8 --points 500 --snapshots 10 --out " + dir);
  ASSERT_EQ(o.code, 0) << o.out;
  EXPECT_TRUE(fs::exists(dir + "/reconstruction.ply"));
  EXPECT_TRUE(fs::exists(dir + "/snapshots/step_00000.ply"));
  EXPECT_TRUE(fs::exists(dir + "/snapshots/step_00010.ply"));
  const std::string json = Slurp(dir + "/result.json");
  EXPECT_NE(json.find("\"stage\": \"reconstruct\""), std::string::npos);
  EXPECT_NE(json.find("\"converged\": true"), std::string::npos);
  EXPECT_NE(json.find("\"consistent_fraction\""), std::string::npos);
  EXPECT_NE(json.find("\"dense_hull\""), std::string::npos);
  EXPECT_NE(o.out.find("dense visual hull"), std::string::npos) << o.out;
  const mesh::TriangleMesh surface = mesh::LoadMesh(dir + "/reconstruction.ply");
  EXPECT_EQ(surface.vertices.size(), 22u * 22u + 2u);
  EXPECT_EQ(mesh::CountBoundaryOrNonManifoldEdges(surface), 0u);
  // Without the dense hull there is no figure for it, neither in result.json nor printed (it
  // once printed "dense visual hull 0.000 mm").
  const Outcome bare = RunCli(
      "reconstruct --object sphere --num-views 8 --points 500 "
      "--no-dense-hull --out " +
      dir + "/bare");
  ASSERT_EQ(bare.code, 0) << bare.out;
  EXPECT_EQ(bare.out.find("dense visual hull"), std::string::npos) << bare.out;
  EXPECT_EQ(Slurp(dir + "/bare/result.json").find("\"dense_hull\""), std::string::npos);
  EXPECT_NE(bare.out.find("image-consistent"), std::string::npos) << bare.out;
}

TEST(Cli, ReconstructStepCapIsReportedAndBadParametersExitTwo) {
  const std::string dir = testing::TempDir("cli_recon_bad");
  const Outcome capped =
      RunCli("reconstruct --object ellipsoid --num-views 6 --points 200 --max-steps 3 --out " +
             dir + "/cap");
  EXPECT_EQ(capped.code, 0) << capped.out;
  EXPECT_NE(capped.out.find("warning: step cap of 3 reached"), std::string::npos) << capped.out;
  EXPECT_NE(Slurp(dir + "/cap/result.json").find("\"status\": \"reconstruction step cap reached"),
            std::string::npos);
  EXPECT_NE(Slurp(dir + "/cap/result.json").find("\"converged\": false"), std::string::npos);
  struct Case {
    std::string args, expect;
  };
  const Case cases[] = {
      {"--mass 0", "ReconstructionOptions.mass = 0: must be > 0 kg"},
      {"--dt 0", "ReconstructionOptions.dt = 0: must be in (0, 0.01] s"},
      {"--epsilon 1.5", "ReconstructionOptions.epsilon = 1.5: must be in (0, 1)"},
      {"--points 12", "Grid.meridians = 3: must be >= 4 (n_s too small for a grid)"},
  };
  for (const Case& c : cases) {
    const Outcome o =
        RunCli("reconstruct --object sphere --num-views 4 " + c.args + " --out " + dir + "/x");
    EXPECT_EQ(o.code, 2) << c.args << "\n" << o.out;
    EXPECT_EQ(Lines(o.out), 1) << o.out;
    EXPECT_NE(o.out.find(c.expect), std::string::npos) << o.out;
  }
  EXPECT_FALSE(fs::exists(dir + "/x/result.json"));
}

// Issue 20's numeric class: options that are numbers but not usable ones (infinite, or finite
// and far outside what the stage can integrate or bound) crashed planning with SIGSEGV, or hung.
// Each is now one line naming the option, exit 2, and no result.
TEST(Cli, OptionsThatWouldCrashOrHangAStageAreNamedUpFront) {
  const std::string dir = testing::TempDir("cli_numeric");
  struct Case {
    std::string args, expect;
  };
  const Case cases[] = {
      // Reconstruction: the semi-implicit step's stability (dt^2 k lambda / m + 2 dt b / m < 4).
      {"--stiffness 1e6",
       "ReconstructionOptions.stiffness = 1e+06: the surface's step is unstable"},
      {"--damping 3e9", "ReconstructionOptions.damping = 3e+09: the surface's step is unstable"},
      {"--mass 1e-300", "the surface's step is unstable with mass 1e-300 kg"},
      {"--force 1e308", "ReconstructionOptions.force = 1e+308: one step from rest moves a point"},
      {"--epsilon inf", "ReconstructionOptions.epsilon = inf: not a finite number"},
      // Planning: weights and lengths with documented ranges, infinity never.
      {"--kcm inf", "PlannerOptions.k_cm = inf: not a finite number"},
      {"--ka 1e308", "PlannerOptions.k_a = 1e+308: must be in [0, 1e6]"},
      {"--delta-f 1e308", "HandBarrierOptions.delta_f = 1e+308: must be in [0, 1] m"},
      {"--safety nan", "HandBarrierOptions.safety_distance = nan: not a finite number"},
      // Trajectories: at most a million control steps (these hung).
      {"--max-speed 1e-300", "more than 1e6 control steps"},
      {"--max-accel 1e-300", "more than 1e6 control steps"},
      {"--control-rate 1e308", "more than 1e6 control steps"},
      // Bounded work: step and iteration caps have upper bounds (docs/cli.md, "How long").
      {"--max-steps 2000000000",
       "ReconstructionOptions.max_steps = 2000000000: must be in [1, 1000000]"},
      {"--snapshot-iterations 2000000000",
       "PlanningOptions.iterations_per_snapshot = 2000000000: must be <= 100000"},
  };
  for (const Case& c : cases) {
    const Outcome o = RunCli("run -q --object sphere --num-views 6 --points 500 --hand radial3 " +
                             c.args + " --out " + dir + "/x");
    EXPECT_EQ(o.code, 2) << c.args << "\n" << o.out;
    EXPECT_EQ(Lines(o.out), 1) << c.args << "\n" << o.out;
    EXPECT_NE(o.out.find(c.expect), std::string::npos) << c.args << "\n" << o.out;
    EXPECT_EQ(o.out.find("nan m"), std::string::npos) << o.out;
    EXPECT_FALSE(fs::exists(dir + "/x/result.json")) << c.args;
  }
}

TEST(Cli, HandPrintsFingersAndEvaluatesOne) {
  const Outcome o = RunCli("hand --hand radial3");
  ASSERT_EQ(o.code, 0) << o.out;
  EXPECT_NE(o.out.find("3 fingers"), std::string::npos) << o.out;
  EXPECT_NE(o.out.find("f2_flexion3"), std::string::npos);
  EXPECT_NE(o.out.find("workspace"), std::string::npos);
  const Outcome fk = RunCli("hand --hand radial4 --finger 1 --fk 0 0 0 0");
  ASSERT_EQ(fk.code, 0) << fk.out;
  // Straight up from the base at (0, 0.065, 0): knuckle 1 cm, links 5 + 4 + 3 cm.
  EXPECT_NE(fk.out.find("fingertip 0.000000 0.065000 0.130000"), std::string::npos) << fk.out;
  const Outcome ik = RunCli("hand --hand radial4 --finger 0 --ik 0.055 0 0.1");
  ASSERT_EQ(ik.code, 0) << ik.out;
  EXPECT_NE(ik.out.find("IK converged"), std::string::npos) << ik.out;
  const Outcome far = RunCli("hand --hand radial4 --finger 0 --ik 1 0 0");
  EXPECT_EQ(far.code, 0) << far.out;  // unreachable is a result, not an error
  EXPECT_NE(far.out.find("IK unreachable"), std::string::npos) << far.out;
}

TEST(Cli, HandBadInputExitsTwo) {
  const std::string dir = testing::TempDir("cli_hand");
  std::ofstream(dir + "/broken.urdf") << "<robot name='x'><link name='a'></robot>";
  std::ofstream(dir + "/rigid.urdf")
      << "<robot name='x'><link name='a'/><link name='b'/>"
         "<joint name='j' type='fixed'><parent link='a'/><child link='b'/></joint></robot>";
  std::ofstream(dir + "/nolimit.urdf") << "<robot name='x'><link name='a'/><link name='b'/><joint "
                                          "name='j' type='revolute'><parent link='a'/>"
                                          "<child link='b'/><axis xyz='0 0 1'/><limit lower='0' "
                                          "upper='0' effort='1' velocity='1'/></joint></robot>";
  struct Case {
    std::string args, expect;
  };
  const Case cases[] = {
      {"hand --hand " + dir + "/broken.urdf", dir + "/broken.urdf: urdf: malformed URDF"},
      {"hand --hand " + dir + "/rigid.urdf", dir + "/rigid.urdf: fingers = 0: no finger found"},
      {"hand --hand radial4 --tips f0_tip nope", "fingertip link = nope: no such link in the URDF"},
      {"hand --hand " + dir + "/nolimit.urdf",
       "joint j limits = 0 .. 0: a movable joint needs lower < upper limits"},
      {"hand --hand " + dir + "/missing.urdf", dir + "/missing.urdf: no such URDF file"},
      {"hand --hand radial4 --finger 0 --fk 0 0", "--fk = 2 values: finger f0_tip has 4 joints"},
      {"hand --hand radial4 --finger 9 --fk 0 0 0 0", "--finger = 9: must name a finger 0..3"},
      {"hand --hand radial4 --finger 0 --fk 0 3 0 0",
       "--fk f0_flexion1 = 3: outside the limits [-0.9, 0.5]"},
  };
  for (const Case& c : cases) {
    const Outcome o = RunCli(c.args);
    EXPECT_EQ(o.code, 2) << c.args << "\n" << o.out;
    EXPECT_EQ(Lines(o.out), 1) << c.args << "\n" << o.out;
    EXPECT_NE(o.out.find(c.expect), std::string::npos) << c.args << "\n" << o.out;
  }
}

// --min-fingers below 2 (a grasp needs two contacts at least): a usage error naming it, exit 2,
// in plan, run and eval, and nothing written.
TEST(Cli, MinFingersBelowTwoExitsTwo) {
  const std::string dir = testing::TempDir("cli_min_fingers");
  for (const std::string& args :
       {std::string("plan --object sphere --min-fingers 1 --out ") + dir + "/p",
        std::string("run --object sphere --min-fingers 0 --out ") + dir + "/r",
        std::string("eval --objects sphere --hands radial3 --min-fingers 1 --out ") + dir + "/e"}) {
    const Outcome o = RunCli(args);
    EXPECT_EQ(o.code, 2) << args << "\n" << o.out;
    EXPECT_EQ(Lines(o.out), 1) << args << "\n" << o.out;
    EXPECT_NE(o.out.find("--min-fingers: Value"), std::string::npos) << o.out;
    EXPECT_NE(o.out.find("not in range 2 to 64"), std::string::npos) << o.out;
  }
  EXPECT_FALSE(fs::exists(dir + "/p/result.json"));
  EXPECT_FALSE(fs::exists(dir + "/r/result.json"));
  EXPECT_FALSE(fs::exists(dir + "/e/eval.csv"));
}

// The Middlebury dino's folder with its silhouette recipe (docs/preshape.md).
std::string DinoViews() {
  return "--views " + testing::SharedData("views/dinoSparseRing") +
         " --threshold 0.19 --open 0 --close 0 --dilate 10 --erode 7";
}

TEST(Cli, PreshapeOnTheMiddleburyDino) {
  VISGRASP_REQUIRE_SHARED("views/dinoSparseRing/dinoSR_par.txt");
  const std::string dir = testing::TempDir("cli_dino");
  const Outcome o = RunCli("preshape " + DinoViews() + " --out " + dir);
  ASSERT_EQ(o.code, 0) << o.out;
  EXPECT_TRUE(fs::exists(dir + "/silhouettes/dinoSR0001.png"));
  EXPECT_TRUE(fs::exists(dir + "/ellipsoid.ply"));
  EXPECT_FALSE(fs::exists(dir + "/object.ply"));  // the truth is unknown for real images
}

// The contract of `run` (its numbers are checked in-process, tests/pipeline/run_test.cpp):
// exit 0, every file result.json names, the trajectory's format, the figures.
TEST(Cli, RunWritesEveryFileItsResultNames) {
  const std::string dir = testing::TempDir("cli_run");
  const Outcome o =
      RunCli("run --object sphere --num-views 8 --hand radial3 --fingers 3 --out " + dir + "/r");
  ASSERT_EQ(o.code, 0) << o.out;
  const nlohmann::json r = nlohmann::json::parse(Slurp(dir + "/r/result.json"));
  EXPECT_EQ(r["format"], "visgrasp.result/1");
  EXPECT_EQ(r["status"], "ok");
  EXPECT_EQ(r["stage"], "run");
  for (const auto& [role, file] : r["files"].items())
    EXPECT_TRUE(fs::exists(dir + "/r/" + file.get<std::string>())) << role;
  for (const char* role : {"polyhedron", "ellipsoid", "silhouettes", "object", "reconstruction",
                           "snapshots", "trajectory", "trajectory_csv", "trajectory_ros2",
                           "figure_evolution", "figure_grasp", "figure_silhouettes"})
    EXPECT_TRUE(r["files"].contains(role)) << role;
  EXPECT_EQ(r["trajectory"]["file"], "trajectory.json");
  EXPECT_EQ(r["trajectory"]["ros2"], "trajectory_ros2.yaml");
  EXPECT_EQ(r["evaluation"]["true_object"]["mu"], 0.5);
  EXPECT_EQ(r["evaluation"]["true_object"]["cone_edges"], 8);
  for (const char* key : {"silhouettes", "preshape", "reconstruction", "planning",
                          "reconstruction_and_planning_wall", "trajectory", "total"})
    EXPECT_TRUE(r["timing_ms"].contains(key)) << key;
  const nlohmann::json tj = nlohmann::json::parse(Slurp(dir + "/r/trajectory.json"));
  EXPECT_EQ(tj["format"], "visgrasp.trajectory/1");
  EXPECT_EQ(tj["joint_names"].size(), 12u);  // 3 fingers x 4 joints
  EXPECT_EQ(tj["points"][0]["positions"].size(), 12u);
  EXPECT_EQ(core::ReadImage(dir + "/r/fig_grasp.png").width, 800);
  EXPECT_NE(o.out.find("true object: every fingertip meets the surface, force closure"),
            std::string::npos)
      << o.out;
}

// Issue 19's gate through the command line: a view set whose view 4 was given view 9's mask
// stops after the preshape with exit 1, result.json naming view 4, its overlay framed in red.
TEST(Cli, AViewThatTheOthersDoNotBackStopsTheRunWithExitOne) {
  const std::string dir = testing::TempDir("cli_gate");
  ASSERT_EQ(RunCli("render --object teddy --out " + dir + "/scene").code, 0);
  fs::copy_file(dir + "/scene/masks/view_009.png", dir + "/scene/masks/view_004.png",
                fs::copy_options::overwrite_existing);
  const Outcome o = RunCli("plan --views " + dir + "/scene --hand radial3 --out " + dir + "/p");
  EXPECT_EQ(o.code, 1) << o.out;
  const nlohmann::json r = nlohmann::json::parse(Slurp(dir + "/p/result.json"));
  EXPECT_NE(r["status"].get<std::string>().find(
                "the silhouettes disagree: the other views back only part of view_004"),
            std::string::npos)
      << r["status"];
  EXPECT_EQ(r["consistency"]["passed"], false);
  EXPECT_EQ(r["consistency"]["min_support"], 0.9);
  EXPECT_LT(r["silhouettes"][4]["support"].get<double>(), 0.9);
  EXPECT_FALSE(r.contains("reconstruction"));
  EXPECT_FALSE(fs::exists(dir + "/p/reconstruction.ply"));
  const core::Image overlay = core::ReadImage(dir + "/p/silhouettes/view_004.png");
  EXPECT_EQ(overlay.at(0, 0, 0), 230);  // the red frame
  EXPECT_EQ(overlay.at(0, 0, 1), 20);
  // With the gate off the same views go on to a plan.
  const Outcome off =
      RunCli("preshape --views " + dir + "/scene --min-view-support 0 --out " + dir + "/q");
  EXPECT_EQ(off.code, 0) << off.out;
}

// Views without a support plane (the Middlebury dino's, any view set without `support_plane`)
// have no table: the hand's clearances to it are infinite in the planner and null in
// result.json. Before, result.json's finiteness check took them for a bug (exit 3), and the
// dino with the defaults ended there.
TEST(Cli, ViewsWithoutATableGiveNullTableClearances) {
  const std::string dir = testing::TempDir("cli_no_table");
  ASSERT_EQ(RunCli("render --object sphere --num-views 8 --out " + dir + "/scene").code, 0);
  std::string yaml = Slurp(dir + "/scene/views.yaml");
  const size_t at = yaml.find("support_plane:");
  ASSERT_NE(at, std::string::npos);
  yaml.erase(at, yaml.find('\n', at) + 1 - at);
  std::ofstream(dir + "/scene/views.yaml") << yaml;
  const Outcome o =
      RunCli("plan --views " + dir + "/scene --hand radial3 --fingers 3 --out " + dir + "/p");
  ASSERT_EQ(o.code, 0) << o.out;
  EXPECT_NE(o.out.find(", no table,"), std::string::npos) << o.out;
  const nlohmann::json r = nlohmann::json::parse(Slurp(dir + "/p/result.json"));
  const nlohmann::json& h = r["grasp"]["hand"];
  EXPECT_TRUE(h["min_table_clearance_m"].is_null());
  for (const auto& f : h["fingers"]) {
    EXPECT_TRUE(f["table_clearance_m"].is_null());
    EXPECT_GT(f["palm_distance_m"].get<double>(), 0);  // a palm box is there: a number
  }
}

// The paper's equations taken literally diverge (docs/reconstruction.md): a valid choice that
// ends without a grasp, so exit 1 with result.json saying so (it was exit 2, an input error),
// the surface kept the last one inside the bound, every number in result.json finite.
TEST(Cli, TheLiteralEquationsDivergeAndTheRunSaysSoWithExitOne) {
  const std::string dir = testing::TempDir("cli_literal");
  const Outcome o = RunCli(
      // One planner iteration per snapshot and no dense hull: the planner, which takes every
      // snapshot of the surface flying apart, and the hull are most of this run's time (3.0 ->
      // 1.7 s in release, more under the sanitizers); the reconstruction does not depend on them.
      "run -q --object sphere --num-views 8 --points 500 --literal --hand radial3 "
      "--snapshot-iterations 1 --no-dense-hull --out " +
      dir + "/r");
  EXPECT_EQ(o.code, 1) << o.out;
  EXPECT_EQ(Lines(o.out), 1) << o.out;
  const nlohmann::json r = nlohmann::json::parse(Slurp(dir + "/r/result.json"));
  EXPECT_EQ(r["status"].get<std::string>().rfind("reconstruction diverged: the surface diverged "
                                                 "at step ",
                                                 0),
            0u)
      << r["status"];
  EXPECT_EQ(r["reconstruction"]["status"], "diverged");
  EXPECT_EQ(r["reconstruction"]["converged"], false);
  EXPECT_FALSE(r.contains("grasp"));
  EXPECT_FALSE(r.contains("trajectory"));
  // The kept surface: within 100 preshape semi-axes of the centroid (about 7.5 m here).
  const mesh::TriangleMesh kept = mesh::LoadMesh(dir + "/r/reconstruction.ply");
  ASSERT_FALSE(kept.vertices.empty());
  for (const auto& x : kept.vertices) ASSERT_LT(x.norm(), 10.0);
}

TEST(Cli, AnUnreachableGraspExitsOneWithAResultThatSaysWhy) {
  const std::string dir = testing::TempDir("cli_unreachable");
  const Outcome o = RunCli(
      "plan --object box --size 0.4 --hand radial3 --fingers 3 --no-fallback --out " + dir + "/p");
  EXPECT_EQ(o.code, 1) << o.out;
  const nlohmann::json r = nlohmann::json::parse(Slurp(dir + "/p/result.json"));
  EXPECT_NE(r["status"].get<std::string>().find("no grasp found"), std::string::npos)
      << r["status"];
  EXPECT_EQ(r["grasp"]["status"], "no reachable initial configuration");
}

TEST(Cli, RunBadOptionsExitTwo) {
  const std::string dir = testing::TempDir("cli_run_bad");
  const Outcome o = RunCli("run --object sphere --max-speed -1 --out " + dir + "/r");
  EXPECT_EQ(o.code, 2);
  EXPECT_NE(o.out.find("max_speed = -1: must be > 0 m/s"), std::string::npos) << o.out;
  EXPECT_FALSE(fs::exists(dir + "/r/result.json"));
}

TEST(Cli, EvalWritesATableAndASummary) {
  const std::string dir = testing::TempDir("cli_eval");
  const Outcome o = RunCli("eval --objects sphere --hands radial3 --out " + dir + "/e");
  ASSERT_EQ(o.code, 0) << o.out;
  const std::string csv = Slurp(dir + "/e/eval.csv");
  EXPECT_EQ(csv.rfind("object,hand,fingers,status", 0), 0u);
  EXPECT_NE(csv.find("\nsphere,radial3,3,\"ok\","), std::string::npos) << csv;
  const std::string md = Slurp(dir + "/e/eval.md");
  EXPECT_NE(md.find("| sphere | radial3 | 3 | ok |"), std::string::npos) << md;
  EXPECT_NE(md.find("1 of 1 cases (100 %)"), std::string::npos) << md;  // the sphere closes
  // Every finger's guarded close meets the sphere (closes_on_nothing and the summary say 0), no
  // simulation without --physics, and the grasp uses the 3 fingers asked for (fingers_used).
  EXPECT_NE(csv.find("closes_on_nothing,physics,fingers_used\n"), std::string::npos) << csv;
  EXPECT_EQ(csv.substr(csv.size() - 6), ",0,,3\n") << csv;
  EXPECT_NE(md.find("a finger closing on nothing (to the end of its guarded close): 0."),
            std::string::npos)
      << md;
  EXPECT_TRUE(fs::exists(dir + "/e/sphere-radial3-3/result.json"));
  EXPECT_NE(o.out.find("[1/1] sphere, radial3, 3 fingers"), std::string::npos) << o.out;
}

// run --physics simulates the grasp on the true sphere (result.json's physics block, the
// figure); simulate on the folder gives the same verdict from its files and writes physics.json;
// eval --physics adds the column and the summary's rate.
TEST(Cli, PhysicsSaysWhetherTheGraspHolds) {
  const std::string dir = testing::TempDir("cli_physics");
  const Outcome o = RunCli(
      "run --object sphere --num-views 8 --hand radial3 --fingers 3 "
      "--physics --out " +
      dir + "/r");
  ASSERT_EQ(o.code, 0) << o.out;
  const nlohmann::json r = nlohmann::json::parse(Slurp(dir + "/r/result.json"));
  const nlohmann::json& p = r["physics"];
  EXPECT_EQ(p["success"], true) << p.dump();
  EXPECT_EQ(p["object"], "true object");
  EXPECT_EQ(p["model"], "fingertips");
  EXPECT_EQ(p["mu"], 0.5);
  EXPECT_EQ(p["mass_kg"], 0.1);
  ASSERT_EQ(p["directions"].size(), 6u);
  for (const auto& d : p["directions"]) {
    EXPECT_LT(d["translation_m"].get<double>(), 0.02) << d.dump();
    EXPECT_LT(d["rotation_deg"].get<double>(), 15.0) << d.dump();
  }
  EXPECT_LE(p["initial_penetration_m"].get<double>(), 0.003);
  EXPECT_TRUE(r["timing_ms"].contains("physics"));
  EXPECT_TRUE(fs::exists(dir + "/r/fig_physics.png"));
  EXPECT_NE(o.out.find("physics (fingertips, true object, mu 0.5, 0.1 kg"), std::string::npos)
      << o.out;
  const Outcome s = RunCli("simulate " + dir + "/r");
  ASSERT_EQ(s.code, 0) << s.out;
  const nlohmann::json q = nlohmann::json::parse(Slurp(dir + "/r/physics.json"));
  EXPECT_EQ(q["success"], true);
  EXPECT_EQ(q["verdict"], "held");
  // The mesh read back from object.ply (single precision) moves the numbers by a hair only.
  for (size_t k = 0; k < 6; ++k)
    EXPECT_NEAR(q["directions"][k]["translation_m"].get<double>(),
                p["directions"][k]["translation_m"].get<double>(), 1e-3);
  // The whole hand: its URDF geometry closing along the planned paths onto the sphere.
  const Outcome full = RunCli("simulate " + dir + "/r --hand-model full");
  ASSERT_EQ(full.code, 0) << full.out;
  const nlohmann::json h = nlohmann::json::parse(Slurp(dir + "/r/physics.json"));
  EXPECT_EQ(h["model"], "full");
  EXPECT_EQ(h["verdict"], "held") << h.dump();
  ASSERT_EQ(h["touched"].size(), 3u);
  for (const auto& t : h["touched"]) EXPECT_NE(t.get<std::string>(), "");
  EXPECT_NE(full.out.find("finger 0 met the object with the link after joint"), std::string::npos)
      << full.out;
  // Another hand than the one the run planned with is refused.
  const Outcome other = RunCli("simulate " + dir + "/r --hand-model full --hand radial4");
  EXPECT_EQ(other.code, 2);
  EXPECT_NE(other.out.find("grasp.hand.name = radial3: the run was planned with another hand"),
            std::string::npos)
      << other.out;
  const Outcome e = RunCli(
      "eval --objects sphere --hands radial3 --no-oracle --no-dense-hull "
      "--physics --out " +
      dir + "/e");
  ASSERT_EQ(e.code, 0) << e.out;
  const std::string csv = Slurp(dir + "/e/eval.csv");
  EXPECT_EQ(csv.substr(csv.size() - 8), ",held,3\n") << csv;
  // --no-dense-hull: no hull column (hull_mean_px, the 14th), the true surface's distance kept.
  {
    std::vector<std::string> fields;
    std::stringstream row(csv.substr(csv.find('\n') + 1));
    for (std::string x; std::getline(row, x, ',');) fields.push_back(x);
    ASSERT_GE(fields.size(), 15u) << csv;
    EXPECT_EQ(fields[13], "") << csv;
    EXPECT_NE(fields[14], "") << csv;
    const auto j = nlohmann::json::parse(Slurp(dir + "/e/sphere-radial3-3/result.json"));
    EXPECT_FALSE(j["evaluation"]["reconstruction"].contains("dense_hull")) << j.dump();
  }
  EXPECT_NE(Slurp(dir + "/e/eval.md").find("held in 1 of 1 cases (100 %)"), std::string::npos);
}

TEST(Cli, SimulateBadInputExitsTwoNamingTheFile) {
  const std::string dir = testing::TempDir("cli_simulate_bad");
  Outcome o = RunCli("simulate " + dir + "/none");
  EXPECT_EQ(o.code, 2);
  EXPECT_NE(o.out.find(dir + "/none/result.json: no such file"), std::string::npos) << o.out;
  EXPECT_EQ(Lines(o.out), 1) << o.out;
  fs::create_directories(dir + "/bad");
  std::ofstream(dir + "/bad/result.json") << "{ not json";
  o = RunCli("simulate " + dir + "/bad");
  EXPECT_EQ(o.code, 2);
  EXPECT_NE(o.out.find(dir + "/bad/result.json: json"), std::string::npos) << o.out;
  std::ofstream(dir + "/bad/result.json") << R"({"format": "visgrasp.result/1"})";
  o = RunCli("simulate " + dir + "/bad");
  EXPECT_EQ(o.code, 2);
  EXPECT_NE(o.out.find("grasp = missing: the run has no planned grasp"), std::string::npos)
      << o.out;
  std::ofstream(dir + "/bad/result.json")
      << R"({"grasp": {"contacts": [{"position": [0, 0], "normal": [1, 0, 0]}]}})";
  o = RunCli("simulate " + dir + "/bad");
  EXPECT_EQ(o.code, 2);
  EXPECT_NE(o.out.find("contacts[0].position = [0,0]: expected [x, y, z]"), std::string::npos)
      << o.out;
  std::ofstream(dir + "/bad/result.json")
      << R"({"grasp": {"contacts": [{"position": [0, 0, 0], "normal": [1, 0, 0]}]}})";
  o = RunCli("simulate " + dir + "/bad");
  EXPECT_EQ(o.code, 2);
  EXPECT_NE(o.out.find(dir + "/bad/reconstruction.ply: no such file"), std::string::npos) << o.out;
  o = RunCli("simulate " + dir + "/bad --hand-model full");
  EXPECT_EQ(o.code, 2);
  EXPECT_NE(o.out.find("grasp.hand = missing: the full hand model needs the plan's hand check"),
            std::string::npos)
      << o.out;
  o = RunCli("simulate " + dir + "/bad --object-mass -1");
  EXPECT_EQ(o.code, 2) << o.out;
}

TEST(Cli, AMinimumOvershootBeyondTheGuardedCloseIsExitTwo) {
  const std::string dir = testing::TempDir("cli_overshoot");
  const Outcome o = RunCli(
      "plan --object sphere --hand radial3 --fingers 3 --guard-overshoot 0.01 "
      "--min-overshoot 0.02 --out " +
      dir + "/p");
  EXPECT_EQ(o.code, 2) << o.out;
  EXPECT_NE(o.out.find("min_overshoot = 0.02: must be in [0, guard_overshoot] m"),
            std::string::npos)
      << o.out;
  EXPECT_FALSE(fs::exists(dir + "/p/result.json"));
}

TEST(Cli, EvalBadInputExitsTwoBeforeAnyWork) {
  const std::string dir = testing::TempDir("cli_eval_bad");
  const Outcome a = RunCli("eval --objects sphere,nothing --hands radial3 --out " + dir + "/e");
  EXPECT_EQ(a.code, 2);
  EXPECT_NE(a.out.find("nothing: no such procedural object or mesh file"), std::string::npos)
      << a.out;
  const Outcome b = RunCli("eval --objects sphere --hands nohand --out " + dir + "/e");
  EXPECT_EQ(b.code, 2);
  EXPECT_FALSE(fs::exists(dir + "/e/eval.csv"));
}

TEST(Cli, ConfigFileGivesOptionsThatFlagsOverride) {
  const std::string dir = testing::TempDir("cli_config");
  {
    std::ofstream c(dir + "/run.yaml");
    c << "# a run's options\nobject: sphere\nhand: radial3\nfingers: 3\nserial: true\n"
         "max-speed: 0.05\nno-figures: true\n";
  }
  const Outcome a = RunCli("run --config " + dir + "/run.yaml --out " + dir + "/a");
  ASSERT_EQ(a.code, 0) << a.out;
  const nlohmann::json ra = nlohmann::json::parse(Slurp(dir + "/a/result.json"));
  EXPECT_EQ(ra["grasp"]["hand"]["name"], "radial3");
  EXPECT_EQ(ra["grasp"]["fingers"], 3);
  EXPECT_FALSE(fs::exists(dir + "/a/fig_grasp.png"));  // no-figures: true
  // The command line's --max-speed wins over the file's: a faster trajectory.
  const Outcome b = RunCli("run --config " + dir + "/run.yaml --max-speed 0.2 --out " + dir + "/b");
  ASSERT_EQ(b.code, 0) << b.out;
  const nlohmann::json rb = nlohmann::json::parse(Slurp(dir + "/b/result.json"));
  EXPECT_LT(rb["trajectory"]["duration_s"].get<double>(),
            ra["trajectory"]["duration_s"].get<double>());
}

TEST(Cli, BadConfigFilesExitTwoNamingTheFile) {
  const std::string dir = testing::TempDir("cli_config_bad");
  {
    std::ofstream(dir + "/broken.yaml") << "object: [1\n";
    std::ofstream(dir + "/nested.yaml") << "hand:\n  a: 1\n";
    std::ofstream(dir + "/unknown.yaml") << "object: sphere\nfingerz: 3\n";
    std::ofstream(dir + "/value.yaml") << "object: sphere\nfingers: three\n";
  }
  const struct {
    std::string file, message;
  } cases[] = {
      {dir + "/broken.yaml", dir + "/broken.yaml: yaml = line 2"},
      {dir + "/nested.yaml", dir + "/nested.yaml: hand = a map"},
      {dir + "/missing.yaml", dir + "/missing.yaml: no such config file"},
      // Options CLI11 refuses: the message still names the file and the key.
      {dir + "/unknown.yaml", dir + "/unknown.yaml: fingerz: "},
      {dir + "/value.yaml", dir + "/value.yaml: fingers: "},
  };
  for (const auto& c : cases) {
    const Outcome o = RunCli("run --config " + c.file + " --out " + dir + "/o");
    EXPECT_EQ(o.code, 2) << c.file;
    EXPECT_NE(o.out.find(c.message), std::string::npos) << o.out;
  }
  EXPECT_FALSE(fs::exists(dir + "/o/result.json"));
}

// visgrasp view of a plan (no trajectory: the hand drawn once, at the grasp): the page's files,
// and scene.js's hand placed as the plan's check places it: each finger at its contact
// (closing.q_contact), so each contact is the centre of a tip sphere (radial3's tip point), to
// the contact's IK residual (0.1 mm) and the page's rounding (0.01 mm).
TEST(Cli, ViewWritesThePageOfAPlanAndBadRunFoldersExitTwo) {
  const std::string dir = testing::TempDir("cli_view");
  const Outcome plan =
      RunCli("plan --object sphere --num-views 6 --hand radial3 --quiet --out " + dir + "/p");
  ASSERT_EQ(plan.code, 0) << plan.out;
  const Outcome view = RunCli("view " + dir + "/p");
  ASSERT_EQ(view.code, 0) << view.out;
  EXPECT_NE(view.out.find("hand 13 pieces over 1 frame, 6 cameras"), std::string::npos) << view.out;
  for (const char* f : {"index.html", "viewer.js", "three.min.js", "scene.js"})
    EXPECT_TRUE(fs::is_regular_file(dir + "/p/viewer/" + f)) << f;
  const std::string script = Slurp(dir + "/p/viewer/scene.js");
  const std::string prefix = "window.visgraspScene = ";
  ASSERT_EQ(script.rfind(prefix, 0), 0u);
  const nlohmann::json s =
      nlohmann::json::parse(script.substr(prefix.size(), script.size() - prefix.size() - 2));
  const nlohmann::json r = nlohmann::json::parse(Slurp(dir + "/p/result.json"));
  EXPECT_EQ(s["format"], "visgrasp.viewer/1");
  EXPECT_EQ(s["cameras"].size(), 6u);
  EXPECT_EQ(s["hand"]["frames"].size(), 1u);
  EXPECT_TRUE(s["object"].is_object());
  const auto& pieces = s["hand"]["pieces"];
  const auto& m = s["hand"]["frames"][0]["m"];
  ASSERT_EQ(m.size(), 12 * pieces.size());
  const auto& contacts = r["grasp"]["contacts"];
  for (size_t c = 0; c < contacts.size(); ++c) {
    const Eigen::Vector3d p(contacts[c]["position"][0], contacts[c]["position"][1],
                            contacts[c]["position"][2]);
    double nearest = 1e9;  // the nearest piece's centroid (a sphere's centre)
    for (size_t k = 0; k < pieces.size(); ++k) {
      Eigen::Matrix<double, 3, 4> T;
      for (int i = 0; i < 12; ++i) T(i / 4, i % 4) = m[12 * k + static_cast<size_t>(i)];
      const auto& v = pieces[k]["positions"];
      Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
      for (size_t i = 0; i + 2 < v.size(); i += 3)
        centroid += Eigen::Vector3d(v[i], v[i + 1], v[i + 2]);
      centroid /= static_cast<double>(v.size() / 3);
      nearest = std::min(nearest, (T * centroid.homogeneous() - p).norm());
    }
    EXPECT_LT(nearest, 1e-4 + 1e-5) << "contact " << c;
  }

  // The GLB scene reads back (assimp, every node's transform applied): its bounding box is the
  // union of the object's, the final surface's and the hand's at the grasp, turned y up ((x, y,
  // z) -> (x, z, -y)), to float precision; the 3 mm contact spheres may add up to 3 mm.
  const Outcome glb = RunCli("view " + dir + "/p --glb " + dir + "/p/scene.glb --quiet");
  ASSERT_EQ(glb.code, 0) << glb.out;
  {
    const mesh::TriangleMesh back = mesh::LoadMesh(dir + "/p/scene.glb");
    const mesh::Box box = mesh::BoundingBox(back);
    Eigen::AlignedBox3d inner, outer;
    auto add = [&](const nlohmann::json& pos, const Eigen::Matrix<double, 3, 4>& T) {
      for (size_t i = 0; i + 2 < pos.size(); i += 3)
        inner.extend(T * Eigen::Vector4d(pos[i], pos[i + 1], pos[i + 2], 1));
    };
    Eigen::Matrix<double, 3, 4> I = Eigen::Matrix<double, 3, 4>::Identity();
    add(s["object"]["positions"], I);
    add(s["reconstruction"].back()["positions"], I);
    for (size_t k = 0; k < pieces.size(); ++k) {
      Eigen::Matrix<double, 3, 4> T;
      for (int i = 0; i < 12; ++i)
        T(i / 4, i % 4) = s["hand"]["at_grasp"][12 * k + static_cast<size_t>(i)];
      add(pieces[k]["positions"], T);
    }
    outer = inner;
    for (const auto& c : contacts) {
      const Eigen::Vector3d p(c["position"][0], c["position"][1], c["position"][2]);
      outer.extend(p + Eigen::Vector3d::Constant(0.003));
      outer.extend(p - Eigen::Vector3d::Constant(0.003));
    }
    // Turned y up, a box's min and max corners swap along the new z.
    const Eigen::Vector3d in_min(inner.min().x(), inner.min().z(), -inner.max().y());
    const Eigen::Vector3d in_max(inner.max().x(), inner.max().z(), -inner.min().y());
    const Eigen::Vector3d out_min(outer.min().x(), outer.min().z(), -outer.max().y());
    const Eigen::Vector3d out_max(outer.max().x(), outer.max().z(), -outer.min().y());
    for (int k = 0; k < 3; ++k) {
      EXPECT_LE(box.min[k], in_min[k] + 1e-6) << k;
      EXPECT_GE(box.min[k], out_min[k] - 1e-6) << k;
      EXPECT_GE(box.max[k], in_max[k] - 1e-6) << k;
      EXPECT_LE(box.max[k], out_max[k] + 1e-6) << k;
    }
  }

  // Bad run folders: one line naming the file, exit 2, no viewer folder.
  fs::create_directories(dir + "/empty");
  fs::create_directories(dir + "/corrupt");
  { std::ofstream(dir + "/corrupt/result.json") << "{\"format\": \"visgrasp.result/1\", "; }
  fs::create_directories(dir + "/nohand");
  {
    nlohmann::json j = r;
    j["grasp"]["hand"]["urdf"] = dir + "/gone.urdf";
    j["files"].erase("snapshots");
    std::ofstream(dir + "/nohand/result.json") << j.dump();
    fs::copy(dir + "/p/reconstruction.ply", dir + "/nohand/reconstruction.ply");
    fs::copy(dir + "/p/object.ply", dir + "/nohand/object.ply");
  }
  struct Case {
    std::string args, expect, folder;
  };
  const Case cases[] = {
      {"view " + dir + "/empty", dir + "/empty/result.json: no such file", dir + "/empty"},
      {"view " + dir + "/corrupt", dir + "/corrupt/result.json", dir + "/corrupt"},
      {"view " + dir + "/nohand", dir + "/gone.urdf", dir + "/nohand"},
      {"view " + dir + "/p --serve 70000", "--serve", ""},
  };
  for (const Case& c : cases) {
    const Outcome o = RunCli(c.args);
    EXPECT_EQ(o.code, 2) << c.args << "\n" << o.out;
    EXPECT_EQ(Lines(o.out), 1) << c.args << "\n" << o.out;
    EXPECT_NE(o.out.find(c.expect), std::string::npos) << c.args << "\n" << o.out;
    if (!c.folder.empty()) EXPECT_FALSE(fs::exists(c.folder + "/viewer")) << c.args;
  }
}

}  // namespace
}  // namespace visgrasp
