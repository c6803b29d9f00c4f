#include "io/atomic_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <string>
#include <system_error>

#include "libblend/core/errors.h"

namespace blend::io {
namespace fs = std::filesystem;

namespace {

std::atomic<unsigned long long> g_counter{0};

std::string errno_text(int err) { return err != 0 ? std::strerror(err) : "unknown error"; }

[[noreturn]] void fail(const fs::path& target, const std::string& reason) {
  throw IoError("cannot write " + target.string() + ": " + reason);
}

/// Directory that will hold the temporary (the target's parent, "." if none).
fs::path parent_of(const fs::path& target) {
  fs::path parent = target.parent_path();
  return parent.empty() ? fs::path(".") : parent;
}

/// Creates and reserves a fresh temporary next to `target`.
fs::path make_temp(const fs::path& target) {
  const fs::path dir = parent_of(target);
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) {
    if (fs::exists(dir, ec)) fail(target, "parent " + dir.string() + " is not a directory");
    fail(target, "parent directory " + dir.string() + " does not exist");
  }
  const std::string name = target.filename().string();
  if (name.empty() || name == "." || name == "..") fail(target, "not a file name");
  const std::string ext = target.extension().string();
  for (int attempt = 0; attempt < 100; ++attempt) {
    const fs::path tmp =
        dir / (name + ".tmp-" + std::to_string(::getpid()) + "-" +
               std::to_string(g_counter.fetch_add(1, std::memory_order_relaxed)) + ext);
    const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd >= 0) {
      ::close(fd);
      return tmp;
    }
    if (errno != EEXIST) {
      fail(target, "cannot create temporary file " + tmp.string() + ": " + errno_text(errno));
    }
  }
  fail(target, "cannot find a free temporary file name");
}

void remove_quietly(const fs::path& p) {
  std::error_code ec;
  fs::remove(p, ec);
}

/// fsync(2) of a file or directory; returns errno (0 on success).
int sync_path(const fs::path& p, bool directory) {
  const int fd = ::open(p.c_str(), (directory ? O_RDONLY | O_DIRECTORY : O_RDONLY) | O_CLOEXEC);
  if (fd < 0) return errno;
  int err = 0;
  if (::fsync(fd) != 0) err = errno;
  ::close(fd);
  return err;
}

}  // namespace

void write_file_atomic(const fs::path& target,
                       const std::function<void(const fs::path& tmp)>& writer) {
  const fs::path tmp = make_temp(target);
  try {
    writer(tmp);
  } catch (const Error&) {
    remove_quietly(tmp);
    throw;
  } catch (const std::exception& e) {
    remove_quietly(tmp);
    fail(target, e.what());
  } catch (...) {
    remove_quietly(tmp);
    fail(target, "unknown exception in writer");
  }

  struct stat st{};
  if (::stat(tmp.c_str(), &st) != 0) {
    const int err = errno;
    remove_quietly(tmp);
    fail(target, "temporary file " + tmp.string() + " vanished: " + errno_text(err));
  }
  if (!S_ISREG(st.st_mode)) {
    remove_quietly(tmp);
    fail(target, "temporary " + tmp.string() + " is not a regular file");
  }
  if (const int err = sync_path(tmp, false); err != 0) {
    remove_quietly(tmp);
    fail(target, "fsync failed: " + errno_text(err));
  }
  // Keep the permissions of the file being replaced.
  struct stat old{};
  if (::stat(target.c_str(), &old) == 0 && S_ISREG(old.st_mode)) {
    ::chmod(tmp.c_str(), old.st_mode & 07777);
  }
  if (::rename(tmp.c_str(), target.c_str()) != 0) {
    const int err = errno;
    remove_quietly(tmp);
    fail(target, "rename from " + tmp.string() + " failed: " + errno_text(err));
  }
  sync_path(parent_of(target), true);  // durability of the rename; best effort
}

void write_stream_atomic(const fs::path& target,
                         const std::function<void(std::ostream& out)>& writer) {
  write_file_atomic(target, [&](const fs::path& tmp) {
    errno = 0;
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) fail(target, "cannot open " + tmp.string() + ": " + errno_text(errno));
    writer(out);
    errno = 0;
    out.flush();
    if (!out) fail(target, "write error: " + errno_text(errno));
    out.close();
    if (out.fail()) fail(target, "close failed: " + errno_text(errno));
  });
}

void write_text_atomic(const fs::path& target, std::string_view content) {
  write_file_atomic(target, [&](const fs::path& tmp) {
    const int fd = ::open(tmp.c_str(), O_WRONLY | O_TRUNC | O_CLOEXEC);
    if (fd < 0) fail(target, "cannot open " + tmp.string() + ": " + errno_text(errno));
    const char* p = content.data();
    std::size_t left = content.size();
    while (left > 0) {
      const ssize_t n = ::write(fd, p, left);
      if (n < 0) {
        if (errno == EINTR) continue;
        const int err = errno;
        ::close(fd);
        fail(target, "write error: " + errno_text(err));
      }
      p += n;
      left -= static_cast<std::size_t>(n);
    }
    if (::close(fd) != 0) fail(target, "close failed: " + errno_text(errno));
  });
}

}  // namespace blend::io
