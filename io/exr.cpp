#include "io/exr.h"

#include <ImathBox.h>
#include <ImathVec.h>
#include <ImfChannelList.h>
#include <ImfDoubleAttribute.h>
#include <ImfFloatAttribute.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfInputFile.h>
#include <ImfIntAttribute.h>
#include <ImfOutputFile.h>
#include <ImfStringAttribute.h>
#include <ImfTestFile.h>
#include <ImfVecAttribute.h>

#include <array>
#include <cmath>
#include <system_error>

#include "io/atomic_file.h"
#include "libblend/core/errors.h"

namespace blend::io {

namespace fs = std::filesystem;

namespace {

constexpr std::array<const char*, 8> kRequired = {
    "channels",         "compression",        "dataWindow",       "displayWindow",
    "lineOrder",        "pixelAspectRatio",   "screenWindowCenter", "screenWindowWidth"};

bool is_required(const std::string& name) {
  for (const char* r : kRequired)
    if (name == r) return true;
  return false;
}

/// Largest image the reader accepts (texels), against corrupt headers.
constexpr long long kMaxTexels = 1LL << 30;

[[noreturn]] void io_fail(const fs::path& path, const std::string& what) {
  throw IoError(path.string() + ": " + what);
}

}  // namespace

const char* exr_attribute_type(const ExrAttribute& value) {
  switch (value.index()) {
    case 0: return "string";
    case 1: return "int";
    case 2: return "double";
    case 3: return "v2d";
    default: return "v3d";
  }
}

void write_exr(const ExrImage& image, const fs::path& path) {
  const std::string what = "EXR image " + path.string();
  if (image.width < 1 || image.height < 1)
    throw InvalidInput(what + ": image size " + std::to_string(image.width) + " x " +
                       std::to_string(image.height) + " is empty");
  if (image.channels.empty()) throw InvalidInput(what + ": no channel to write");
  const std::size_t n = std::size_t(image.width) * std::size_t(image.height);
  for (const auto& [name, values] : image.channels) {
    if (name.empty()) throw InvalidInput(what + ": a channel has an empty name");
    if (values.size() != n)
      throw InvalidInput(what + ": channel " + name + " has " + std::to_string(values.size()) +
                         " values, expected width*height = " + std::to_string(n));
  }
  for (const auto& [name, value] : image.attributes) {
    if (name.empty()) throw InvalidInput(what + ": an attribute has an empty name");
    if (is_required(name))
      throw InvalidInput(what + ": attribute " + name + " is a required OpenEXR attribute and "
                         "cannot be set");
  }
  write_file_atomic(path, [&](const fs::path& tmp) {
    Imf::Header header(image.width, image.height);
    header.compression() = Imf::ZIP_COMPRESSION;
    Imf::FrameBuffer fb;
    const std::size_t row_bytes = sizeof(float) * std::size_t(image.width);
    for (const auto& [name, values] : image.channels) {
      header.channels().insert(name, Imf::Channel(Imf::FLOAT));
      fb.insert(name, Imf::Slice(Imf::FLOAT,
                                 reinterpret_cast<char*>(const_cast<float*>(values.data())),
                                 sizeof(float), row_bytes));
    }
    for (const auto& [name, value] : image.attributes) {
      std::visit(
          [&, &name = name](const auto& v) {
            using T = std::decay_t<decltype(v)>;
            if constexpr (std::is_same_v<T, std::string>)
              header.insert(name, Imf::StringAttribute(v));
            else if constexpr (std::is_same_v<T, int>)
              header.insert(name, Imf::IntAttribute(v));
            else if constexpr (std::is_same_v<T, double>)
              header.insert(name, Imf::DoubleAttribute(v));
            else if constexpr (std::is_same_v<T, Eigen::Vector2d>)
              header.insert(name, Imf::V2dAttribute(Imath::V2d(v.x(), v.y())));
            else
              header.insert(name, Imf::V3dAttribute(Imath::V3d(v.x(), v.y(), v.z())));
          },
          value);
    }
    Imf::OutputFile file(tmp.c_str(), header);
    file.setFrameBuffer(fb);
    file.writePixels(image.height);
  });
}

ExrImage read_exr(const fs::path& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) io_fail(path, "no such file");
  if (!fs::is_regular_file(path, ec)) io_fail(path, "not a regular file");
  if (fs::file_size(path, ec) == 0) io_fail(path, "file is empty (0 bytes)");
  bool tiled = false, deep = false, multipart = false;
  if (!Imf::isOpenExrFile(path.c_str(), tiled, deep, multipart))
    io_fail(path, "not an OpenEXR file (no OpenEXR magic number; unreadable or another format)");
  if (deep) io_fail(path, "deep OpenEXR images are not supported (expected a flat image)");
  ExrImage img;
  try {
    Imf::InputFile file(path.c_str());
    const Imf::Header& h = file.header();
    const Imath::Box2i dw = h.dataWindow();
    const long long w = (long long)dw.max.x - dw.min.x + 1, hh = (long long)dw.max.y - dw.min.y + 1;
    if (w < 1 || hh < 1 || w * hh > kMaxTexels)
      io_fail(path, "unsupported data window " + std::to_string(w) + " x " + std::to_string(hh));
    img.width = int(w);
    img.height = int(hh);
    const std::size_t n = std::size_t(w) * std::size_t(hh);
    Imf::FrameBuffer fb;
    for (auto it = h.channels().begin(); it != h.channels().end(); ++it) {
      if (it.channel().xSampling != 1 || it.channel().ySampling != 1)
        io_fail(path, std::string("channel ") + it.name() + " is subsampled (not supported)");
      auto& values = img.channels[it.name()];
      values.assign(n, 0.0f);
      fb.insert(it.name(), Imf::Slice::Make(Imf::FLOAT, values.data(), dw, sizeof(float),
                                            sizeof(float) * std::size_t(w)));
    }
    file.setFrameBuffer(fb);
    file.readPixels(dw.min.y, dw.max.y);
    for (auto it = h.begin(); it != h.end(); ++it) {
      const std::string name = it.name();
      if (is_required(name)) continue;
      const Imf::Attribute& a = it.attribute();
      if (auto* s = dynamic_cast<const Imf::StringAttribute*>(&a))
        img.attributes[name] = s->value();
      else if (auto* i = dynamic_cast<const Imf::IntAttribute*>(&a))
        img.attributes[name] = i->value();
      else if (auto* d = dynamic_cast<const Imf::DoubleAttribute*>(&a))
        img.attributes[name] = d->value();
      else if (auto* f = dynamic_cast<const Imf::FloatAttribute*>(&a))
        img.attributes[name] = double(f->value());
      else if (auto* v = dynamic_cast<const Imf::V2dAttribute*>(&a))
        img.attributes[name] = Eigen::Vector2d(v->value().x, v->value().y);
      else if (auto* vf = dynamic_cast<const Imf::V2fAttribute*>(&a))
        img.attributes[name] = Eigen::Vector2d(vf->value().x, vf->value().y);
      else if (auto* v3 = dynamic_cast<const Imf::V3dAttribute*>(&a))
        img.attributes[name] = Eigen::Vector3d(v3->value().x, v3->value().y, v3->value().z);
      else if (auto* v3f = dynamic_cast<const Imf::V3fAttribute*>(&a))
        img.attributes[name] = Eigen::Vector3d(v3f->value().x, v3f->value().y, v3f->value().z);
    }
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {
    io_fail(path, std::string("cannot read OpenEXR image: ") + e.what());
  }
  return img;
}

ExrImage to_exr_image(const DisplacementMap& map) {
  map.check("displacement map");
  ExrImage img;
  img.width = map.width;
  img.height = map.height;
  img.channels["X"] = map.dx;
  img.channels["Y"] = map.dy;
  img.channels["Z"] = map.dz;
  img.channels["height"] = map.height_channel;
  img.channels["mask"] = map.mask;
  img.attributes["blend.format"] = std::string(kDisplacementFormat);
  img.attributes["blend.uvMin"] = map.uv_min;
  img.attributes["blend.uvMax"] = map.uv_max;
  img.attributes["blend.origin"] = map.origin;
  img.attributes["blend.uvToWorld"] = map.uv_to_world;
  img.attributes["blend.frame"] = map.frame;
  img.attributes["blend.source"] = map.source;
  img.attributes["blend.software"] = map.software;
  return img;
}

DisplacementMap from_exr_image(const ExrImage& image, const std::string& name) {
  auto fail = [&](const std::string& m) -> void { throw IoError(name + ": " + m); };
  DisplacementMap m;
  m.width = image.width;
  m.height = image.height;
  auto channel = [&](const char* c, std::vector<float>& out) {
    const auto it = image.channels.find(c);
    if (it == image.channels.end()) {
      std::string have;
      for (const auto& [k, v] : image.channels) have += (have.empty() ? "" : ", ") + k;
      fail(std::string("missing channel \"") + c + "\" (a displacement map needs X, Y, Z, "
           "height and mask; the file has " + (have.empty() ? "none" : have) + ")");
    }
    out = it->second;
  };
  channel("X", m.dx);
  channel("Y", m.dy);
  channel("Z", m.dz);
  channel("height", m.height_channel);
  channel("mask", m.mask);
  auto attribute = [&](const char* a, auto& out) {
    using T = std::decay_t<decltype(out)>;
    const auto it = image.attributes.find(a);
    if (it == image.attributes.end())
      fail(std::string("missing attribute ") + a + " (not a libblend displacement map?)");
    if (!std::holds_alternative<T>(it->second))
      fail(std::string("attribute ") + a + " must be " + exr_attribute_type(ExrAttribute(std::in_place_type<T>)) +
           ", found " + exr_attribute_type(it->second));
    out = std::get<T>(it->second);
  };
  std::string format;
  attribute("blend.format", format);
  if (format != kDisplacementFormat)
    fail("attribute blend.format is \"" + format + "\", expected \"" + kDisplacementFormat + "\"");
  attribute("blend.uvMin", m.uv_min);
  attribute("blend.uvMax", m.uv_max);
  attribute("blend.origin", m.origin);
  attribute("blend.uvToWorld", m.uv_to_world);
  attribute("blend.frame", m.frame);
  attribute("blend.source", m.source);
  attribute("blend.software", m.software);
  try {
    m.check("invalid displacement map");
  } catch (const InvalidInput& e) {
    fail(e.what());
  }
  return m;
}

void write_displacement_exr(const DisplacementMap& map, const fs::path& path) {
  write_exr(to_exr_image(map), path);
}

DisplacementMap read_displacement_exr(const fs::path& path) {
  return from_exr_image(read_exr(path), path.string());
}

}  // namespace blend::io
