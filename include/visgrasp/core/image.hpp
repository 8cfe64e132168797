// Plain 8-bit images and masks, so that public headers need no OpenCV: row-major, channels
// interleaved (RGB order for 3 channels), pixel (u, v) at index (v * width + u) * channels.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace visgrasp::core {

struct Image {
  int width = 0;
  int height = 0;
  int channels = 0;                  ///< 1 (grey or mask: 0 background, 255 object) or 3 (RGB)
  std::vector<std::uint8_t> pixels;  ///< width * height * channels bytes

  Image() = default;
  Image(int w, int h, int c, std::uint8_t fill = 0)
      : width(w), height(h), channels(c), pixels(static_cast<size_t>(w) * h * c, fill) {}
  bool empty() const { return pixels.empty(); }
  std::uint8_t& at(int u, int v, int c = 0) {
    return pixels[(static_cast<size_t>(v) * width + u) * channels + c];
  }
  std::uint8_t at(int u, int v, int c = 0) const {
    return pixels[(static_cast<size_t>(v) * width + u) * channels + c];
  }
};

/// The largest image ReadImage takes: 100 megapixels (a 12-bit 100 MP camera's frame).
inline constexpr double kMaxImagePixels = 1e8;

/// Reads a PNG or JPEG image or mask (libpng and libjpeg, their messages kept: nothing is
/// printed); 1 or 3 channels as stored (docs/formats.md, "Images and masks"). A PNG's chunk
/// structure and CRCs are checked first (a damaged PNG is named, with the chunk and the byte).
/// Other formats are refused by name. Throws core::Error (kIo when missing, kParse when damaged,
/// undecodable or another format, kInvalidInput beyond kMaxImagePixels).
Image ReadImage(const std::string& path);
/// Writes an image as PNG (.png) or JPEG (.jpg, .jpeg, quality 95), by the extension (libpng,
/// libjpeg). Throws core::Error: kInvalidInput for another extension, kIo when it cannot write.
void WriteImage(const std::string& path, const Image& image);

}  // namespace visgrasp::core
