#include "visgrasp/core/image.hpp"

#include <zlib.h>

#include <cctype>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "visgrasp/core/error.hpp"

namespace visgrasp::core {

namespace {

std::uint32_t BigEndian32(const unsigned char* p) {
  return (std::uint32_t{p[0]} << 24) | (std::uint32_t{p[1]} << 16) | (std::uint32_t{p[2]} << 8) |
         std::uint32_t{p[3]};
}

// A PNG's chunk structure, before libpng sees it: libpng reports a damaged file on stderr by
// itself ("libpng error: ...") before OpenCV returns nothing, so the damage is found here and
// named instead: the signature, each chunk's length and CRC, IHDR first with a valid header and
// a size within kMaxImagePixels, an IDAT, and IEND. (The IDAT's zlib stream is left to libpng:
// inflating it twice would double the decoding time, and a damaged stream with intact CRCs is
// only made on purpose.)
void CheckPng(const std::string& path, const std::vector<unsigned char>& b) {
  static const unsigned char kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (b.size() < 8 || std::memcmp(b.data(), kSignature, 8) != 0) return;  // not a PNG
  size_t at = 8;
  bool header = false, data = false;
  while (true) {
    if (b.size() - at < 12) {
      ThrowParse(
          path, "PNG",
          "truncated at byte " + ToText(at) + " of " + ToText(b.size()) + " (no IEND chunk)");
    }
    const std::uint32_t length = BigEndian32(&b[at]);
    const std::string type(reinterpret_cast<const char*>(&b[at + 4]), 4);
    std::string shown = type;  // printable in the message
    for (char& c : shown) c = std::isalnum(static_cast<unsigned char>(c)) ? c : '?';
    const std::string where = "chunk " + shown + " at byte " + ToText(at);
    if (length > 0x7fffffffu || length > b.size() - at - 12) {
      ThrowParse(path, "PNG " + where,
                 "length " + ToText(length) + " runs past the end of the file (" +
                     ToText(b.size()) + " bytes): truncated or damaged");
    }
    const unsigned char* body = &b[at + 8];
    const auto crc =
        static_cast<std::uint32_t>(crc32(crc32(0L, Z_NULL, 0), &b[at + 4], length + 4));
    if (crc != BigEndian32(body + length)) {
      ThrowParse(path, "PNG " + where, "CRC mismatch: the file is damaged");
    }
    if (!header) {
      if (type != "IHDR" || length != 13)
        ThrowParse(path, "PNG " + where, "the first chunk must be IHDR");
      const std::uint32_t w = BigEndian32(body), h = BigEndian32(body + 4);
      const int depth = body[8], colour = body[9];
      const bool valid_depth =
          (colour == 0 && (depth == 1 || depth == 2 || depth == 4 || depth == 8 || depth == 16)) ||
          (colour == 3 && depth >= 1 && depth <= 8 && (depth & (depth - 1)) == 0) ||
          ((colour == 2 || colour == 4 || colour == 6) && (depth == 8 || depth == 16));
      if (w == 0 || h == 0 || w > 0x7fffffffu || h > 0x7fffffffu)
        ThrowParse(path, "PNG IHDR", ToText(w) + " x " + ToText(h) + " pixels: not an image size");
      if (static_cast<double>(w) * h > kMaxImagePixels) {
        ThrowInvalid(path, "PNG IHDR", ToText(w) + " x " + ToText(h) + " pixels",
                     "more than the " + ToText(kMaxImagePixels) + " pixels an image may have");
      }
      if (!valid_depth || body[10] != 0 || body[11] != 0 || body[12] > 1) {
        ThrowParse(path, "PNG IHDR",
                   "bit depth " + ToText(depth) + ", colour type " + ToText(colour) +
                       ": not a valid PNG header");
      }
      header = true;
    } else if (type == "IDAT") {
      data = true;
    } else if (type == "IEND") {
      if (!data) ThrowParse(path, "PNG", "no IDAT chunk: the file holds no pixels");
      return;
    }
    at += 12 + length;
  }
}

// A JPEG must end with its end-of-image marker: libjpeg decodes a truncated file silently, the
// missing rows grey.
void CheckJpeg(const std::string& path, const std::vector<unsigned char>& b) {
  if (b.size() < 3 || b[0] != 0xff || b[1] != 0xd8 || b[2] != 0xff) return;  // not a JPEG
  size_t end = b.size();
  while (end > 2 && b[end - 1] == 0) --end;  // some writers pad
  if (end < 4 || b[end - 2] != 0xff || b[end - 1] != 0xd9) {
    ThrowParse(path, "JPEG",
               "no end-of-image marker: the file is truncated (" + ToText(b.size()) + " bytes)");
  }
}

}  // namespace

Image ReadImage(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) ThrowIo(path, "no such image file");
  std::vector<unsigned char> bytes;
  {
    std::ifstream in(path, std::ios::binary);
    if (!in) ThrowIo(path, "cannot open for reading");
    bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  if (bytes.empty()) ThrowParse(path, "", "an empty file: not an image");
  CheckPng(path, bytes);
  CheckJpeg(path, bytes);
  cv::Mat mat;
  try {
    mat = cv::imdecode(bytes, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception&) {
    mat.release();
  }
  if (mat.empty()) ThrowParse(path, "", "not a decodable image");
  if (static_cast<double>(mat.total()) > kMaxImagePixels) {
    ThrowInvalid(path, "image", ToText(mat.cols) + " x " + ToText(mat.rows) + " pixels",
                 "more than the " + ToText(kMaxImagePixels) + " pixels an image may have");
  }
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
