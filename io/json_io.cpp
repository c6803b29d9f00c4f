#include "io/json_io.h"

#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <system_error>

#include "io/atomic_file.h"
#include "libblend/core/errors.h"

namespace blend::io {
namespace fs = std::filesystem;

namespace {

std::string read_all(const fs::path& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw IoError("cannot read " + path.string() + ": file does not exist");
  if (fs::is_directory(path, ec)) throw IoError("cannot read " + path.string() + ": is a directory");
  errno = 0;
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    throw IoError("cannot read " + path.string() + ": " +
                  (errno ? std::strerror(errno) : "cannot open"));
  }
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw IoError("cannot read " + path.string() + ": read error");
  return std::move(ss).str();
}

/// JSON pointer of the first non-finite number, or empty optional.
bool find_non_finite(const nlohmann::json& j, std::string& where) {
  if (j.is_number_float()) return !std::isfinite(j.get<double>());
  if (j.is_object()) {
    for (auto it = j.begin(); it != j.end(); ++it) {
      if (find_non_finite(it.value(), where)) {
        // Escape per RFC 6901.
        std::string key;
        for (char c : it.key()) {
          if (c == '~') key += "~0";
          else if (c == '/') key += "~1";
          else key += c;
        }
        key.insert(0, 1, '/');
        where.insert(0, key);
        return true;
      }
    }
  } else if (j.is_array()) {
    for (std::size_t i = 0; i < j.size(); ++i) {
      if (find_non_finite(j[i], where)) {
        std::string idx = std::to_string(i);
        idx.insert(0, 1, '/');
        where.insert(0, idx);
        return true;
      }
    }
  }
  return false;
}

}  // namespace

nlohmann::json read_json(const fs::path& path) {
  const std::string text = read_all(path);
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    // e.byte is the 1-based position of the offending byte (one past the end
    // for an unexpected end of input).
    const std::size_t pos = e.byte > 0 ? std::min<std::size_t>(e.byte - 1, text.size()) : 0;
    std::size_t line = 1, col = 1;
    for (std::size_t i = 0; i < pos; ++i) {
      if (text[i] == '\n') {
        ++line;
        col = 1;
      } else {
        ++col;
      }
    }
    throw IoError(path.string() + ":" + std::to_string(line) + ":" + std::to_string(col) +
                  ": invalid JSON: " + e.what());
  }
}

std::string json_text(const nlohmann::json& value) {
  std::string where;
  if (find_non_finite(value, where)) {
    throw InvalidInput("JSON value at '" + where +
                       "' is not finite (NaN/Inf cannot be written as JSON)");
  }
  try {
    return value.dump(2) + "\n";
  } catch (const nlohmann::json::type_error& e) {
    throw InvalidInput(std::string("JSON value cannot be serialized: ") + e.what());
  }
}

void write_json(const fs::path& path, const nlohmann::json& value) {
  write_text_atomic(path, json_text(value));
}

}  // namespace blend::io
