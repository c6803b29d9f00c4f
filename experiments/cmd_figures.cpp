// Placeholder: registers nothing yet.
#include "experiments/cli.h"

namespace blend::cli {
void add_figures(CLI::App&, Run&) {}
}  // namespace blend::cli
