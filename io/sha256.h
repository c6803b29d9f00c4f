#pragma once
// SHA-256 (FIPS 180-4) for provenance manifests: content hashes of input
// meshes and configuration files. Self-contained implementation (no OpenSSL
// dependency for the library's consumers); checked against the NIST test
// vectors in tests/io_test.cpp.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>

namespace blend::io {

/// Incremental SHA-256.
class Sha256 {
 public:
  Sha256();
  void update(const void* data, std::size_t size);
  void update(std::string_view s) { update(s.data(), s.size()); }
  /// Lower-case hex digest (64 characters). Finalizes: the object must not be
  /// updated afterwards (a second call returns the same digest).
  std::string hex_digest();

 private:
  void block(const unsigned char* p);
  std::uint32_t h_[8];
  unsigned char buf_[64];
  std::size_t buf_len_ = 0;
  std::uint64_t total_ = 0;
  bool finished_ = false;
  std::string digest_;
};

/// SHA-256 of a byte string, lower-case hex.
std::string sha256_hex(std::string_view data);

/// SHA-256 of a file's bytes, lower-case hex (streamed, constant memory).
/// Throws IoError naming the file when it is missing, not a regular file or
/// unreadable.
std::string file_sha256(const std::filesystem::path& path);

}  // namespace blend::io
