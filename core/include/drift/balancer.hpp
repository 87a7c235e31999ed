// balance_slice_grid: the device side of the balancer. Histograms on the
// backend, sums over the ranks with MPI_Allreduce, cut decisions on the host
// (balance.cpp); every rank computes the same cuts from the same sums.
#pragma once

#include <mpi.h>

#include <vector>

#include <thrust/fill.h>
#include <thrust/for_each.h>
#include <thrust/iterator/counting_iterator.h>

#include "drift/balance.hpp"
#include "drift/histogram.hpp"
#include "drift/particles.hpp"

namespace drift {

namespace detail {

/// Counts the store's particles in the given intervals (collective sum over comm).
template <class Real, class Backend>
std::vector<std::uint64_t> count_in_intervals(const ParticleStore<Real, Backend>& s, int axis,
                                              const std::vector<double>& group_cuts,
                                              const std::vector<int>& first, const std::vector<double>& lo,
                                              const std::vector<double>& hi, double top, int cells,
                                              MPI_Comm comm) {
  using VD = typename Backend::template vector<double>;
  using VI = typename Backend::template vector<int>;
  using VC = typename Backend::template vector<unsigned long long>;
  const VD d_groups(group_cuts.begin(), group_cuts.end()), d_lo(lo.begin(), lo.end()),
      d_hi(hi.begin(), hi.end());
  const VI d_first(first.begin(), first.end());
  VC d_counts(lo.size() * std::size_t(cells), 0ull);
  auto raw = [](const auto& v) { return thrust::raw_pointer_cast(v.data()); };
  thrust::for_each(
      Backend::policy(), thrust::counting_iterator<std::size_t>(0),
      thrust::counting_iterator<std::size_t>(s.slots()),
      IntervalHistogramKernel<Real>{raw(s.x), raw(s.y), raw(s.dest), axis, raw(d_groups),
                                    int(group_cuts.size()) - 1, raw(d_first), raw(d_lo), raw(d_hi), top,
                                    cells, thrust::raw_pointer_cast(d_counts.data())});
  std::vector<std::uint64_t> local(d_counts.size()), all(d_counts.size());
  Backend::copy_to_host(local.data(), raw(d_counts), local.size() * sizeof(std::uint64_t));
  MPI_Allreduce(local.data(), all.data(), int(all.size()), MPI_UINT64_T, MPI_SUM, comm);
  return all;
}

/// Runs the recursive cut search along one axis for every group.
template <class Real, class Backend>
std::vector<double> search_cuts(const ParticleStore<Real, Backend>& s, int axis,
                                const std::vector<double>& groups, const std::vector<std::uint64_t>& totals,
                                int parts, double lo, double hi, const BalanceOptions& o, double tol_count,
                                MPI_Comm comm) {
  const int ngroups = int(groups.size()) - 1;
  CutSearch cs = start_cut_search(totals, std::vector<int>(ngroups, parts), lo, hi, o.cells);
  const double min_w = o.min_width * (hi - lo);
  std::vector<int> first(ngroups + 1, 0);
  for (int g = 0; g < ngroups; ++g) first[g + 1] = first[g] + (parts - 1);
  for (int level = 0; !cs.cuts.empty(); ++level) {
    std::vector<double> ilo(cs.cuts.size()), ihi(cs.cuts.size());
    for (std::size_t k = 0; k < cs.cuts.size(); ++k) {
      ilo[k] = cs.cuts[k].done ? 0.0 : cs.cuts[k].lo;
      ihi[k] = cs.cuts[k].done ? 0.0 : cs.cuts[k].hi;
    }
    const auto counts = count_in_intervals(s, axis, groups, first, ilo, ihi, hi, o.cells, comm);
    if (!refine_cuts(cs, counts, tol_count, min_w, level + 1 >= o.max_levels)) break;
  }
  std::vector<double> out;
  for (int g = 0; g < ngroups; ++g) {
    std::vector<double> mine;
    for (int k = 0; k < parts - 1; ++k) mine.push_back(cs.cuts[std::size_t(g) * (parts - 1) + k].value);
    const auto v = separate_cuts(mine, parts, lo, hi, min_w);
    out.insert(out.end(), v.begin(), v.end());
  }
  return out;
}

}  // namespace detail

/// A new slice grid of the same shape with px columns holding equal counts, and in each
/// column py rows holding equal counts, to within the tolerance (collective).
template <class Real, class Backend>
SliceGrid balance_slice_grid(const ParticleStore<Real, Backend>& s, const SliceGrid& old, const Box& d,
                             const BalanceOptions& o, std::uint64_t global_n, MPI_Comm comm) {
  const int px = old.px(), py = old.py();
  const double share = double(global_n) / (px * py);
  const double tol = std::max(o.tolerance * share, 0.5);
  const std::vector<double> whole_x = {d.lo_x, d.hi_x};
  const std::vector<double> xcuts =
      px > 1 ? detail::search_cuts(s, 0, whole_x, {global_n}, px, d.lo_x, d.hi_x, o, tol, comm)
             : std::vector<double>{d.lo_x, d.hi_x};
  // Column totals under the new x-cuts: one cell over the whole height per column.
  std::vector<int> first(px + 1);
  for (int g = 0; g <= px; ++g) first[g] = g;
  const auto totals = detail::count_in_intervals(s, 1, xcuts, first, std::vector<double>(px, d.lo_y),
                                                 std::vector<double>(px, d.hi_y), d.hi_y, 1, comm);
  std::vector<double> ycuts;
  if (py > 1) {
    ycuts = detail::search_cuts(s, 1, xcuts, totals, py, d.lo_y, d.hi_y, o, tol, comm);
  } else {
    for (int c = 0; c < px; ++c) ycuts.insert(ycuts.end(), {d.lo_y, d.hi_y});
  }
  return SliceGrid(px, py, xcuts, ycuts);
}

}  // namespace drift
