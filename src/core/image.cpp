#include "visgrasp/core/image.hpp"

#include <cstdio>  // jpeglib.h uses FILE and size_t

#include <jerror.h>
#include <jpeglib.h>  // before jerror.h, which uses its types
#include <png.h>
#include <zlib.h>

#include <cctype>
#include <csetjmp>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "visgrasp/core/error.hpp"

namespace visgrasp::core {

namespace {

std::uint32_t BigEndian32(const unsigned char* p) {
  return (std::uint32_t{p[0]} << 24) | (std::uint32_t{p[1]} << 16) | (std::uint32_t{p[2]} << 8) |
         std::uint32_t{p[3]};
}

bool IsPng(const std::vector<unsigned char>& b) {
  return b.size() >= 8 && std::memcmp(b.data(), "\x89PNG\r\n\x1a\n", 8) == 0;
}

bool IsJpeg(const std::vector<unsigned char>& b) {
  return b.size() >= 3 && b[0] == 0xff && b[1] == 0xd8 && b[2] == 0xff;
}

// What a file that is neither PNG nor JPEG looks like, for the message.
std::string FormatName(const std::vector<unsigned char>& b) {
  auto starts = [&](const char* magic, size_t n, size_t at = 0) {
    return b.size() >= at + n && std::memcmp(b.data() + at, magic, n) == 0;
  };
  if (starts("BM", 2)) return "a BMP image";
  if (starts("II*\0", 4) || starts("MM\0*", 4)) return "a TIFF image";
  if (starts("RIFF", 4) && starts("WEBP", 4, 8)) return "a WebP image";
  if (b.size() >= 2 && b[0] == 'P' && b[1] >= '1' && b[1] <= '7') return "a PNM image";
  if (starts("\0\0\0\x0cjP  ", 8) || starts("\xff\x4f\xff\x51", 4)) return "a JPEG 2000 image";
  if (starts("DICM", 4, 128)) return "a DICOM file";
  if (starts("#?RADIANCE", 10) || starts("#?RGBE", 6)) return "a Radiance HDR image";
  if (starts("\x76\x2f\x31\x01", 4)) return "an OpenEXR image";
  if (starts("GIF8", 4)) return "a GIF image";
  return "not a PNG or JPEG file";
}

// At most kMaxImagePixels, for every format.
void CheckPixelCount(const std::string& path, const std::string& field, std::uint32_t w,
                     std::uint32_t h) {
  if (static_cast<double>(w) * h > kMaxImagePixels) {
    ThrowInvalid(path, field, ToText(w) + " x " + ToText(h) + " pixels",
                 "more than the " + ToText(kMaxImagePixels) + " pixels an image may have");
  }
}

// A PNG's chunk structure, before libpng sees it, so that damage is named with the chunk and the
// byte: the signature, each chunk's length and CRC, IHDR first with a valid header and a size
// within kMaxImagePixels, an IDAT, and IEND. (Damage inside the IDAT's zlib stream under intact
// CRCs is left to DecodePng, which reports libpng's reason.)
void CheckPng(const std::string& path, const std::vector<unsigned char>& b) {
  if (!IsPng(b)) return;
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
      CheckPixelCount(path, "PNG IHDR", w, h);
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
  if (!IsJpeg(b)) return;
  size_t end = b.size();
  while (end > 2 && b[end - 1] == 0) --end;  // some writers pad
  if (end < 4 || b[end - 2] != 0xff || b[end - 1] != 0xd9) {
    ThrowParse(path, "JPEG",
               "no end-of-image marker: the file is truncated (" + ToText(b.size()) + " bytes)");
  }
}

// PNG and JPEG are decoded here, with libpng and libjpeg(-turbo) directly rather than through
// OpenCV: OpenCV leaves both libraries' default message handlers in place, which print on stderr
// ("libpng error: IDAT: incorrect data check", "Corrupt JPEG data: ...") and, for JPEG, go on
// decoding damaged data into grey rows. Here each library's error and warning goes to a handler
// that keeps the message, and the error leaves the decoder by longjmp (the libraries are C: a C++
// exception must not unwind through them). The functions that call setjmp hold no object with a
// destructor; the pixels live in the caller's Image.

struct PngSource {
  const unsigned char* data;
  size_t size;
  size_t at;
  char message[200];
};

void PngError(png_structp png, png_const_charp text) {
  auto* src = static_cast<PngSource*>(png_get_error_ptr(png));
  std::snprintf(src->message, sizeof src->message, "%s", text);
  png_longjmp(png, 1);
}

void PngWarning(png_structp, png_const_charp) {}  // ancillary trouble (a bad tEXt, gAMA): ignored

void PngRead(png_structp png, png_bytep out, png_size_t n) {
  auto* src = static_cast<PngSource*>(png_get_io_ptr(png));
  if (n > src->size - src->at) png_error(png, "the file ends inside a chunk");
  std::memcpy(out, src->data + src->at, n);
  src->at += n;
}

// The PNG's pixels as stored: grey (1 channel) or colour (3, RGB); palettes expanded, alpha
// dropped, 16 bits scaled to 8 (rounded: v / 257), 1, 2 and 4-bit grey expanded to 0-255.
// Returns false with src->message on damage.
bool DecodePngInto(PngSource* src, Image* image) {
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, src, PngError, PngWarning);
  if (png == nullptr)
    return std::snprintf(src->message, sizeof src->message, "out of memory"), false;
  png_infop info = png_create_info_struct(png);
  if (info == nullptr || setjmp(png_jmpbuf(png))) {
    png_destroy_read_struct(&png, info ? &info : nullptr, nullptr);
    return false;
  }
  png_set_read_fn(png, src, PngRead);
  png_read_info(png, info);
  const int colour = png_get_color_type(png, info), depth = png_get_bit_depth(png, info);
  if (colour == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(png);
  if ((colour & PNG_COLOR_MASK_COLOR) == 0 && depth < 8) png_set_expand_gray_1_2_4_to_8(png);
  // Every alpha channel goes: the file's own, and the one a tRNS chunk gives a palette (its
  // expansion adds one) or a grey or RGB image.
  png_set_strip_alpha(png);
  if (depth == 16) png_set_scale_16(png);
  const int passes = png_set_interlace_handling(png);
  png_read_update_info(png, info);
  const int channels = png_get_channels(png, info);
  const png_uint_32 width = png_get_image_width(png, info),
                    height = png_get_image_height(png, info);
  if ((channels != 1 && channels != 3) || png_get_rowbytes(png, info) != width * channels) {
    std::snprintf(src->message, sizeof src->message, "%d channels after expansion", channels);
    png_destroy_read_struct(&png, &info, nullptr);
    return false;
  }
  // Image's constructor may throw std::bad_alloc: the pixels are sized before the rows are read,
  // and a throw here leaves libpng's structures to the caller's catch (they are then leaked
  // once, for an image CheckPng already bounded to kMaxImagePixels).
  *image = Image(static_cast<int>(width), static_cast<int>(height), channels);
  for (int pass = 0; pass < passes; ++pass) {
    for (png_uint_32 v = 0; v < height; ++v)
      png_read_row(png, image->pixels.data() + static_cast<size_t>(v) * width * channels, nullptr);
  }
  png_read_end(png, nullptr);
  png_destroy_read_struct(&png, &info, nullptr);
  return true;
}

Image DecodePng(const std::string& path, const std::vector<unsigned char>& b) {
  PngSource src{b.data(), b.size(), 0, ""};
  Image image;
  if (!DecodePngInto(&src, &image))
    ThrowParse(path, "PNG", std::string("damaged image data (libpng: ") + src.message + ")");
  return image;
}

struct JpegErrors {
  jpeg_error_mgr manager;  // first: libjpeg hands this struct's address back as cinfo->err
  std::jmp_buf jump;
  char message[JMSG_LENGTH_MAX];
  bool refused;              // message is why the JPEG is refused, not libjpeg's reason for damage
  JDIMENSION width, height;  // the header's size, when refused for it (message empty)
};

void JpegFail(j_common_ptr cinfo) {
  auto* e = reinterpret_cast<JpegErrors*>(cinfo->err);
  (*cinfo->err->format_message)(cinfo, e->message);
  std::longjmp(e->jump, 1);
}

// libjpeg's warnings about the entropy-coded data are corrupt data it decodes past ("Corrupt
// JPEG data: premature end of data segment", a bad Huffman or arithmetic code, a lost restart
// marker, the file's end inside the scan): errors here. The others change no pixel and some
// cameras' files carry them: bytes after the image's end, an unknown JFIF revision or Adobe
// transform code, a damaged ICC profile (the pixels are read as stored), SOS parameters of a
// non-sequential file.
void JpegMessage(j_common_ptr cinfo, int level) {
  if (level >= 0) return;  // trace messages
  switch (cinfo->err->msg_code) {
    case JWRN_EXTRANEOUS_DATA:
    case JWRN_JFIF_MAJOR:
    case JWRN_ADOBE_XFORM:
    case JWRN_BOGUS_ICC:
    case JWRN_NOT_SEQUENTIAL:
      return;
    default:
      JpegFail(cinfo);
  }
}

void JpegOutput(j_common_ptr) {}

// The JPEG's pixels: grey (1 channel) or RGB (3). Returns false with e->message on damage.
bool DecodeJpegInto(const std::vector<unsigned char>& b, JpegErrors* e, Image* image) {
  jpeg_decompress_struct cinfo;
  cinfo.err = jpeg_std_error(&e->manager);
  e->manager.error_exit = JpegFail;
  e->manager.emit_message = JpegMessage;
  e->manager.output_message = JpegOutput;
  if (setjmp(e->jump)) {
    jpeg_destroy_decompress(&cinfo);
    return false;
  }
  jpeg_create_decompress(&cinfo);
  jpeg_mem_src(&cinfo, b.data(), static_cast<unsigned long>(b.size()));
  jpeg_read_header(&cinfo, TRUE);
  if (cinfo.jpeg_color_space == JCS_CMYK || cinfo.jpeg_color_space == JCS_YCCK) {
    std::snprintf(e->message, sizeof e->message, "a CMYK JPEG: save it as RGB or grey");
    e->refused = true;
    jpeg_destroy_decompress(&cinfo);
    return false;
  }
  cinfo.out_color_space = cinfo.num_components == 1 ? JCS_GRAYSCALE : JCS_RGB;
  if (static_cast<double>(cinfo.image_width) * cinfo.image_height > kMaxImagePixels) {
    e->width = cinfo.image_width, e->height = cinfo.image_height;
    e->refused = true;
    jpeg_destroy_decompress(&cinfo);
    return false;
  }
  jpeg_start_decompress(&cinfo);
  const int w = static_cast<int>(cinfo.output_width), h = static_cast<int>(cinfo.output_height),
            c = cinfo.output_components;
  *image = Image(w, h, c);
  while (cinfo.output_scanline < cinfo.output_height) {
    JSAMPROW row = image->pixels.data() + static_cast<size_t>(cinfo.output_scanline) * w * c;
    jpeg_read_scanlines(&cinfo, &row, 1);
  }
  jpeg_finish_decompress(&cinfo);
  jpeg_destroy_decompress(&cinfo);
  return true;
}

Image DecodeJpeg(const std::string& path, const std::vector<unsigned char>& b) {
  JpegErrors e{};
  Image image;
  if (!DecodeJpegInto(b, &e, &image)) {
    if (e.refused && e.message[0] == 0) CheckPixelCount(path, "JPEG", e.width, e.height);
    if (e.refused) ThrowInvalid(path, "JPEG", e.message, "not an image this reader takes");
    ThrowParse(path, "JPEG", std::string("damaged image data (libjpeg: ") + e.message + ")");
  }
  return image;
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
  if (IsPng(bytes)) return DecodePng(path, bytes);
  if (IsJpeg(bytes)) return DecodeJpeg(path, bytes);
  // Other formats are not read: OpenCV's decoders for them (BMP, TIFF, WebP, PNM, JPEG 2000,
  // DICOM, HDR, ...) print on stderr when a file is damaged ("imdecode_(...): can't read
  // header", GDCM's and OpenJPEG's own lines; found by fuzz_image) and some write temporary
  // files, so a damaged one could not be the one-line error.
  ThrowParse(path, "image format",
             FormatName(bytes) + ": visgrasp reads PNG and JPEG images " +
                 "and masks (convert it, e.g. `convert FILE out.png`)");
}

namespace {

void PngWrite(png_structp png, png_bytep data, png_size_t n) {
  auto* out = static_cast<std::vector<unsigned char>*>(png_get_io_ptr(png));
  out->insert(out->end(), data, data + n);
}

void PngFlush(png_structp) {}

// The image as a PNG (zlib's fastest level, as OpenCV wrote them), into `out`; false with
// `message` when libpng fails. Holds no object with a destructor across setjmp.
bool EncodePng(const Image& image, std::vector<unsigned char>* out, PngSource* err) {
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, err, PngError, PngWarning);
  if (png == nullptr)
    return std::snprintf(err->message, sizeof err->message, "out of memory"), false;
  png_infop info = png_create_info_struct(png);
  if (info == nullptr || setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, info ? &info : nullptr);
    return false;
  }
  png_set_write_fn(png, out, PngWrite, PngFlush);
  png_set_compression_level(png, 1);
  png_set_IHDR(png, info, static_cast<png_uint_32>(image.width),
               static_cast<png_uint_32>(image.height), 8,
               image.channels == 1 ? PNG_COLOR_TYPE_GRAY : PNG_COLOR_TYPE_RGB, PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_write_info(png, info);
  const size_t row = static_cast<size_t>(image.width) * image.channels;
  for (int v = 0; v < image.height; ++v)
    png_write_row(png, const_cast<png_bytep>(image.pixels.data() + static_cast<size_t>(v) * row));
  png_write_end(png, info);
  png_destroy_write_struct(&png, &info);
  return true;
}

// The image as a JPEG (quality 95, as OpenCV wrote them), into `out`.
bool EncodeJpeg(const Image& image, std::vector<unsigned char>* out, JpegErrors* e) {
  jpeg_compress_struct cinfo;
  cinfo.err = jpeg_std_error(&e->manager);
  e->manager.error_exit = JpegFail;
  e->manager.emit_message = JpegMessage;
  e->manager.output_message = JpegOutput;
  unsigned char* buffer = nullptr;
  unsigned long size = 0;
  if (setjmp(e->jump)) {
    jpeg_destroy_compress(&cinfo);
    std::free(buffer);
    return false;
  }
  jpeg_create_compress(&cinfo);
  jpeg_mem_dest(&cinfo, &buffer, &size);
  cinfo.image_width = static_cast<JDIMENSION>(image.width);
  cinfo.image_height = static_cast<JDIMENSION>(image.height);
  cinfo.input_components = image.channels;
  cinfo.in_color_space = image.channels == 1 ? JCS_GRAYSCALE : JCS_RGB;
  jpeg_set_defaults(&cinfo);
  jpeg_set_quality(&cinfo, 95, TRUE);
  jpeg_start_compress(&cinfo, TRUE);
  const size_t row = static_cast<size_t>(image.width) * image.channels;
  while (cinfo.next_scanline < cinfo.image_height) {
    JSAMPROW r = const_cast<JSAMPROW>(image.pixels.data() + cinfo.next_scanline * row);
    jpeg_write_scanlines(&cinfo, &r, 1);
  }
  jpeg_finish_compress(&cinfo);
  jpeg_destroy_compress(&cinfo);
  out->assign(buffer, buffer + size);
  std::free(buffer);
  return true;
}

}  // namespace

void WriteImage(const std::string& path, const Image& image) {
  if (image.empty() || (image.channels != 1 && image.channels != 3)) {
    ThrowInvalid(path, "image", ToText(image.channels) + " channels",
                 "cannot write an empty image or one without 1 or 3 channels");
  }
  std::string ext = std::filesystem::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  std::vector<unsigned char> bytes;
  if (ext == ".png") {
    PngSource err{nullptr, 0, 0, ""};
    if (!EncodePng(image, &bytes, &err))
      ThrowIo(path, std::string("cannot encode the PNG (libpng: ") + err.message + ")");
  } else if (ext == ".jpg" || ext == ".jpeg") {
    JpegErrors e{};
    if (!EncodeJpeg(image, &bytes, &e))
      ThrowIo(path, std::string("cannot encode the JPEG (libjpeg: ") + e.message + ")");
  } else {
    ThrowInvalid(path, "image format", ext.empty() ? "no extension" : ext,
                 "visgrasp writes PNG (.png) and JPEG (.jpg, .jpeg) images");
  }
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  if (f)
    f.write(reinterpret_cast<const char*>(bytes.data()),
            static_cast<std::streamsize>(bytes.size()));
  if (!f) ThrowIo(path, "cannot write image");
}

}  // namespace visgrasp::core
