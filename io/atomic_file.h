#pragma once
// Atomic file replacement: a reader of `target` sees either the old content
// or the complete new content, never a half-written file.
//
// Contract (all functions below):
//   * The content is written to a temporary file in the target's directory,
//     named "<filename>.tmp-<pid>-<counter><extension>" (the target's
//     extension is repeated at the end so that writers that pick a format
//     from the file name, like OpenMesh's, still work). The name is reserved
//     with O_CREAT|O_EXCL, so concurrent writers never share a temporary.
//   * The temporary is fsync'ed and then rename(2)d over the target; the
//     directory is fsync'ed afterwards (best effort). If the target already
//     exists, its permission bits are copied to the new file.
//   * On any failure (the writer throws, an I/O error, rename fails) the
//     temporary is removed, the target is left untouched, and blend::IoError
//     is thrown naming the target and the reason (strerror text). Exception:
//     a blend::Error thrown by the writer itself (e.g. InvalidInput) is
//     rethrown unchanged after the clean-up.
//   * The parent directory is NOT created: a missing parent directory throws
//     IoError ("parent directory ... does not exist"). A mistyped output path
//     should fail loudly rather than grow a stray directory tree; callers that
//     want it call std::filesystem::create_directories first.
//   * A target that is a symbolic link is replaced by a regular file (the
//     link itself is replaced, not the file it points to). A target that is a
//     directory fails with IoError.
//   * Thread-safe: distinct threads/processes may write distinct or even the
//     same target concurrently; the last rename wins.
#include <filesystem>
#include <functional>
#include <ostream>
#include <string_view>

namespace blend::io {

/// Writes `target` atomically: `writer` receives the path of the (already
/// created, empty) temporary file and must write the complete content there,
/// e.g. with a library function that takes a file name. It may throw.
void write_file_atomic(const std::filesystem::path& target,
                       const std::function<void(const std::filesystem::path& tmp)>& writer);

/// Writes `target` atomically through a binary std::ostream opened on the
/// temporary. A stream in a failed state after `writer` returns (or after the
/// final flush) is an IoError.
void write_stream_atomic(const std::filesystem::path& target,
                         const std::function<void(std::ostream& out)>& writer);

/// Writes exactly the bytes of `content` to `target` atomically.
void write_text_atomic(const std::filesystem::path& target, std::string_view content);

}  // namespace blend::io
