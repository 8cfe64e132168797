#include "visgrasp/core/image.hpp"

#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "visgrasp/core/error.hpp"

namespace visgrasp::core {

Image ReadImage(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) ThrowIo(path, "no such image file");
  cv::Mat mat;
  try {
    mat = cv::imread(path, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception&) {
    mat.release();
  }
  if (mat.empty()) ThrowParse(path, "", "not a decodable image");
  if (mat.depth() != CV_8U) {
    cv::Mat converted;
    double scale = mat.depth() == CV_16U ? 1.0 / 257.0 : 1.0;
    mat.convertTo(converted, CV_8U, scale);
    mat = converted;
  }
  cv::Mat rgb;
  switch (mat.channels()) {
    case 1:
      rgb = mat;
      break;
    case 3:
      cv::cvtColor(mat, rgb, cv::COLOR_BGR2RGB);
      break;
    case 4:
      cv::cvtColor(mat, rgb, cv::COLOR_BGRA2RGB);
      break;
    default:
      ThrowParse(path, "channels", "unsupported channel count " + ToText(mat.channels()));
  }
  Image image(rgb.cols, rgb.rows, rgb.channels());
  for (int v = 0; v < rgb.rows; ++v) {
    std::memcpy(&image.pixels[static_cast<size_t>(v) * rgb.cols * rgb.channels()], rgb.ptr(v),
                static_cast<size_t>(rgb.cols) * rgb.channels());
  }
  return image;
}

void WriteImage(const std::string& path, const Image& image) {
  if (image.empty() || (image.channels != 1 && image.channels != 3)) {
    ThrowInvalid(path, "image", ToText(image.channels) + " channels",
                 "cannot write an empty image or one without 1 or 3 channels");
  }
  cv::Mat mat(image.height, image.width, image.channels == 1 ? CV_8UC1 : CV_8UC3,
              const_cast<std::uint8_t*>(image.pixels.data()));
  cv::Mat out;  // never convert in place: `mat` wraps the caller's pixels
  if (image.channels == 3) {
    cv::cvtColor(mat, out, cv::COLOR_RGB2BGR);
  } else {
    out = mat;
  }
  bool ok = false;
  try {
    ok = cv::imwrite(path, out);
  } catch (const cv::Exception&) {
    ok = false;
  }
  if (!ok) ThrowIo(path, "cannot write image");
}

}  // namespace visgrasp::core
