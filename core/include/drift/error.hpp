// The one exception type the library throws for user-facing failures.
#pragma once

#include <stdexcept>
#include <string>

namespace drift {

/// A failure with a message meant for the user and the process exit code it maps to:
/// 2 for bad input (scene, options, files), 3 for a failure during a run.
class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& what, int exit_code = 2)
      : std::runtime_error(what), exit_code_(exit_code) {}
  int exit_code() const { return exit_code_; }

 private:
  int exit_code_;
};

/// A failure halfway through a collective library operation (a parallel HDF5 write that
/// failed on some rank): the library cannot finish or shut down cleanly, so the caller
/// reports the message and stops the job (MPI_Abort with exit_code()).
class FatalError : public Error {
 public:
  using Error::Error;
};

}  // namespace drift
