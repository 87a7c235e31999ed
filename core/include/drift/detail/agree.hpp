// Agreeing on a failure across ranks: each rank says what went wrong on it (or
// nothing), and every rank learns the same message, so that all of them take the same
// path afterwards (a collective write stops everywhere or nowhere).
#pragma once

#include <mpi.h>

#include <string>

namespace drift {

/// Collective: "" when `mine` is empty on every rank, else the message of the lowest
/// rank whose `mine` is not.
std::string first_failure(const std::string& mine, MPI_Comm comm);

}  // namespace drift
