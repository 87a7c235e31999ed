// Per-phase wall-clock timers (paper Table 1). Device work in this library is
// synchronous at phase boundaries, so host timers measure it.
#pragma once

#include <array>
#include <chrono>
#include <cstddef>

namespace drift {

/// The phases of a step. pack..unpack are the step's exchanges; a balance is split into
/// its histograms, its reductions over the ranks, its cut search (with the owner
/// relabelling) and the particle exchange that follows it (balance_migrate).
enum class Phase {
  integrate,
  pack,
  transfer,
  mpi,
  unpack,
  resort,
  balance_histogram,
  balance_reduce,
  balance_search,
  balance_migrate,
  output,
  count_
};

constexpr int kPhaseCount = int(Phase::count_);

/// The name of a phase as written to summary.json.
const char* phase_name(Phase p);

/// Opt-in timing of the steps inside the phases, for finding where an exchange or a
/// balance spends its time: with the environment variable DRIFT_TRACE=S (seconds), every
/// TraceSpan that lasts S or longer is printed to stderr as
/// "drift trace: rank R: NAME: X ms". Returns S, or a negative number when unset.
double trace_threshold();
/// Prints "drift trace: rank R: PREFIX NAME: X ms" (R: the rank in MPI_COMM_WORLD) when
/// tracing is on and `seconds` reaches the threshold; with `bytes`, the name is followed
/// by their size, "NAME, 12.5 MB".
void trace(const char* prefix, const char* name, double seconds, std::size_t bytes = 0);

class PhaseTimers {
 public:
  void add(Phase p, double seconds) { total_[int(p)] += seconds; }
  double total(Phase p) const { return total_[int(p)]; }
  const std::array<double, kPhaseCount>& totals() const { return total_; }

 private:
  std::array<double, kPhaseCount> total_{};
};

/// Adds the time from construction to destruction (or stop()) to one phase.
class ScopedPhase {
 public:
  ScopedPhase(PhaseTimers& t, Phase p) : t_(&t), p_(p), start_(std::chrono::steady_clock::now()) {}
  ~ScopedPhase() { stop(); }
  ScopedPhase(const ScopedPhase&) = delete;
  ScopedPhase& operator=(const ScopedPhase&) = delete;
  /// Stops the clock early and returns the seconds measured.
  double stop() {
    if (!t_) return 0.0;
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    t_->add(p_, s);
    t_ = nullptr;
    trace("phase ", phase_name(p_), s);
    return s;
  }

 private:
  PhaseTimers* t_;
  Phase p_;
  std::chrono::steady_clock::time_point start_;
};

/// One traced step: from construction to destruction (see trace_threshold).
class TraceSpan {
 public:
  /// `bytes`: the size of what the step allocates, maps or moves, printed with its name.
  explicit TraceSpan(const char* name, std::size_t bytes = 0) : name_(name), bytes_(bytes) {
    if (trace_threshold() >= 0) start_ = std::chrono::steady_clock::now();
  }
  ~TraceSpan() {
    if (trace_threshold() >= 0)
      trace("", name_, std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count(), bytes_);
  }
  TraceSpan(const TraceSpan&) = delete;
  TraceSpan& operator=(const TraceSpan&) = delete;

 private:
  const char* name_;
  std::size_t bytes_;
  std::chrono::steady_clock::time_point start_{};
};

}  // namespace drift
