// SliceGridBalancer: the device side of the slice-grid balance (paper §5.3).
//
// Two passes, each returning a new SliceGrid that the caller adopts and then
// migrates the particles to:
//   columns  the x-cuts, from x histograms of every rank: summed inside each
//            column (column communicator), then across the columns (row
//            communicator); each column keeps its y-cuts;
//   rows     once the particles are in their new columns, the y-cuts of each
//            column from y histograms summed over that column's ranks only;
//            the columns' cuts are then shared along the rows.
// On small grids a balance of counts takes both passes before moving anything
// (balance_grid): the rows' histograms of each new column come from the particles
// that fall in it wherever they are, summed over all ranks, so one migration
// follows instead of two, to the same grid.
// Cut decisions are made on the host (balance.cpp) from sums that every rank of
// a communicator holds identically, so every rank computes the same cuts.
#pragma once

#include <mpi.h>

#include <chrono>
#include <cstdint>
#include <numeric>
#include <vector>

#include "drift/balance.hpp"
#include "drift/detail/histogram.hpp"
#include "drift/detail/particles.hpp"
#include "drift/slice_grid.hpp"
#include "drift/timers.hpp"

namespace drift {

template <class Real, class Backend>
class SliceGridBalancer {
 public:
  /// Splits `comm` by the grid's columns and rows (collective); the grid's shape is fixed.
  SliceGridBalancer(MPI_Comm comm, const SliceGrid& grid) {
    int rank = 0;
    MPI_Comm_rank(comm, &rank);
    column_ = grid.column_of(rank);
    MPI_Comm_split(comm, column_, grid.row_of(rank), &column_comm_);
    MPI_Comm_split(comm, grid.row_of(rank), column_, &row_comm_);
  }
  ~SliceGridBalancer() {
    MPI_Comm_free(&column_comm_);
    MPI_Comm_free(&row_comm_);
  }
  SliceGridBalancer(const SliceGridBalancer&) = delete;
  SliceGridBalancer& operator=(const SliceGridBalancer&) = delete;

  /// New x-cuts giving every column N/px particles; each column keeps its y-cuts (collective).
  /// Each of this rank's particles counts `weight` times (1 everywhere: particle counts).
  SliceGrid balance_columns(const ParticleStore<Real, Backend>& s, const SliceGrid& old, const Box& d,
                            const BalanceOptions& o, std::uint64_t weight, PhaseTimers& timers) {
    if (old.px() == 1) return old;
    return SliceGrid(old.px(), old.py(), x_pass(s, old, d, o, weight, timers).xcuts, old.ycuts());
  }

  /// Counts a level of balance_grid's y pass may take (px (py - 1) cells, summed over all
  /// ranks) for it to be used: beyond them the two passes' y pass, whose counts stay in a
  /// column ((py - 1) cells, summed over py ranks), costs less than the migration saved.
  static constexpr std::int64_t kOneMigrationCounts = 8192;
  /// Whether a balance of counts on grid `g` takes balance_grid (one migration) rather than
  /// balance_columns, a migration and balance_rows (two): the same grid either way.
  static bool one_migration(const SliceGrid& g, const BalanceOptions& o) {
    return std::int64_t(g.px()) * (g.py() - 1) * o.cells <= kOneMigrationCounts;
  }

  /// Both passes with one migration after them, for particles that all count once: the
  /// x-cuts as balance_columns, then the y-cuts of every new column from the y histograms
  /// of the particles that fall in it wherever they are now, summed over all ranks (not
  /// only the column's, which would need the particles in their columns first). The same
  /// grid as balance_columns, a migration and balance_rows (collective).
  SliceGrid balance_grid(const ParticleStore<Real, Backend>& s, const SliceGrid& old, const Box& d,
                         const BalanceOptions& o, PhaseTimers& timers) {
    const int px = old.px(), py = old.py();
    if (py == 1) return balance_columns(s, old, d, o, 1, timers);
    const XPass x = x_pass(s, old, d, o, 1, timers);
    const auto sum_all = [this](std::vector<std::uint64_t>& v) { sum_over_all(v); };
    // Each new column's total comes from the y search's first level, which counts every
    // particle of the column once.
    const std::vector<double> ycuts = search(s, 1, x.xcuts, {}, py, d.lo_y, d.hi_y, o, x.tol, sum_all, timers);
    return SliceGrid(px, py, x.xcuts, ycuts);
  }

  /// New y-cuts inside every column giving each rank of the column an equal share; the
  /// particles must be in their columns already (collective). `weight` as above.
  SliceGrid balance_rows(const ParticleStore<Real, Backend>& s, const SliceGrid& old, const Box& d,
                         const BalanceOptions& o, std::uint64_t weight, PhaseTimers& timers) {
    const int px = old.px(), py = old.py();
    if (py == 1) return old;
    std::vector<std::uint64_t> everything = {std::uint64_t(s.live()) * weight};
    {
      ScopedPhase t(timers, Phase::balance_reduce);
      sum_over_all(everything);
    }
    const double tol = tolerance_count(o, everything[0], old.size());
    weight_ = weight;
    const auto sum_column = [this](std::vector<std::uint64_t>& v) { reduce(v, column_comm_); };
    std::vector<std::uint64_t> total = {std::uint64_t(s.live()) * weight};
    {
      ScopedPhase t(timers, Phase::balance_reduce);
      sum_column(total);
    }
    const std::vector<double> mine =
        search(s, 1, {d.lo_x, d.hi_x}, total, py, d.lo_y, d.hi_y, o, tol, sum_column, timers);
    std::vector<double> ycuts(std::size_t(px) * (py + 1));
    {
      ScopedPhase t(timers, Phase::balance_reduce);
      MPI_Allgather(mine.data(), py + 1, MPI_DOUBLE, ycuts.data(), py + 1, MPI_DOUBLE, row_comm_);
    }
    return SliceGrid(px, py, old.xcuts(), ycuts);
  }

 private:
  template <class T>
  using vec = typename Backend::template vector<T>;

  /// The x pass: the cuts giving every column N/px particles (old's cuts for one column)
  /// and the count tolerance both passes use. Each of this rank's particles counts `weight`
  /// times (collective).
  struct XPass {
    std::vector<double> xcuts;
    double tol;
  };
  XPass x_pass(const ParticleStore<Real, Backend>& s, const SliceGrid& old, const Box& d, const BalanceOptions& o,
               std::uint64_t weight, PhaseTimers& timers) {
    const auto sum_all = [this](std::vector<std::uint64_t>& v) { sum_over_all(v); };
    std::vector<std::uint64_t> total = {std::uint64_t(s.live()) * weight};
    {
      ScopedPhase t(timers, Phase::balance_reduce);
      sum_all(total);
    }
    const double tol = tolerance_count(o, total[0], old.size());
    weight_ = weight;
    if (old.px() == 1) return {old.xcuts(), tol};
    return {search(s, 0, {d.lo_x, d.hi_x}, total, old.px(), d.lo_x, d.hi_x, o, tol, sum_all, timers), tol};
  }

  static double tolerance_count(const BalanceOptions& o, std::uint64_t global_n, int ranks) {
    return std::max(o.tolerance * double(global_n) / ranks, 0.5);
  }

  static void reduce(std::vector<std::uint64_t>& v, MPI_Comm comm) {
    MPI_Allreduce(MPI_IN_PLACE, v.data(), int(v.size()), MPI_UINT64_T, MPI_SUM, comm);
  }
  /// Sums over every rank: this column's ranks, then one rank of every column.
  void sum_over_all(std::vector<std::uint64_t>& v) const {
    reduce(v, column_comm_);
    reduce(v, row_comm_);
  }

  /// This rank's counts of its particles in the given intervals (host copy).
  std::vector<std::uint64_t> count(const ParticleStore<Real, Backend>& s, int axis,
                                   const std::vector<double>& group_cuts, const std::vector<int>& first,
                                   const std::vector<double>& lo, const std::vector<double>& hi, double top,
                                   int cells, HistogramMethod method) {
    d_groups_.assign(group_cuts.begin(), group_cuts.end());
    d_lo_.assign(lo.begin(), lo.end());
    d_hi_.assign(hi.begin(), hi.end());
    d_first_.assign(first.begin(), first.end());
    const int nbins = int(lo.size()) * cells;
    d_counts_.resize(std::size_t(nbins));
    const IntervalBins<Real> bins{
        raw(s.x),      raw(s.y),   raw(s.dest), axis, raw(d_groups_), int(group_cuts.size()) - 1,
        raw(d_first_), raw(d_lo_), raw(d_hi_),  top,  cells};
    Backend::histogram(s.slots(), bins, nbins, method, raw(d_counts_));
    std::vector<std::uint64_t> out(static_cast<std::size_t>(nbins));
    Backend::copy_to_host(out.data(), raw(d_counts_), out.size() * sizeof(std::uint64_t));
    if (weight_ != 1)
      for (auto& c : out) c *= weight_;
    return out;
  }

  /// The recursive cut search along one axis for every group: `parts` equal parts of
  /// each group total, refined level by level; `sum` makes each level's counts global.
  /// Every cut of a group starts on the whole [lo, hi], so the first level counts each
  /// group's particles once, over one interval, for all its cuts; empty `totals`: the
  /// groups' totals are that level's sums (each particle lies in [lo, hi]).
  template <class Sum>
  std::vector<double> search(const ParticleStore<Real, Backend>& s, int axis,
                             const std::vector<double>& groups, std::vector<std::uint64_t> totals, int parts,
                             double lo, double hi, const BalanceOptions& o, double tol_count, const Sum& sum,
                             PhaseTimers& timers) {
    const int ngroups = int(groups.size()) - 1;
    const std::size_t cells = std::size_t(o.cells);
    // One level's counts over the given intervals, summed by `sum`.
    const auto level_counts = [&](const std::vector<int>& first, const std::vector<double>& ilo,
                                  const std::vector<double>& ihi) {
      std::vector<std::uint64_t> counts;
      {
        ScopedPhase t(timers, Phase::balance_histogram);
        counts = count(s, axis, groups, first, ilo, ihi, hi, o.cells, o.histogram);
      }
      ScopedPhase t(timers, Phase::balance_reduce);
      sum(counts);
      return counts;
    };
    std::vector<int> one(ngroups + 1);  // level 0: one interval a group, [lo, hi]
    std::iota(one.begin(), one.end(), 0);
    const std::vector<std::uint64_t> whole =
        level_counts(one, std::vector<double>(ngroups, lo), std::vector<double>(ngroups, hi));
    if (totals.empty()) {
      totals.assign(std::size_t(ngroups), 0);
      for (int g = 0; g < ngroups; ++g)
        for (std::size_t c = 0; c < cells; ++c) totals[std::size_t(g)] += whole[std::size_t(g) * cells + c];
    }
    CutSearch cs = start_cut_search(totals, std::vector<int>(ngroups, parts), lo, hi, o.cells);
    const double min_w = o.min_width * (hi - lo);
    std::vector<int> first(ngroups + 1, 0);
    for (int g = 0; g < ngroups; ++g) first[g + 1] = first[g] + (parts - 1);
    bool open = !cs.cuts.empty();
    if (open) {
      ScopedPhase t(timers, Phase::balance_search);
      std::vector<std::uint64_t> counts(cs.cuts.size() * cells);
      for (std::size_t k = 0; k < cs.cuts.size(); ++k) {
        const auto* row = whole.data() + std::size_t(cs.cuts[k].group) * cells;
        std::copy(row, row + cells, counts.begin() + std::ptrdiff_t(k * cells));
      }
      open = refine_cuts(cs, counts, tol_count, min_w, 1 >= o.max_levels);
    }
    for (int level = 1; open; ++level) {
      std::vector<double> ilo(cs.cuts.size()), ihi(cs.cuts.size());
      for (std::size_t k = 0; k < cs.cuts.size(); ++k) {
        ilo[k] = cs.cuts[k].done ? 0.0 : cs.cuts[k].lo;
        ihi[k] = cs.cuts[k].done ? 0.0 : cs.cuts[k].hi;
      }
      const std::vector<std::uint64_t> counts = level_counts(first, ilo, ihi);
      ScopedPhase t(timers, Phase::balance_search);
      open = refine_cuts(cs, counts, tol_count, min_w, level + 1 >= o.max_levels);
    }
    ScopedPhase t(timers, Phase::balance_search);
    std::vector<double> out;
    for (int g = 0; g < ngroups; ++g) {
      std::vector<double> mine;
      for (int k = 0; k < parts - 1; ++k) mine.push_back(cs.cuts[std::size_t(g) * (parts - 1) + k].value);
      const auto v = separate_cuts(mine, parts, lo, hi, min_w);
      out.insert(out.end(), v.begin(), v.end());
    }
    return out;
  }

  int column_ = 0;
  std::uint64_t weight_ = 1;  ///< what each of this rank's particles counts in the pass under way
  MPI_Comm column_comm_ = MPI_COMM_NULL, row_comm_ = MPI_COMM_NULL;
  vec<double> d_groups_, d_lo_, d_hi_;
  vec<int> d_first_;
  vec<unsigned long long> d_counts_;
};

}  // namespace drift
