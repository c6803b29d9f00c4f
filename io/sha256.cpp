#include "io/sha256.h"

#include <openssl/evp.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <stdexcept>
#include <vector>

#include "libblend/core/errors.h"

namespace blend::io {

struct Sha256::Impl {
  EVP_MD_CTX* ctx = nullptr;
  bool finished = false;
  std::string digest;
};

Sha256::Sha256() : impl_(std::make_unique<Impl>()) {
  impl_->ctx = EVP_MD_CTX_new();
  if (!impl_->ctx || EVP_DigestInit_ex(impl_->ctx, EVP_sha256(), nullptr) != 1)
    throw std::runtime_error("OpenSSL: cannot initialise SHA-256");
}

Sha256::~Sha256() { EVP_MD_CTX_free(impl_->ctx); }

void Sha256::update(const void* data, std::size_t size) {
  if (impl_->finished) throw std::logic_error("Sha256::update after hex_digest");
  if (size > 0 && EVP_DigestUpdate(impl_->ctx, data, size) != 1)
    throw std::runtime_error("OpenSSL: SHA-256 update failed");
}

std::string Sha256::hex_digest() {
  if (!impl_->finished) {
    unsigned char md[EVP_MAX_MD_SIZE];
    unsigned int len = 0;
    if (EVP_DigestFinal_ex(impl_->ctx, md, &len) != 1)
      throw std::runtime_error("OpenSSL: SHA-256 final failed");
    static const char* hex = "0123456789abcdef";
    for (unsigned int i = 0; i < len; ++i) {
      impl_->digest.push_back(hex[md[i] >> 4]);
      impl_->digest.push_back(hex[md[i] & 15]);
    }
    impl_->finished = true;
  }
  return impl_->digest;
}

std::string sha256_hex(std::string_view data) {
  Sha256 h;
  h.update(data);
  return h.hex_digest();
}

std::string file_sha256(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) {
    throw IoError("cannot hash " + path.string() + ": file does not exist");
  }
  if (!std::filesystem::is_regular_file(path, ec)) {
    throw IoError("cannot hash " + path.string() + ": not a regular file");
  }
  errno = 0;
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    throw IoError("cannot hash " + path.string() + ": " +
                  (errno ? std::strerror(errno) : "cannot open"));
  }
  Sha256 h;
  std::vector<char> buf(1 << 16);
  while (in) {
    in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
    const auto n = in.gcount();
    if (n > 0) h.update(buf.data(), static_cast<std::size_t>(n));
  }
  if (in.bad()) throw IoError("cannot hash " + path.string() + ": read error");
  return h.hex_digest();
}

}  // namespace blend::io
