// Placeholder: registers nothing yet.
#include "experiments/cli.h"

namespace blend::cli {
void add_render(CLI::App&, Run&) {}
}  // namespace blend::cli
