#pragma once
// JSON views of the fit stage's results, shared by blend fit and blend
// transfer reports.
#include <nlohmann/json.hpp>
#include <string>

#include "libblend/pipeline/fit.h"

namespace blend::cli {

nlohmann::json parameterize_json(const ParameterizeResult& r);
nlohmann::json fit_json(const FitResult& r);

/// FitOptions from the command-line spellings (see blend fit --help).
/// Throws InvalidInput for inconsistent choices (a stretch model without
/// --align ceres).
FitOptions fit_options_from(const std::string& region, int rings, double margin, int max_growths,
                            const std::string& align, const std::string& model, double stretch,
                            const std::string& loss, const std::string& energy,
                            const std::string& solver, int auto_refs);

/// Replaces non-finite numbers by null, recursively (JSON has no NaN).
nlohmann::json finite_json(nlohmann::json j);

}  // namespace blend::cli
