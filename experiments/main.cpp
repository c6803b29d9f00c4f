// The blend program: libblend's command-line front end.
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <iostream>
#include <limits>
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
// mapping whose pages fault in again each time, and the heap is trimmed
// back to the system between stages. The program keeps freed memory for
// reuse instead: the heap settings every benchmark here runs with
// (DESIGN.md §5, docs/performance.md), unless the user set either
// threshold in GLIBC_TUNABLES.
void keep_the_heap() {
#if defined(__GLIBC__)
  const char* tunables = std::getenv("GLIBC_TUNABLES");
  if (tunables != nullptr && (std::strstr(tunables, "glibc.malloc.mmap_threshold") != nullptr ||
                              std::strstr(tunables, "glibc.malloc.trim_threshold") != nullptr))
    return;
  mallopt(M_MMAP_THRESHOLD, 256 << 20);
  mallopt(M_TRIM_THRESHOLD, std::numeric_limits<int>::max());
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
  keep_the_heap();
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
