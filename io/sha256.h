#pragma once
// SHA-256 content hashes for provenance manifests (input meshes, configs),
// computed with OpenSSL's libcrypto (EVP interface).
#include <cstddef>
#include <filesystem>
#include <memory>
#include <string>
#include <string_view>

namespace blend::io {

/// Incremental SHA-256.
class Sha256 {
 public:
  Sha256();
  ~Sha256();
  Sha256(const Sha256&) = delete;
  Sha256& operator=(const Sha256&) = delete;
  void update(const void* data, std::size_t size);
  void update(std::string_view s) { update(s.data(), s.size()); }
  /// Lower-case hex digest (64 characters). Finalizes: the object must not be
  /// updated afterwards (a second call returns the same digest).
  std::string hex_digest();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// SHA-256 of a byte string, lower-case hex.
std::string sha256_hex(std::string_view data);

/// SHA-256 of a file's bytes, lower-case hex (streamed, constant memory).
/// Throws IoError naming the file when it is missing, not a regular file or
/// unreadable.
std::string file_sha256(const std::filesystem::path& path);

}  // namespace blend::io
