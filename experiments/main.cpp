// The blend program: libblend's command-line front end.
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <iostream>
#include <limits>
#include <string>
#if defined(__linux__)
#include <sys/stat.h>
#include <unistd.h>

#include <cstdint>
#include <fstream>
#include <sstream>
#endif
#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include "examples/counting_solver.h"
#include "examples/laplacian_coords_method.h"
#include "experiments/cli.h"
#include "experiments/transfer_flags.h"
#include "libblend/core/errors.h"

// Large meshes allocate and free temporaries of hundreds of MB in every
// stage. With glibc's defaults a block above the mmap threshold is a fresh
// mapping whose pages fault in again each time, the heap is trimmed back to
// the system between stages, and every page is a 4 KiB one: first touches
// and TLB misses dominate whole stages (docs/performance.md). The program
// therefore runs with
//   * transparent huge pages for the heap (glibc.malloc.hugetlb=1, glibc
//     2.35 and later; older ones ignore it),
//   * blocks of up to 1 GiB from the heap, and freed memory kept for reuse
//     (mmap and trim thresholds).
// glibc reads its tunables only when a process starts, so the program sets
// GLIBC_TUNABLES and executes itself once more, first thing, and at most
// once (a marker variable tells the restarted process). It leaves the heap
// to the user when GLIBC_TUNABLES is already set: then only the two
// thresholds are set (mallopt: 256 MiB and INT_MAX), unless the user's
// tunables name one. Without a restart (it failed, glibc dropped the
// variable, or the program was started through the dynamic loader, where
// /proc/self/exe is the loader) the same mallopt thresholds apply. The
// variables are removed after the restart, so that processes the program
// starts (a browser for screenshots) get the system's defaults.
constexpr const char* kHeapTunables =
    "glibc.malloc.hugetlb=1:glibc.malloc.mmap_threshold=1073741824:"
    "glibc.malloc.trim_threshold=4294967295";
constexpr const char* kRestarted = "BLEND_HEAP_RESTARTED";

#if defined(__GLIBC__) && defined(__linux__)
/// The thresholds by mallopt, in words.
std::string set_thresholds() {
  const bool ok = mallopt(M_MMAP_THRESHOLD, 256 << 20) == 1 &&
                  mallopt(M_TRIM_THRESHOLD, std::numeric_limits<int>::max()) == 1;
  return ok ? "mallopt: mmap threshold 256 MiB, trim threshold INT_MAX"
            : "mallopt refused the thresholds: glibc's defaults";
}

/// True when /proc/self/exe is the file this code was loaded from: not so
/// when the program was started through the dynamic loader (then it is the
/// loader). Compares the inode of /proc/self/exe with that of the mapping
/// holding this function (/proc/self/maps).
bool runs_own_image() {
  struct stat exe {};
  if (stat("/proc/self/exe", &exe) != 0) return false;
  const auto here = reinterpret_cast<std::uintptr_t>(&runs_own_image);
  std::ifstream maps("/proc/self/maps");
  std::string line;
  while (std::getline(maps, line)) {
    std::istringstream in(line);
    std::string range, perms, offset, device;
    unsigned long long inode = 0;
    char dash = 0;
    std::uintptr_t lo = 0, hi = 0;
    if (!(in >> range >> perms >> offset >> device >> inode)) continue;
    std::istringstream r(range);
    if (!(r >> std::hex >> lo >> dash >> hi) || here < lo || here >= hi) continue;
    return inode == static_cast<unsigned long long>(exe.st_ino);
  }
  return false;
}
#endif

/// The heap's settings, in words (the reports' "heap").
std::string tune_the_heap(char** argv) {
#if defined(__GLIBC__) && defined(__linux__)
  const bool restarted = std::getenv(kRestarted) != nullptr;
  const char* tunables = std::getenv("GLIBC_TUNABLES");
  if (restarted) {
    // The program's own tunables, unless the loader changed or dropped
    // them; in every case they are not passed on.
    unsetenv(kRestarted);
    const bool kept = tunables != nullptr && std::strcmp(tunables, kHeapTunables) == 0;
    unsetenv("GLIBC_TUNABLES");
    if (kept) return std::string("GLIBC_TUNABLES=") + kHeapTunables + " (set by the program)";
    return "the restart lost GLIBC_TUNABLES; " + set_thresholds();
  }
  if (tunables == nullptr) {
    if (runs_own_image()) {
      setenv("GLIBC_TUNABLES", kHeapTunables, 1);
      setenv(kRestarted, "1", 1);
      execv("/proc/self/exe", argv);  // returns only when it fails
      unsetenv("GLIBC_TUNABLES");
      unsetenv(kRestarted);
    }
    return set_thresholds();
  }
  const std::string user = tunables;
  if (user.find("glibc.malloc.mmap_threshold") != std::string::npos ||
      user.find("glibc.malloc.trim_threshold") != std::string::npos)
    return "GLIBC_TUNABLES=" + user + " (the user's)";
  return "GLIBC_TUNABLES=" + user + " (the user's), " + set_thresholds();
#else
  (void)argv;
  return "the system's defaults";
#endif
}

// OpenBLAS (CHOLMOD's BLAS when libblend is built against it) starts one
// thread per core. Its idle threads spin and compete with libblend's own
// parallel steps on small machines, and every timing in docs/ was measured
// with one BLAS thread (docs/performance.md). So the program uses one unless
// the user chose (OPENBLAS_NUM_THREADS). Weak: absent with another BLAS.
extern "C" void openblas_set_num_threads(int) __attribute__((weak));

int main(int argc, char** argv) {
  using namespace blend::cli;
  globals().heap = tune_the_heap(argv);
  if (openblas_set_num_threads != nullptr && std::getenv("OPENBLAS_NUM_THREADS") == nullptr)
    openblas_set_num_threads(1);
  // The example plug-ins, registered as a user's program registers its own.
  blend::examples::register_laplacian_coords_method();
  blend::examples::register_counting_solver("counting-cholmod", "cholmod");
  CLI::App app{"blend: transfer localized surface detail from a patch onto a base mesh"};
  app.require_subcommand(1);
  app.set_version_flag("--version", version());
  app.add_flag("-q,--quiet", globals().quiet, "silence progress messages on stderr");
  app.fallthrough();
  Run run;
  add_info(app, run);
  add_generate(app, run);
  add_demo(app, run);
  add_segment(app, run);
  add_thinplate(app, run);
  add_fit(app, run);
  add_transfer(app, run);
  add_compare(app, run);
  add_quality(app, run);
  add_render(app, run);
  add_displacement(app, run);
  add_figures(app, run);
  add_sweep(app, run);
  add_place(app, run);
  add_repair(app, run);
  add_view(app, run);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? kOk : kUsage;
  }
  try {
    return run ? run() : kUsage;
  } catch (const QualityRejected& e) {
    std::cerr << "blend: " << e.what() << "\n";
    return kQuality;
  } catch (const blend::InvalidOption& e) {
    const std::string flag = flag_for_option(e.option());
    std::cerr << "blend: invalid input: "
              << (flag.empty() ? "option " + e.option() : flag + " (" + e.option() + ")") << ": "
              << e.reason() << "\n";
    return kInvalidInput;
  } catch (const blend::InvalidInput& e) {
    std::cerr << "blend: invalid input: " << e.what() << "\n";
    return kInvalidInput;
  } catch (const blend::TopologyError& e) {
    std::cerr << "blend: topology error: " << e.what() << "\n";
    return kTopology;
  } catch (const blend::IoError& e) {
    std::cerr << "blend: " << e.what() << "\n";
    return kIo;
  } catch (const blend::SolverError& e) {
    std::cerr << "blend: solver error: " << e.what() << "\n";
    return kSolver;
  } catch (const std::exception& e) {
    std::cerr << "blend: error: " << e.what() << "\n";
    return kFailure;
  }
}
