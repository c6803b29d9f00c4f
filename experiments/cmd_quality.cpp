// Placeholder: registers nothing yet.
#include "experiments/cli.h"

namespace blend::cli {
void add_quality(CLI::App&, Run&) {}
}  // namespace blend::cli
