// blend segment / blend thinplate (placeholder until the stages land).
#include "experiments/cli.h"

namespace blend::cli {
void add_segment(CLI::App&, Run&) {}
void add_thinplate(CLI::App&, Run&) {}
}  // namespace blend::cli
