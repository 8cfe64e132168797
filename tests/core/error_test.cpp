#include "visgrasp/core/error.hpp"

#include <gtest/gtest.h>

#include <zlib.h>

#include <cmath>
#include <fstream>
#include <iterator>
#include <limits>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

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

TEST(Image, CorruptFileIsAParseError) {
  const std::string dir = testing::TempDir("image_bad");
  { std::ofstream(dir + "/bad.png") << "not a png"; }
  VISGRASP_EXPECT_ERROR(ReadImage(dir + "/bad.png"), ErrorKind::kParse, "bad.png");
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
}

}  // namespace
}  // namespace visgrasp::core
