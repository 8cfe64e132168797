// core::Image <-> cv::Mat (internal to the library; public headers carry no OpenCV).
#pragma once

#include <cstring>
#include <opencv2/core.hpp>

#include "visgrasp/core/image.hpp"

namespace visgrasp::internal {

/// A cv::Mat header over the image's pixels (no copy; RGB order kept).
inline cv::Mat Wrap(const core::Image& img) {
  return cv::Mat(img.height, img.width, img.channels == 1 ? CV_8UC1 : CV_8UC3,
                 const_cast<std::uint8_t*>(img.pixels.data()));
}

inline core::Image FromMat(const cv::Mat& m) {
  core::Image img(m.cols, m.rows, m.channels());
  for (int v = 0; v < m.rows; ++v) {
    std::memcpy(&img.pixels[static_cast<size_t>(v) * m.cols * m.channels()], m.ptr(v),
                static_cast<size_t>(m.cols) * m.channels());
  }
  return img;
}

}  // namespace visgrasp::internal
