// View sets: N calibrated cameras with their images and/or silhouette masks, and the readers
// and writers of the on-disk formats (our views.yaml, Middlebury *_par.txt, ROS camera_info and
// OpenCV FileStorage intrinsics). The formats are documented in docs/formats.md.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "visgrasp/camera/camera.hpp"
#include "visgrasp/core/image.hpp"

namespace visgrasp::camera {

/// One calibrated view. Either image or mask (or both) is present.
struct View {
  std::string name;
  Camera camera;
  core::Image image;       ///< RGB or grey, camera.width x camera.height; may be empty
  core::Image mask;        ///< 1 channel, 0 background / 255 object; may be empty
  std::string image_file;  ///< where the image came from (for messages); may be empty
  std::string mask_file;
};

/// \brief N views of one object. `support_plane`, when known, is (a, b, c, d) with the object on
/// the side a x + b y + c z + d >= 0 (for our synthetic scenes: (0, 0, 1, 0), the table z = 0).
struct ViewSet {
  std::vector<View> views;
  std::optional<Eigen::Vector4d> support_plane;
  std::string source;  ///< the folder or file it was read from

  size_t size() const { return views.size(); }
};

/// Which parts of a view set to load from disk.
struct ReadViewsOptions {
  bool load_images = true;
  bool load_masks = true;
  /// Threads decoding the views' images and masks (views.yaml and COLMAP; the views and any
  /// error are the same for every count: the first bad view in order is the one named).
  int threads = 2;
};

inline constexpr const char* kViewsFormat = "visgrasp.views";
inline constexpr int kViewsVersion = 1;

/// \brief Reads a view set from `path`: a folder holding views.yaml, a views.yaml file, a
/// Middlebury folder (a *_par.txt beside its images) or a COLMAP text model (cameras.txt and
/// images.txt, ReadColmapText). Throws core::Error naming the file, field
/// and value on every problem: missing files, malformed YAML, wrong matrix sizes, non-positive
/// focal lengths, an image whose size disagrees with the calibration.
ViewSet ReadViewSet(const std::string& path, const ReadViewsOptions& options = {});

/// Reads our views.yaml (path of the file itself).
ViewSet ReadViewsYaml(const std::string& yaml_path, const ReadViewsOptions& options = {});

/// \brief Reads a Middlebury `*_par.txt` ("name k11..k33 r11..r33 t1 t2 t3" per line,
/// P = K [R t] mapping world to camera); images are looked up beside the file.
ViewSet ReadMiddlebury(const std::string& par_path, const ReadViewsOptions& options = {});

/// \brief Writes `views` into folder `dir`: views.yaml, images/NAME.png, masks/NAME.png (for the
/// views that have them). The folder is created. Doubles are written with 17 significant digits
/// so that ReadViewSet gives back the same numbers.
void WriteViewSet(const std::string& dir, const ViewSet& views);

/// \brief Reads a COLMAP text model: a folder holding cameras.txt and images.txt (as COLMAP's
/// `model_converter --output_type TXT` writes them; points3D.txt is not read). Camera models
/// SIMPLE_PINHOLE, PINHOLE, SIMPLE_RADIAL, RADIAL, OPENCV and FULL_OPENCV (its k4..k6 zero).
/// COLMAP puts pixel centres at +0.5 (the image's corner is the origin), we at integers: the
/// principal point moves by -0.5. Poses are world-to-camera there. Images are looked up beside
/// the model, in its images/, then in ../images and ../../images (a project's sparse/0). No masks
/// and no support plane. Throws core::Error naming the file, the line and the field.
ViewSet ReadColmapText(const std::string& dir, const ReadViewsOptions& options = {});

/// Writes `views` as a COLMAP text model into `dir`: cameras.txt (one camera per view: PINHOLE,
/// OPENCV with distortion, FULL_OPENCV when k3 is not 0), images.txt (poses, the images' file
/// names), an empty points3D.txt; numbers in their shortest exact form. ReadColmapText reads it
/// back (with the images beside it or in images/).
void WriteColmapText(const std::string& dir, const ViewSet& views);

/// Writes one camera's intrinsics as a ROS camera_info YAML in camera_calibration's layout
/// (plumb_bob; rectification identity, projection [K | 0]); ReadIntrinsicsYaml reads it back to
/// the same numbers.
void WriteCameraInfoYaml(const std::string& path, const Camera& camera,
                         const std::string& camera_name);

/// Intrinsics of one camera: what a calibration file holds.
struct Intrinsics {
  int width = 0;
  int height = 0;
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
  Eigen::Matrix<double, 5, 1> distortion = Eigen::Matrix<double, 5, 1>::Zero();
};

/// \brief Reads intrinsics from a ROS camera_info YAML (image_width, image_height,
/// camera_matrix, distortion_coefficients with distortion_model plumb_bob) or an OpenCV
/// FileStorage YAML (camera_matrix / distortion_coefficients as !!opencv-matrix); detected from
/// the content. Throws core::Error naming the file and field.
Intrinsics ReadIntrinsicsYaml(const std::string& path);

}  // namespace visgrasp::camera
