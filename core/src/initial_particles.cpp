// The checks of a user's initial particles (check_initial_particles): each rank looks at
// its own share, the ranks agree on the first failure, and ids given twice are found by
// sending each id to the rank id % ranks (an all-to-all of the ids, once at setup).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <tuple>

#include "drift/detail/agree.hpp"
#include "drift/detail/format.hpp"
#include "drift/engine.hpp"
#include "drift/error.hpp"

namespace drift {

namespace {

std::string num(double v) { return detail::format_number(v); }

std::string where(int rank, std::size_t i, std::uint64_t id) {
  return "particle " + std::to_string(i) + " on rank " + std::to_string(rank) + " (id " + std::to_string(id) + ")";
}

/// Particles to check: a user's (InitialParticles) or a checkpoint's (ParticleState).
struct Share {
  const std::vector<std::uint64_t>& id;
  const std::vector<double>&x, &y;
  std::size_t size() const { return id.size(); }
};

/// The first problem with this rank's own share, or "".
std::string check_share(const Scene& s, const Share& p, int rank) {
  if (p.x.size() != p.id.size() || p.y.size() != p.id.size())
    return "rank " + std::to_string(rank) + " gives " + std::to_string(p.id.size()) + " ids, " +
           std::to_string(p.x.size()) + " x and " + std::to_string(p.y.size()) +
           " y (each particle needs one of each)";
  const bool periodic = s.boundary == Boundary::periodic;
  const auto inside = [&](double v, double lo, double hi) { return v >= lo && (periodic ? v < hi : v <= hi); };
  for (std::size_t i = 0; i < p.size(); ++i) {
    const double x = p.x[i], y = p.y[i];
    if (!std::isfinite(x) || !std::isfinite(y))
      return where(rank, i, p.id[i]) + " has a non-finite position (" + num(x) + ", " + num(y) + ")";
    if (!inside(x, s.lo_x, s.hi_x) || !inside(y, s.lo_y, s.hi_y)) {
      const char* close = periodic ? ")" : "]";
      return where(rank, i, p.id[i]) + " is at (" + num(x) + ", " + num(y) + "), outside the domain [" +
             num(s.lo_x) + ", " + num(s.hi_x) + close + " x [" + num(s.lo_y) + ", " + num(s.hi_y) + close;
    }
  }
  return "";
}

/// The smallest id given twice over all ranks, as a message (the same on every rank), or "".
std::string find_duplicates(const Share& p, MPI_Comm comm) {
  int rank = 0, size = 1;
  MPI_Comm_rank(comm, &rank);
  MPI_Comm_size(comm, &size);
  // Each record: id, origin rank, index there.
  struct Rec {
    std::uint64_t id;
    std::uint64_t rank;
    std::uint64_t index;
  };
  std::vector<int> send_counts(std::size_t(size), 0);
  for (std::uint64_t id : p.id) ++send_counts[std::size_t(id % std::uint64_t(size))];
  std::vector<int> send_displs(std::size_t(size) + 1, 0);
  for (int r = 0; r < size; ++r) send_displs[std::size_t(r) + 1] = send_displs[std::size_t(r)] + send_counts[std::size_t(r)];
  std::vector<Rec> out(p.size());
  std::vector<int> fill(send_displs.begin(), send_displs.end() - 1);
  for (std::size_t i = 0; i < p.size(); ++i) {
    const std::uint64_t id = p.id[i];
    out[std::size_t(fill[std::size_t(id % std::uint64_t(size))]++)] = {id, std::uint64_t(rank), std::uint64_t(i)};
  }
  std::vector<int> recv_counts(std::size_t(size), 0);
  MPI_Alltoall(send_counts.data(), 1, MPI_INT, recv_counts.data(), 1, MPI_INT, comm);
  std::vector<int> recv_displs(std::size_t(size) + 1, 0);
  for (int r = 0; r < size; ++r) recv_displs[std::size_t(r) + 1] = recv_displs[std::size_t(r)] + recv_counts[std::size_t(r)];
  // Three 64-bit words a record.
  const std::size_t ranks = static_cast<std::size_t>(size);
  std::vector<int> sc(ranks), sd(ranks), rc(ranks), rd(ranks);
  for (int r = 0; r < size; ++r) {
    sc[std::size_t(r)] = 3 * send_counts[std::size_t(r)];
    sd[std::size_t(r)] = 3 * send_displs[std::size_t(r)];
    rc[std::size_t(r)] = 3 * recv_counts[std::size_t(r)];
    rd[std::size_t(r)] = 3 * recv_displs[std::size_t(r)];
  }
  std::vector<Rec> in(std::size_t(recv_displs[std::size_t(size)]));
  MPI_Alltoallv(out.data(), sc.data(), sd.data(), MPI_UINT64_T, in.data(), rc.data(), rd.data(), MPI_UINT64_T,
                comm);
  std::sort(in.begin(), in.end(),
            [](const Rec& a, const Rec& b) { return std::tie(a.id, a.rank, a.index) < std::tie(b.id, b.rank, b.index); });
  // This rank's smallest duplicated id, then the smallest over all ranks.
  unsigned long long mine = std::numeric_limits<unsigned long long>::max(), least = mine;
  const Rec* first = nullptr;
  for (std::size_t i = 1; i < in.size(); ++i)
    if (in[i].id == in[i - 1].id) {
      mine = in[i].id;
      first = &in[i - 1];
      break;
    }
  MPI_Allreduce(&mine, &least, 1, MPI_UNSIGNED_LONG_LONG, MPI_MIN, comm);
  if (least == std::numeric_limits<unsigned long long>::max()) return "";
  std::string msg;
  if (first && mine == least) {
    const Rec& a = first[0];
    const Rec& b = first[1];
    msg = "id " + std::to_string(a.id) + " is given twice (particle " + std::to_string(a.index) + " on rank " +
          std::to_string(a.rank) + " and particle " + std::to_string(b.index) + " on rank " +
          std::to_string(b.rank) + ")";
  }
  return first_failure(msg, comm);
}

/// The checks of both kinds of particles; `prefix` and `given` name them in messages.
void check(const Scene& scene, const Share& p, MPI_Comm comm, const std::string& prefix, const std::string& given,
           const std::string& rule, std::uint64_t expected, const std::string& expected_name) {
  int rank = 0;
  MPI_Comm_rank(comm, &rank);
  std::string bad = first_failure(check_share(scene, p, rank), comm);
  if (!bad.empty()) throw Error(prefix + bad);
  unsigned long long mine = p.size(), total = 0;
  MPI_Allreduce(&mine, &total, 1, MPI_UNSIGNED_LONG_LONG, MPI_SUM, comm);
  if (total != expected)
    throw Error(prefix + std::to_string(total) + " " + given + ", but " + expected_name + " = " +
                std::to_string(expected) + " (" + rule + ")");
  bad = find_duplicates(p, comm);
  if (!bad.empty()) throw Error(prefix + bad);
}

}  // namespace

void check_initial_particles(const Scene& scene, const InitialParticles& p, MPI_Comm comm) {
  check(scene, Share{p.id, p.x, p.y}, comm, "initial particles: ", "given",
        "the count must be the number of particles given", scene.initial.count, "particles.count");
}

void check_restart_particles(const Scene& scene, const ParticleState& p, MPI_Comm comm, std::int64_t alive) {
  if (alive < 0)
    check(scene, Share{p.id, p.x, p.y}, comm, "restart: ", "in the saved state",
          "a run keeps its particles: the saved state is not this scene's", scene.initial.count,
          "particles.count");
  else
    check(scene, Share{p.id, p.x, p.y}, comm, "restart: ", "in the saved state",
          "the saved load history's count of the particles alive", std::uint64_t(alive), "alive");
}

}  // namespace drift
