#include "visgrasp/camera/view_set.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <exception>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "internal/parallel.hpp"
#include "internal/yaml.hpp"
#include "visgrasp/core/error.hpp"

namespace fs = std::filesystem;

namespace visgrasp::camera {
namespace {

using core::ThrowInvalid;
using core::ThrowIo;
using core::ThrowParse;
using core::ToText;

using internal::LoadYamlFile;
using internal::YamlDouble;

// Typed accessors that turn yaml-cpp's exceptions into our one-line errors.
template <typename T>
T Get(const YAML::Node& node, const std::string& file, const std::string& field) {
  if (!node || node.IsNull()) ThrowParse(file, field, "missing");
  try {
    return node.as<T>();
  } catch (const YAML::Exception&) {
    ThrowParse(file, field,
               "has the wrong type (a " + std::string(typeid(T).name()) + " expected)");
  }
}

int GetInt(const YAML::Node& node, const std::string& file, const std::string& field) {
  if (!node || !node.IsScalar()) ThrowParse(file, field, "missing or not an integer");
  try {
    return node.as<int>();
  } catch (const YAML::Exception&) {
    ThrowInvalid(file, field, node.Scalar(), "not an integer");
  }
}

std::string GetString(const YAML::Node& node, const std::string& file, const std::string& field) {
  if (!node || !node.IsScalar()) ThrowParse(file, field, "missing or not a string");
  return node.Scalar();
}

// A flat list of `expected` numbers (a nested list of rows is accepted too).
std::vector<double> GetNumbers(const YAML::Node& node, const std::string& file,
                               const std::string& field, size_t expected) {
  if (!node || !node.IsSequence()) ThrowParse(file, field, "missing or not a list of numbers");
  std::vector<double> values;
  for (size_t i = 0; i < node.size(); ++i) {
    if (node[i].IsSequence()) {
      for (size_t j = 0; j < node[i].size(); ++j) {
        values.push_back(
            YamlDouble(node[i][j], file, field + "[" + ToText(i) + "][" + ToText(j) + "]"));
      }
    } else {
      values.push_back(YamlDouble(node[i], file, field + "[" + ToText(i) + "]"));
    }
  }
  if (values.size() != expected) {
    ThrowInvalid(file, field, ToText(values.size()) + " numbers",
                 "wrong size: expected " + ToText(expected));
  }
  return values;
}

Eigen::Matrix3d MatrixFromRowMajor(const std::vector<double>& v) {
  Eigen::Matrix3d M;
  M << v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7], v[8];
  return M;
}

// An OpenCV "!!opencv-matrix" map {rows, cols, dt, data} or a ROS {rows, cols, data} map.
std::vector<double> GetMatrixMap(const YAML::Node& node, const std::string& file,
                                 const std::string& field, int rows, int cols_or_any) {
  if (!node) ThrowParse(file, field, "missing");
  if (node.IsSequence())
    return GetNumbers(node, file, field, static_cast<size_t>(rows * cols_or_any));
  if (!node.IsMap()) ThrowParse(file, field, "not a matrix");
  const int r = GetInt(node["rows"], file, field + ".rows");
  const int c = GetInt(node["cols"], file, field + ".cols");
  // The declared shape must be the one asked for: a 1 x 5 "camera_matrix" with its 5 numbers
  // was read as 3 x 3, past the end of its data (found by fuzz_calibration).
  if (r != rows || (cols_or_any > 0 && c != cols_or_any) || c <= 0) {
    ThrowInvalid(file, field, ToText(r) + "x" + ToText(c),
                 "wrong shape: expected " + ToText(rows) + "x" +
                     (cols_or_any > 0 ? ToText(cols_or_any) : std::string("N")));
  }
  return GetNumbers(node["data"], file, field + ".data", static_cast<size_t>(r) * c);
}

Eigen::Matrix<double, 5, 1> DistortionFrom(const std::vector<double>& d, const std::string& file,
                                           const std::string& field) {
  Eigen::Matrix<double, 5, 1> out = Eigen::Matrix<double, 5, 1>::Zero();
  if (d.size() != 4 && d.size() != 5 && d.size() != 8) {
    ThrowInvalid(file, field, ToText(d.size()) + " numbers", "wrong size: expected 4, 5 or 8");
  }
  for (size_t i = 0; i < std::min<size_t>(d.size(), 5); ++i) out[static_cast<int>(i)] = d[i];
  if (d.size() == 8 && (d[5] != 0 || d[6] != 0 || d[7] != 0)) {
    ThrowInvalid(file, field, ToText(d[5]) + " " + ToText(d[6]) + " " + ToText(d[7]),
                 "the rational model (k4..k6) is not supported; give 5 coefficients");
  }
  return out;
}

std::vector<double> GetDistortionList(const YAML::Node& node, const std::string& file,
                                      const std::string& field) {
  if (!node) ThrowParse(file, field, "missing");
  if (node.IsMap()) {
    const int r = GetInt(node["rows"], file, field + ".rows");
    const int c = GetInt(node["cols"], file, field + ".cols");
    if (r < 1 || c < 1 || (r != 1 && c != 1)) {  // (and r * c could overflow an int)
      ThrowInvalid(file, field, ToText(r) + "x" + ToText(c), "wrong shape: expected 1xN or Nx1");
    }
    return GetNumbers(node["data"], file, field + ".data", static_cast<size_t>(r) * c);
  }
  if (!node.IsSequence()) ThrowParse(file, field, "not a list of numbers");
  return GetNumbers(node, file, field, node.size());
}

void LoadViewPixels(View& view, const std::string& file, const std::string& prefix,
                    const ReadViewsOptions& options) {
  auto check_size = [&](const core::Image& img, const std::string& path, const std::string& what) {
    if (img.width != view.camera.width || img.height != view.camera.height) {
      ThrowInvalid(file, prefix + "." + what,
                   path + " (" + ToText(img.width) + "x" + ToText(img.height) + ")",
                   "image size disagrees with the calibration " + ToText(view.camera.width) + "x" +
                       ToText(view.camera.height));
    }
  };
  if (options.load_images && !view.image_file.empty()) {
    view.image = core::ReadImage(view.image_file);
    check_size(view.image, view.image_file, "image");
  }
  if (options.load_masks && !view.mask_file.empty()) {
    core::Image m = core::ReadImage(view.mask_file);
    check_size(m, view.mask_file, "mask");
    if (m.channels != 1) {
      core::Image grey(m.width, m.height, 1);
      for (size_t i = 0; i < grey.pixels.size(); ++i) grey.pixels[i] = m.pixels[i * m.channels];
      m = std::move(grey);
    }
    for (auto& p : m.pixels) p = p >= 128 ? 255 : 0;
    view.mask = std::move(m);
  }
}

// The pixels of set.views, read in options.threads threads (PNG and JPEG decoding is most of a
// view set's reading), then `pending`, the error that stopped the parse at the view after them:
// the first error in view order is the one thrown, as when each view was read in turn.
void LoadAllPixels(ViewSet& set, const std::vector<std::pair<std::string, std::string>>& where,
                   const ReadViewsOptions& options, std::exception_ptr pending) {
  internal::ParallelFor(set.views.size(), options.threads, [&](size_t i) {
    LoadViewPixels(set.views[i], where[i].first, where[i].second, options);
  });
  if (pending) std::rethrow_exception(pending);
}

std::string Resolve(const fs::path& base, const std::string& rel) {
  fs::path p(rel);
  return (p.is_absolute() ? p : base / p).lexically_normal().string();
}

}  // namespace

namespace {
Intrinsics ReadIntrinsicsYamlUnchecked(const std::string& path) {
  YAML::Node root = LoadYamlFile(path);
  if (!root.IsMap()) ThrowParse(path, "", "not a YAML map of calibration fields");
  Intrinsics in;
  in.width = GetInt(root["image_width"], path, "image_width");
  in.height = GetInt(root["image_height"], path, "image_height");
  const char* k_names[] = {"camera_matrix", "cameraMatrix", "K"};
  const char* d_names[] = {"distortion_coefficients", "dist_coeffs", "distCoeffs", "D"};
  std::string k_field, d_field;
  for (const char* n : k_names) {
    if (root[n]) {
      k_field = n;
      break;
    }
  }
  for (const char* n : d_names) {
    if (root[n]) {
      d_field = n;
      break;
    }
  }
  if (k_field.empty()) ThrowParse(path, "camera_matrix", "missing");
  in.K = MatrixFromRowMajor(GetMatrixMap(root[k_field], path, k_field, 3, 3));
  if (root["distortion_model"]) {
    const std::string model = GetString(root["distortion_model"], path, "distortion_model");
    if (model != "plumb_bob" && model != "rational_polynomial") {
      ThrowInvalid(path, "distortion_model", model, "only plumb_bob (k1 k2 p1 p2 k3) is supported");
    }
  }
  if (!d_field.empty()) {
    in.distortion = DistortionFrom(GetDistortionList(root[d_field], path, d_field), path, d_field);
  }
  Camera probe;
  probe.width = in.width;
  probe.height = in.height;
  probe.K = in.K;
  probe.distortion = in.distortion;
  ValidateCamera(probe, path, "");
  return in;
}
}  // namespace

Intrinsics ReadIntrinsicsYaml(const std::string& path) {
  return internal::WithYamlErrors(path, [&] { return ReadIntrinsicsYamlUnchecked(path); });
}

namespace {
ViewSet ReadViewsYamlUnchecked(const std::string& yaml_path, const ReadViewsOptions& options) {
  const std::string& file = yaml_path;
  YAML::Node root = LoadYamlFile(file);
  if (!root.IsMap()) ThrowParse(file, "", "not a YAML map");
  const std::string format = GetString(root["format"], file, "format");
  if (format != kViewsFormat) ThrowInvalid(file, "format", format, "expected visgrasp.views");
  const int version = GetInt(root["version"], file, "version");
  if (version != kViewsVersion) {
    ThrowInvalid(file, "version", ToText(version), "unsupported version (this build reads 1)");
  }
  const fs::path base = fs::path(file).parent_path();
  ViewSet set;
  set.source = file;
  if (root["support_plane"] && !root["support_plane"].IsNull()) {
    auto v = GetNumbers(root["support_plane"], file, "support_plane", 4);
    Eigen::Vector4d plane(v[0], v[1], v[2], v[3]);
    const double n = plane.head<3>().norm();
    if (!(n > 1e-12)) ThrowInvalid(file, "support_plane", "[0 0 0 d]", "normal must be non-zero");
    set.support_plane = plane;
  }
  const YAML::Node views = root["views"];
  if (!views || !views.IsSequence() || views.size() == 0) {
    ThrowParse(file, "views", "missing or empty list of views");
  }
  std::set<std::string> names;
  std::vector<std::pair<std::string, std::string>> where;  // per view: file and field, for errors
  std::exception_ptr pending;
  try {
    for (size_t i = 0; i < views.size(); ++i) {
      const YAML::Node v = views[i];
      const std::string prefix = "views[" + ToText(i) + "]";
      if (!v.IsMap()) ThrowParse(file, prefix, "not a map");
      View view;
      view.name = v["name"] ? GetString(v["name"], file, prefix + ".name") : "view_" + ToText(i);
      if (!names.insert(view.name).second)
        ThrowInvalid(file, prefix + ".name", view.name, "duplicate view name");
      Camera& cam = view.camera;
      if (v["intrinsics"]) {
        const std::string calib =
            Resolve(base, GetString(v["intrinsics"], file, prefix + ".intrinsics"));
        Intrinsics in = ReadIntrinsicsYaml(calib);
        cam.width = in.width;
        cam.height = in.height;
        cam.K = in.K;
        cam.distortion = in.distortion;
      } else {
        cam.width = GetInt(v["width"], file, prefix + ".width");
        cam.height = GetInt(v["height"], file, prefix + ".height");
        cam.K = MatrixFromRowMajor(GetNumbers(v["K"], file, prefix + ".K", 9));
        if (v["distortion"]) {
          cam.distortion =
              DistortionFrom(GetNumbers(v["distortion"], file, prefix + ".distortion",
                                        v["distortion"].IsSequence() ? v["distortion"].size() : 0),
                             file, prefix + ".distortion");
        }
      }
      const YAML::Node pose = v["T_world_cam"];
      if (!pose || !pose.IsMap()) ThrowParse(file, prefix + ".T_world_cam", "missing or not a map");
      auto t = GetNumbers(pose["translation"], file, prefix + ".T_world_cam.translation", 3);
      auto q = GetNumbers(pose["rotation_xyzw"], file, prefix + ".T_world_cam.rotation_xyzw", 4);
      cam.T_world_cam.translation = Eigen::Vector3d(t[0], t[1], t[2]);
      cam.T_world_cam.rotation = Eigen::Quaterniond(q[3], q[0], q[1], q[2]);
      ValidateCamera(cam, file, prefix);
      // Bit-exact round trip: keep a quaternion that is already unit length to 1e-12 as written.
      if (std::abs(cam.T_world_cam.rotation.norm() - 1.0) > 1e-12)
        cam.T_world_cam.rotation.normalize();
      if (v["image"])
        view.image_file = Resolve(base, GetString(v["image"], file, prefix + ".image"));
      if (v["mask"]) view.mask_file = Resolve(base, GetString(v["mask"], file, prefix + ".mask"));
      if (view.image_file.empty() && view.mask_file.empty()) {
        ThrowParse(file, prefix, "neither image nor mask given");
      }
      where.emplace_back(file, prefix);
      set.views.push_back(std::move(view));
    }
  } catch (...) {
    pending = std::current_exception();
  }
  LoadAllPixels(set, where, options, pending);
  return set;
}
}  // namespace

ViewSet ReadViewsYaml(const std::string& yaml_path, const ReadViewsOptions& options) {
  return internal::WithYamlErrors(yaml_path,
                                  [&] { return ReadViewsYamlUnchecked(yaml_path, options); });
}

ViewSet ReadMiddlebury(const std::string& par_path, const ReadViewsOptions& options) {
  const std::string& file = par_path;
  std::error_code ec;
  if (!fs::is_regular_file(file, ec)) ThrowIo(file, "no such file");
  std::ifstream in(file);
  if (!in) ThrowIo(file, "cannot open for reading");
  const fs::path base = fs::path(file).parent_path();
  std::string line;
  int count = -1;
  while (std::getline(in, line)) {
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    std::istringstream ls(line);
    if (!(ls >> count) || count <= 0) ThrowParse(file, "line 1", "expected the number of views");
    break;
  }
  if (count <= 0) ThrowParse(file, "line 1", "empty file");
  ViewSet set;
  set.source = file;
  int line_no = 1;
  while (static_cast<int>(set.views.size()) < count && std::getline(in, line)) {
    ++line_no;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    std::istringstream ls(line);
    std::string name;
    double v[21];
    ls >> name;
    for (double& x : v) {
      if (!(ls >> x)) {
        ThrowParse(file, "line " + ToText(line_no),
                   "expected 'imgname k11..k33 r11..r33 t1 t2 t3' (21 numbers)");
      }
    }
    View view;
    view.name = fs::path(name).stem().string();
    Camera& cam = view.camera;
    cam.K << v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7], v[8];
    Eigen::Matrix3d R_cam_world;
    R_cam_world << v[9], v[10], v[11], v[12], v[13], v[14], v[15], v[16], v[17];
    const Eigen::Vector3d t_cam_world(v[18], v[19], v[20]);
    if (std::abs(R_cam_world.determinant() - 1.0) > 1e-3 ||
        !(R_cam_world * R_cam_world.transpose()).isIdentity(1e-3)) {
      ThrowInvalid(file, "line " + ToText(line_no) + " R",
                   "det " + ToText(R_cam_world.determinant()), "not a rotation matrix");
    }
    Pose T_cam_world = Pose::FromRt(R_cam_world, t_cam_world);
    cam.T_world_cam = T_cam_world.Inverse();
    view.image_file = Resolve(base, name);
    // The file holds no image size: take it from the image.
    core::Image img = core::ReadImage(view.image_file);
    cam.width = img.width;
    cam.height = img.height;
    ValidateCamera(cam, file, "line " + ToText(line_no));
    if (options.load_images) view.image = std::move(img);
    set.views.push_back(std::move(view));
  }
  if (static_cast<int>(set.views.size()) != count) {
    ThrowParse(file, "line 1",
               "announces " + ToText(count) + " views but holds " + ToText(set.views.size()));
  }
  return set;
}

ViewSet ReadViewSet(const std::string& path, const ReadViewsOptions& options) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) {
    const fs::path yaml = fs::path(path) / "views.yaml";
    if (fs::is_regular_file(yaml, ec)) return ReadViewsYaml(yaml.string(), options);
    std::vector<fs::path> pars;
    for (const auto& entry : fs::directory_iterator(path, ec)) {
      const std::string n = entry.path().filename().string();
      if (n.size() > 8 && n.compare(n.size() - 8, 8, "_par.txt") == 0) pars.push_back(entry.path());
    }
    if (pars.size() == 1) return ReadMiddlebury(pars[0].string(), options);
    if (pars.size() > 1) ThrowInvalid(path, "", "", "more than one *_par.txt: name the file");
    if (fs::is_regular_file(fs::path(path) / "cameras.txt", ec) ||
        fs::is_regular_file(fs::path(path) / "cameras.bin", ec))
      return ReadColmapText(path, options);
    ThrowIo(path, "neither views.yaml, a Middlebury *_par.txt nor a COLMAP model in this folder");
  }
  if (!fs::exists(path, ec)) ThrowIo(path, "no such file or folder");
  const std::string n = fs::path(path).filename().string();
  if (n.size() > 8 && n.compare(n.size() - 8, 8, "_par.txt") == 0)
    return ReadMiddlebury(path, options);
  return ReadViewsYaml(path, options);
}

void WriteViewSet(const std::string& dir, const ViewSet& set) {
  std::error_code ec;
  fs::create_directories(fs::path(dir) / "images", ec);
  fs::create_directories(fs::path(dir) / "masks", ec);
  if (ec) ThrowIo(dir, "cannot create folder: " + ec.message());
  YAML::Emitter out;
  out.SetDoublePrecision(17);
  out << YAML::BeginMap;
  out << YAML::Key << "format" << YAML::Value << kViewsFormat;
  out << YAML::Key << "version" << YAML::Value << kViewsVersion;
  if (set.support_plane) {
    out << YAML::Key << "support_plane" << YAML::Value << YAML::Flow << YAML::BeginSeq;
    for (int i = 0; i < 4; ++i) out << (*set.support_plane)[i];
    out << YAML::EndSeq;
  }
  out << YAML::Key << "views" << YAML::Value << YAML::BeginSeq;
  for (const View& view : set.views) {
    const Camera& c = view.camera;
    out << YAML::BeginMap;
    out << YAML::Key << "name" << YAML::Value << view.name;
    if (!view.image.empty()) {
      out << YAML::Key << "image" << YAML::Value << "images/" + view.name + ".png";
      core::WriteImage((fs::path(dir) / "images" / (view.name + ".png")).string(), view.image);
    }
    if (!view.mask.empty()) {
      out << YAML::Key << "mask" << YAML::Value << "masks/" + view.name + ".png";
      core::WriteImage((fs::path(dir) / "masks" / (view.name + ".png")).string(), view.mask);
    }
    out << YAML::Key << "width" << YAML::Value << c.width;
    out << YAML::Key << "height" << YAML::Value << c.height;
    out << YAML::Key << "K" << YAML::Value << YAML::Flow << YAML::BeginSeq;
    for (int r = 0; r < 3; ++r)
      for (int k = 0; k < 3; ++k) out << c.K(r, k);
    out << YAML::EndSeq;
    out << YAML::Key << "distortion" << YAML::Value << YAML::Flow << YAML::BeginSeq;
    for (int k = 0; k < 5; ++k) out << c.distortion[k];
    out << YAML::EndSeq;
    out << YAML::Key << "T_world_cam" << YAML::Value << YAML::BeginMap;
    out << YAML::Key << "translation" << YAML::Value << YAML::Flow << YAML::BeginSeq
        << c.T_world_cam.translation.x() << c.T_world_cam.translation.y()
        << c.T_world_cam.translation.z() << YAML::EndSeq;
    const auto& q = c.T_world_cam.rotation;
    out << YAML::Key << "rotation_xyzw" << YAML::Value << YAML::Flow << YAML::BeginSeq << q.x()
        << q.y() << q.z() << q.w() << YAML::EndSeq;
    out << YAML::EndMap;
    out << YAML::EndMap;
  }
  out << YAML::EndSeq;
  out << YAML::EndMap;
  std::ofstream f(fs::path(dir) / "views.yaml");
  f << "# visgrasp view set: see docs/formats.md\n" << out.c_str() << "\n";
  if (!f) ThrowIo((fs::path(dir) / "views.yaml").string(), "cannot write");
}

// ---- COLMAP text models -------------------------------------------------------------------

namespace {

// The data lines of a COLMAP text file: (line number, tokens), comments and blank lines skipped.
std::vector<std::pair<int, std::vector<std::string>>> ColmapLines(const fs::path& path,
                                                                  bool keep_blank) {
  std::ifstream in(path);
  if (!in) ThrowIo(path.string(), "cannot open for reading");
  std::vector<std::pair<int, std::vector<std::string>>> out;
  std::string line;
  int no = 0;
  while (std::getline(in, line)) {
    ++no;
    if (!line.empty() && line[0] == '#') continue;
    std::istringstream ls(line);
    std::vector<std::string> tokens;
    for (std::string t; ls >> t;) tokens.push_back(t);
    if (tokens.empty() && !keep_blank) continue;
    out.emplace_back(no, std::move(tokens));
  }
  return out;
}

double ColmapNumber(const std::string& token, const std::string& file, const std::string& field) {
  char* end = nullptr;
  const double v = std::strtod(token.c_str(), &end);
  if (token.empty() || end != token.c_str() + token.size() || !std::isfinite(v))
    ThrowInvalid(file, field, token, "expected a finite number");
  return v;
}

long ColmapInteger(const std::string& token, const std::string& file, const std::string& field) {
  char* end = nullptr;
  const long v = std::strtol(token.c_str(), &end, 10);
  if (token.empty() || end != token.c_str() + token.size())
    ThrowInvalid(file, field, token, "expected an integer");
  return v;
}

// COLMAP's camera models with the parameters we keep (fx fy cx cy, k1 k2 p1 p2 k3).
struct ColmapModel {
  const char* name;
  size_t params;
};
constexpr ColmapModel kColmapModels[] = {{"SIMPLE_PINHOLE", 3}, {"PINHOLE", 4},
                                         {"SIMPLE_RADIAL", 4},  {"RADIAL", 5},
                                         {"OPENCV", 8},         {"FULL_OPENCV", 12}};

}  // namespace

ViewSet ReadColmapText(const std::string& dir, const ReadViewsOptions& options) {
  const fs::path base(dir);
  const fs::path cameras_txt = base / "cameras.txt", images_txt = base / "images.txt";
  std::error_code ec;
  if (!fs::is_regular_file(cameras_txt, ec) || !fs::is_regular_file(images_txt, ec)) {
    if (fs::is_regular_file(base / "cameras.bin", ec))
      ThrowInvalid((base / "cameras.bin").string(), "", "binary",
                   "a binary COLMAP model: convert it with colmap model_converter --input_path " +
                       dir + " --output_path " + dir + " --output_type TXT");
    ThrowIo(dir, "no cameras.txt and images.txt (a COLMAP text model) in this folder");
  }
  const std::string cfile = cameras_txt.string(), ifile = images_txt.string();
  // Cameras: CAMERA_ID MODEL WIDTH HEIGHT PARAMS[]
  std::map<long, Camera> cameras;
  for (const auto& [no, t] : ColmapLines(cameras_txt, false)) {
    const std::string at = "line " + ToText(no);
    if (t.size() < 4) ThrowParse(cfile, at, "expected CAMERA_ID MODEL WIDTH HEIGHT PARAMS[]");
    const long id = ColmapInteger(t[0], cfile, at + " CAMERA_ID");
    const ColmapModel* model = nullptr;
    for (const auto& m : kColmapModels)
      if (t[1] == m.name) model = &m;
    if (model == nullptr)
      ThrowInvalid(cfile, at + " MODEL", t[1],
                   "not supported (SIMPLE_PINHOLE, PINHOLE, SIMPLE_RADIAL, RADIAL, OPENCV, "
                   "FULL_OPENCV)");
    if (t.size() != 4 + model->params)
      ThrowParse(cfile, at,
                 std::string(model->name) + " takes " + ToText(model->params) +
                     " parameters, not " + ToText(t.size() - 4));
    Camera c;
    const long w = ColmapInteger(t[2], cfile, at + " WIDTH");
    const long h = ColmapInteger(t[3], cfile, at + " HEIGHT");
    if (w <= 0 || h <= 0 || w > 1000000 || h > 1000000)
      ThrowInvalid(cfile, at + " WIDTH HEIGHT", t[2] + " " + t[3], "not an image size");
    c.width = static_cast<int>(w);
    c.height = static_cast<int>(h);
    std::vector<double> p;
    for (size_t k = 4; k < t.size(); ++k)
      p.push_back(ColmapNumber(t[k], cfile, at + " PARAMS[" + ToText(k - 4) + "]"));
    const std::string m = model->name;
    double fx, fy, cx, cy;
    if (m == "SIMPLE_PINHOLE" || m == "SIMPLE_RADIAL" || m == "RADIAL") {
      fx = fy = p[0];
      cx = p[1];
      cy = p[2];
      if (m != "SIMPLE_PINHOLE") c.distortion[0] = p[3];
      if (m == "RADIAL") c.distortion[1] = p[4];
    } else {
      fx = p[0];
      fy = p[1];
      cx = p[2];
      cy = p[3];
      for (size_t k = 4; k < p.size() && k < 9; ++k) c.distortion[static_cast<int>(k - 4)] = p[k];
      if (m == "FULL_OPENCV" && (p[9] != 0 || p[10] != 0 || p[11] != 0))
        ThrowInvalid(cfile, at + " PARAMS[9..11]", t[13] + " " + t[14] + " " + t[15],
                     "the rational terms k4 k5 k6 are not supported (only k1 k2 p1 p2 k3)");
    }
    // COLMAP's pixel centres are at +0.5 (the image's corner is the origin); ours at integers.
    c.K << fx, 0, cx - 0.5, 0, fy, cy - 0.5, 0, 0, 1;
    if (!cameras.emplace(id, c).second) ThrowInvalid(cfile, at + " CAMERA_ID", t[0], "used twice");
  }
  if (cameras.empty()) ThrowParse(cfile, "", "no camera");
  // Images: two lines each, IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME, then the 2-D points.
  ViewSet set;
  set.source = dir;
  const auto lines = ColmapLines(images_txt, true);
  std::set<std::string> names;
  std::vector<std::pair<std::string, std::string>> where;  // per view: file and field, for errors
  std::exception_ptr pending;
  try {
    for (size_t i = 0; i < lines.size(); ++i) {
      const auto& [no, t] = lines[i];
      if (t.empty()) continue;  // a blank line where a view's 2-D points would be
      const std::string at = "line " + ToText(no);
      if (t.size() < 10)
        ThrowParse(ifile, at, "expected IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME");
      double v[7];
      const char* fields[7] = {"QW", "QX", "QY", "QZ", "TX", "TY", "TZ"};
      for (int k = 0; k < 7; ++k)
        v[k] = ColmapNumber(t[static_cast<size_t>(k + 1)], ifile, at + " " + fields[k]);
      const long cam_id = ColmapInteger(t[8], ifile, at + " CAMERA_ID");
      const auto it = cameras.find(cam_id);
      if (it == cameras.end()) ThrowInvalid(ifile, at + " CAMERA_ID", t[8], "not in cameras.txt");
      // NAME may hold spaces: the rest of the tokens.
      std::string name = t[9];
      for (size_t k = 10; k < t.size(); ++k) name += " " + t[k];
      Eigen::Quaterniond q_cam_world(v[0], v[1], v[2], v[3]);
      if (std::abs(q_cam_world.norm() - 1.0) > 1e-6)
        ThrowInvalid(ifile, at + " QW QX QY QZ", ToText(q_cam_world.norm()),
                     "not a unit quaternion");
      q_cam_world.normalize();
      Pose T_cam_world;
      T_cam_world.rotation = q_cam_world;
      T_cam_world.translation = Eigen::Vector3d(v[4], v[5], v[6]);
      View view;
      view.name = fs::path(name).stem().string();
      if (!names.insert(view.name).second)
        ThrowInvalid(ifile, at + " NAME", name, "two images of the same name");
      view.camera = it->second;
      view.camera.T_world_cam = T_cam_world.Inverse();
      ValidateCamera(view.camera, ifile, at);
      // The image: beside the model, in its images/, or in a project's images/ (sparse/0).
      for (const fs::path& d :
           {base, base / "images", base / ".." / "images", base / ".." / ".." / "images"}) {
        if (fs::is_regular_file(d / name, ec)) {
          view.image_file = (d / name).lexically_normal().string();
          break;
        }
      }
      if (view.image_file.empty())
        ThrowIo(
            (base / name).string(),
            "no such image (looked beside the model, in images/, ../images/ and ../../images/)");
      where.emplace_back(ifile, at);
      set.views.push_back(std::move(view));
      ++i;  // the 2-D points line
    }
  } catch (...) {
    pending = std::current_exception();
  }
  LoadAllPixels(set, where, options, pending);
  if (set.views.empty()) ThrowParse(ifile, "", "no image");
  return set;
}

void WriteColmapText(const std::string& dir, const ViewSet& set) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) ThrowIo(dir, "cannot create folder: " + ec.message());
  std::ostringstream cams, imgs;
  cams << "# Camera list with one line of data per camera:\n"
          "#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n"
          "# Number of cameras: "
       << set.views.size() << "\n";
  imgs << "# Image list with two lines of data per image:\n"
          "#   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME\n"
          "#   POINTS2D[] as (X, Y, POINT3D_ID)\n"
          "# Number of images: "
       << set.views.size() << ", mean observations per image: 0\n";
  for (size_t i = 0; i < set.views.size(); ++i) {
    const View& v = set.views[i];
    const Camera& c = v.camera;
    if (c.K(0, 1) != 0)
      ThrowInvalid(dir, v.name + ".K", ToText(c.K(0, 1)), "COLMAP's models have no skew");
    const auto& d = c.distortion;
    const bool pinhole = d.isZero(0.0);
    cams << i + 1 << (pinhole ? " PINHOLE " : (d[4] == 0 ? " OPENCV " : " FULL_OPENCV ")) << c.width
         << " " << c.height << " " << ToText(c.K(0, 0)) << " " << ToText(c.K(1, 1)) << " "
         << ToText(c.K(0, 2) + 0.5) << " " << ToText(c.K(1, 2) + 0.5);
    if (!pinhole) {
      for (int k = 0; k < (d[4] == 0 ? 4 : 5); ++k) cams << " " << ToText(d[k]);
      if (d[4] != 0) cams << " 0 0 0";
    }
    cams << "\n";
    const Pose T_cam_world = c.T_world_cam.Inverse();
    const Eigen::Quaterniond& q = T_cam_world.rotation;
    const std::string file =
        v.image_file.empty() ? v.name + ".png" : fs::path(v.image_file).filename().string();
    imgs << i + 1 << " " << ToText(q.w()) << " " << ToText(q.x()) << " " << ToText(q.y()) << " "
         << ToText(q.z()) << " " << ToText(T_cam_world.translation.x()) << " "
         << ToText(T_cam_world.translation.y()) << " " << ToText(T_cam_world.translation.z()) << " "
         << i + 1 << " " << file << "\n\n";
  }
  auto write = [&](const char* name, const std::string& text) {
    const fs::path p = fs::path(dir) / name;
    std::ofstream out(p);
    out << text;
    out.close();
    if (!out) ThrowIo(p.string(), "cannot write");
  };
  write("cameras.txt", cams.str());
  write("images.txt", imgs.str());
  write("points3D.txt",
        "# 3D point list with one line of data per point:\n"
        "#   POINT3D_ID, X, Y, Z, R, G, B, ERROR, TRACK[] as (IMAGE_ID, POINT2D_IDX)\n"
        "# Number of points: 0, mean track length: 0\n");
}

void WriteCameraInfoYaml(const std::string& path, const Camera& c, const std::string& name) {
  auto list = [](std::initializer_list<double> v) {
    std::string s = "[";
    for (double x : v) s += (s.size() > 1 ? ", " : "") + ToText(x);
    return s + "]";
  };
  // A plain YAML scalar when it is one, else single-quoted.
  auto quoted = [](const std::string& n) {
    const bool plain =
        !n.empty() &&
        n.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_.-") ==
            std::string::npos;
    if (plain) return n;
    std::string q = "'";
    for (char ch : n) q += ch == '\'' ? std::string("''") : std::string(1, ch);
    return q + "'";
  };
  const auto& K = c.K;
  const auto& d = c.distortion;
  std::ostringstream y;
  y << "image_width: " << c.width << "\n"
    << "image_height: " << c.height << "\n"
    << "camera_name: " << quoted(name) << "\n"
    << "camera_matrix:\n  rows: 3\n  cols: 3\n  data: "
    << list({K(0, 0), K(0, 1), K(0, 2), K(1, 0), K(1, 1), K(1, 2), K(2, 0), K(2, 1), K(2, 2)})
    << "\n"
    << "distortion_model: plumb_bob\n"
    << "distortion_coefficients:\n  rows: 1\n  cols: 5\n  data: "
    << list({d[0], d[1], d[2], d[3], d[4]}) << "\n"
    << "rectification_matrix:\n  rows: 3\n  cols: 3\n  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]\n"
    << "projection_matrix:\n  rows: 3\n  cols: 4\n  data: "
    << list({K(0, 0), K(0, 1), K(0, 2), 0, K(1, 0), K(1, 1), K(1, 2), 0, 0, 0, 1, 0}) << "\n";
  std::ofstream out(path);
  out << y.str();
  out.close();
  if (!out) ThrowIo(path, "cannot write");
}

}  // namespace visgrasp::camera
