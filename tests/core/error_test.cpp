#include "visgrasp/core/error.hpp"

#include <gtest/gtest.h>

#include <zlib.h>

#include <cmath>
#include <fstream>
#include <iterator>
#include <limits>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <utility>

#include "test_support.hpp"
#include "visgrasp/core/image.hpp"

namespace visgrasp::core {
namespace {

TEST(Error, MessageNamesFileFieldAndValueOnOneLine) {
  Error e(ErrorKind::kInvalidInput, "views.yaml", "views[2].K.fx", "-5", "must be > 0\npixels");
  EXPECT_STREQ(e.what(), "views.yaml: views[2].K.fx = -5: must be > 0 pixels");
  EXPECT_EQ(e.kind(), ErrorKind::kInvalidInput);
  EXPECT_EQ(e.file(), "views.yaml");
  EXPECT_EQ(e.field(), "views[2].K.fx");
  EXPECT_EQ(e.value(), "-5");
}

TEST(Error, IoErrorHasNoField) {
  VISGRASP_EXPECT_ERROR(ThrowIo("missing.ply", "no such file"), ErrorKind::kIo,
                        "missing.ply: no such file");
}

TEST(Validator, ReportsFirstViolatedConstraint) {
  Validator v("Options", "config.yaml");
  v.Require(true, "a", 1, "never")
      .Require(false, "mass", -0.5, "must be > 0")
      .Require(false, "dt", 0, "later");
  EXPECT_FALSE(v.ok());
  EXPECT_EQ(v.Message(), "Options.mass = -0.5: must be > 0");
  VISGRASP_EXPECT_ERROR(v.Throw(), ErrorKind::kInvalidInput,
                        "config.yaml: Options.mass = -0.5: must be > 0");
}

TEST(Validator, NonFiniteNumbersFailEveryRule) {
  // "must be >= 0" holds for infinity: a floating-point value must be finite as well.
  const double inf = std::numeric_limits<double>::infinity(), nan = std::nan("");
  Validator a("Options");
  a.Require(inf >= 0, "k", inf, "must be >= 0");
  EXPECT_EQ(a.Message(), "Options.k = inf: not a finite number (must be >= 0)");
  Validator b("Options");
  b.Require(!(nan < 0), "k", nan, "must be >= 0");
  EXPECT_EQ(b.Message(), "Options.k = nan: not a finite number (must be >= 0)");
  Validator c("Options");
  c.Require(true, "n", 1000000000, "an integer is only held to its rule")
      .Require(true, "x", -std::numeric_limits<double>::max(), "finite however large");
  EXPECT_TRUE(c.ok());
}

TEST(Validator, PassesWhenEverythingHolds) {
  Validator v("Options");
  v.Require(1 > 0, "x", 1, "must be > 0");
  EXPECT_TRUE(v.ok());
  EXPECT_NO_THROW(v.Throw());
}

TEST(Image, WriteReadRoundTripIsExactForPng) {
  const std::string dir = testing::TempDir("image");
  Image rgb(7, 5, 3);
  for (size_t i = 0; i < rgb.pixels.size(); ++i) rgb.pixels[i] = static_cast<std::uint8_t>(i * 37);
  WriteImage(dir + "/a.png", rgb);
  Image back = ReadImage(dir + "/a.png");
  EXPECT_EQ(back.width, 7);
  EXPECT_EQ(back.height, 5);
  EXPECT_EQ(back.channels, 3);
  EXPECT_EQ(back.pixels, rgb.pixels);
}

// The writer's own encoders: PNG exact in grey and colour, JPEG within its loss (a smooth
// ramp at quality 95), and OpenCV reads both back the same; another extension or an unwritable
// folder is a one-line error naming the file.
TEST(Image, WriterEncodesPngAndJpegAndRefusesOtherFormats) {
  const std::string dir = testing::TempDir("image_write");
  Image grey(64, 48, 1), rgb(64, 48, 3);
  for (int v = 0; v < 48; ++v)
    for (int u = 0; u < 64; ++u) {
      grey.at(u, v, 0) = static_cast<std::uint8_t>(2 * u + v);
      for (int c = 0; c < 3; ++c) rgb.at(u, v, c) = static_cast<std::uint8_t>(2 * u + v + 20 * c);
    }
  for (const Image* img : {&grey, &rgb}) {
    const std::string png = dir + "/x" + std::to_string(img->channels) + ".PNG";
    WriteImage(png, *img);
    EXPECT_EQ(ReadImage(png).pixels, img->pixels);
    const cv::Mat cv_png = cv::imread(png, cv::IMREAD_UNCHANGED);
    ASSERT_EQ(cv_png.channels(), img->channels);
    const std::string jpg = dir + "/x" + std::to_string(img->channels) + ".jpg";
    WriteImage(jpg, *img);
    const Image back = ReadImage(jpg);
    ASSERT_EQ(back.channels, img->channels);
    ASSERT_EQ(back.pixels.size(), img->pixels.size());
    int worst = 0;
    for (size_t i = 0; i < back.pixels.size(); ++i)
      worst = std::max(worst, std::abs(int{back.pixels[i]} - int{img->pixels[i]}));
    EXPECT_LE(worst, 6) << jpg;
    EXPECT_EQ(cv::imread(jpg, cv::IMREAD_UNCHANGED).channels(), img->channels);
  }
  VISGRASP_EXPECT_ERROR(WriteImage(dir + "/x.bmp", rgb), ErrorKind::kInvalidInput,
                        "x.bmp: image format = .bmp: visgrasp writes PNG (.png) and JPEG");
  VISGRASP_EXPECT_ERROR(WriteImage(dir + "/no/such/folder/x.png", rgb), ErrorKind::kIo,
                        "x.png: cannot write image");
}

TEST(Image, CorruptFileIsAParseError) {
  const std::string dir = testing::TempDir("image_bad");
  { std::ofstream(dir + "/bad.png") << "not a png"; }
  VISGRASP_EXPECT_ERROR(ReadImage(dir + "/bad.png"), ErrorKind::kParse,
                        "bad.png: image format: not a PNG or JPEG file");
  // Other formats are refused by name, printing nothing: OpenCV's decoders for them print on
  // stderr when a file is damaged (found by fuzz_image: BMP, DICOM, JPEG 2000, HDR).
  cv::Mat m(8, 8, CV_8UC3, cv::Scalar(1, 2, 3));
  ASSERT_TRUE(cv::imwrite(dir + "/image.bmp", m));
  std::string bmp;
  {
    std::ifstream in(dir + "/image.bmp", std::ios::binary);
    bmp.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  std::ofstream(dir + "/cut.bmp", std::ios::binary) << bmp.substr(0, 30);
  for (const char* name : {"/image.bmp", "/cut.bmp"}) {
    ::testing::internal::CaptureStderr();
    VISGRASP_EXPECT_ERROR(ReadImage(dir + name), ErrorKind::kParse,
                          "image format: a BMP image: visgrasp reads PNG and JPEG");
    EXPECT_EQ(::testing::internal::GetCapturedStderr(), "") << name;
  }
  VISGRASP_EXPECT_ERROR(ReadImage(dir + "/missing.png"), ErrorKind::kIo,
                        "missing.png: no such image file");
}

// Issue 20: libpng printed "libpng error: ..." on stderr before our one line, and a truncated
// JPEG was decoded with grey rows. Each damage is named (the chunk, the byte) and nothing else
// is printed.
TEST(Image, DamagedPngAndJpegFilesAreNamedAndPrintNothing) {
  const std::string dir = testing::TempDir("image_damaged");
  Image img(64, 48, 3);
  for (size_t i = 0; i < img.pixels.size(); ++i)
    img.pixels[i] = static_cast<uint8_t>(i * 7919 % 251);
  WriteImage(dir + "/ok.png", img);
  std::string png;
  {
    std::ifstream in(dir + "/ok.png", std::ios::binary);
    png.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  ASSERT_GT(png.size(), 100u);
  auto write = [&](const std::string& name, const std::string& bytes) {
    std::ofstream(dir + "/" + name, std::ios::binary) << bytes;
    return dir + "/" + name;
  };
  std::string flipped = png;
  flipped[png.size() / 2] = static_cast<char>(flipped[png.size() / 2] ^ 0x20);  // inside IDAT
  std::string huge = png;  // IHDR claims 100000 x 100000 pixels, its CRC made right
  for (int k : {16, 20}) {
    huge[k] = 0, huge[k + 1] = 1, huge[k + 2] = static_cast<char>(0x86),
    huge[k + 3] = static_cast<char>(0xa0);
  }
  const auto crc = crc32(crc32(0L, Z_NULL, 0), reinterpret_cast<const Bytef*>(&huge[12]), 17);
  for (int k = 0; k < 4; ++k) huge[29 + k] = static_cast<char>((crc >> (24 - 8 * k)) & 0xff);
  struct Case {
    std::string file;
    ErrorKind kind;
    std::string expect;
  };
  const Case cases[] = {
      {write("truncated.png", png.substr(0, png.size() / 2)), ErrorKind::kParse,
       "chunk IDAT at byte 33: length"},
      {write("flipped.png", flipped), ErrorKind::kParse, "CRC mismatch"},
      {write("no_end.png", png.substr(0, png.size() - 12)), ErrorKind::kParse, "no IEND"},
      {write("huge.png", huge), ErrorKind::kInvalidInput, "100000 x 100000 pixels"},
      {write("empty.png", ""), ErrorKind::kParse, "an empty file"},
  };
  for (const Case& c : cases) {
    ::testing::internal::CaptureStderr();
    VISGRASP_EXPECT_ERROR(ReadImage(c.file), c.kind, c.expect);
    EXPECT_EQ(::testing::internal::GetCapturedStderr(), "") << c.file;
  }
  // A JPEG cut short: libjpeg would fill the missing rows with grey, silently.
  cv::Mat m(48, 64, CV_8UC3);
  cv::randu(m, 0, 255);
  std::vector<uchar> jpg;
  ASSERT_TRUE(cv::imencode(".jpg", m, jpg));
  const std::string whole(jpg.begin(), jpg.end());
  EXPECT_EQ(ReadImage(write("ok.jpg", whole)).width, 64);
  VISGRASP_EXPECT_ERROR(ReadImage(write("cut.jpg", whole.substr(0, whole.size() / 2))),
                        ErrorKind::kParse, "no end-of-image marker");
  // Damage the CRCs and the end marker do not show: a byte of the PNG's zlib stream changed and
  // the chunk's CRC made right again (libpng: "incorrect data check" or the like), and a JPEG's
  // scan cut in the middle with its end marker put back (libjpeg's "premature end of data
  // segment", a warning it decodes past). Both were printed by the libraries, the JPEG decoded.
  std::string inflated = png;
  const size_t idat = png.find("IDAT");
  ASSERT_NE(idat, std::string::npos);
  const size_t idat_length =
      (static_cast<unsigned char>(png[idat - 2]) << 8) | static_cast<unsigned char>(png[idat - 1]);
  ASSERT_GT(idat_length, 20u);
  inflated[idat + 4 + idat_length / 2] =
      static_cast<char>(inflated[idat + 4 + idat_length / 2] ^ 0x55);
  const auto idat_crc = crc32(crc32(0L, Z_NULL, 0), reinterpret_cast<const Bytef*>(&inflated[idat]),
                              static_cast<uInt>(idat_length + 4));
  for (int k = 0; k < 4; ++k)
    inflated[idat + 4 + idat_length + k] = static_cast<char>((idat_crc >> (24 - 8 * k)) & 0xff);
  const std::string scan_cut = whole.substr(0, whole.size() * 2 / 3) + "\xff\xd9";
  for (const auto& [file, expect] :
       {std::pair{write("zlib.png", inflated), std::string("PNG: damaged image data (libpng: ")},
        std::pair{write("scan.jpg", scan_cut),
                  std::string("JPEG: damaged image data (libjpeg: ")}}) {
    ::testing::internal::CaptureStderr();
    VISGRASP_EXPECT_ERROR(ReadImage(file), ErrorKind::kParse, expect);
    EXPECT_EQ(::testing::internal::GetCapturedStderr(), "") << file;
  }
}

// PNG and JPEG are decoded with libpng and libjpeg directly (so that neither prints): the pixels
// are those OpenCV's reader gives, for every layout OpenCV writes (grey, colour, alpha, 16 bits,
// 1 bit; a JPEG in grey and colour, progressive, with restart markers). OpenCV's path:
// IMREAD_UNCHANGED, 16 bits scaled by 1/257, BGR(A) to RGB.
TEST(Image, PngAndJpegDecodeToOpenCvsPixels) {
  const std::string dir = testing::TempDir("image_layouts");
  cv::RNG rng(7);
  auto reference = [](const std::string& file) {
    cv::Mat m = cv::imread(file, cv::IMREAD_UNCHANGED);
    if (m.depth() == CV_16U) m.convertTo(m, CV_8U, 1.0 / 257.0);
    if (m.channels() == 3) cv::cvtColor(m, m, cv::COLOR_BGR2RGB);
    if (m.channels() == 4) cv::cvtColor(m, m, cv::COLOR_BGRA2RGB);
    return m;
  };
  struct Layout {
    std::string name;
    int type;
    std::vector<int> params;
  };
  const Layout layouts[] = {{"grey8.png", CV_8UC1, {}},
                            {"grey16.png", CV_16UC1, {}},
                            {"rgb8.png", CV_8UC3, {}},
                            {"rgb16.png", CV_16UC3, {}},
                            {"rgba8.png", CV_8UC4, {}},
                            {"bilevel.png", CV_8UC1, {cv::IMWRITE_PNG_BILEVEL, 1}},
                            {"grey.jpg", CV_8UC1, {cv::IMWRITE_JPEG_QUALITY, 90}},
                            {"rgb.jpg", CV_8UC3, {cv::IMWRITE_JPEG_QUALITY, 90}},
                            {"progressive.jpg", CV_8UC3, {cv::IMWRITE_JPEG_PROGRESSIVE, 1}},
                            {"restarts.jpg", CV_8UC3, {cv::IMWRITE_JPEG_RST_INTERVAL, 2}}};
  for (const Layout& l : layouts) {
    cv::Mat m(37, 53, l.type);
    rng.fill(m, cv::RNG::UNIFORM, 0, l.type == CV_16UC1 || l.type == CV_16UC3 ? 65536 : 256);
    if (l.name == "bilevel.png") m = (m > 127) & 255;
    const std::string file = dir + "/" + l.name;
    ASSERT_TRUE(cv::imwrite(file, m, l.params)) << file;
    const cv::Mat want = reference(file);
    const Image got = ReadImage(file);
    ASSERT_EQ(got.width, want.cols) << file;
    ASSERT_EQ(got.height, want.rows) << file;
    ASSERT_EQ(got.channels, want.channels()) << file;
    const cv::Mat wrapped(got.height, got.width, CV_8UC(got.channels),
                          const_cast<uint8_t*>(got.pixels.data()));
    EXPECT_EQ(cv::norm(wrapped, want, cv::NORM_INF), 0) << file;
  }
}

// Palette PNGs (OpenCV does not write them), built chunk by chunk: without and with a tRNS chunk
// (libpng's palette expansion then adds an alpha channel, which is dropped), interlaced, and a
// grey image with a tRNS colour key. Each reads as the palette's colours (grey values), as
// OpenCV's reader gives them for the palette ones.
TEST(Image, PalettePngsWithTransparencyReadAsTheirColours) {
  const std::string dir = testing::TempDir("image_palette");
  auto chunk = [](const std::string& type, const std::string& data) {
    std::string c;
    for (int k = 3; k >= 0; --k) c += static_cast<char>((data.size() >> (8 * k)) & 0xff);
    const std::string body = type + data;
    c += body;
    const auto crc = crc32(crc32(0L, Z_NULL, 0), reinterpret_cast<const Bytef*>(body.data()),
                           static_cast<uInt>(body.size()));
    for (int k = 3; k >= 0; --k) c += static_cast<char>((crc >> (8 * k)) & 0xff);
    return c;
  };
  constexpr int kW = 5, kH = 3;
  const unsigned char palette[4][3] = {{10, 20, 30}, {200, 0, 50}, {0, 255, 0}, {90, 90, 250}};
  auto index = [](int u, int v) { return (u + 2 * v) % 4; };
  auto png = [&](int colour, bool trns, bool interlaced) {
    std::string ihdr;
    for (int size : {kW, kH})
      for (int k = 3; k >= 0; --k) ihdr += static_cast<char>((size >> (8 * k)) & 0xff);
    ihdr += std::string{8, static_cast<char>(colour), 0, 0, static_cast<char>(interlaced)};
    // Raw rows, filter type 0; an Adam7 image's passes, each its own rows of its own pixels.
    std::string raw;
    auto pixel = [&](int u, int v) {
      return static_cast<char>(colour == 3 ? index(u, v) : 40 * index(u, v));
    };
    if (!interlaced) {
      for (int v = 0; v < kH; ++v) {
        raw += '\0';
        for (int u = 0; u < kW; ++u) raw += pixel(u, v);
      }
    } else {
      const int x0[7] = {0, 4, 0, 2, 0, 1, 0}, y0[7] = {0, 0, 4, 0, 2, 0, 1},
                dx[7] = {8, 8, 4, 4, 2, 2, 1}, dy[7] = {8, 8, 8, 4, 4, 2, 2};
      for (int p = 0; p < 7; ++p) {
        if (x0[p] >= kW || y0[p] >= kH) continue;
        for (int v = y0[p]; v < kH; v += dy[p]) {
          raw += '\0';
          for (int u = x0[p]; u < kW; u += dx[p]) raw += pixel(u, v);
        }
      }
    }
    std::string z(compressBound(static_cast<uLong>(raw.size())), '\0');
    uLongf zsize = static_cast<uLongf>(z.size());
    EXPECT_EQ(compress(reinterpret_cast<Bytef*>(z.data()), &zsize,
                       reinterpret_cast<const Bytef*>(raw.data()), static_cast<uLong>(raw.size())),
              Z_OK);
    z.resize(zsize);
    std::string file = "\x89PNG\r\n\x1a\n" + chunk("IHDR", ihdr);
    if (colour == 3) file += chunk("PLTE", std::string(reinterpret_cast<const char*>(palette), 12));
    if (trns)
      file += chunk("tRNS", colour == 3 ? std::string("\xff\x80\x00\x40", 4)
                                        : std::string("\x00\x28", 2));  // grey 40: clear
    return file + chunk("IDAT", z) + chunk("IEND", "");
  };
  struct Case {
    std::string name;
    int colour;
    bool trns, interlaced;
  };
  for (const Case& c :
       {Case{"palette.png", 3, false, false}, Case{"palette_trns.png", 3, true, false},
        Case{"palette_trns_adam7.png", 3, true, true}, Case{"grey_trns.png", 0, true, false}}) {
    const std::string file = dir + "/" + c.name;
    std::ofstream(file, std::ios::binary) << png(c.colour, c.trns, c.interlaced);
    const Image got = ReadImage(file);
    ASSERT_EQ(got.width, kW) << c.name;
    ASSERT_EQ(got.height, kH) << c.name;
    ASSERT_EQ(got.channels, c.colour == 3 ? 3 : 1) << c.name;
    for (int v = 0; v < kH; ++v)
      for (int u = 0; u < kW; ++u)
        for (int k = 0; k < got.channels; ++k)
          EXPECT_EQ(got.at(u, v, k), c.colour == 3 ? palette[index(u, v)][k] : 40 * index(u, v))
              << c.name << " at " << u << ", " << v;
    if (c.colour == 3) {  // OpenCV's reader: the same colours (BGR or BGRA)
      cv::Mat m = cv::imread(file, cv::IMREAD_UNCHANGED);
      ASSERT_FALSE(m.empty()) << c.name;
      EXPECT_EQ(m.at<uchar>(1, 0 * m.channels() + 2), palette[index(0, 1)][0]) << c.name;
    }
  }
}

}  // namespace
}  // namespace visgrasp::core
