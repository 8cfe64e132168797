// libFuzzer harnesses for every reader of a user's file (docs/fuzzing.md). One source, one
// executable per reader: VISGRASP_FUZZ_READER selects which. Each input is written to a file
// named as the reader expects (the readers take paths, as a user's files are), read, and the
// result checked: a reader either throws core::Error (the user's one-line error) or returns
// values that are finite and consistent. Anything else - another exception, a signal, a
// sanitizer report, a hang past -timeout - is a finding.
#include <unistd.h>
#include <zlib.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "visgrasp/camera/view_set.hpp"
#include "visgrasp/core/error.hpp"
#include "visgrasp/core/image.hpp"
#include "visgrasp/core/log.hpp"
#include "visgrasp/hand/hand_model.hpp"
#include "visgrasp/mesh/mesh.hpp"
#include "visgrasp/pipeline/config.hpp"
#include "visgrasp/traj/trajectory.hpp"

namespace fs = std::filesystem;
using namespace visgrasp;

namespace {

// A private folder per process (libFuzzer's -jobs/-workers run several at once), removed at exit.
const fs::path& Dir() {
  struct Folder {
    fs::path path = fs::temp_directory_path() / ("visgrasp_fuzz_" + std::to_string(getpid()));
    Folder() { fs::create_directories(path); }
    ~Folder() {
      std::error_code ec;
      fs::remove_all(path, ec);
    }
  };
  static const Folder dir;
  return dir.path;
}

[[maybe_unused]] std::string Write(const std::string& name, const uint8_t* data, size_t size) {
  const fs::path p = Dir() / name;
  std::ofstream(p, std::ios::binary)
      .write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  return p.string();
}

// A finding that is not a crash: the reader accepted the file and handed back nonsense.
void Check(bool ok, const char* what) {
  if (!ok) {
    std::fprintf(stderr, "fuzz: accepted input gave %s\n", what);
    std::abort();
  }
}

[[maybe_unused]] void CheckViews(const camera::ViewSet& vs) {
  for (const auto& v : vs.views) {
    const camera::Camera& c = v.camera;
    Check(c.width > 0 && c.height > 0, "a camera without a size");
    Check(c.K.allFinite() && c.K(0, 0) > 0 && c.K(1, 1) > 0, "a camera matrix not finite");
    Check(c.distortion.allFinite(), "a distortion not finite");
    Check(c.T_world_cam.translation.allFinite(), "a camera position not finite");
    Check(std::abs(c.T_world_cam.rotation.norm() - 1) < 1e-6, "a camera rotation not a rotation");
  }
  if (vs.support_plane) Check(vs.support_plane->allFinite(), "a support plane not finite");
}

[[maybe_unused]] void CheckMesh(const mesh::TriangleMesh& m) {
  const int n = static_cast<int>(m.vertices.size());
  for (const auto& v : m.vertices) Check(v.allFinite(), "a vertex not finite");
  for (const auto& t : m.triangles)
    Check(t.minCoeff() >= 0 && t.maxCoeff() < n, "a face index out of range");
}

// Recomputes the CRC of every whole chunk of a PNG (nothing for another file).
[[maybe_unused]] void FixPngCrcs(std::string* b) {
  if (b->size() < 8 || b->compare(0, 8, "\x89PNG\r\n\x1a\n") != 0) return;
  auto u8 = [&](size_t i) { return static_cast<uint32_t>(static_cast<unsigned char>((*b)[i])); };
  for (size_t at = 8; b->size() - at >= 12;) {
    const uint32_t length = u8(at) << 24 | u8(at + 1) << 16 | u8(at + 2) << 8 | u8(at + 3);
    if (length > b->size() - at - 12) return;
    const auto crc = static_cast<uint32_t>(crc32(
        crc32(0L, Z_NULL, 0), reinterpret_cast<const Bytef*>(b->data() + at + 4), length + 4));
    for (int k = 0; k < 4; ++k)
      (*b)[at + 8 + length + k] = static_cast<char>((crc >> (24 - 8 * k)) & 0xff);
    at += 12 + length;
  }
}

void ReadOne(const uint8_t* data, size_t size) {
#if VISGRASP_FUZZ_READER == 1  // views.yaml (cameras only: the images it names are not there)
  const std::string p = Write("views.yaml", data, size);
  CheckViews(camera::ReadViewsYaml(p, {false, false}));
#elif VISGRASP_FUZZ_READER == 2  // Middlebury *_par.txt
  const std::string p = Write("fuzz_par.txt", data, size);
  CheckViews(camera::ReadMiddlebury(p, {false, false}));
#elif VISGRASP_FUZZ_READER == 3  // ROS camera_info or OpenCV FileStorage intrinsics
  const std::string p = Write("camera.yaml", data, size);
  const camera::Intrinsics in = camera::ReadIntrinsicsYaml(p);
  Check(in.width > 0 && in.height > 0 && in.K.allFinite() && in.distortion.allFinite(),
        "intrinsics not finite");
#elif VISGRASP_FUZZ_READER == 4  // COLMAP text model: cameras.txt, then images.txt after a NUL
  const std::string s(reinterpret_cast<const char*>(data), size);
  const size_t cut = s.find('\0');
  const std::string cams = s.substr(0, cut),
                    imgs = cut == std::string::npos ? "" : s.substr(cut + 1);
  Write("cameras.txt", reinterpret_cast<const uint8_t*>(cams.data()), cams.size());
  Write("images.txt", reinterpret_cast<const uint8_t*>(imgs.data()), imgs.size());
  CheckViews(camera::ReadColmapText(Dir().string(), {false, false}));
#elif VISGRASP_FUZZ_READER == 5  // config YAML (--config)
  const std::string text(reinterpret_cast<const char*>(data), size);
  for (const auto& e : pipeline::ParseConfig(text, "fuzz.yaml"))
    Check(!e.key.empty(), "an empty key");
#elif VISGRASP_FUZZ_READER == 6  // meshes: the first byte picks the format's extension
  if (size == 0) return;
  static const char* const kExt[] = {".ply", ".off", ".obj", ".stl"};
  const std::string p = Write(std::string("mesh") + kExt[data[0] % 4], data + 1, size - 1);
  CheckMesh(mesh::LoadMesh(p));
#elif VISGRASP_FUZZ_READER == 7  // URDF hands
  const std::string xml(reinterpret_cast<const char*>(data), size);
  const hand::HandModel h = hand::LoadHandFromString(xml, "fuzz.urdf");
  Check(!h.fingers.empty(), "a hand without fingers");
#elif VISGRASP_FUZZ_READER == 8  // images and masks (PNG, JPEG, ... by content)
  // A mutated PNG chunk fails its CRC, so that few inputs would reach libpng's decoding: for
  // inputs of even size the harness makes every chunk's CRC right again (the odd ones keep the
  // CRC check itself under the fuzzer).
  std::string bytes(reinterpret_cast<const char*>(data), size);
  if (size % 2 == 0) FixPngCrcs(&bytes);
  const std::string p =
      Write("image.png", reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size());
  const core::Image im = core::ReadImage(p);
  Check(im.width > 0 && im.height > 0 &&
            im.pixels.size() == static_cast<size_t>(im.width) * im.height * im.channels,
        "an image whose size does not match its pixels");
#elif VISGRASP_FUZZ_READER == 9  // ROS messages: the first byte picks trajectory or grasp
  if (size == 0) return;
  const std::string p = Write("message.yaml", data + 1, size - 1);
  if (data[0] % 2 == 0) {
    const traj::Trajectory t = traj::ReadJointTrajectoryYaml(p);
    for (const auto& pt : t.points) Check(std::isfinite(pt.time_from_start), "a time not finite");
  } else {
    traj::ReadMoveItGraspYaml(p);
  }
#else
#error \
    "VISGRASP_FUZZ_READER: 1 views, 2 middlebury, 3 calibration, 4 colmap, 5 config, 6 mesh, 7 urdf, 8 image, 9 ros"
#endif
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  core::SetLogLevel(core::LogLevel::kOff);  // warnings are not findings
  // The images the Middlebury and COLMAP seeds name (a Middlebury file takes each view's size
  // from its image): small, so that decoding them costs little.
  const core::Image grey(64, 48, 1, 128);
  for (const char* name : {"view_000.png", "view_001.png"})
    core::WriteImage((Dir() / name).string(), grey);
  return 0;
}

namespace {
std::string last_error;  // the replay's check that seeds are valid inputs
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  last_error.clear();
  try {
    ReadOne(data, size);
  } catch (const core::Error& e) {
    // The contract: a one-line error naming the file, the field and the value.
    last_error = e.what();
  }
  return 0;
}

/// The error the last input ended with (empty: it was read). For replay_main.cpp.
extern "C" const char* VisgraspFuzzLastError() { return last_error.c_str(); }
