#pragma once
// The command-line option group of the transfer, shared by blend transfer,
// compare and demo: each flag is bound to an option of TransferOptions by its
// JSON path (libblend/pipeline/json.h), so the library's defaults are the
// flags' defaults and the library's validate() names the flag at fault.
//
//   --options FILE   TransferOptions as JSON (a report's "options" object);
//                    flags given on the command line override it.
#include <CLI/CLI.hpp>

#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "libblend/core/errors.h"
#include "libblend/pipeline/transfer.h"

namespace blend::cli {

class TransferFlags {
 public:
  /// What a subcommand runs: the whole transfer (transfer, demo, sweep), the
  /// transfer with its own method list (compare: no --method), or the fit
  /// stages only (fit: the fit and solver flags; --options holds
  /// FitOptions, e.g. a fit report's "options").
  enum class Scope { transfer, transfer_without_method, fit };

  /// Adds the group to `cmd`.
  void add_to(CLI::App* cmd, Scope scope = Scope::transfer);

  /// The options: defaults, then --options FILE, then the flags given.
  /// Validated (blend::validate); throws InvalidOption naming the flag.
  TransferOptions options() const;

  /// --strict: a failed quality gate is an error (exit code 7), not a warning.
  bool strict() const { return *strict_; }
  /// --repair: repair the input meshes after reading them (read_input).
  bool repair() const { return *repair_; }

 private:
  struct Flag {
    CLI::Option* option = nullptr;
    std::string path;                        ///< "reconstruct.arap.tolerance"
    std::function<nlohmann::json()> value;  ///< the parsed value, as JSON
  };
  template <typename T>
  CLI::Option* bind(CLI::App* cmd, const std::string& flag, const std::string& path,
                    const std::string& help);
  void add_fit_flags(CLI::App* cmd);

  Scope scope_ = Scope::transfer;

  std::vector<Flag> flags_;
  std::shared_ptr<std::string> options_file_ = std::make_shared<std::string>();
  std::shared_ptr<bool> strict_ = std::make_shared<bool>(false);
  std::shared_ptr<bool> repair_ = std::make_shared<bool>(false);
  std::shared_ptr<std::vector<std::string>> params_ = std::make_shared<std::vector<std::string>>();
};

/// The command-line flag bound to an option path, or "" (for messages).
std::string flag_for_option(const std::string& path);

/// Rethrows an InvalidOption with the flag that sets it, when there is one:
/// "--tolerance (reconstruct.arap.tolerance): must be ...".
[[noreturn]] void rethrow_with_flag(const InvalidOption& e);

}  // namespace blend::cli
