// blend transfer (placeholder until the reconstruction stage lands).
#include "experiments/cli.h"

namespace blend::cli {
void add_transfer(CLI::App&, Run&) {}
}  // namespace blend::cli
