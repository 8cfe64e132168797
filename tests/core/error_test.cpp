#include "visgrasp/core/error.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <limits>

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

}  // namespace
}  // namespace visgrasp::core
