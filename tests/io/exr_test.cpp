// OpenEXR images and displacement-map files (io/exr.h): exact round trips
// of every channel and attribute, and the error contract.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>

#include "io/exr.h"
#include "libblend/core/errors.h"
#include "tests/test_support.h"

namespace fs = std::filesystem;
using blend::DisplacementMap;
using blend::IoError;
using blend::InvalidInput;
using namespace blend::io;

namespace {

class Exr : public blend::test::TempDirTest {
 protected:
  bool only_file(const std::string& name) const {
    int n = 0;
    for (const auto& e : fs::directory_iterator(dir_)) {
      ++n;
      if (e.path().filename() != name) return false;
    }
    return n == 1;
  }
};

/// A 7 × 5 map whose channels hold distinct values that are not short
/// decimals (float rounding would show), including negatives, a denormal
/// and the extremes of float.
DisplacementMap sample_map() {
  DisplacementMap m;
  m.width = 7;
  m.height = 5;
  const std::size_t n = m.texels();
  for (std::size_t i = 0; i < n; ++i) {
    const float t = float(i);
    m.dx.push_back(std::sin(1.3f * t) / 3.0f);
    m.dy.push_back(-t / 7.0f);
    m.dz.push_back(std::exp(-0.1f * t) * 1e-3f);
    m.height_channel.push_back(std::cos(0.7f * t) * 0.05f);
    m.mask.push_back(std::fmod(t * 0.37f, 1.0f));
  }
  m.dx[3] = std::numeric_limits<float>::denorm_min();
  m.dy[4] = std::numeric_limits<float>::max();
  m.dz[5] = std::numeric_limits<float>::lowest();
  m.mask[0] = 1.0f;
  const double tau = 1.0 / 3.0;  // texel size, not a binary fraction
  m.uv_min = {-0.1, 0.7};
  m.uv_max = m.uv_min + Eigen::Vector2d(7 * tau, 5 * tau);
  m.origin = {0.123456789012345678, -1e-17};
  m.uv_to_world = M_PI;
  m.frame = "custom frame: t_u, n x t_u, n";
  m.source = "patch caf\xc3\xa9.ply (sha256 0123abcd)";  // UTF-8
  m.software = "blend 0.1.0+test";
  return m;
}

}  // namespace

TEST_F(Exr, DisplacementMapRoundTripsEveryChannelAndAttributeExactly) {
  const DisplacementMap m = sample_map();
  write_displacement_exr(m, path("m.exr"));
  EXPECT_TRUE(only_file("m.exr"));  // no temporary left behind
  const DisplacementMap r = read_displacement_exr(path("m.exr"));
  EXPECT_EQ(r.width, m.width);
  EXPECT_EQ(r.height, m.height);
  EXPECT_EQ(r.dx, m.dx);
  EXPECT_EQ(r.dy, m.dy);
  EXPECT_EQ(r.dz, m.dz);
  EXPECT_EQ(r.height_channel, m.height_channel);
  EXPECT_EQ(r.mask, m.mask);
  EXPECT_EQ(r.uv_min, m.uv_min);
  EXPECT_EQ(r.uv_max, m.uv_max);
  EXPECT_EQ(r.origin, m.origin);
  EXPECT_EQ(r.uv_to_world, m.uv_to_world);
  EXPECT_EQ(r.frame, m.frame);
  EXPECT_EQ(r.source, m.source);
  EXPECT_EQ(r.software, m.software);
}

TEST_F(Exr, FileLayoutUsesTheDocumentedChannelAndAttributeNames) {
  write_displacement_exr(sample_map(), path("m.exr"));
  const ExrImage img = read_exr(path("m.exr"));
  ASSERT_EQ(img.channels.size(), 5u);
  for (const char* c : {"X", "Y", "Z", "height", "mask"}) EXPECT_TRUE(img.channels.count(c)) << c;
  EXPECT_EQ(img.channels.at("Y")[4], std::numeric_limits<float>::max());  // row 0, column 4
  EXPECT_EQ(std::get<std::string>(img.attributes.at("blend.format")), kDisplacementFormat);
  EXPECT_TRUE(std::holds_alternative<Eigen::Vector2d>(img.attributes.at("blend.uvMin")));
  EXPECT_TRUE(std::holds_alternative<Eigen::Vector2d>(img.attributes.at("blend.uvMax")));
  EXPECT_TRUE(std::holds_alternative<Eigen::Vector2d>(img.attributes.at("blend.origin")));
  EXPECT_TRUE(std::holds_alternative<double>(img.attributes.at("blend.uvToWorld")));
  for (const char* a : {"blend.frame", "blend.source", "blend.software"})
    EXPECT_TRUE(std::holds_alternative<std::string>(img.attributes.at(a))) << a;
  // OpenEXR's required attributes are not reported as custom ones.
  EXPECT_EQ(img.attributes.count("dataWindow"), 0u);
  EXPECT_EQ(img.attributes.count("compression"), 0u);
}

TEST_F(Exr, GenericImageRoundTripsIntAndVectorAttributes) {
  ExrImage img;
  img.width = 3;
  img.height = 2;
  img.channels["depth"] = {1, 2, 3, 4, 5, 6};
  img.channels["a"] = {-1, -2, -3, -4, -5, -6.5f};
  img.attributes["count"] = 42;
  img.attributes["direction"] = Eigen::Vector3d(0.1, -0.2, 1.0 / 3.0);
  img.attributes["note"] = std::string("");
  write_exr(img, path("g.exr"));
  const ExrImage r = read_exr(path("g.exr"));
  EXPECT_EQ(r.width, 3);
  EXPECT_EQ(r.height, 2);
  EXPECT_EQ(r.channels, img.channels);
  EXPECT_EQ(std::get<int>(r.attributes.at("count")), 42);
  EXPECT_EQ(std::get<Eigen::Vector3d>(r.attributes.at("direction")),
            Eigen::Vector3d(0.1, -0.2, 1.0 / 3.0));
  EXPECT_EQ(std::get<std::string>(r.attributes.at("note")), "");
}

TEST_F(Exr, MissingFileIsAnIoErrorNamingIt) {
  try {
    read_displacement_exr(path("absent.exr"));
    FAIL() << "no exception";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("absent.exr"), std::string::npos) << e.what();
  }
}

TEST_F(Exr, NonExrFileIsAnIoError) {
  std::ofstream(path("fake.exr")) << "ply\nformat ascii 1.0\nend_header\n";
  try {
    read_displacement_exr(path("fake.exr"));
    FAIL() << "no exception";
  } catch (const IoError& e) {
    const std::string w = e.what();
    EXPECT_NE(w.find("fake.exr"), std::string::npos) << w;
    EXPECT_NE(w.find("not an OpenEXR file"), std::string::npos) << w;
  }
  std::ofstream(path("empty.exr")).close();
  EXPECT_THROW(read_exr(path("empty.exr")), IoError);
}

TEST_F(Exr, TruncatedFileIsAnIoError) {
  write_displacement_exr(sample_map(), path("m.exr"));
  const auto size = fs::file_size(path("m.exr"));
  fs::resize_file(path("m.exr"), size / 2);
  try {
    read_displacement_exr(path("m.exr"));
    FAIL() << "no exception";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("m.exr"), std::string::npos) << e.what();
  }
}

TEST_F(Exr, MissingChannelIsAnIoErrorNamingTheChannel) {
  ExrImage img = to_exr_image(sample_map());
  img.channels.erase("mask");
  write_exr(img, path("nomask.exr"));
  try {
    read_displacement_exr(path("nomask.exr"));
    FAIL() << "no exception";
  } catch (const IoError& e) {
    const std::string w = e.what();
    EXPECT_NE(w.find("nomask.exr"), std::string::npos) << w;
    EXPECT_NE(w.find("\"mask\""), std::string::npos) << w;
  }
}

TEST_F(Exr, MissingOrMistypedAttributeIsAnIoError) {
  {
    ExrImage img = to_exr_image(sample_map());
    img.attributes["blend.uvMin"] = std::string("0 0");
    write_exr(img, path("typed.exr"));
    try {
      read_displacement_exr(path("typed.exr"));
      FAIL() << "no exception";
    } catch (const IoError& e) {
      const std::string w = e.what();
      EXPECT_NE(w.find("typed.exr"), std::string::npos) << w;
      EXPECT_NE(w.find("blend.uvMin must be v2d, found string"), std::string::npos) << w;
    }
  }
  {
    ExrImage img = to_exr_image(sample_map());
    img.attributes.erase("blend.uvToWorld");
    write_exr(img, path("noscale.exr"));
    EXPECT_THROW(read_displacement_exr(path("noscale.exr")), IoError);
  }
  {
    ExrImage img = to_exr_image(sample_map());
    img.attributes["blend.format"] = std::string("something else 2");
    write_exr(img, path("format.exr"));
    EXPECT_THROW(read_displacement_exr(path("format.exr")), IoError);
  }
  {
    // Valid types, invalid content: texels that are not square.
    ExrImage img = to_exr_image(sample_map());
    img.attributes["blend.uvMax"] = Eigen::Vector2d(10.0, 10.0);
    write_exr(img, path("square.exr"));
    try {
      read_displacement_exr(path("square.exr"));
      FAIL() << "no exception";
    } catch (const IoError& e) {
      EXPECT_NE(std::string(e.what()).find("not square"), std::string::npos) << e.what();
    }
  }
}

TEST_F(Exr, NonFiniteTexelInAFileIsAnIoError) {
  ExrImage img = to_exr_image(sample_map());
  img.channels["Z"][6] = std::numeric_limits<float>::quiet_NaN();
  write_exr(img, path("nan.exr"));  // a generic image may hold NaN
  try {
    read_displacement_exr(path("nan.exr"));
    FAIL() << "no exception";
  } catch (const IoError& e) {
    const std::string w = e.what();
    EXPECT_NE(w.find("non-finite"), std::string::npos) << w;
    EXPECT_NE(w.find("(6, 0)"), std::string::npos) << w;
  }
}

TEST_F(Exr, InvalidMapIsRefusedBeforeAnythingIsWritten) {
  DisplacementMap m = sample_map();
  m.dz.pop_back();
  EXPECT_THROW(write_displacement_exr(m, path("bad.exr")), InvalidInput);
  m = sample_map();
  m.dx[2] = std::numeric_limits<float>::infinity();
  EXPECT_THROW(write_displacement_exr(m, path("bad.exr")), InvalidInput);
  m = sample_map();
  m.uv_to_world = 0.0;
  EXPECT_THROW(write_displacement_exr(m, path("bad.exr")), InvalidInput);
  m = sample_map();
  m.mask[1] = 1.5f;
  EXPECT_THROW(write_displacement_exr(m, path("bad.exr")), InvalidInput);
  EXPECT_TRUE(fs::is_empty(dir_));
  ExrImage img;
  img.width = 2;
  img.height = 1;
  img.channels["a"] = {1, 2};
  img.attributes["dataWindow"] = 3;
  EXPECT_THROW(write_exr(img, path("bad.exr")), InvalidInput);
  EXPECT_TRUE(fs::is_empty(dir_));
}

TEST_F(Exr, UnwritableTargetIsAnIoErrorAndLeavesNoFile) {
  EXPECT_THROW(write_displacement_exr(sample_map(), dir_ / "no-such-dir" / "m.exr"), IoError);
  fs::create_directories(path("adir.exr"));
  EXPECT_THROW(write_displacement_exr(sample_map(), path("adir.exr")), IoError);
  EXPECT_TRUE(only_file("adir.exr"));
}
