// head-recon: the command-line tool. Exit codes: 0 success, 2 bad input (one line naming
// the file and the problem), 1 internal error. Never a stack trace or an abort.
#include <exception>
#include <iostream>
#include <string>
#include <vector>

#include "head_recon/exceptions.h"
#include "head_recon/version.h"

namespace {

const char* kUsage =
    "usage: head-recon <command> [options]\n"
    "\n"
    "commands:\n"
    "  version                      print the version and the library versions\n"
    "  --help                       this text\n";

int run(const std::vector<std::string>& args) {
  if (args.empty() || args[0] == "--help" || args[0] == "-h" || args[0] == "help") {
    std::cout << kUsage;
    return args.empty() ? 2 : 0;
  }
  const std::string& command = args[0];
  if (command == "version" || command == "--version") {
    std::cout << "head-recon " << head_recon::version() << " (" << head_recon::library_versions() << ")\n";
    return 0;
  }
  throw head_recon::InvalidInput("unknown command '" + command + "' (see head-recon --help)");
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(std::vector<std::string>(argv + 1, argv + argc));
  } catch (const head_recon::InvalidInput& e) {
    std::cerr << "head-recon: error: " << e.what() << '\n';
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "head-recon: internal error: " << e.what() << '\n';
    return 1;
  }
}
