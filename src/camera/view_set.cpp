#include "visgrasp/camera/view_set.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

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
  if (r * c <= 0) ThrowInvalid(file, field, ToText(r) + "x" + ToText(c), "empty matrix");
  return GetNumbers(node["data"], file, field + ".data", static_cast<size_t>(r * c));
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
    return GetNumbers(node["data"], file, field + ".data", static_cast<size_t>(std::max(0, r * c)));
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

std::string Resolve(const fs::path& base, const std::string& rel) {
  fs::path p(rel);
  return (p.is_absolute() ? p : base / p).lexically_normal().string();
}

}  // namespace

Intrinsics ReadIntrinsicsYaml(const std::string& path) {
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

ViewSet ReadViewsYaml(const std::string& yaml_path, const ReadViewsOptions& options) {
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
    if (v["image"]) view.image_file = Resolve(base, GetString(v["image"], file, prefix + ".image"));
    if (v["mask"]) view.mask_file = Resolve(base, GetString(v["mask"], file, prefix + ".mask"));
    if (view.image_file.empty() && view.mask_file.empty()) {
      ThrowParse(file, prefix, "neither image nor mask given");
    }
    LoadViewPixels(view, file, prefix, options);
    set.views.push_back(std::move(view));
  }
  return set;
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
    ThrowIo(path, "neither views.yaml nor a Middlebury *_par.txt in this folder");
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

}  // namespace visgrasp::camera
