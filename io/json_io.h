#pragma once
// JSON files (configurations, run reports, provenance manifests) on top of
// nlohmann::json.
//
//   read_json   parses a whole file; IoError naming the file on a missing /
//               unreadable file, and "<file>:<line>:<column>: ..." on a parse
//               error (line and column 1-based, column counted in bytes).
//               An empty file is a parse error.
//   write_json  writes atomically (io/atomic_file.h) with 2-space
//               indentation and a trailing newline. Non-finite numbers
//               (NaN, ±Inf), which nlohmann would silently write as null,
//               throw InvalidInput naming the JSON pointer of the first one;
//               invalid UTF-8 in strings throws InvalidInput too. Nothing is
//               written in either case.
//
// Content hashes for manifests: file_sha256 / sha256_hex (io/sha256.h).
#include <filesystem>

#include <nlohmann/json.hpp>

#include "io/sha256.h"

namespace blend::io {

nlohmann::json read_json(const std::filesystem::path& path);

void write_json(const std::filesystem::path& path, const nlohmann::json& value);

/// Exactly the text write_json writes: dump(2) plus "\n"; same checks.
std::string json_text(const nlohmann::json& value);

}  // namespace blend::io
