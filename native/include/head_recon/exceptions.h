#pragma once
// Typed exceptions of the native core. Bad input (a file, a parameter, a mesh that cannot
// be processed as given) throws InvalidInput, which the Python module turns into a
// ValueError subclass and the CLI into exit code 2. A numerical failure on valid input
// throws SolverError (RuntimeError in Python, exit code 1 in the CLI). A run stopped by its
// caller throws Cancelled. Nothing in the core
// aborts on input: asserts guard internal invariants only.

#include <stdexcept>
#include <string>

namespace head_recon {

/// Input that cannot be processed as given; the message says what to fix.
class InvalidInput : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

/// A numerical method failed on input that passed validation.
class SolverError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A long operation stopped because its caller asked it to (a progress callback returned
/// false). Nothing it would have produced is returned.
class Cancelled : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace head_recon
