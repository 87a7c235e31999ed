// Simulation<Real, Backend, Base>: the rank-local engine. Written once; instantiated
// for OmpBackend by the host compiler (omp_engine.cpp) and for CudaBackend by
// nvcc (cuda_engine.cu), and for a user's field in the user's own translation unit
// (drift/user_field.hpp). Base is the interface with the field source it keeps
// (field_source.hpp). It owns the store, the slice grid and the timers and runs the
// step: advance (with owner lookup) -> exchange -> defragment.
#pragma once

#include <mpi.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <numeric>
#include <optional>
#include <type_traits>

#include <thrust/fill.h>
#include <thrust/functional.h>
#include <thrust/transform_reduce.h>
#include <thrust/for_each.h>
#include <thrust/iterator/counting_iterator.h>

#include "drift/attributes.hpp"
#include "drift/detail/advance_kernel.hpp"
#include "drift/detail/agree.hpp"
#include "drift/detail/balancer.hpp"
#include "drift/domain.hpp"
#include "drift/engine.hpp"
#include "drift/detail/field_source.hpp"
#include "drift/fields.hpp"
#include "drift/detail/frame.hpp"
#include "drift/initial.hpp"
#include "drift/integrators.hpp"
#include "drift/detail/lifecycle_kernels.hpp"
#include "drift/detail/migration.hpp"
#include "drift/detail/particles.hpp"
#include "drift/detail/select.hpp"
#include "drift/release.hpp"
#include "drift/slice_grid.hpp"

namespace drift {

static_assert(kHole == kHoleOwner, "DeviceView::owner marks holes as the store does");

/// The field's velocity at sample points (Engine::sample_velocity).
template <class Real, class Field>
struct SampleKernel {
  const Real *x, *y;
  Real *u, *v;
  Field field;
  Real t;
  DRIFT_INLINE void operator()(std::size_t i) const {
    const Vec2<Real> w = field.velocity(x[i], y[i], t);
    u[i] = w.x;
    v[i] = w.y;
  }
};

template <class Real, class Backend, class Base = detail::BuiltinEngineBase>
class Simulation final : public Base {
 public:
  template <class T>
  using vec = typename Backend::template vector<T>;
  using Source = typename Base::Source;

  /// `given`: the user's initial particles (checked: check_initial_particles), instead of
  /// those particles.* generates; ignored with `restart`.
  /// `base` goes to Base with the source (a user engine's update).
  template <class... BaseArgs>
  Simulation(const Scene& scene, MPI_Comm comm, bool gpu_aware, const EngineState* restart,
             const InitialParticles* given, Source source, BaseArgs&&... base)
      : Base(std::move(source), std::forward<BaseArgs>(base)...),
        scene_(scene),
        comm_(dup(comm)),
        grid_(make_grid(scene, comm_)),
        resort_(scene.defrag, scene.sort_interval),
        layout_(carried_layout(scene)) {
    MPI_Comm_rank(comm_, &rank_);
    MPI_Comm_size(comm_, &size_);
    IntegratorTypes::visit(scene.integrator, scene.integrator_params,
                           [&](auto i) { own_times_ = takes_own_times<decltype(i)>::value; });
    store_.columns.resize(std::size_t(layout_.count()));
    upload_grid();
    order_ = resolve_order(scene.order, size_);
    // Overlap needs triggers that do not read the load of the step before the next starts.
    const bool load_free = scene.balance.mode == BalanceMode::off || scene.balance.mode == BalanceMode::every;
    // Releases and removals change the store between blocks: it must be whole there.
    const bool comes_and_goes = scene.removes() || !scene.releases.empty();
    overlap_ = scene.overlap == Overlap::on ||
               (scene.overlap == Overlap::auto_ && !Backend::memory_is_host && load_free && !comes_and_goes);
    if (overlap_ && !load_free) {
      MPI_Comm_free(&comm_);  // no destructor runs for a constructor that throws
      throw Error("migration.overlap = \"on\" needs balance.mode = \"every\" or \"off\"", 2);
    }
    if (overlap_ && comes_and_goes) {
      MPI_Comm_free(&comm_);
      throw Error("migration.overlap = \"on\" cannot be used with [[release]] tables, domain.boundary = \"open\" "
                  "or particles.max_age (particles join and leave between the steps)", 2);
    }
    migrator_ = std::make_unique<Migrator<Real, Backend>>(comm_, gpu_aware, scene.node_copy);
    migrator_->set_overlap(overlap_);
    balancer_ = std::make_unique<SliceGridBalancer<Real, Backend>>(comm_, grid_);
    domain_ =
        Domain<Real>{Real(scene.lo_x), Real(scene.lo_y), Real(scene.hi_x), Real(scene.hi_y), scene.boundary};
    resolve_compensation(restart);
    if (restart)
      restore(*restart);
    else if (given)
      initialise_from(*given);
    else
      initialise();
  }
  ~Simulation() override {
    migrator_.reset();
    balancer_.reset();
    MPI_Comm_free(&comm_);
  }

  void advance(std::int64_t n) override {
    while (n > 0) {
      // Up to the next exchange, at most kMaxFusedSteps per launch.
      const std::int64_t k = scene_.exchange_every, to_exchange = k - step_ % k;
      // Releases come between blocks: a block ends at each release step.
      const std::int64_t next = next_release_step(scene_, step_);
      const std::int64_t to_release = next < 0 ? n : next - step_;
      const int m = int(std::min<std::int64_t>({n, to_exchange, to_release, std::int64_t(kMaxFusedSteps)}));
      advance_block(m);
      n -= m;
    }
    if (in_flight_) land();  // the store is whole between calls
  }

  std::int64_t step() const override { return step_; }
  double time() const override { return scene_.t0 + double(step_) * scene_.dt; }
  std::int64_t local_count() const override { return store_.live(); }
  std::int64_t local_slots() const override { return std::int64_t(store_.slots()); }
  std::int64_t local_capacity() const override { return std::int64_t(store_.capacity()); }
  std::int64_t global_count() const override {
    long long mine = store_.live(), all = 0;
    MPI_Allreduce(&mine, &all, 1, MPI_LONG_LONG, MPI_SUM, comm_);
    return all;
  }

  ParticleState local_state() const override {
    const std::size_t n = store_.slots();
    std::vector<Real> x(n), y(n);
    std::vector<std::uint64_t> id(n);
    std::vector<int> dest(n);
    Backend::copy_to_host(x.data(), raw(store_.x), n * sizeof(Real));
    Backend::copy_to_host(y.data(), raw(store_.y), n * sizeof(Real));
    Backend::copy_to_host(id.data(), raw(store_.id), n * sizeof(std::uint64_t));
    Backend::copy_to_host(dest.data(), raw(store_.dest), n * sizeof(int));
    std::vector<Real> cx(store_.compensated ? n : 0), cy(cx.size());
    if (store_.compensated) {
      Backend::copy_to_host(cx.data(), raw(store_.cx), n * sizeof(Real));
      Backend::copy_to_host(cy.data(), raw(store_.cy), n * sizeof(Real));
    }
    std::vector<std::vector<std::uint64_t>> cols(store_.columns.size(), std::vector<std::uint64_t>(n));
    for (std::size_t a = 0; a < cols.size(); ++a)
      Backend::copy_to_host(cols[a].data(), raw(store_.columns[a]), n * sizeof(std::uint64_t));
    ParticleState out;
    out.carried_names = layout_.names;
    out.carried.resize(cols.size());
    const std::size_t live = std::size_t(store_.live());
    out.id.reserve(live);
    out.x.reserve(live);
    out.y.reserve(live);
    out.cx.reserve(cx.empty() ? 0 : live);
    out.cy.reserve(cx.empty() ? 0 : live);
    for (std::size_t i = 0; i < n; ++i)
      if (dest[i] != kHole) {
        out.id.push_back(id[i]);
        out.x.push_back(double(x[i]));
        out.y.push_back(double(y[i]));
        if (!cx.empty()) {
          out.cx.push_back(double(cx[i]));
          out.cy.push_back(double(cy[i]));
        }
        for (std::size_t a = 0; a < cols.size(); ++a) out.carried[a].push_back(cols[a][i]);
      }
    return out;
  }

  ParticleData local_particles() const override {
    ParticleState s = local_state();
    ParticleData out;
    out.id = std::move(s.id);
    out.x = std::move(s.x);
    out.y = std::move(s.y);
    for (std::size_t i = 0; i < s.cx.size(); ++i) {
      out.x[i] += s.cx[i];
      out.y[i] += s.cy[i];
    }
    add_attributes(s, &out);
    return out;
  }

  std::vector<std::uint64_t> pixel_counts(int nx, int ny, const Box& box) const override {
    const std::size_t bins = std::size_t(nx) * std::size_t(ny);
    vec<unsigned long long> counts(bins);
    Backend::histogram(store_.slots(),
                       PixelBins<Real>{raw(store_.x), raw(store_.y), raw(store_.dest), box.lo_x, box.lo_y,
                                       box.hi_x, box.hi_y, nx, ny},
                       int(bins), HistogramMethod::atomic, raw(counts));
    std::vector<std::uint64_t> out(bins);
    Backend::copy_to_host(out.data(), raw(counts), bins * sizeof(std::uint64_t));
    return out;
  }

  DeviceView device_view() const override {
    DeviceView d;
    d.slots = store_.slots();
    d.id = raw(store_.id);
    d.owner = raw(store_.dest);
    d.on_device = !Backend::memory_is_host;
    const Real* cx = store_.compensated ? raw(store_.cx) : nullptr;
    const Real* cy = store_.compensated ? raw(store_.cy) : nullptr;
    if constexpr (std::is_same<Real, double>::value) {
      d.x64 = raw(store_.x), d.y64 = raw(store_.y), d.cx64 = cx, d.cy64 = cy;
    } else {
      d.x32 = raw(store_.x), d.y32 = raw(store_.y), d.cx32 = cx, d.cy32 = cy;
    }
    return d;
  }

  void sample_velocity(const std::vector<double>& xs, const std::vector<double>& ys, double t,
                       std::vector<double>* us, std::vector<double>* vs) const override {
    if (xs.size() != ys.size()) throw Error("sample_velocity: x and y differ in length");
    const std::size_t n = xs.size();
    us->assign(n, 0.0);
    vs->assign(n, 0.0);
    if (n == 0) return;
    const std::vector<Real> hx(xs.begin(), xs.end()), hy(ys.begin(), ys.end());
    vec<Real> x(n), y(n), u(n), v(n);
    Backend::copy_to_device(raw(x), hx.data(), n * sizeof(Real));
    Backend::copy_to_device(raw(y), hy.data(), n * sizeof(Real));
    const bool ok = this->source_.template visit_at<Real>(t, [&](auto field) {
      thrust::for_each(Backend::policy(), thrust::counting_iterator<std::size_t>(0),
                       thrust::counting_iterator<std::size_t>(n),
                       SampleKernel<Real, decltype(field)>{raw(x), raw(y), raw(u), raw(v), field, Real(t)});
    });
    if (!ok) throw Error("unknown field '" + scene_.field_type + "'");
    std::vector<Real> hu(n), hv(n);
    Backend::copy_to_host(hu.data(), raw(u), n * sizeof(Real));
    Backend::copy_to_host(hv.data(), raw(v), n * sizeof(Real));
    us->assign(hu.begin(), hu.end());
    vs->assign(hv.begin(), hv.end());
  }

  EngineState state() const override {
    EngineState e;
    e.step = step_;
    e.particles = local_state();
    e.compensated = store_.compensated;
    e.px = grid_.px();
    e.py = grid_.py();
    e.xcuts = grid_.xcuts();
    e.ycuts = grid_.ycuts();
    e.resort_interval = resort_.interval();
    e.balance_lost = auto_rule_.lost();
    e.balance_cost = auto_rule_.cost();
    e.load = load_;
    return e;
  }

  ParticleData gather_particles(int root) const override {
    stop_if_nonfinite_now();
    const ParticleData mine = local_particles();
    int n = int(mine.size());
    std::vector<int> counts(size_), displs(size_ + 1, 0);
    MPI_Gather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, root, comm_);
    for (int r = 0; r < size_; ++r) displs[r + 1] = displs[r] + (rank_ == root ? counts[r] : 0);
    ParticleData all;
    const std::size_t total = std::size_t(displs[size_]);
    all.id.resize(total);
    all.x.resize(total);
    all.y.resize(total);
    MPI_Gatherv(mine.id.data(), n, MPI_UINT64_T, all.id.data(), counts.data(), displs.data(), MPI_UINT64_T,
                root, comm_);
    MPI_Gatherv(mine.x.data(), n, MPI_DOUBLE, all.x.data(), counts.data(), displs.data(), MPI_DOUBLE, root,
                comm_);
    MPI_Gatherv(mine.y.data(), n, MPI_DOUBLE, all.y.data(), counts.data(), displs.data(), MPI_DOUBLE, root,
                comm_);
    all.attributes.resize(mine.attributes.size());
    for (std::size_t a = 0; a < mine.attributes.size(); ++a) {
      all.attributes[a].resize(total);
      MPI_Gatherv(mine.attributes[a].data(), n, MPI_DOUBLE, all.attributes[a].data(), counts.data(),
                  displs.data(), MPI_DOUBLE, root, comm_);
    }
    if (rank_ != root) return {};
    std::vector<std::size_t> order(total);
    std::iota(order.begin(), order.end(), std::size_t(0));
    std::sort(order.begin(), order.end(),
              [&](std::size_t a, std::size_t b) { return all.id[a] < all.id[b]; });
    ParticleData sorted;
    sorted.id.resize(total);
    sorted.x.resize(total);
    sorted.y.resize(total);
    sorted.attribute_names = mine.attribute_names;
    sorted.attributes.assign(all.attributes.size(), std::vector<double>(total));
    for (std::size_t i = 0; i < total; ++i) {
      sorted.id[i] = all.id[order[i]];
      sorted.x[i] = all.x[order[i]];
      sorted.y[i] = all.y[order[i]];
      for (std::size_t a = 0; a < all.attributes.size(); ++a) sorted.attributes[a][i] = all.attributes[a][order[i]];
    }
    return sorted;
  }

  void rebalance() override {
    if (scene_.balance.weight == BalanceWeight::time) {
      balance_with(weight_of(measured_relative_cost()));
      return;
    }
    if (!balancer_->one_migration(grid_, scene_.balance)) {
      balance_with(1);
      return;
    }
    // Every particle counts once: both passes' cuts, then one migration.
    adopt(balancer_->balance_grid(store_, grid_, scene_.domain(), scene_.balance, timers_));
    work_seconds_ = 0;
    work_particle_steps_ = 0;
  }
  void rebalance_weighted(double relative_cost) override { balance_with(weight_of(relative_cost)); }
  const std::vector<LoadRecord>& load_history() const override { return load_; }

  const SliceGrid& grid() const override { return grid_; }
  const PhaseTimers& timers() const override { return timers_; }
  const PhaseTimers& balance_exchange_timers() const override { return balance_exchange_timers_; }
  const MigrationStats& migration_stats() const override { return migrator_->stats(); }
  const ResortScheduler& resort() const override { return resort_; }
  const Scene& scene() const override { return scene_; }
  int rank() const override { return rank_; }
  int nranks() const override { return size_; }
  MPI_Comm comm() const override { return comm_; }
  const CompensationJudgement& compensation_judgement() const override { return judgement_; }
  bool compensates() const override { return store_.compensated; }
  std::string backend_name() const override { return Backend::name; }
  std::string device_name() const override { return Backend::device_name(); }

 private:
  static MPI_Comm dup(MPI_Comm c) {
    MPI_Comm d;
    MPI_Comm_dup(c, &d);
    return d;
  }
  static SliceGrid make_grid(const Scene& s, MPI_Comm comm) {
    int size = 1;
    MPI_Comm_size(comm, &size);
    return first_grid(size, s.domain(), s.px, s.py, s.x_cuts, s.y_cuts);
  }

  void upload_grid() {
    grid_x_.assign(grid_.xcuts().begin(), grid_.xcuts().end());
    grid_y_.assign(grid_.ycuts().begin(), grid_.ycuts().end());
    grid_view_ = SliceGridView{raw(grid_x_), raw(grid_y_), grid_.px(), grid_.py()};
  }

  /// One balance: columns first, then the rows inside the columns once the particles are
  /// in them; each of this rank's particles counts `weight` times (a weight of this rank's
  /// own: where a particle is when the rows are cut decides what it counts).
  void balance_with(std::uint64_t weight) {
    adopt(balancer_->balance_columns(store_, grid_, scene_.domain(), scene_.balance, weight, timers_));
    adopt(balancer_->balance_rows(store_, grid_, scene_.domain(), scene_.balance, weight, timers_));
    work_seconds_ = 0;
    work_particle_steps_ = 0;
  }
  /// A relative cost as the balancer's integer weight: 1/256 resolution, at least 1.
  static std::uint64_t weight_of(double relative_cost) {
    const double w = std::round(256 * relative_cost);
    return w >= 1 && std::isfinite(w) ? std::uint64_t(std::min(w, 1e9)) : 1;
  }
  /// This rank's advance time per particle-step since the last balance over the mean of
  /// all ranks (1 for a rank that advanced nothing; collective).
  double measured_relative_cost() {
    double mine[2] = {work_seconds_, work_particle_steps_}, all[2] = {0, 0};
    MPI_Allreduce(mine, all, 2, MPI_DOUBLE, MPI_SUM, comm_);
    if (!(all[0] > 0 && all[1] > 0 && mine[0] > 0 && mine[1] > 0)) return 1;
    return (mine[0] / mine[1]) / (all[0] / all[1]);
  }

  /// Makes `g` the grid: relabels every particle's owner and moves the particles.
  void adopt(const SliceGrid& g) {
    if (g == grid_) return;
    std::size_t leavers = 0;
    {
      ScopedPhase t(timers_, Phase::balance_search);
      grid_ = g;
      upload_grid();
      leavers = Backend::transform_select(
          store_.slots(),
          RelabelKernel<Real>{raw(store_.x), raw(store_.y), raw(store_.dest), grid_view_, rank_}, nullptr, 0);
    }
    ScopedPhase t(timers_, Phase::balance_migrate);
    // The exchange's own phases are not the step's: they split balance_migrate.
    migrator_->exchange(store_, scene_.defrag == DefragMode::compact, balance_exchange_timers_,
                        std::int64_t(leavers));
  }

  /// The re-sort: the holes removed, and in the cells' order (memory.order, resolved) the
  /// live particles ordered by cell of this rank's subdomain; where the device lacks the
  /// sort's scratch, only the holes removed (said once per rank on stderr).
  void reorder() {
    if (order_ != MemoryOrder::cells) return store_.remove_holes();
    if (store_.sort_by_cell(grid_.subdomain(rank_)) || order_warned_) return;
    order_warned_ = true;
    std::fprintf(stderr,
                 "drift: warning: rank %d: too little device memory to sort its %zu slots by cell "
                 "(memory.order = \"cells\"); their order is kept while memory is short\n",
                 rank_, store_.slots());
  }

  /// A balancing run on several ranks gives each rank room for kBalanceRoom times `mean`
  /// particles from the start, where the device has it: a balance then leaves each rank
  /// near the mean, and its arrivals fit without growing the store (a device allocation,
  /// about 1 ms a GB) while the exchange waits.
  static constexpr double kBalanceRoom = 1.1;
  void reserve_for_balances(std::size_t mean) {
    if (scene_.balance.mode == BalanceMode::off || size_ == 1) return;
    store_.reserve(std::size_t(std::ceil(kBalanceRoom * double(mean))));
  }

  /// The field's top speed at time t over kTopSpeedPoints^2 points spread over the domain
  /// (cell centres), the largest over the ranks (collective).
  static constexpr int kTopSpeedPoints = 33;
  double top_speed(double t) {
    const int m = kTopSpeedPoints;
    std::vector<double> xs, ys, us, vs;
    for (int j = 0; j < m; ++j)
      for (int i = 0; i < m; ++i) {
        xs.push_back(scene_.lo_x + (scene_.hi_x - scene_.lo_x) * (i + 0.5) / m);
        ys.push_back(scene_.lo_y + (scene_.hi_y - scene_.lo_y) * (j + 0.5) / m);
      }
    sample_velocity(xs, ys, t, &us, &vs);
    double top = 0;
    for (std::size_t k = 0; k < us.size(); ++k) top = std::max(top, std::hypot(us[k], vs[k]));
    if (!std::isfinite(top)) top = 0;
    MPI_Allreduce(MPI_IN_PLACE, &top, 1, MPI_DOUBLE, MPI_MAX, comm_);
    return top;
  }

  /// Judges the scene by the compensation rule (drift/compensation.hpp) at the run's start,
  /// and decides compensation = "auto" by it; a restart continues as its checkpoint ran.
  /// (scene_ keeps "auto": checkpoints store the scene as given.)
  void resolve_compensation(const EngineState* restart) {
    const double t = scene_.t0 + (restart ? double(restart->step) * scene_.dt : 0.0);
    judgement_ = judge_compensation(scene_, top_speed(t));
    store_.compensated = scene_.compensation == Compensation::kahan ||
                         (scene_.compensation == Compensation::auto_ &&
                          (restart ? restart->compensated : judgement_.stalls));
  }

  void initialise() {
    const std::uint64_t n = scene_.initial.count;
    const std::uint64_t first = n * std::uint64_t(rank_) / std::uint64_t(size_);
    const std::uint64_t last = n * std::uint64_t(rank_ + 1) / std::uint64_t(size_);
    reserve_for_balances(std::size_t(n / std::uint64_t(size_)));
    store_.resize(std::size_t(last - first), rank_);
    thrust::for_each(Backend::policy(), thrust::counting_iterator<std::size_t>(0),
                     thrust::counting_iterator<std::size_t>(last - first),
                     InitKernel<Real>{raw(store_.x), raw(store_.y), store_.compensated ? raw(store_.cx) : nullptr,
                                      store_.compensated ? raw(store_.cy) : nullptr, raw(store_.id),
                                      raw(store_.dest), scene_.initial, domain_, grid_view_, first});
    start_columns(0, std::size_t(last - first), 0);
    // Every particle goes straight to its owner, however far (multi-hop in one exchange).
    PhaseTimers setup;
    migrator_->exchange(store_, true, setup);
    reorder();  // no holes after a compacting exchange: the order only
    release_at(0);
    total_ = std::uint64_t(global_count());
    record_load(false);
  }

  /// Starts from the user's particles (checked before: check_initial_particles): this
  /// rank's share to its owner, as the generated ones go.
  void initialise_from(const InitialParticles& p) {
    const std::size_t n = p.size();
    reserve_for_balances(std::size_t(scene_.initial.count / std::uint64_t(size_)));
    store_.resize(n, rank_);
    const auto upload = [&](auto& dst, const std::vector<double>& src) {
      std::vector<Real> v(src.begin(), src.end());
      Backend::copy_to_device(raw(dst), v.data(), n * sizeof(Real));
    };
    upload(store_.x, p.x);
    upload(store_.y, p.y);
    if (store_.compensated) {
      thrust::fill(Backend::policy(), store_.cx.begin(), store_.cx.begin() + std::ptrdiff_t(n), Real(0));
      thrust::fill(Backend::policy(), store_.cy.begin(), store_.cy.begin() + std::ptrdiff_t(n), Real(0));
    }
    Backend::copy_to_device(raw(store_.id), p.id.data(), n * sizeof(std::uint64_t));
    thrust::fill(Backend::policy(), store_.dest.begin(), store_.dest.begin() + std::ptrdiff_t(n), rank_);
    start_columns(0, n, 0);
    const std::size_t leavers = Backend::transform_select(
        n, RelabelKernel<Real>{raw(store_.x), raw(store_.y), raw(store_.dest), grid_view_, rank_}, nullptr,
        0);
    PhaseTimers setup;
    migrator_->exchange(store_, true, setup, std::int64_t(leavers));
    reorder();
    release_at(0);
    total_ = std::uint64_t(global_count());
    record_load(false);
  }

  /// Continues a saved run: this rank's share of the saved particles (bit for bit) goes
  /// to its owner under the saved grid when the layout is the same, else under the even
  /// grid followed by one balance when the scene balances.
  void restore(const EngineState& r) {
    const ParticleState& p = r.particles;
    const std::size_t n = p.size();
    if (store_.compensated && p.cx.size() != n)
      throw Error("restart: the saved particles carry no compensation, but the scene asks for it");
    if (p.carried_names != layout_.names)
      throw Error("restart: the saved particles carry the columns [" + join_names(p.carried_names) +
                  "], but the scene's particles.attributes and particles.max_age need [" +
                  join_names(layout_.names) + "]");
    const bool same_layout = r.px == grid_.px() && r.py == grid_.py();
    if (same_layout) {
      grid_ = SliceGrid(r.px, r.py, r.xcuts, r.ycuts);
      upload_grid();
    }
    reserve_for_balances(n);
    store_.resize(n, rank_);
    const auto upload = [&](auto& dst, const std::vector<double>& src) {
      std::vector<Real> v(src.begin(), src.end());
      Backend::copy_to_device(raw(dst), v.data(), n * sizeof(Real));
    };
    upload(store_.x, p.x);
    upload(store_.y, p.y);
    if (store_.compensated) {
      upload(store_.cx, p.cx);
      upload(store_.cy, p.cy);
    }
    for (std::size_t a = 0; a < store_.columns.size(); ++a)
      Backend::copy_to_device(raw(store_.columns[a]), p.carried[a].data(), n * sizeof(std::uint64_t));
    Backend::copy_to_device(raw(store_.id), p.id.data(), n * sizeof(std::uint64_t));
    thrust::fill(Backend::policy(), store_.dest.begin(), store_.dest.begin() + std::ptrdiff_t(n), rank_);
    const std::size_t leavers = Backend::transform_select(
        n, RelabelKernel<Real>{raw(store_.x), raw(store_.y), raw(store_.dest), grid_view_, rank_}, nullptr,
        0);
    PhaseTimers setup;
    migrator_->exchange(store_, true, setup, std::int64_t(leavers));
    reorder();  // as after the initial exchange
    step_ = r.step;
    looked_step_ = r.step;
    total_ = std::uint64_t(global_count());
    removed_ = r.load.empty() ? 0 : std::uint64_t(r.load.back().removed);
    if (r.resort_interval > 0) resort_.restore(r.resort_interval);
    auto_rule_.restore(r.balance_lost, r.balance_cost);
    load_ = r.load;
    if (!same_layout && scene_.balance.mode != BalanceMode::off) {
      rebalance();
      record_load(true);
    } else if (!same_layout || load_.empty()) {
      record_load(false);
    }
  }

  /// Steps between the looks for a non-finite position (one pass over the positions, apart
  /// from the advance, so that the step itself carries no check). A position that
  /// overflowed stays NaN or infinite through the later steps and wraps, so the look finds
  /// it. The run also looks at the steps its outputs are written at (the scene's periods of
  /// snapshots, ParaView files, frames and checkpoints), at its last step and when
  /// gather_particles is called.
  static constexpr std::int64_t kNonFiniteEvery = 32;

  /// This rank's first slot (the lowest) whose particle has a non-finite position, noted as
  /// the message the run stops with (stop_if_nonfinite); none: nothing noted. Covers the
  /// steps since the last look.
  void look_for_nonfinite() const {
    if (nonfinite_.empty() && store_.slots()) {
      const std::size_t n = store_.slots();
      const auto first = thrust::counting_iterator<std::size_t>(0), last = first + std::ptrdiff_t(n);
      // The first slot whose position is not finite, over x and y alone; a hole there (its
      // position stale) sends the look over the particles only.
      const auto look = [&](const int* dest) {
        return thrust::transform_reduce(Backend::policy(), first, last,
                                        NotFiniteSlot<Real>{raw(store_.x), raw(store_.y), dest, n}, n,
                                        thrust::minimum<std::size_t>());
      };
      std::size_t slot = look(nullptr);
      if (slot < n) {
        int dest = 0;
        Backend::copy_to_host(&dest, raw(store_.dest) + slot, sizeof dest);
        if (dest == kHole) slot = look(raw(store_.dest));
      }
      if (slot < n) note_nonfinite(slot);
    }
    looked_step_ = step_;
  }
  /// Whether a look is due after a block that ended at step_.
  bool nonfinite_look_due() const {
    if (step_ - looked_step_ >= kNonFiniteEvery || step_ >= scene_.steps) return true;
    for (std::int64_t every : {scene_.h5_every, scene_.pvtu_every, scene_.viz_every, scene_.checkpoint_every})
      if (every > 0 && step_ % every == 0) return true;
    return false;
  }
  /// Collective: looks now and stops every rank when any holds a non-finite position
  /// (before an output).
  void stop_if_nonfinite_now() const {
    if (looked_step_ != step_) look_for_nonfinite();
    int here = nonfinite_.empty() ? 0 : 1, any = 0;
    MPI_Allreduce(&here, &any, 1, MPI_INT, MPI_MAX, comm_);
    if (any) throw Error(first_failure(nonfinite_, comm_), 3);
  }

  /// The particle of slot `slot`, whose position is not finite after the steps since the
  /// last look: what the run stops with.
  void note_nonfinite(std::size_t slot) const {
    std::uint64_t id = 0;
    Real p[2] = {0, 0};
    Backend::copy_to_host(&id, raw(store_.id) + slot, sizeof id);
    Backend::copy_to_host(&p[0], raw(store_.x) + slot, sizeof(Real));
    Backend::copy_to_host(&p[1], raw(store_.y) + slot, sizeof(Real));
    char when[64], b[320];
    if (step_ == looked_step_ + 1)
      std::snprintf(when, sizeof when, "step %lld", (long long)step_);
    else
      std::snprintf(when, sizeof when, "steps %lld to %lld", (long long)(looked_step_ + 1), (long long)step_);
    std::snprintf(b, sizeof b,
                  "%s: particle %llu has a non-finite position (x = %g, y = %g) on rank %d: the velocity "
                  "times time.dt overflows, or the field is not finite there",
                  when, (unsigned long long)id, double(p[0]), double(p[1]), rank_);
    nonfinite_ = b;
  }
  /// Collective (after measure_load): every rank stops with exit code 3 when any rank
  /// noted a non-finite position, with the lowest such rank's message.
  void stop_if_nonfinite() {
    if (!any_nonfinite_) return;
    throw Error(first_failure(nonfinite_, comm_), 3);
  }

  /// One allreduce: the fullest and the emptiest rank (the total is conserved), the
  /// slowest rank's step time and whether any rank holds a non-finite position. Counts
  /// travel as doubles: exact below 2^53.
  LoadRecord measure_load(bool balanced, double step_seconds = 0) {
    double v[4] = {double(store_.live()), -double(store_.live()), step_seconds, nonfinite_.empty() ? 0.0 : 1.0},
           r[4] = {0, 0, 0, 0};
    MPI_Allreduce(v, r, 4, MPI_DOUBLE, MPI_MAX, comm_);
    any_nonfinite_ = r[3] > 0;
    const double mean = double(total_) / size_;
    LoadRecord l{step_,    time(), std::int64_t(r[0]), std::int64_t(-r[1]), mean > 0 ? r[0] / mean : 1.0,
                 balanced, r[2]};
    l.alive = std::int64_t(total_);
    l.released = std::int64_t(released_through(scene_, step_));
    l.removed = std::int64_t(removed_);
    return l;
  }
  void record_load(bool balanced) { load_.push_back(measure_load(balanced)); }

  /// Whether the trigger fires after a block of `m` steps that ended at step_.
  bool balance_due(const LoadRecord& l, int m) {
    const BalanceOptions& b = scene_.balance;
    switch (b.mode) {
      case BalanceMode::auto_:
        return auto_rule_.record(l.step_seconds, l.max_over_mean);
      case BalanceMode::every:
        return step_ / b.every != (step_ - m) / b.every;  // a multiple of `every` was reached
      case BalanceMode::threshold: {
        const double mean = double(total_) / size_;
        if (mean <= 0) return false;
        return std::max(double(l.max) - mean, mean - double(l.min)) / mean > b.threshold;  // eq. 28
      }
      default:
        return false;
    }
  }

  /// The start time of the launch's k-th step.
  double step_start(int k) const { return scene_.t0 + double(step_ + k) * scene_.dt; }
  /// What a launch of `m` steps asks of the field: its stage times are those make_stages
  /// gives each step (start, half and end), when the integrator takes its stage slices.
  detail::LaunchSpan launch_span(int m) const {
    detail::LaunchSpan span;
    span.t0 = time();
    span.t1 = time() + double(m) * scene_.dt;
    span.slots = store_.slots();
    if (!own_times_)
      for (int k = 0; k < m; ++k) {
        const double t = step_start(k), dt = scene_.dt;
        span.stage_times.insert(span.stage_times.end(), {t, t + 0.5 * dt, t + dt});
      }
    return span;
  }

  /// Launches `m` fused steps over all slots; returns the leavers (particles now owned
  /// by another rank). With an exchange in flight (overlap) it completes behind this
  /// advance, whose launch leaves its leavers' slots alone (their owner is another rank,
  /// or the gather beside it has made them holes), and its arrivals are advanced after
  /// it, their leavers joining the same keys: the same particles in the same slots as an
  /// exchange before the launch gives, so the same exchange follows.
  std::size_t integrate(int m) {
    work_particle_steps_ += double(store_.live()) * m;
    // Every block that starts at a multiple of exchange_every follows an exchange (or the
    // start); one after a restart elsewhere, or after a block cut at kMaxFusedSteps, does
    // not claim it.
    const bool after_exchange = step_ % scene_.exchange_every == 0;
    std::size_t leavers = 0;
    std::optional<TraceSpan> built;  ///< traced from the field's prepare to the launch
    const auto launch_as = [&](auto field, auto integrator, auto kind, auto track) {
      using F = decltype(field);
      using Kind = decltype(kind);
      using S = decltype(stage_slice_at<Real, Kind>(field, 0.0));
      using K = AdvanceKernel<Real, F, S, decltype(integrator), typename Base::Update, decltype(track)::value>;
      StepTable<S> table{};
      table.count = m;
      for (int k = 0; k < m; ++k) {
        table.t[k] = step_start(k);
        table.step[k] = make_stages<Real, Kind>(field, table.t[k], scene_.dt);
      }
      const auto kernel = [&] {  // the store's arrays now (the arrivals may move them)
        Real* cx = store_.compensated ? raw(store_.cx) : nullptr;
        Real* cy = store_.compensated ? raw(store_.cy) : nullptr;
        K k{raw(store_.x), raw(store_.y), cx,      cy,         raw(store_.dest), field,
            integrator,    table,         domain_, grid_view_, Real(scene_.dt),  rank_,
            after_exchange};
        if (layout_.distance >= 0) k.travelled = raw(store_.columns[std::size_t(layout_.distance)]);
        if (order_ == MemoryOrder::cells) k.runs_allowed = K::slot_runs;
        if constexpr (detail::updates<typename Base::Update>) {
          k.update = this->user_update();
          k.columns = store_.carried();
          k.user = layout_.user;
          k.dt_exact = scene_.dt;
        }
        return k;
      };
      // The leavers' (owner, slot) keys go straight to the exchange's buffer.
      std::size_t room = 0;
      int shift = 32;
      std::uint64_t* keys = migrator_->leaver_keys(store_.slots(), &room, &shift);
      std::size_t arrival_room = 0;
      built.reset();
      {
        ScopedPhase t(timers_, Phase::integrate);
        Backend::select_begin();
        Backend::select(store_.slots(), kernel(), keys, room, shift);
        work_seconds_ += t.stop();
      }
      if (in_flight_) {
        TraceSpan beside("step: the exchange in flight, completed beside the advance");
        // The last exchange's sort and gather, beside this advance (begin() deferred them).
        {
          ScopedPhase t(timers_, Phase::pack);
          migrator_->launch_pack(store_);
        }
        const Arrivals a = complete_in_flight();
        if (a.count) {
          ScopedPhase t(timers_, Phase::integrate);
          work_particle_steps_ += double(a.count) * m;
          // The second part of the selection: in the same slot order within its own runs
          // only, so its keys join the first part's only when there are any.
          // Each arrival goes from its record into its slot, advanced by the same thread.
          std::uint64_t* again_keys = migrator_->arrival_keys(a.count, store_.slots(), &arrival_room);
          const auto unpack = migrator_->unpacker(store_, a);
          Backend::select(a.count, ArriveThenAdvance<decltype(unpack), K, Arrivals>{unpack, kernel(), a},
                          again_keys, arrival_room, shift, a, 1);
          migrator_->unpacked();
          work_seconds_ += t.stop();
        }
      }
      ScopedPhase t(timers_, Phase::integrate);
      std::size_t again = 0;
      const std::size_t stayed = Backend::selected(&again);
      leavers = stayed + again;
      keys_collected_ = stayed <= room && again <= arrival_room && migrator_->join_arrival_keys(stayed, again);
      work_seconds_ += t.stop();
    };
    // The device's launches know whether they carry the distance when compiled (Track).
    const auto launch = [&](auto field, auto integrator, auto kind) {
      if constexpr (Backend::memory_is_host)
        launch_as(field, integrator, kind, std::integral_constant<Track, Track::at_run_time>{});
      else if (layout_.distance >= 0)
        launch_as(field, integrator, kind, std::integral_constant<Track, Track::always>{});
      else
        launch_as(field, integrator, kind, std::integral_constant<Track, Track::never>{});
    };
    {
      TraceSpan t("step: the field's prepare (frames loaded, blended)");
      this->source_.prepare(launch_span(m));
    }
    // From here to the launch: the stage table, the kernel's functor, the keys' room.
    built.emplace("step: the launch built");
    bool ok = this->source_.template visit<Real>([&](auto field) {
      IntegratorTypes::visit(scene_.integrator, scene_.integrator_params, [&](auto integrator) {
        // The near slices when the field has them, the integrator uses them and dt allows
        // them: a kernel for each reach, so that none carries another's code path.
        using F = decltype(field);
        using I = decltype(integrator);
        if constexpr (near_stages_possible<F, I>) {
          const std::optional<Reach> reach = near_stages_reach<F, I>(field, scene_.dt, !Backend::memory_is_host);
          if (reach == Reach::close) return launch(field, integrator, NearStages<Reach::close>{});
          if (reach == Reach::wide) return launch(field, integrator, NearStages<Reach::wide>{});
        }
        launch(field, integrator, PlainStages{});
      });
    });
    if (!ok) throw Error("unknown field '" + scene_.field_type + "'");
    return leavers;
  }

  /// `m` steps in one launch, then the exchange when one is due, the re-sort when the
  /// model says so, the load measurement and the balance trigger (land()). With overlap
  /// the exchange is only begun here and stays in flight into the next block, unless a
  /// re-sort may be due or a balance is: those need the store whole.
  void advance_block(int m) {
    TraceSpan block("step: one block of steps");
    const auto start = std::chrono::steady_clock::now();
    if (in_flight_) flight_seconds_ = std::chrono::duration<double>(start - flight_start_).count();
    const std::size_t leavers = integrate(m);
    step_ += m;
    TraceSpan after("step: after the advance (look, exchange begun, re-sort model, land)");
    // The store is whole here (an exchange completed behind the advance has written its
    // arrivals); the look's finding travels in the next load measurement.
    if (nonfinite_look_due()) look_for_nonfinite();
    const bool exchange = step_ % scene_.exchange_every == 0;
    if (exchange)
      migrator_->begin(store_, scene_.defrag == DefragMode::compact, timers_, std::int64_t(leavers),
                       keys_collected_ ? LeaverKeys::collected : LeaverKeys::overflowed, overlap_);
    in_flight_ = exchange;
    flight_start_ = start;
    flight_m_ = m;
    bool resort_may_be_due = false;
    if (scene_.defrag != DefragMode::compact) {
      const double block =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() / m;
      for (int k = 0; k < m; ++k) resort_.record_step(block);
      // The holes now include the leavers', and the live count leaves out the arrivals: a
      // re-sort that the exchange's end makes due is due now too.
      resort_may_be_due = resort_.due() || store_.holes > store_.live();
    }
    const bool balance_at_step = scene_.balance.mode == BalanceMode::every &&
                                 step_ / scene_.balance.every != (step_ - m) / scene_.balance.every;
    if (!(overlap_ && exchange) || resort_may_be_due || balance_at_step) land();
  }

  /// The exchange in flight completed behind the advance that integrate() launched (no
  /// re-sort or balance can be due: advance_block() would have landed the block); its
  /// block's load is recorded.
  Arrivals complete_in_flight() {
    const Arrivals a = migrator_->complete(store_, timers_, true, true);
    in_flight_ = false;
    finish_block(flight_m_, flight_seconds_);
    return a;
  }

  /// Ends the last block: completes its exchange if in flight, re-sorts when due, records
  /// its load and balances when the trigger says so.
  void land() {
    if (in_flight_) {
      migrator_->complete(store_, timers_);
      in_flight_ = false;
    }
    if (scene_.removes()) remove_leaving();
    // The cost model weighs time only: holes also cost memory, so the store is re-sorted
    // as well once they outnumber the live particles (at most twice the slots needed).
    if (scene_.defrag != DefragMode::compact && (resort_.due() || store_.holes > store_.live())) {
      ScopedPhase t(timers_, Phase::resort);
      reorder();
      resort_.record_sort(t.stop());
    }
    release_at(step_);
    finish_block(flight_m_, std::chrono::duration<double>(std::chrono::steady_clock::now() - flight_start_).count());
  }

  /// The load after a block of `m` steps that took `seconds`, and the balance its trigger
  /// asks for.
  void finish_block(int m, double seconds) {
    LoadRecord load = measure_load(false, seconds);
    stop_if_nonfinite();
    if (balance_due(load, m)) {
      const double step_seconds = load.step_seconds;
      const auto b0 = std::chrono::steady_clock::now();
      rebalance();
      load = measure_load(true, std::chrono::duration<double>(std::chrono::steady_clock::now() - b0).count());
      load.balance_seconds = load.step_seconds;
      load.step_seconds = step_seconds;
      auto_rule_.balanced(load.balance_seconds);
    }
    load_.push_back(load);
  }

  static std::string join_names(const std::vector<std::string>& v) {
    std::string out;
    for (std::size_t i = 0; i < v.size(); ++i) out += (i ? ", " : "") + v[i];
    return out;
  }

  /// The carried columns of slots [first, last), particles released at `step` where they
  /// are now (StartColumns).
  void start_columns(std::size_t first, std::size_t last, std::int64_t step) {
    if (store_.columns.empty() || last <= first) return;
    StartColumns<Real> k{raw(store_.x), raw(store_.y), store_.carried(), layout_.release_step, layout_.x0,
                         layout_.y0, layout_.distance, layout_.user, layout_.user_count, {}, step};
    for (int a = 0; a < layout_.user_count; ++a) {
      const AttributeSpec& u = scene_.user_attributes[std::size_t(a)];
      k.initial[a] = attribute_word(u.type, u.initial);
    }
    thrust::for_each(Backend::policy(), thrust::counting_iterator<std::size_t>(first),
                     thrust::counting_iterator<std::size_t>(last), k);
  }

  /// The particles the [[release]] tables release at `step` that this rank owns, appended
  /// to its store (drift/release.hpp: every rank computes the same particles and keeps its
  /// own). No collective.
  void release_at(std::int64_t step) {
    if (scene_.releases.empty() || !any_release_at(scene_, step)) return;
    total_ += released_through(scene_, step) - released_through(scene_, step - 1);
    std::vector<Real> hx, hy;
    std::vector<std::uint64_t> hid;
    for (std::size_t r = 0; r < scene_.releases.size(); ++r) {
      const ReleaseSpec& spec = scene_.releases[r];
      if (!releases_at(spec, step)) continue;
      const std::uint64_t first = first_release_id(scene_, r, step);
      for (std::int64_t k = 0; k < spec.count; ++k) {
        const std::uint64_t id = first + std::uint64_t(k);
        const Vec2<double> p0 = release_position(spec, scene_.initial.seed, k, id);
        const Vec2<Real> p = domain_.apply(Vec2<Real>{Real(p0.x), Real(p0.y)});
        if (grid_.owner(double(p.x), double(p.y)) != rank_) continue;
        hx.push_back(p.x);
        hy.push_back(p.y);
        hid.push_back(id);
      }
    }
    const std::size_t m = hx.size(), at = store_.slots();
    if (m == 0) return;
    store_.resize(at + m, rank_);
    Backend::copy_to_device(raw(store_.x) + at, hx.data(), m * sizeof(Real));
    Backend::copy_to_device(raw(store_.y) + at, hy.data(), m * sizeof(Real));
    Backend::copy_to_device(raw(store_.id) + at, hid.data(), m * sizeof(std::uint64_t));
    const auto end = std::ptrdiff_t(at + m);
    thrust::fill(Backend::policy(), store_.dest.begin() + std::ptrdiff_t(at), store_.dest.begin() + end, rank_);
    if (store_.compensated) {
      thrust::fill(Backend::policy(), store_.cx.begin() + std::ptrdiff_t(at), store_.cx.begin() + end, Real(0));
      thrust::fill(Backend::policy(), store_.cy.begin() + std::ptrdiff_t(at), store_.cy.begin() + end, Real(0));
    }
    start_columns(at, at + m, step);
  }

  /// Removes the particles that left an open box or grew older than particles.max_age
  /// (collective: the run's count of them). Their slots become holes, as a leaver's do.
  void remove_leaving() {
    const Real* cx = store_.compensated ? raw(store_.cx) : nullptr;
    const Real* cy = store_.compensated ? raw(store_.cy) : nullptr;
    const std::uint64_t* rs = layout_.release_step >= 0 ? raw(store_.columns[std::size_t(layout_.release_step)]) : nullptr;
    const std::size_t mine = Backend::transform_select(
        store_.slots(),
        RemoveKernel<Real>{raw(store_.x), raw(store_.y), cx, cy, raw(store_.dest), rs, domain_,
                           scene_.boundary == Boundary::open, step_, scene_.dt, scene_.max_age},
        nullptr, 0);
    store_.holes += std::int64_t(mine);
    if (mine && scene_.defrag == DefragMode::compact) store_.remove_holes();
    unsigned long long here = mine, all = 0;
    MPI_Allreduce(&here, &all, 1, MPI_UNSIGNED_LONG_LONG, MPI_SUM, comm_);
    removed_ += all;
    total_ -= all;
  }

  /// The particle attributes of the outputs (particles.attributes) for the particles of
  /// `s` (this rank's live ones, in storage order), into `out`, whose positions they are.
  void add_attributes(const ParticleState& s, ParticleData* out) const {
    const std::size_t n = out->size();  // s has given its id, x and y to out
    std::vector<double> u, v;
    for (const std::string& name : scene_.attributes)
      if ((name == "u" || name == "v" || name == "speed") && u.empty() && n) sample_velocity(out->x, out->y, time(), &u, &v);
    for (const std::string& name : scene_.attributes) {
      std::vector<double> a(n);
      if (name == "age") {
        const auto& rs = s.carried[std::size_t(layout_.release_step)];
        for (std::size_t i = 0; i < n; ++i) a[i] = double(step_ - std::int64_t(rs[i])) * scene_.dt;
      } else if (name == "x0" || name == "y0") {
        const auto& c = s.carried[std::size_t(name == "x0" ? layout_.x0 : layout_.y0)];
        for (std::size_t i = 0; i < n; ++i) a[i] = attribute_value(AttributeType::float64, c[i]);
      } else if (name == "distance") {
        const auto& c = s.carried[std::size_t(layout_.distance)];
        for (std::size_t i = 0; i < n; ++i) a[i] = attribute_value(AttributeType::float64, c[i]);
      } else if (name == "u") {
        a = u;
      } else if (name == "v") {
        a = v;
      } else if (name == "speed") {
        for (std::size_t i = 0; i < n; ++i) a[i] = std::hypot(u[i], v[i]);
      }
      out->attribute_names.push_back(name);
      out->attributes.push_back(std::move(a));
    }
    for (int k = 0; k < layout_.user_count; ++k) {
      const AttributeSpec& spec = scene_.user_attributes[std::size_t(k)];
      const auto& c = s.carried[std::size_t(layout_.user + k)];
      std::vector<double> a(n);
      for (std::size_t i = 0; i < n; ++i) a[i] = attribute_value(spec.type, c[i]);
      out->attribute_names.push_back(spec.name);
      out->attributes.push_back(std::move(a));
    }
  }

  Scene scene_;
  MPI_Comm comm_;
  int rank_ = 0, size_ = 1;
  SliceGrid grid_;
  vec<double> grid_x_, grid_y_;
  SliceGridView grid_view_{};
  Domain<Real> domain_{};
  ParticleStore<Real, Backend> store_;
  std::unique_ptr<Migrator<Real, Backend>> migrator_;
  std::unique_ptr<SliceGridBalancer<Real, Backend>> balancer_;
  ResortScheduler resort_;
  MemoryOrder order_ = MemoryOrder::slots;  ///< memory.order as this run resolved it
  bool order_warned_ = false;  ///< the cell order's lack of memory was said
  CompensationJudgement judgement_;  ///< the compensation rule for this run (resolve_compensation)
  PhaseTimers timers_;
  PhaseTimers balance_exchange_timers_;  ///< the exchanges inside balances
  std::int64_t step_ = 0;
  double work_seconds_ = 0, work_particle_steps_ = 0;  ///< the advance since the last balance (weight = time)
  bool own_times_ = false;  ///< the integrator chooses its stage times (takes_own_times)
  bool keys_collected_ = false;  ///< the last advance put every leaver's key in the migrator's buffer
  bool overlap_ = false;         ///< steps' exchanges complete behind the next advance (migration.overlap)
  bool in_flight_ = false;       ///< the last block's exchange was begun and not completed
  std::chrono::steady_clock::time_point flight_start_{};  ///< when the last block started
  int flight_m_ = 0;             ///< the last block's steps
  double flight_seconds_ = 0;    ///< the last block's time, start to the next block's start
  std::uint64_t total_ = 0;    ///< particles in the run (every rank)
  std::uint64_t removed_ = 0;  ///< particles removed from the run since its start (every rank)
  CarriedLayout layout_;       ///< the store's carried columns
  std::vector<LoadRecord> load_;
  AutoBalanceRule auto_rule_;
  mutable std::string nonfinite_;      ///< this rank's first non-finite position, as a message ("" = none)
  mutable std::int64_t looked_step_ = 0;  ///< the step of the last look for one (look_for_nonfinite)
  bool any_nonfinite_ = false;  ///< the last measure_load found one on some rank
};

}  // namespace drift
