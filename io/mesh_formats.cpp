#include "io/mesh_formats.h"

#include <algorithm>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <system_error>

#include "libblend/core/errors.h"

namespace blend::io::detail {
namespace {

// ---- text helpers ------------------------------------------------------------

bool is_space(char c) {
  return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\f' || c == '\v';
}

/// Splits `line` at whitespace into `out` (views into `line`).
void split(std::string_view line, std::vector<std::string_view>& out) {
  out.clear();
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && is_space(line[i])) ++i;
    const std::size_t b = i;
    while (i < line.size() && !is_space(line[i])) ++i;
    if (i > b) out.push_back(line.substr(b, i - b));
  }
}

/// Line-by-line reader; strips '\r' and, with `comment` set, everything from
/// that character on.
class Lines {
 public:
  Lines(std::string_view text, char comment) : text_(text), comment_(comment) {}
  bool next(std::string_view& line) {
    if (pos_ >= text_.size()) return false;
    std::size_t e = text_.find('\n', pos_);
    if (e == std::string_view::npos) e = text_.size();
    line = text_.substr(pos_, e - pos_);
    pos_ = e + 1;
    ++line_;
    if (comment_ != '\0') {
      if (const auto c = line.find(comment_); c != std::string_view::npos) line = line.substr(0, c);
    }
    return true;
  }
  std::size_t line_number() const { return line_; }

 private:
  std::string_view text_;
  char comment_;
  std::size_t pos_ = 0;
  std::size_t line_ = 0;
};

std::string quote(std::string_view s) {
  std::string r = "'";
  for (char c : s.substr(0, 40)) r += (static_cast<unsigned char>(c) < 32 || c == 127) ? '?' : c;
  if (s.size() > 40) r += "...";
  return r + "'";
}

[[noreturn]] void fail_at(const std::string& file, std::size_t line, const std::string& what) {
  throw IoError(file + ":" + std::to_string(line) + ": " + what);
}
[[noreturn]] void fail(const std::string& file, const std::string& what) {
  throw IoError(file + ": " + what);
}

bool to_double(std::string_view s, double& v) {
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

bool to_int(std::string_view s, std::int64_t& v) {
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

std::uint8_t unit_to_byte(double c) {
  if (!(c >= 0.0)) return 0;  // also NaN
  if (c >= 1.0) return 255;
  return static_cast<std::uint8_t>(std::lround(c * 255.0));
}

std::uint8_t int_to_byte(double c) {
  if (!(c >= 0.0)) return 0;
  if (c >= 255.0) return 255;
  return static_cast<std::uint8_t>(std::lround(c));
}

// ---- OBJ ---------------------------------------------------------------------

}  // namespace

RawMesh parse_obj(std::string_view text, const std::string& file, bool read_colors) {
  RawMesh m;
  Lines lines(text, '#');
  std::string_view line;
  std::vector<std::string_view> tok;
  std::vector<double> colors;  // 3 per vertex while all vertices have them
  bool all_colored = true;
  while (lines.next(line)) {
    split(line, tok);
    if (tok.empty()) continue;
    if (tok[0] == "v") {
      if (tok.size() < 4) fail_at(file, lines.line_number(), "vertex with fewer than 3 coordinates");
      for (int k = 1; k <= 3; ++k) {
        double v;
        if (!to_double(tok[k], v)) {
          fail_at(file, lines.line_number(), "bad coordinate " + quote(tok[k]));
        }
        m.xyz.push_back(v);
      }
      if (read_colors && all_colored && tok.size() == 7) {
        for (int k = 4; k <= 6; ++k) {
          double c;
          if (!to_double(tok[k], c)) {
            fail_at(file, lines.line_number(), "bad colour value " + quote(tok[k]));
          }
          colors.push_back(c);
        }
      } else {
        all_colored = false;
      }
    } else if (tok[0] == "f") {
      const std::int64_t nv = static_cast<std::int64_t>(m.n_vertices());
      for (std::size_t k = 1; k < tok.size(); ++k) {
        std::string_view t = tok[k];
        if (const auto s = t.find('/'); s != std::string_view::npos) t = t.substr(0, s);
        std::int64_t i;
        if (!to_int(t, i)) fail_at(file, lines.line_number(), "bad vertex index " + quote(tok[k]));
        // 1-based; negative: relative to the vertices read so far; 0: invalid.
        m.corners.push_back(i > 0 ? i - 1 : (i < 0 ? nv + i : -1));
      }
      m.face_start.push_back(m.corners.size());
      m.face_line.push_back(lines.line_number());
    }
    // vt, vn, g, o, s, usemtl, mtllib, l, p, ...: ignored.
  }
  if (read_colors && all_colored && m.n_vertices() > 0) {
    m.rgb.resize(colors.size());
    for (std::size_t i = 0; i < colors.size(); ++i) m.rgb[i] = unit_to_byte(colors[i]);
  }
  return m;
}

// ---- OFF ---------------------------------------------------------------------

RawMesh parse_off(std::string_view text, const std::string& file, bool read_colors) {
  RawMesh m;
  Lines lines(text, '#');
  std::string_view line;
  std::vector<std::string_view> tok;

  // Header keyword: [ST][C][N][4][n]OFF.
  while (lines.next(line)) {
    split(line, tok);
    if (!tok.empty()) break;
  }
  if (tok.empty()) fail(file, "not an OFF file (no header)");
  const std::string_view kw = tok[0];
  if (kw.size() < 3 || kw.substr(kw.size() - 3) != "OFF") {
    fail_at(file, lines.line_number(), "not an OFF file: header is " + quote(kw));
  }
  std::string_view prefix = kw.substr(0, kw.size() - 3);
  bool has_st = false, has_c = false, has_n = false;
  if (prefix.starts_with("ST")) {
    has_st = true;
    prefix.remove_prefix(2);
  }
  if (prefix.starts_with("C")) {
    has_c = true;
    prefix.remove_prefix(1);
  }
  if (prefix.starts_with("N")) {
    has_n = true;
    prefix.remove_prefix(1);
  }
  if (!prefix.empty()) {
    fail_at(file, lines.line_number(),
            "unsupported OFF variant " + quote(kw) + " (only [ST][C][N]OFF in 3D)");
  }
  std::vector<std::string_view> counts(tok.begin() + 1, tok.end());
  if (!counts.empty() && counts[0] == "BINARY") {
    fail_at(file, lines.line_number(), "binary OFF is not supported");
  }
  while (counts.size() < 2 && lines.next(line)) {  // counts may follow on later lines
    split(line, tok);
    counts.insert(counts.end(), tok.begin(), tok.end());  // views into `text`
  }
  std::int64_t nv = 0, nf = 0;
  if (counts.size() < 2 || !to_int(counts[0], nv) || !to_int(counts[1], nf) || nv < 0 || nf < 0) {
    fail_at(file, lines.line_number(), "bad OFF vertex/face counts");
  }
  const std::size_t budget = text.size();  // each record takes at least one byte
  if (static_cast<std::uint64_t>(nv) > budget || static_cast<std::uint64_t>(nf) > budget) {
    fail(file, "truncated: header declares " + std::to_string(nv) + " vertices and " +
                   std::to_string(nf) + " faces");
  }
  m.xyz.reserve(static_cast<std::size_t>(nv) * 3);

  std::vector<double> colors;
  bool float_colors = false;
  const std::size_t fixed = 3 + (has_n ? 3 : 0);
  for (std::int64_t i = 0; i < nv;) {
    if (!lines.next(line)) {
      fail(file, "truncated: expected " + std::to_string(nv) + " vertices, found " +
                     std::to_string(i));
    }
    split(line, tok);
    if (tok.empty()) continue;
    if (tok.size() < 3) fail_at(file, lines.line_number(), "vertex with fewer than 3 coordinates");
    for (int k = 0; k < 3; ++k) {
      double v;
      if (!to_double(tok[k], v)) {
        fail_at(file, lines.line_number(), "bad coordinate " + quote(tok[k]));
      }
      m.xyz.push_back(v);
    }
    if (has_c && read_colors) {
      std::size_t nc = tok.size() > fixed ? tok.size() - fixed : 0;
      if (has_st) nc = nc >= 2 ? nc - 2 : 0;
      if (nc != 3 && nc != 4) {
        fail_at(file, lines.line_number(), "COFF vertex without an r g b [a] colour");
      }
      for (std::size_t k = fixed; k < fixed + 3; ++k) {
        double c;
        if (!to_double(tok[k], c)) {
          fail_at(file, lines.line_number(), "bad colour value " + quote(tok[k]));
        }
        if (tok[k].find_first_of(".eE") != std::string_view::npos) float_colors = true;
        colors.push_back(c);
      }
    }
    ++i;
  }
  if (has_c && read_colors) {
    m.rgb.resize(colors.size());
    for (std::size_t i = 0; i < colors.size(); ++i) {
      m.rgb[i] = float_colors ? unit_to_byte(colors[i]) : int_to_byte(colors[i]);
    }
  }

  m.corners.reserve(static_cast<std::size_t>(nf) * 3);
  for (std::int64_t f = 0; f < nf;) {
    if (!lines.next(line)) {
      fail(file, "truncated: expected " + std::to_string(nf) + " faces, found " +
                     std::to_string(f));
    }
    split(line, tok);
    if (tok.empty()) continue;
    std::int64_t n;
    if (!to_int(tok[0], n) || n < 0) {
      fail_at(file, lines.line_number(), "bad face vertex count " + quote(tok[0]));
    }
    if (static_cast<std::int64_t>(tok.size()) < n + 1) {
      fail_at(file, lines.line_number(), "face declares " + std::to_string(n) +
                                             " vertices but lists fewer");
    }
    for (std::int64_t k = 1; k <= n; ++k) {
      std::int64_t i;
      if (!to_int(tok[static_cast<std::size_t>(k)], i)) {
        fail_at(file, lines.line_number(),
                "bad vertex index " + quote(tok[static_cast<std::size_t>(k)]));
      }
      m.corners.push_back(i);
    }
    m.face_start.push_back(m.corners.size());
    m.face_line.push_back(lines.line_number());
    ++f;
  }
  return m;
}

// ---- PLY ---------------------------------------------------------------------

namespace {

enum class PlyType { Int8, Uint8, Int16, Uint16, Int32, Uint32, Float32, Float64 };

bool ply_type(std::string_view s, PlyType& t) {
  if (s == "char" || s == "int8") t = PlyType::Int8;
  else if (s == "uchar" || s == "uint8") t = PlyType::Uint8;
  else if (s == "short" || s == "int16") t = PlyType::Int16;
  else if (s == "ushort" || s == "uint16") t = PlyType::Uint16;
  else if (s == "int" || s == "int32") t = PlyType::Int32;
  else if (s == "uint" || s == "uint32") t = PlyType::Uint32;
  else if (s == "float" || s == "float32") t = PlyType::Float32;
  else if (s == "double" || s == "float64") t = PlyType::Float64;
  else return false;
  return true;
}

std::size_t ply_size(PlyType t) {
  switch (t) {
    case PlyType::Int8:
    case PlyType::Uint8: return 1;
    case PlyType::Int16:
    case PlyType::Uint16: return 2;
    case PlyType::Int32:
    case PlyType::Uint32:
    case PlyType::Float32: return 4;
    case PlyType::Float64: return 8;
  }
  return 0;
}

bool is_float(PlyType t) { return t == PlyType::Float32 || t == PlyType::Float64; }

struct PlyProperty {
  std::string name;
  PlyType type = PlyType::Float32;
  bool list = false;
  PlyType count_type = PlyType::Uint8;
};

struct PlyElement {
  std::string name;
  std::size_t count = 0;
  std::vector<PlyProperty> props;
};

enum class PlyFormat { Ascii, BinaryLE, BinaryBE };

/// Reads values from the body of a PLY file, ASCII or binary.
class PlyBody {
 public:
  PlyBody(std::string_view data, std::size_t pos, std::size_t line, PlyFormat format,
          const std::string& file)
      : data_(data), pos_(pos), line_(line), format_(format), file_(file) {}

  double read(PlyType t) {
    if (format_ == PlyFormat::Ascii) return read_ascii();
    const std::size_t n = ply_size(t);
    if (data_.size() - pos_ < n) fail(file_, "truncated binary PLY data");
    unsigned char b[8];
    std::memcpy(b, data_.data() + pos_, n);
    pos_ += n;
    const bool swap = (format_ == PlyFormat::BinaryLE) != (std::endian::native == std::endian::little);
    if (swap) std::reverse(b, b + n);
    switch (t) {
      case PlyType::Int8: return static_cast<double>(static_cast<std::int8_t>(b[0]));
      case PlyType::Uint8: return static_cast<double>(b[0]);
      case PlyType::Int16: return static_cast<double>(load<std::int16_t>(b));
      case PlyType::Uint16: return static_cast<double>(load<std::uint16_t>(b));
      case PlyType::Int32: return static_cast<double>(load<std::int32_t>(b));
      case PlyType::Uint32: return static_cast<double>(load<std::uint32_t>(b));
      case PlyType::Float32: return static_cast<double>(load<float>(b));
      case PlyType::Float64: return load<double>(b);
    }
    return 0.0;
  }

  /// Reads a list count or an index: must be an integer.
  std::int64_t read_int(PlyType t) {
    const double v = read(t);
    if (!(v == std::floor(v)) || std::abs(v) > 9.0e15) {
      fail_here("non-integer list count or index");
    }
    return static_cast<std::int64_t>(v);
  }

  [[noreturn]] void fail_here(const std::string& what) const {
    if (format_ == PlyFormat::Ascii) fail_at(file_, line_, what);
    fail(file_, what + " (byte " + std::to_string(pos_) + ")");
  }

  std::size_t remaining() const { return data_.size() - pos_; }

 private:
  template <class T>
  static T load(const unsigned char* b) {
    T v;
    std::memcpy(&v, b, sizeof(T));
    return v;
  }

  double read_ascii() {
    while (pos_ < data_.size() && is_space(data_[pos_])) {
      if (data_[pos_] == '\n') ++line_;
      ++pos_;
    }
    if (pos_ >= data_.size()) fail(file_, "truncated ASCII PLY data");
    const std::size_t b = pos_;
    while (pos_ < data_.size() && !is_space(data_[pos_])) ++pos_;
    const std::string_view tok = data_.substr(b, pos_ - b);
    double v;
    if (!to_double(tok, v)) fail_at(file_, line_, "bad number " + quote(tok));
    return v;
  }

  std::string_view data_;
  std::size_t pos_;
  std::size_t line_;
  PlyFormat format_;
  const std::string& file_;
};

}  // namespace

RawMesh parse_ply(std::string_view data, const std::string& file, bool read_colors,
                  const std::string* scalar_name, bool need_faces) {
  RawMesh m;
  // ---- header
  std::size_t pos = 0, line_no = 0;
  auto next_line = [&](std::string_view& line) {
    if (pos >= data.size()) return false;
    std::size_t e = data.find('\n', pos);
    if (e == std::string_view::npos) e = data.size();
    line = data.substr(pos, e - pos);
    pos = std::min(e + 1, data.size());
    ++line_no;
    return true;
  };
  std::string_view line;
  std::vector<std::string_view> tok;
  if (!next_line(line)) fail(file, "empty file");
  split(line, tok);
  if (tok.size() != 1 || tok[0] != "ply") fail(file, "not a PLY file (missing 'ply' magic)");
  PlyFormat format = PlyFormat::Ascii;
  bool have_format = false, have_end = false;
  std::vector<PlyElement> elements;
  while (next_line(line)) {
    split(line, tok);
    if (tok.empty()) continue;
    if (tok[0] == "comment" || tok[0] == "obj_info") continue;
    if (tok[0] == "format") {
      if (tok.size() < 3) fail_at(file, line_no, "bad format line");
      if (tok[1] == "ascii") format = PlyFormat::Ascii;
      else if (tok[1] == "binary_little_endian") format = PlyFormat::BinaryLE;
      else if (tok[1] == "binary_big_endian") format = PlyFormat::BinaryBE;
      else fail_at(file, line_no, "unknown PLY format " + quote(tok[1]));
      have_format = true;
    } else if (tok[0] == "element") {
      std::int64_t n;
      if (tok.size() != 3 || !to_int(tok[2], n) || n < 0) {
        fail_at(file, line_no, "bad element line");
      }
      elements.push_back({std::string(tok[1]), static_cast<std::size_t>(n), {}});
    } else if (tok[0] == "property") {
      if (elements.empty()) fail_at(file, line_no, "property before any element");
      PlyProperty p;
      if (tok.size() == 5 && tok[1] == "list") {
        p.list = true;
        if (!ply_type(tok[2], p.count_type) || !ply_type(tok[3], p.type) ||
            is_float(p.count_type)) {
          fail_at(file, line_no, "bad list property types");
        }
        p.name = tok[4];
      } else if (tok.size() == 3) {
        if (!ply_type(tok[1], p.type)) {
          fail_at(file, line_no, "unknown property type " + quote(tok[1]));
        }
        p.name = tok[2];
      } else {
        fail_at(file, line_no, "bad property line");
      }
      elements.back().props.push_back(p);
    } else if (tok[0] == "end_header") {
      have_end = true;
      break;
    } else {
      fail_at(file, line_no, "unexpected header line " + quote(line));
    }
  }
  if (!have_format) fail(file, "PLY header has no format line");
  if (!have_end) fail(file, "PLY header has no end_header");
  m.binary = format != PlyFormat::Ascii;

  // ---- body
  PlyBody body(data, pos, line_no + 1, format, file);
  bool seen_vertex = false;
  for (const PlyElement& el : elements) {
    const bool is_vertex = el.name == "vertex";
    const bool is_face = el.name == "face";
    int ix = -1, iy = -1, iz = -1, ir = -1, ig = -1, ib = -1, iscalar = -1, iface = -1;
    for (std::size_t k = 0; k < el.props.size(); ++k) {
      const PlyProperty& p = el.props[k];
      const int kk = static_cast<int>(k);
      if (is_vertex) {
        if (p.name == "x") ix = kk;
        else if (p.name == "y") iy = kk;
        else if (p.name == "z") iz = kk;
        else if (p.name == "red" || p.name == "diffuse_red") ir = kk;
        else if (p.name == "green" || p.name == "diffuse_green") ig = kk;
        else if (p.name == "blue" || p.name == "diffuse_blue") ib = kk;
        else if (p.name != "alpha") m.vertex_properties.push_back(p.name);
        if (scalar_name && p.name == *scalar_name) {
          if (p.list) fail(file, "vertex property '" + p.name + "' is a list, not a scalar");
          iscalar = kk;
        }
      } else if (is_face && p.list && (p.name == "vertex_indices" || p.name == "vertex_index")) {
        iface = kk;
      }
    }
    if (is_vertex) {
      if (seen_vertex) fail(file, "more than one vertex element");
      seen_vertex = true;
      if (ix < 0 || iy < 0 || iz < 0) fail(file, "vertex element lacks x, y or z");
      for (int k : {ix, iy, iz, ir, ig, ib}) {
        if (k >= 0 && el.props[static_cast<std::size_t>(k)].list) {
          fail(file, "vertex property '" + el.props[static_cast<std::size_t>(k)].name +
                         "' is a list");
        }
      }
      if (el.count > body.remaining()) {
        fail(file, "truncated: header declares " + std::to_string(el.count) + " vertices");
      }
      m.xyz.resize(el.count * 3);
    }
    if (is_face && iface < 0) fail(file, "face element without a vertex_indices list");
    if (is_face && el.count > body.remaining()) {
      fail(file, "truncated: header declares " + std::to_string(el.count) + " faces");
    }
    const bool colors = is_vertex && read_colors && ir >= 0 && ig >= 0 && ib >= 0;
    if (colors) m.rgb.resize(el.count * 3);
    if (is_vertex && iscalar >= 0) m.scalar.emplace(el.count);
    std::vector<double> vals(el.props.size());
    for (std::size_t i = 0; i < el.count; ++i) {
      for (std::size_t k = 0; k < el.props.size(); ++k) {
        const PlyProperty& p = el.props[k];
        if (!p.list) {
          vals[k] = body.read(p.type);
          continue;
        }
        const std::int64_t n = body.read_int(p.count_type);
        if (n < 0) body.fail_here("negative list length");
        const bool store = is_face && static_cast<int>(k) == iface;
        for (std::int64_t j = 0; j < n; ++j) {
          if (store) {
            const std::int64_t idx = body.read_int(p.type);
            if (need_faces) m.corners.push_back(idx);
          } else {
            body.read(p.type);
          }
        }
        if (store && need_faces) m.face_start.push_back(m.corners.size());
      }
      if (is_vertex) {
        m.xyz[3 * i] = vals[static_cast<std::size_t>(ix)];
        m.xyz[3 * i + 1] = vals[static_cast<std::size_t>(iy)];
        m.xyz[3 * i + 2] = vals[static_cast<std::size_t>(iz)];
        if (colors) {
          const int ch[3] = {ir, ig, ib};
          for (int c = 0; c < 3; ++c) {
            const PlyProperty& p = el.props[static_cast<std::size_t>(ch[c])];
            const double v = vals[static_cast<std::size_t>(ch[c])];
            m.rgb[3 * i + static_cast<std::size_t>(c)] =
                is_float(p.type) ? unit_to_byte(v) : int_to_byte(v);
          }
        }
        if (iscalar >= 0) (*m.scalar)[i] = vals[static_cast<std::size_t>(iscalar)];
      }
    }
  }
  if (!seen_vertex) fail(file, "PLY file has no vertex element");
  return m;
}

// ---- writers -----------------------------------------------------------------

namespace {

/// Buffered text/binary output with fast number formatting.
class Out {
 public:
  Out(std::ostream& os, int precision) : os_(os), precision_(precision) { buf_.reserve(kChunk + 256); }
  ~Out() = default;
  void str(std::string_view s) {
    buf_.append(s);
    maybe_flush();
  }
  void chr(char c) {
    buf_.push_back(c);
    maybe_flush();
  }
  void num(double v) {
    char b[64];
    const auto r = precision_ > 0
                       ? std::to_chars(b, b + sizeof b, v, std::chars_format::general, precision_)
                       : std::to_chars(b, b + sizeof b, v);
    buf_.append(b, r.ptr);
  }
  void num(long long v) {
    char b[32];
    const auto r = std::to_chars(b, b + sizeof b, v);
    buf_.append(b, r.ptr);
  }
  template <class T>
  void raw(T v) {  // little-endian binary
    unsigned char b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));
    if constexpr (std::endian::native == std::endian::big) std::reverse(b, b + sizeof(T));
    buf_.append(reinterpret_cast<const char*>(b), sizeof(T));
    maybe_flush();
  }
  void flush() {
    os_.write(buf_.data(), static_cast<std::streamsize>(buf_.size()));
    buf_.clear();
  }

 private:
  static constexpr std::size_t kChunk = 1 << 20;
  void maybe_flush() {
    if (buf_.size() >= kChunk) flush();
  }
  std::ostream& os_;
  int precision_;
  std::string buf_;
};

}  // namespace

void write_obj(std::ostream& os, const ExportMesh& m, int precision) {
  Out out(os, precision);
  out.str("# written by libblend: ");
  out.num(static_cast<long long>(m.n_vertices()));
  out.str(" vertices, ");
  out.num(static_cast<long long>(m.n_faces()));
  out.str(" faces\n");
  const bool colors = !m.rgb.empty();
  for (std::size_t v = 0; v < m.n_vertices(); ++v) {
    out.str("v");
    for (int k = 0; k < 3; ++k) {
      out.chr(' ');
      out.num(m.xyz[3 * v + static_cast<std::size_t>(k)]);
    }
    if (colors) {
      for (int k = 0; k < 3; ++k) {
        out.chr(' ');
        out.num(m.rgb[3 * v + static_cast<std::size_t>(k)] / 255.0);
      }
    }
    out.chr('\n');
  }
  for (std::size_t f = 0; f < m.n_faces(); ++f) {
    out.str("f");
    for (int k = 0; k < 3; ++k) {
      out.chr(' ');
      out.num(static_cast<long long>(m.tris[3 * f + static_cast<std::size_t>(k)]) + 1);
    }
    out.chr('\n');
  }
  out.flush();
}

void write_off(std::ostream& os, const ExportMesh& m, int precision) {
  Out out(os, precision);
  const bool colors = !m.rgb.empty();
  out.str(colors ? "COFF\n" : "OFF\n");
  out.num(static_cast<long long>(m.n_vertices()));
  out.chr(' ');
  out.num(static_cast<long long>(m.n_faces()));
  out.str(" 0\n");
  for (std::size_t v = 0; v < m.n_vertices(); ++v) {
    for (int k = 0; k < 3; ++k) {
      if (k) out.chr(' ');
      out.num(m.xyz[3 * v + static_cast<std::size_t>(k)]);
    }
    if (colors) {
      for (int k = 0; k < 3; ++k) {
        out.chr(' ');
        out.num(static_cast<long long>(m.rgb[3 * v + static_cast<std::size_t>(k)]));
      }
    }
    out.chr('\n');
  }
  for (std::size_t f = 0; f < m.n_faces(); ++f) {
    out.chr('3');
    for (int k = 0; k < 3; ++k) {
      out.chr(' ');
      out.num(static_cast<long long>(m.tris[3 * f + static_cast<std::size_t>(k)]));
    }
    out.chr('\n');
  }
  out.flush();
}

void write_ply(std::ostream& os, const ExportMesh& m, bool binary, int precision) {
  Out out(os, precision);
  const bool colors = !m.rgb.empty();
  const bool scalar = !m.scalar.empty();
  out.str("ply\nformat ");
  out.str(binary ? "binary_little_endian" : "ascii");
  out.str(" 1.0\ncomment written by libblend\nelement vertex ");
  out.num(static_cast<long long>(m.n_vertices()));
  out.str("\nproperty double x\nproperty double y\nproperty double z\n");
  if (colors) out.str("property uchar red\nproperty uchar green\nproperty uchar blue\n");
  if (scalar) {
    out.str("property double ");
    out.str(m.scalar_name);
    out.chr('\n');
  }
  out.str("element face ");
  out.num(static_cast<long long>(m.n_faces()));
  out.str("\nproperty list uchar int vertex_indices\nend_header\n");
  for (std::size_t v = 0; v < m.n_vertices(); ++v) {
    if (binary) {
      for (int k = 0; k < 3; ++k) out.raw(m.xyz[3 * v + static_cast<std::size_t>(k)]);
      if (colors) {
        for (int k = 0; k < 3; ++k) out.raw(m.rgb[3 * v + static_cast<std::size_t>(k)]);
      }
      if (scalar) out.raw(m.scalar[v]);
      continue;
    }
    for (int k = 0; k < 3; ++k) {
      if (k) out.chr(' ');
      out.num(m.xyz[3 * v + static_cast<std::size_t>(k)]);
    }
    if (colors) {
      for (int k = 0; k < 3; ++k) {
        out.chr(' ');
        out.num(static_cast<long long>(m.rgb[3 * v + static_cast<std::size_t>(k)]));
      }
    }
    if (scalar) {
      out.chr(' ');
      out.num(m.scalar[v]);
    }
    out.chr('\n');
  }
  for (std::size_t f = 0; f < m.n_faces(); ++f) {
    if (binary) {
      out.raw(std::uint8_t{3});
      for (int k = 0; k < 3; ++k) out.raw(static_cast<std::int32_t>(m.tris[3 * f + static_cast<std::size_t>(k)]));
      continue;
    }
    out.chr('3');
    for (int k = 0; k < 3; ++k) {
      out.chr(' ');
      out.num(static_cast<long long>(m.tris[3 * f + static_cast<std::size_t>(k)]));
    }
    out.chr('\n');
  }
  out.flush();
}

}  // namespace blend::io::detail
