#include "visgrasp/camera/view_set.hpp"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "test_support.hpp"
#include "visgrasp/core/error.hpp"

namespace visgrasp::camera {
namespace {

namespace fs = std::filesystem;

std::string Slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

void Write(const std::string& path, const std::string& text) { std::ofstream(path) << text; }

ViewSet SmallSet() {
  ViewSet set;
  set.support_plane = Eigen::Vector4d(0, 0, 1, 0);
  for (int i = 0; i < 3; ++i) {
    View v;
    v.name = "cam" + std::to_string(i);
    Camera& c = v.camera;
    c.width = 64;
    c.height = 48;
    c.K << 50.123456789012345 + i, 0.1, 31.7, 0, 51.98765432109876, 23.3, 0, 0, 1;
    c.distortion << -0.1 / 3, 0.01 * i, 1e-4, -2e-4, 1.0 / 7;
    c.T_world_cam = LookAt({0.3 * std::cos(i), 0.3 * std::sin(i), 0.2 + 0.01 * i}, {0, 0, 0.05});
    v.mask = core::Image(64, 48, 1, 0);
    for (int u = 20; u < 40; ++u) v.mask.at(u, 20 + i) = 255;
    v.image = core::Image(64, 48, 3, 17);
    set.views.push_back(v);
  }
  return set;
}

TEST(ViewSet, RoundTripsExactly) {
  const std::string dir = testing::TempDir("views_roundtrip");
  const ViewSet set = SmallSet();
  WriteViewSet(dir, set);
  const ViewSet back = ReadViewSet(dir);
  ASSERT_EQ(back.size(), set.size());
  ASSERT_TRUE(back.support_plane.has_value());
  EXPECT_EQ(*back.support_plane, *set.support_plane);
  for (size_t i = 0; i < set.size(); ++i) {
    const Camera &a = set.views[i].camera, &b = back.views[i].camera;
    EXPECT_EQ(back.views[i].name, set.views[i].name);
    EXPECT_EQ(a.width, b.width);
    EXPECT_EQ(a.height, b.height);
    EXPECT_EQ(a.K, b.K);  // bit-exact
    EXPECT_EQ(a.distortion, b.distortion);
    EXPECT_EQ(a.T_world_cam.translation, b.T_world_cam.translation);
    EXPECT_EQ(a.T_world_cam.rotation.coeffs(), b.T_world_cam.rotation.coeffs());
    EXPECT_EQ(set.views[i].mask.pixels, back.views[i].mask.pixels);
    EXPECT_EQ(set.views[i].image.pixels, back.views[i].image.pixels);
  }
  // Writing what was read gives the same file, byte for byte.
  const std::string dir2 = testing::TempDir("views_roundtrip2");
  WriteViewSet(dir2, back);
  EXPECT_EQ(Slurp(dir + "/views.yaml"), Slurp(dir2 + "/views.yaml"));
}

std::string ErrorOf(const std::string& path) {
  try {
    ReadViewSet(path);
  } catch (const core::Error& e) {
    return e.what();
  }
  return "no error";
}

TEST(ViewSet, BadInputNamesTheFileAndTheProblem) {
  const std::string dir = testing::TempDir("views_bad");
  WriteViewSet(dir, SmallSet());
  const std::string good = Slurp(dir + "/views.yaml");
  const std::string yaml = dir + "/views.yaml";

  EXPECT_EQ(ErrorOf(dir + "/nothing_here"), dir + "/nothing_here: no such file or folder");

  Write(yaml, "format: visgrasp.views\nversion: 1\nviews: [ {name: a, \n");
  EXPECT_NE(ErrorOf(dir).find(yaml + ": malformed YAML at line"), std::string::npos)
      << ErrorOf(dir);

  std::string s = good;
  s.replace(s.find("K: ["), 4, "K: [1, ");
  Write(yaml, s);
  EXPECT_EQ(ErrorOf(dir), yaml + ": views[0].K = 10 numbers: wrong size: expected 9");

  s = good;
  s.replace(s.find("K: [") + 4, s.find(',', s.find("K: [")) - s.find("K: [") - 4, "-50");
  Write(yaml, s);
  EXPECT_EQ(ErrorOf(dir), yaml + ": views[0].K.fx = -50: focal length must be > 0 pixels");

  s = good;
  s.replace(s.find("width: 64"), 9, "width: 65");
  Write(yaml, s);
  EXPECT_EQ(ErrorOf(dir), yaml + ": views[0].image = " + dir +
                              "/images/cam0.png (64x48): image "
                              "size disagrees with the calibration 65x48");

  s = good;
  s.replace(s.find("images/cam1.png"), 15, "images/gone.png");
  Write(yaml, s);
  EXPECT_EQ(ErrorOf(dir), dir + "/images/gone.png: no such image file");

  // Two views wrong: the first in order is named, however many threads decode the images (view
  // 1's missing image before view 2's bad focal length; view 0's bad focal length before view
  // 2's missing image).
  for (const int threads : {1, 2, 3}) {
    ReadViewsOptions o;
    o.threads = threads;
    std::string two = good;
    two.replace(two.find("images/cam1.png"), 15, "images/gone.png");
    const size_t k2 = two.find("K: [", two.find("images/cam2.png"));
    two.replace(k2 + 4, two.find(',', k2) - k2 - 4, "-50");
    Write(yaml, two);
    std::string message;
    try {
      ReadViewSet(dir, o);
    } catch (const core::Error& e) {
      message = e.what();
    }
    EXPECT_EQ(message, dir + "/images/gone.png: no such image file") << threads << " threads";
    two = good;
    const size_t k1 = two.find("K: [", two.find("images/cam0.png"));
    two.replace(k1 + 4, two.find(',', k1) - k1 - 4, "-50");
    two.replace(two.find("images/cam2.png"), 15, "images/gone.png");
    Write(yaml, two);
    message.clear();
    try {
      ReadViewSet(dir, o);
    } catch (const core::Error& e) {
      message = e.what();
    }
    EXPECT_NE(message.find(": focal length must be > 0 pixels"), std::string::npos)
        << threads << " threads: " << message;
  }

  s = good;
  s.replace(s.find("format: visgrasp.views"), 22, "format: something.else");
  Write(yaml, s);
  EXPECT_EQ(ErrorOf(dir), yaml + ": format = something.else: expected visgrasp.views");
}

TEST(Intrinsics, ReadsRosCameraInfoYaml) {
  const std::string dir = testing::TempDir("ros");
  Write(dir + "/cam.yaml", R"(image_width: 640
image_height: 480
camera_name: webcam
camera_matrix:
  rows: 3
  cols: 3
  data: [551.2, 0, 320.5, 0, 552.7, 240.25, 0, 0, 1]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.21, 0.04, 0.001, -0.002, 0.0]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
projection_matrix:
  rows: 3
  cols: 4
  data: [551.2, 0, 320.5, 0, 0, 552.7, 240.25, 0, 0, 0, 1, 0]
)");
  const Intrinsics in = ReadIntrinsicsYaml(dir + "/cam.yaml");
  EXPECT_EQ(in.width, 640);
  EXPECT_EQ(in.height, 480);
  EXPECT_EQ(in.K(0, 0), 551.2);
  EXPECT_EQ(in.K(1, 1), 552.7);
  EXPECT_EQ(in.K(0, 2), 320.5);
  EXPECT_EQ(in.K(1, 2), 240.25);
  EXPECT_EQ(in.distortion[0], -0.21);
  EXPECT_EQ(in.distortion[3], -0.002);
}

TEST(Intrinsics, ReadsOpenCvFileStorageYaml) {
  const std::string dir = testing::TempDir("ocv");
  Write(dir + "/cam.yml", R"(%YAML:1.0
---
image_width: 800
image_height: 600
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 6.1e+02, 0., 4.0e+02, 0., 6.2e+02, 3.0e+02, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 5
   cols: 1
   dt: d
   data: [ -0.1, 0.02, 0., 0., 0.003 ]
)");
  const Intrinsics in = ReadIntrinsicsYaml(dir + "/cam.yml");
  EXPECT_EQ(in.width, 800);
  EXPECT_EQ(in.K(0, 0), 610.0);
  EXPECT_EQ(in.K(1, 2), 300.0);
  EXPECT_EQ(in.distortion[4], 0.003);
}

// Found by fuzz_calibration: a matrix map's declared shape was checked only against its own
// data, so a 1 x 5 camera_matrix was read as 3 x 3, past its end; rows x cols could overflow.
TEST(Intrinsics, AMatrixOfTheWrongDeclaredShapeIsNamed) {
  const std::string dir = testing::TempDir("ocv_shape");
  const std::string head = "image_width: 640\nimage_height: 480\n";
  Write(dir + "/k.yml", head + "camera_matrix: {rows: 1, cols: 5, data: [1, 0, 0, 0, 0]}\n");
  try {
    ReadIntrinsicsYaml(dir + "/k.yml");
    ADD_FAILURE() << "a 1 x 5 camera matrix was accepted";
  } catch (const core::Error& e) {
    EXPECT_EQ(e.field(), "camera_matrix");
    EXPECT_EQ(e.value(), "1x5");
  }
  Write(dir + "/d.yml", head +
                            "camera_matrix: [500, 0, 320, 0, 500, 240, 0, 0, 1]\n"
                            "distortion_coefficients: {rows: 65536, cols: 65536, data: [0]}\n");
  try {
    ReadIntrinsicsYaml(dir + "/d.yml");
    ADD_FAILURE() << "a 65536 x 65536 distortion was accepted";
  } catch (const core::Error& e) {
    EXPECT_EQ(e.field(), "distortion_coefficients");
  }
}

TEST(Intrinsics, ViewsYamlCanReferToACalibrationFile) {
  const std::string dir = testing::TempDir("views_intr");
  ViewSet set = SmallSet();
  set.views.resize(1);
  set.views[0].image = core::Image();
  WriteViewSet(dir, set);
  Write(dir + "/cam.yaml",
        "image_width: 64\nimage_height: 48\ncamera_matrix: {rows: 3, cols: 3, "
        "data: [40, 0, 32, 0, 41, 24, 0, 0, 1]}\n");
  std::string s = Slurp(dir + "/views.yaml");
  const size_t a = s.find("    width:"), b = s.find("    T_world_cam:");
  s.replace(a, b - a, "    intrinsics: cam.yaml\n");
  Write(dir + "/views.yaml", s);
  const ViewSet back = ReadViewSet(dir);
  EXPECT_EQ(back.views[0].camera.K(0, 0), 40.0);
  EXPECT_EQ(back.views[0].camera.K(1, 1), 41.0);
  EXPECT_TRUE(back.views[0].camera.distortion.isZero(0));
}

TEST(Intrinsics, WrongMatrixSizeIsNamed) {
  const std::string dir = testing::TempDir("ros_bad");
  Write(dir + "/cam.yaml",
        "image_width: 64\nimage_height: 48\ncamera_matrix: {rows: 3, cols: 3, "
        "data: [40, 0, 32, 0, 41, 24, 0, 0]}\n");
  VISGRASP_EXPECT_THROW_MESSAGE(
      ReadIntrinsicsYaml(dir + "/cam.yaml"),
      dir + "/cam.yaml: camera_matrix.data = 8 numbers: wrong size: expected 9");
}

TEST(Middlebury, DinoReadsAndItsBoundingBoxProjectsOntoTheObject) {
  VISGRASP_REQUIRE_SHARED("views/dinoSparseRing/dinoSR_par.txt");
  const ViewSet set = ReadViewSet(testing::SharedData("views/dinoSparseRing"));
  ASSERT_EQ(set.size(), 16u);
  EXPECT_FALSE(set.support_plane.has_value());
  // The published (tight) bounding box of the dino, from its README.
  const Eigen::Vector3d lo(-0.061897, -0.018874, -0.057845), hi(0.010897, 0.068227, 0.015495);
  const Eigen::Vector3d centre = 0.5 * (lo + hi);
  for (const View& v : set.views) {
    ASSERT_EQ(v.camera.width, 640);
    ASSERT_EQ(v.camera.height, 480);
    ASSERT_EQ(v.image.channels, 3);
    // Bounding box of the pixels brighter than 0.19 (the README's threshold).
    int u0 = 640, u1 = -1, v0 = 480, v1 = -1;
    for (int y = 0; y < 480; ++y) {
      for (int x = 0; x < 640; ++x) {
        const int m = std::max({v.image.at(x, y, 0), v.image.at(x, y, 1), v.image.at(x, y, 2)});
        if (m > 0.19 * 255) {
          u0 = std::min(u0, x), u1 = std::max(u1, x), v0 = std::min(v0, y), v1 = std::max(v1, y);
        }
      }
    }
    Eigen::Vector2d uv;
    ASSERT_TRUE(v.camera.Project(centre, &uv)) << v.name;
    EXPECT_GE(uv.x(), 0) << v.name;
    EXPECT_LE(uv.x(), 639) << v.name;
    EXPECT_GE(uv.y(), 0) << v.name;
    EXPECT_LE(uv.y(), 479) << v.name;
    EXPECT_GE(uv.x(), u0) << v.name;
    EXPECT_LE(uv.x(), u1) << v.name;
    EXPECT_GE(uv.y(), v0) << v.name;
    EXPECT_LE(uv.y(), v1) << v.name;
  }
}

TEST(Middlebury, MalformedLineIsNamed) {
  const std::string dir = testing::TempDir("mb_bad");
  Write(dir + "/x_par.txt", "1\nimg.png 1 2 3\n");
  EXPECT_EQ(ErrorOf(dir), dir +
                              "/x_par.txt: line 2: expected 'imgname k11..k33 r11..r33 t1 t2 t3' "
                              "(21 numbers)");
}

// COLMAP's models have no skew; one camera of each model we write: PINHOLE, OPENCV (k3 = 0),
// FULL_OPENCV.
ViewSet ColmapSet() {
  ViewSet set = SmallSet();
  set.support_plane.reset();
  for (auto& v : set.views) {
    v.camera.K(0, 1) = 0;
    v.mask = core::Image();
  }
  set.views[0].camera.distortion.setZero();
  set.views[1].camera.distortion[4] = 0;
  return set;
}

void ExpectSameCameras(const ViewSet& a, const ViewSet& b, double tolerance) {
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    const Camera &x = a.views[i].camera, &y = b.views[i].camera;
    EXPECT_EQ(a.views[i].name, b.views[i].name);
    EXPECT_EQ(x.width, y.width);
    EXPECT_EQ(x.height, y.height);
    EXPECT_LE((x.K - y.K).cwiseAbs().maxCoeff(), tolerance) << i;
    EXPECT_EQ(x.distortion, y.distortion) << i;
    EXPECT_LE((x.T_world_cam.translation - y.T_world_cam.translation).norm(), tolerance) << i;
    EXPECT_LE(x.T_world_cam.rotation.angularDistance(y.T_world_cam.rotation), tolerance) << i;
  }
}

// Our COLMAP text model reads back: the principal point moved by +0.5 and back (1 ulp at most of
// a few hundred pixels), the pose inverted twice (1e-15 of a 0.3 m pose), distortion exact.
TEST(Colmap, TextModelRoundTrips) {
  const std::string dir = testing::TempDir("colmap_rt");
  const ViewSet set = ColmapSet();
  WriteViewSet(dir, set);  // images/cam0.png ...
  WriteColmapText(dir + "/sparse/0", ReadViewSet(dir));
  EXPECT_NE(Slurp(dir + "/sparse/0/cameras.txt").find("1 PINHOLE 64 48"), std::string::npos);
  EXPECT_NE(Slurp(dir + "/sparse/0/cameras.txt").find("2 OPENCV 64 48"), std::string::npos);
  EXPECT_NE(Slurp(dir + "/sparse/0/cameras.txt").find("3 FULL_OPENCV 64 48"), std::string::npos);
  const ViewSet back = ReadViewSet(dir + "/sparse/0");  // images found in ../../images
  ExpectSameCameras(set, back, 1e-12);
  EXPECT_EQ(back.views[2].image.pixels, set.views[2].image.pixels);
  EXPECT_FALSE(back.support_plane.has_value());
}

// COLMAP's own converter (Debian's colmap): text -> binary -> text gives a model we read to the
// same cameras, bit for bit (COLMAP writes 17 significant digits).
TEST(Colmap, ColmapsOwnConverterGivesTheSameCameras) {
  if (std::system("command -v colmap >/dev/null 2>&1") != 0)
    GTEST_SKIP() << "colmap is not installed (Debian's package colmap)";
  const std::string dir = testing::TempDir("colmap_conv");
  WriteViewSet(dir, ColmapSet());
  WriteColmapText(dir + "/ours", ReadViewSet(dir));
  fs::create_directories(dir + "/bin");
  fs::create_directories(dir + "/theirs");
  const std::string convert =
      "colmap model_converter --input_path " + dir + "/ours --output_path " + dir +
      "/bin --output_type BIN >/dev/null 2>&1 && " + "colmap model_converter --input_path " + dir +
      "/bin --output_path " + dir + "/theirs --output_type TXT >/dev/null 2>&1";
  ASSERT_EQ(std::system(convert.c_str()), 0) << convert;
  const ViewSet ours = ReadViewSet(dir + "/ours"), theirs = ReadViewSet(dir + "/theirs");
  ExpectSameCameras(ours, theirs, 0.0);
  // The binary model alone is named, with the command that converts it.
  EXPECT_NE(ErrorOf(dir + "/bin").find("colmap model_converter"), std::string::npos);
}

TEST(Colmap, BadModelsAreNamed) {
  const std::string dir = testing::TempDir("colmap_bad");
  WriteViewSet(dir, ColmapSet());
  WriteColmapText(dir + "/good", ReadViewSet(dir));
  const std::string cams = Slurp(dir + "/good/cameras.txt"), imgs = Slurp(dir + "/good/images.txt");
  struct Case {
    std::string name, cameras, images, expect;
  };
  auto replace = [](std::string s, const std::string& a, const std::string& b) {
    const size_t at = s.find(a);
    return at == std::string::npos ? s : s.replace(at, a.size(), b);
  };
  const Case cases[] = {
      {"model", replace(cams, "1 PINHOLE", "1 FISHEYE"), imgs,
       "cameras.txt: line 4 MODEL = FISHEYE"},
      {"params", replace(cams, "1 PINHOLE 64 48 ", "1 PINHOLE 64 48 7 "), imgs,
       "PINHOLE takes 4 parameters, not 5"},
      {"id", replace(cams, "1 PINHOLE", "1.5 PINHOLE"), imgs, "CAMERA_ID = 1.5"},
      {"size", replace(cams, "1 PINHOLE 64", "1 PINHOLE -64"), imgs, "not an image size"},
      {"quaternion", cams, replace(imgs, "\n1 ", "\n1 2"), "not a unit quaternion"},
      {"camera", cams, replace(imgs, " 1 cam0.png", " 9 cam0.png"),
       "CAMERA_ID = 9: not in cameras.txt"},
      {"image", cams, replace(imgs, "cam0.png", "gone.png"), "gone.png: no such image"},
      {"nan", replace(cams, "1 PINHOLE 64 48 ", "1 PINHOLE 64 48 nan"), imgs, "PARAMS[0] = nan"},
  };
  for (const Case& c : cases) {
    const std::string d = dir + "/" + c.name;
    fs::create_directories(d);
    Write(d + "/cameras.txt", c.cameras);
    Write(d + "/images.txt", c.images);
    const std::string e = ErrorOf(d);
    EXPECT_NE(e.find(c.expect), std::string::npos) << c.name << ": " << e;
  }
}

// A camera_info file we write reads back to the same numbers, distortion included.
TEST(Intrinsics, CameraInfoYamlRoundTripsExactly) {
  const std::string dir = testing::TempDir("camera_info_rt");
  for (const View& v : SmallSet().views) {
    const std::string path = dir + "/" + v.name + ".yaml";
    WriteCameraInfoYaml(path, v.camera, v.name);
    const Intrinsics in = ReadIntrinsicsYaml(path);
    EXPECT_EQ(in.width, v.camera.width);
    EXPECT_EQ(in.height, v.camera.height);
    EXPECT_EQ(in.K, v.camera.K);
    EXPECT_EQ(in.distortion, v.camera.distortion);
    EXPECT_NE(Slurp(path).find("camera_name: " + v.name), std::string::npos);
  }
}

}  // namespace
}  // namespace visgrasp::camera
