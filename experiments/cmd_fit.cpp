// blend fit (being written).
#include "experiments/cli.h"

namespace blend::cli {
void add_fit(CLI::App&, Run&) {}
}  // namespace blend::cli
