#include "drift/detail/agree.hpp"

namespace drift {

std::string first_failure(const std::string& mine, MPI_Comm comm) {
  int rank = 0, size = 1;
  MPI_Comm_rank(comm, &rank);
  MPI_Comm_size(comm, &size);
  int me = mine.empty() ? size : rank, first = size;
  MPI_Allreduce(&me, &first, 1, MPI_INT, MPI_MIN, comm);
  if (first == size) return "";
  std::string m = rank == first ? mine : std::string();
  int n = int(m.size());
  MPI_Bcast(&n, 1, MPI_INT, first, comm);
  m.resize(std::size_t(n));
  MPI_Bcast(m.data(), n, MPI_CHAR, first, comm);
  return m;
}

}  // namespace drift
