#pragma once
// What every swarmsim command line shares: parsing with the exit codes of swarm/robot/exit_codes.h
// (2 for a bad command line, not CLI11's own 100-114) and the --seed option.

#include <CLI/CLI.hpp>
#include <charconv>
#include <cstdint>
#include <optional>
#include <string>
#include <system_error>

#include "swarm/robot/exit_codes.h"

namespace swarm {

/// Parses `argc`/`argv` into `app`. Empty when the program goes on; otherwise the exit code:
/// 0 after --help (printed), kExitBadInput after CLI11's message on stderr.
inline std::optional<int> parse_command_line(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? kExitOk : kExitBadInput;
  }
  return std::nullopt;
}

/// A run seed written in decimal digits, 0 to 2^64 - 1; empty for anything else (a sign, a
/// blank, hex, a number past the range: nothing wraps or saturates).
inline std::optional<std::uint64_t> parse_seed(const std::string& text) {
  std::uint64_t v = 0;
  const char* end = text.data() + text.size();
  const auto [p, ec] = std::from_chars(text.data(), end, v, 10);
  if (text.empty() || ec != std::errc() || p != end) return std::nullopt;
  return v;
}

/// What a seed may be, for messages.
inline constexpr const char* kSeedRange = "an integer from 0 to 18446744073709551615 (2^64 - 1)";

/// Adds `--seed` to `app`: a seed as parse_seed() reads it, anything else refused by name.
inline CLI::Option* add_seed_option(CLI::App& app, std::optional<std::uint64_t>& seed,
                                    const std::string& help) {
  return app
      .add_option_function<std::string>(
          "--seed", [&seed](const std::string& text) { seed = parse_seed(text); },
          help + "; " + kSeedRange)
      ->check(CLI::Validator(
          [](std::string& text) {
            return parse_seed(text) ? std::string()
                                    : "a seed is " + std::string(kSeedRange) + ", got " + text;
          },
          "", "seed"))
      ->type_name("SEED");
}

}  // namespace swarm
