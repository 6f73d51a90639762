#pragma once
// Running the head-recon command-line tool as a separate process from the C++ tests.

#include <string>

namespace head_recon::test {

/// What one run of the CLI gave: exit code (-1 if killed by a signal), stdout, stderr,
/// wall-clock seconds and the peak resident memory of the process in MiB.
struct CliResult {
  int code = -1;
  std::string out;
  std::string err;
  double seconds = 0;
  double max_rss_mib = 0;
};

/// Runs `head-recon <args>` (args is one shell-quoted string) and waits for it.
CliResult run_cli(const std::string& args);

/// The whole content of a text file ("" if it cannot be read).
std::string slurp(const std::string& path);

/// Number of newline characters in s.
int count_lines(const std::string& s);

/// Expects exit code 2 with exactly one line on stderr that contains `needle` and no sign
/// of an abort or an uncaught exception.
void expect_bad_input(const CliResult& r, const std::string& needle);

}  // namespace head_recon::test
