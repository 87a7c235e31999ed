// The engine side of a gridded field (drift/grid.hpp): GridFrames holds the frames a run
// needs in backend memory (two around the current time, more while one launch spans
// several frame intervals), reads the next ones ahead on host threads of its own
// (JobThreads) that also copy them to the device, and blends the two frames around each
// stage time once per launch when the launch advances more particles than a frame has
// nodes; GridFieldSource hands the kernels a GridField over them; GridEngineBase is the
// interface a grid engine implements (Simulation<Real, Backend, GridEngineBase<Real, Backend>>).
#pragma once

#include <mpi.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <future>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <thrust/for_each.h>
#include <thrust/iterator/counting_iterator.h>

#include "drift/detail/agree.hpp"
#include "drift/detail/format.hpp"
#include "drift/detail/grid_field.hpp"
#include "drift/detail/job_threads.hpp"
#include "drift/detail/particles.hpp"
#include "drift/detail/simulation.hpp"
#include "drift/domain.hpp"
#include "drift/error.hpp"
#include "drift/grid.hpp"
#include "drift/scene.hpp"
#include "drift/timers.hpp"

namespace drift::detail {

/// The kernels' view of a grid for a scene: periodic axes wrap (checked by
/// check_grid_covers), cubic takes Catmull-Rom.
template <class Real>
GridLayout<Real> grid_layout(const GridGeometry& g, const Scene& s) {
  GridLayout<Real> l{};
  l.ox = Real(g.ox);
  l.oy = Real(g.oy);
  l.inv_hx = Real(1.0 / g.hx);
  l.inv_hy = Real(1.0 / g.hy);
  l.nx = int(g.nx);
  l.ny = int(g.ny);
  l.mx = s.boundary == Boundary::periodic ? int(periodic_nodes(g.nx, g.hx, s.hi_x - s.lo_x)) : 0;
  l.my = s.boundary == Boundary::periodic ? int(periodic_nodes(g.ny, g.hy, s.hi_y - s.lo_y)) : 0;
  l.cubic = s.interpolation == Interpolation::cubic;
  return l;
}

/// Writes u[i], v[i] into uv[i] (a frame given as two arrays in backend memory).
template <class Real>
struct InterleaveKernel {
  const Real *u, *v;
  Vec2<Real>* uv;
  DRIFT_INLINE void operator()(std::size_t i) const { uv[i] = Vec2<Real>{u[i], v[i]}; }
};

template <class Real, class Backend>
class GridFrames {
 public:
  using Frame = typename Backend::template buffer<Vec2<Real>>;

  GridFrames(GridSeries series, const Scene& scene, MPI_Comm comm)
      : series_(std::move(series)), layout_(grid_layout<Real>(series_.geometry(), scene)) {
    MPI_Comm_dup(comm, &comm_);
    const std::size_t held = std::min<std::size_t>(series_.frames(), 2);
    const std::size_t need = frame_bytes() * held;
    const std::size_t have = Backend::available_bytes();
    // Frames read ahead (each in backend memory once read, each read on a thread of its
    // own): as many as 512 MiB holds, 1 to 4 on a device (whose host cores only read: a
    // 1024² frame takes 35-49 ms to read, and the steps between two frames can take less)
    // and 1 or 2 on the host (whose cores advance the particles), and no more than the
    // memory left beside the two held and one more.
    if (series_.frames() > 2) {
      const std::size_t fit = have > need ? (have - need) / std::max<std::size_t>(frame_bytes(), 1) : 0;
      constexpr std::size_t most = Backend::memory_is_host ? 2 : 4;
      ahead_count_ = std::clamp<std::size_t>((std::size_t(1) << 29) / std::max<std::size_t>(frame_bytes(), 1), 1, most);
      ahead_count_ = std::max<std::size_t>(std::min(ahead_count_, fit > 0 ? fit - 1 : 0), 1);
    }
    std::string mine;
    if (need + ahead_count_ * frame_bytes() > have)
      mine = "field: the grid " + series_.geometry().describe() + " needs " +
             format_mebibytes(need + ahead_count_ * frame_bytes()) + " per rank (" + std::to_string(held) +
             " frame(s) of " + format_mebibytes(frame_bytes()) +
             (ahead_count_ ? " and " + std::to_string(ahead_count_) + " read ahead" : std::string()) +
             "), and this rank's " + (Backend::memory_is_host ? "host" : "device") + " has " +
             format_mebibytes(have) + " free (grids larger than one device are not supported: docs/FIELDS.md)";
    const std::string failure = first_failure(mine, comm_);
    if (!failure.empty()) {
      MPI_Comm_free(&comm_);  // no destructor runs for a constructor that throws
      throw Error(failure, 2);
    }
    // A reader thread for each frame read ahead, kept for the run.
    if (ahead_count_ > 0) readers_ = std::make_unique<JobThreads>(ahead_count_);
    // The reads' pinned buffers now, before the steps: pinning memory takes milliseconds,
    // and the CUDA calls of the steps wait while a reader thread does it. (A buffer that
    // cannot be had now is tried again by the read that needs it.)
    if constexpr (!Backend::memory_is_host)
      for (std::size_t i = 0; i < ahead_count_; ++i) try {
          auto b = std::make_shared<Staging>();
          b->reserve(frame_bytes());
          staging_.push_back(std::move(b));
        } catch (const std::exception&) {
          break;
        }
  }
  ~GridFrames() {
    for (auto& a : ahead_)
      if (a.data.valid()) a.data.wait();
    MPI_Comm_free(&comm_);
  }
  GridFrames(const GridFrames&) = delete;
  GridFrames& operator=(const GridFrames&) = delete;

  const GridSeries& series() const { return series_; }
  std::size_t frame_bytes() const { return series_.geometry().nodes() * sizeof(Vec2<Real>); }
  /// The backend memory the frames take now: those resident, read ahead, blended and spare.
  std::size_t resident_bytes() const {
    return (resident_.size() + ahead_.size() + blend_memory_.size() + spare_.size()) * frame_bytes();
  }
  double wait_seconds() const { return wait_seconds_; }
  /// Whether every stage slice of the launch prepared last reads one frame (a steady grid,
  /// or each stage time on a frame or blended for it): its kernels then load each node once.
  bool single_frame_slices() const { return single_; }

  /// Makes the frames that the launch's times [t0, t1] need resident (collective: every
  /// rank loads the same frames at the same step, and a frame that cannot be read stops
  /// every rank with exit code 3), then blends them for its stage times (blend_for). Reads
  /// the frames after them ahead (read_ahead() of them, each on a reader thread, so that
  /// reading keeps up with steps faster than one frame's read).
  void prepare(const LaunchSpan& span) {
    load_for(span.t0, span.t1);
    blend_for(span);
  }

  /// Frames read ahead at most.
  std::size_t read_ahead() const { return ahead_count_; }

  /// The kernels' field over the resident frames and those blended for the launch
  /// (prepare first).
  GridField<Real> view() const {
    GridField<Real> f{};
    f.g = layout_;
    f.count = int(resident_.size());
    for (std::size_t i = 0; i < resident_.size(); ++i) {
      f.frame[i] = thrust::raw_pointer_cast(resident_[i].data.data());
      f.time[i] = series_.times()[resident_[i].k];
    }
    f.blended = blended_.times.empty() ? nullptr : &blended_;
    return f;
  }

  /// Calls fn(field) with a GridField that covers time t, without changing what is resident
  /// and without collectives (Engine::sample_velocity, on one rank): the resident frames
  /// when they cover t, else the two around t loaded for the call.
  template <class Fn>
  void with_field_at(double t, Fn&& fn) const {
    const std::vector<double>& times = series_.times();
    if (!resident_.empty() && (series_.is_steady() || (t >= times[first_] && t <= times[last_])))
      return visit_scheme<true>(view(), fn);
    std::size_t k = 0;
    if (!series_.is_steady()) {
      check_within(t, t);
      k = bracket(t);
    }
    GridField<Real> f{};
    f.g = layout_;
    f.count = series_.is_steady() ? 1 : 2;
    Frame held[2];
    for (int i = 0; i < f.count; ++i) {
      held[i] = upload_once(interleave(series_.load(k + std::size_t(i))));
      f.frame[i] = thrust::raw_pointer_cast(held[i].data());
      f.time[i] = times[k + std::size_t(i)];
    }
    visit_scheme<true>(f, fn);
  }

  /// Replaces frame k (host arrays): in the series, and in backend memory when resident.
  void replace(std::size_t k, const GridFrame& frame) {
    check_index(k);
    series_.replace(k, frame);
    if (Slot* s = find(k)) {  // into the memory it has: a solver may hand over a frame every step
      const std::vector<Vec2<Real>> uv = interleave(frame);
      Backend::copy_to_device(raw(s->data), uv.data(), frame_bytes());
    }
    forget_blends();
    drop_ahead(k);
  }
  /// Replaces frame k from arrays in backend memory, of the run's precision.
  void replace_device(std::size_t k, const void* u, const void* v) {
    check_index(k);
    const std::size_t n = series_.geometry().nodes();
    Frame uv(n);
    thrust::for_each(Backend::policy(), thrust::counting_iterator<std::size_t>(0),
                     thrust::counting_iterator<std::size_t>(n),
                     InterleaveKernel<Real>{static_cast<const Real*>(u), static_cast<const Real*>(v), raw(uv)});
    // The series keeps a host copy, so that the frame reloads as it now is.
    std::vector<Vec2<Real>> host(n);
    Backend::copy_to_host(host.data(), raw(uv), frame_bytes());
    GridFrame f;
    f.u.resize(n);
    f.v.resize(n);
    for (std::size_t i = 0; i < n; ++i) f.u[i] = double(host[i].x), f.v[i] = double(host[i].y);
    series_.replace(k, std::move(f));  // checks the values
    if (Slot* s = find(k)) Backend::copy_within(raw(s->data), raw(uv), frame_bytes());
    forget_blends();
    drop_ahead(k);
  }

 private:
  struct Slot {
    std::size_t k;
    Frame data;
  };
  using Staging = typename Backend::HostBuffer;
  /// A frame read ahead on a reader thread, into backend memory, through `staging`.
  struct Ahead {
    std::size_t k;
    std::future<Frame> data;
    std::shared_ptr<Staging> staging;
  };
  /// A pinned host buffer for one read (one of those no read holds, else a new one).
  std::shared_ptr<Staging> staging_for_read() {
    for (const auto& b : staging_)
      if (b.use_count() == 1) return b;
    staging_.push_back(std::make_shared<Staging>());
    return staging_.back();
  }

  void load_for(double t0, double t1) {
    const std::vector<double>& times = series_.times();
    std::size_t first = 0, last = 0;
    if (!series_.is_steady()) {
      check_within(t0, t1);
      first = bracket(t0);
      last = std::size_t(std::lower_bound(times.begin(), times.end(), t1) - times.begin());
      last = std::max(std::min(last, times.size() - 1), first + 1);
      if (last - first + 1 > std::size_t(kMaxGridFrames))
        throw Error("field: one launch of steps spans " + std::to_string(last - first) +
                        " frame intervals of the series, at most " + std::to_string(kMaxGridFrames - 1) +
                        " are held at once (lower migration.exchange_every or time.dt)",
                    3);
    }
    if (first == first_ && last == last_ && !resident_.empty()) return;
    // Keep the frames still needed (the others' memory is reused), load the others (those
    // read ahead when they are).
    std::deque<Slot> keep;
    for (auto& s : resident_)
      if (s.k >= first && s.k <= last)
        keep.push_back(std::move(s));
      else
        spare_.push_back(std::move(s.data));
    resident_ = std::move(keep);
    for (std::size_t k = first; k <= last; ++k)
      if (!find(k)) load(k);
    std::sort(resident_.begin(), resident_.end(), [](const Slot& a, const Slot& b) { return a.k < b.k; });
    first_ = first;
    last_ = last;
    started_ = true;
    if (series_.is_steady()) return;
    // Reads ahead that the run has passed are dropped; the next read_ahead() frames started.
    while (!ahead_.empty() && ahead_.front().k <= last) {
      keep_memory(std::move(ahead_.front()));
      ahead_.pop_front();
    }
    std::size_t next = ahead_.empty() ? last + 1 : ahead_.back().k + 1;
    for (; next < times.size() && next <= last + read_ahead(); ++next) {
      // Each read on a reader thread (one a frame read ahead, kept for the run), into
      // backend memory the main thread hands it (a frame the run no longer needs, when
      // there is one) through a pinned host buffer of its own (a copy the device makes
      // alone), copied there once the work queued so far, which may still read that
      // memory, has finished.
      TraceSpan started("field: a read ahead started");
      Frame into = spare_frame();
      std::shared_ptr<Staging> staging = staging_for_read();
      auto queued = std::make_shared<typename Backend::Marker>();
      queued->record();
      auto read = [series = series_, k = next, into = std::move(into), staging, queued,
                   device = Backend::current_device()]() mutable {
        Backend::use_device(device);
        const GridFrame f = [&] {
          TraceSpan t("field: a frame read (reader thread)");
          return series.load(k);
        }();
        const std::size_t bytes = f.u.size() * sizeof(Vec2<Real>);
        if constexpr (Backend::memory_is_host) {
          queued->wait();
          interleave_into(f, raw(into));
        } else {
          void* room = nullptr;
          {
            TraceSpan t("field: pinned room for a frame (reader thread)", bytes);
            room = staging->reserve(bytes);
          }
          auto* host = static_cast<Vec2<Real>*>(room);
          interleave_into(f, host);
          TraceSpan t("field: a frame copied to the device (reader thread)", bytes);
          Backend::upload_from_thread(raw(into), host, bytes, *queued);
        }
        return std::move(into);
      };
      ahead_.push_back({next, readers_->submit(std::move(read)), staging});
    }
  }

  /// Blends the two resident frames around each of the launch's stage times into a frame of
  /// its own, once, when the launch advances at least as many slots as a frame has nodes
  /// (blending a node costs about what one particle's blending at its nodes does) and the
  /// frames fit: then every stage slice reads one frame. A stage time on a frame needs no
  /// blend, and one blended for the launch before (the start of a step is the end of the
  /// step before) is kept, not blended again. The times blended from the same two frames
  /// are written by one pass over the frames. The velocities are the same to the last bit
  /// either way (blend()).
  void blend_for(const LaunchSpan& span) {
    blended_.times.clear();
    blended_.frames.clear();
    single_ = series_.is_steady();
    if (single_ || span.stage_times.empty()) return;
    const GridField<Real> field = view();
    std::vector<double> need;
    for (double t : span.stage_times)
      if (field.around(t).two && std::find(need.begin(), need.end(), t) == need.end()) need.push_back(t);
    single_ = need.empty();
    if (single_ || span.slots < series_.geometry().nodes() || need.size() > max_blended()) return;
    while (blend_memory_.size() < need.size()) {
      if (Backend::available_bytes() < 2 * frame_bytes()) return;  // no room: blended at each node
      blend_memory_.push_back(Frame(series_.geometry().nodes()));
      blend_keys_.push_back(BlendKey{});
    }
    // The memory of each time: the frame that holds it already, else one that holds no
    // time of this launch.
    std::vector<int> slot(need.size(), -1);
    std::vector<bool> taken(blend_memory_.size(), false);
    std::vector<TwoFrames<Real>> pair(need.size());
    std::vector<BlendKey> key(need.size());
    for (std::size_t i = 0; i < need.size(); ++i) {
      pair[i] = field.around(need[i]);
      key[i] = blend_key(pair[i], need[i]);
      for (std::size_t m = 0; m < blend_keys_.size(); ++m)
        if (!taken[m] && blend_keys_[m] == key[i]) {
          slot[i] = int(m);
          taken[m] = true;
          break;
        }
    }
    std::size_t free_slot = 0;
    std::vector<std::size_t> todo;
    for (std::size_t i = 0; i < need.size(); ++i)
      if (slot[i] < 0) {
        while (taken[free_slot]) ++free_slot;
        slot[i] = int(free_slot);
        taken[free_slot] = true;
        todo.push_back(i);
      }
    TraceSpan t("field: frames blended for the launch");
    // One pass for each pair of frames, writing up to kMaxBlendOut times; `todo` holds the
    // times still to blend, `rest` those of other pairs (or past kMaxBlendOut) for the next.
    while (!todo.empty()) {
      const TwoFrames<Real>& first = pair[todo.front()];
      BlendKernel<Real> kernel{first.uv, first.later, {}, {}, 0};
      std::vector<std::size_t> rest;
      for (std::size_t i : todo) {
        if (pair[i].uv == first.uv && pair[i].later == first.later && kernel.count < kMaxBlendOut) {
          kernel.out[kernel.count] = raw(blend_memory_[std::size_t(slot[i])]);
          kernel.w[kernel.count++] = pair[i].w;
          blend_keys_[std::size_t(slot[i])] = key[i];
        } else {
          rest.push_back(i);
        }
      }
      thrust::for_each(Backend::policy_nosync(), thrust::counting_iterator<std::size_t>(0),
                       thrust::counting_iterator<std::size_t>(series_.geometry().nodes()), kernel);
      todo = std::move(rest);
    }
    for (std::size_t i = 0; i < need.size(); ++i) {
      blended_.times.push_back(need[i]);
      blended_.frames.push_back(raw(blend_memory_[std::size_t(slot[i])]));
    }
    single_ = true;
  }
  /// What a blended frame holds: the time, and the series' frames it was blended from (none:
  /// k0 = k1 = npos). Replacing a frame forgets them all.
  struct BlendKey {
    double t = 0;
    std::size_t k0 = std::size_t(-1), k1 = std::size_t(-1);
    bool operator==(const BlendKey& o) const { return t == o.t && k0 == o.k0 && k1 == o.k1; }
  };
  BlendKey blend_key(const TwoFrames<Real>& n, double t) const {
    BlendKey key{t, std::size_t(-1), std::size_t(-1)};
    for (const Slot& s : resident_) {
      if (raw(s.data) == n.uv) key.k0 = s.k;
      if (raw(s.data) == n.later) key.k1 = s.k;
    }
    return key;
  }
  void forget_blends() { std::fill(blend_keys_.begin(), blend_keys_.end(), BlendKey{}); }
  /// Frames blended for one launch at most: as many as 1 GiB holds, at most one a stage
  /// time of the longest launch.
  std::size_t max_blended() const {
    return std::min<std::size_t>((std::size_t(1) << 30) / std::max<std::size_t>(frame_bytes(), 1),
                                 2 * kMaxFusedSteps + 1);
  }

  /// Refuses times [t0, t1] that leave the series' frames (beyond rounding).
  void check_within(double t0, double t1) const {
    const std::vector<double>& times = series_.times();
    const double lo = times.front(), hi = times.back(), slack = 1e-9 * (hi - lo);
    if (t0 < lo - slack || t1 > hi + slack)
      throw Error("field: time " + format_number(t0 < lo - slack ? t0 : t1, 9) + " is outside the series' frames (" +
                      format_number(lo, 9) + " to " + format_number(hi, 9) + ")",
                  3);
  }
  /// The first of the two frames around time t: the last at or before t, at most the second last.
  std::size_t bracket(double t) const {
    const std::vector<double>& times = series_.times();
    const std::size_t k = std::size_t(std::upper_bound(times.begin(), times.end(), t) - times.begin());
    return k == 0 ? 0 : std::min(k - 1, times.size() - 2);
  }
  /// Backend memory for a frame: of a frame the run no longer needs, when there is one (no
  /// allocation, and no release that waits for the device), else new.
  Frame spare_frame() {
    if (spare_.empty()) return Frame(series_.geometry().nodes());
    Frame f = std::move(spare_.back());
    spare_.pop_back();
    return f;
  }
  /// A frame in backend memory holding uv.
  Frame upload(const std::vector<Vec2<Real>>& uv) { return filled(spare_frame(), uv); }
  /// The same in new memory, for a call that holds the frame only while it runs (with_field_at).
  Frame upload_once(const std::vector<Vec2<Real>>& uv) const { return filled(Frame(), uv); }
  /// f, resized to uv where it differs, holding uv.
  static Frame filled(Frame f, const std::vector<Vec2<Real>>& uv) {
    if (f.size() != uv.size()) f = Frame(uv.size());
    Backend::copy_to_device(raw(f), uv.data(), uv.size() * sizeof(Vec2<Real>));
    return f;
  }
  static std::vector<Vec2<Real>> interleave(const GridFrame& f) {
    std::vector<Vec2<Real>> uv(f.u.size());
    interleave_into(f, uv.data());
    return uv;
  }
  static void interleave_into(const GridFrame& f, Vec2<Real>* uv) {
    for (std::size_t i = 0; i < f.u.size(); ++i) uv[i] = Vec2<Real>{Real(f.u[i]), Real(f.v[i])};
  }
  void check_index(std::size_t k) const {
    if (k >= series_.frames())
      throw Error("field: frame " + std::to_string(k) + " does not exist (the series has " +
                  std::to_string(series_.frames()) + ")");
  }
  /// Drops the read ahead of frame k (its memory kept for the next), when there is one.
  void drop_ahead(std::size_t k) {
    for (auto a = ahead_.begin(); a != ahead_.end(); ++a)
      if (a->k == k) {
        keep_memory(std::move(*a));
        ahead_.erase(a);
        return;
      }
  }
  /// Waits for a read ahead the run no longer needs and keeps its memory as spare.
  void keep_memory(Ahead&& a) {
    try {
      spare_.push_back(a.data.get());
    } catch (const std::exception&) {
      // a frame the run does not need failed to read: nothing to keep, nothing to say
    }
  }
  Slot* find(std::size_t k) {
    for (auto& s : resident_)
      if (s.k == k) return &s;
    return nullptr;
  }
  /// Loads frame k into a new slot (the one read ahead when it is k); every rank agrees on
  /// failure. After the first frames, the time it takes (waiting for the read ahead, or
  /// reading, and the copy to the device) is time the steps wait.
  void load(std::size_t k) {
    TraceSpan t("field: a frame made resident");
    const auto start = std::chrono::steady_clock::now();
    Frame frame;
    std::string mine;
    try {
      auto a = std::find_if(ahead_.begin(), ahead_.end(), [k](const Ahead& x) { return x.k == k; });
      if (a != ahead_.end()) {
        std::future<Frame> read = std::move(a->data);
        ahead_.erase(a);
        frame = read.get();  // rethrows what the read threw
      } else {
        frame = upload(interleave(series_.load(k)));
      }
    } catch (const std::exception& e) {
      mine = e.what();
    }
    const std::string failure = first_failure(mine, comm_);
    if (!failure.empty()) throw Error(failure, started_ ? 3 : 2);
    resident_.push_back(Slot{k, std::move(frame)});
    if (started_) wait_seconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }

  GridSeries series_;
  GridLayout<Real> layout_;
  MPI_Comm comm_;
  // Frames live in deques: a thrust vector's move may throw, so a std::vector that grows
  // would copy every frame it holds (on the device, an allocation, a copy and a free that
  // waits for the device) where a deque moves none.
  std::deque<Slot> resident_;
  std::size_t first_ = 0, last_ = 0;
  std::deque<Ahead> ahead_;  ///< by frame, increasing
  std::vector<std::shared_ptr<Staging>> staging_;  ///< the reads' pinned buffers, reused
  std::size_t ahead_count_ = 0;  ///< read_ahead()
  std::deque<Frame> spare_;  ///< memory of frames no longer resident
  std::deque<Frame> blend_memory_;  ///< the frames blended for a launch (blend_for)
  std::vector<BlendKey> blend_keys_;  ///< what each of blend_memory_ holds
  BlendedFrames<Real> blended_;  ///< those of the launch prepared last
  bool single_ = true;  ///< single_frame_slices()
  double wait_seconds_ = 0;
  bool started_ = false;  ///< the first frames are resident (prepare ran once)
  std::unique_ptr<JobThreads> readers_;  ///< the reads ahead's threads (last: they end first)
};

/// The field source of a grid engine (field_source.hpp): the kernels get the GridField over
/// the frames that `prepare` made resident.
template <class Real, class Backend>
struct GridFieldSource {
  std::shared_ptr<GridFrames<Real, Backend>> frames;
  void prepare(const LaunchSpan& span) const { frames->prepare(span); }
  /// The device's kernels of one-frame slices load each node once and hold fewer registers;
  /// the host's read the slices' flags at run time (one kernel for both).
  template <class R, class Fn>
  bool visit(Fn&& fn) const {
    static_assert(std::is_same<R, Real>::value, "a grid engine runs in the precision of its frames");
    if constexpr (!Backend::memory_is_host)
      if (frames->single_frame_slices()) {
        visit_scheme<false>(frames->view(), fn);
        return true;
      }
    visit_scheme<true>(frames->view(), fn);
    return true;
  }
  template <class R, class Fn>
  bool visit_at(double t, Fn&& fn) const {
    static_assert(std::is_same<R, Real>::value, "a grid engine runs in the precision of its frames");
    frames->with_field_at(t, std::forward<Fn>(fn));
    return true;
  }
};

/// The interface a grid engine implements, with its source.
template <class Real, class Backend>
class GridEngineBase : public GridEngine {
 public:
  using Source = GridFieldSource<Real, Backend>;
  using Update = NoUpdate;  ///< user attributes stay as they start
  const GridGeometry& grid_geometry() const override { return source_.frames->series().geometry(); }
  const std::vector<double>& grid_times() const override { return source_.frames->series().times(); }
  void set_frame(std::size_t k, const GridFrame& frame) override { source_.frames->replace(k, frame); }
  void set_frame_device(std::size_t k, const void* u, const void* v) override {
    source_.frames->replace_device(k, u, v);
  }
  std::size_t grid_bytes() const override { return source_.frames->resident_bytes(); }
  double grid_wait_seconds() const override { return source_.frames->wait_seconds(); }

 protected:
  explicit GridEngineBase(Source s) : source_(std::move(s)) {}
  Update user_update() const { return {}; }
  Source source_;
};

/// A grid engine on Backend in precision Real (grid_omp_engine.cpp, grid_cuda_engine.cu).
template <class Real, class Backend>
std::unique_ptr<GridEngine> make_grid_simulation(const Scene& s, MPI_Comm comm, bool gpu_aware, const EngineSetup& setup,
                                                 GridSeries series) {
  auto frames = std::make_shared<GridFrames<Real, Backend>>(std::move(series), s, comm);
  // The first frames now: a frame that cannot be read is an input error (exit code 2),
  // found before the run writes anything.
  const double t = s.t0 + double(setup.restart ? setup.restart->step : 0) * s.dt;
  LaunchSpan first;
  first.t0 = first.t1 = t;
  frames->prepare(first);
  using Sim = Simulation<Real, Backend, GridEngineBase<Real, Backend>>;
  return std::make_unique<Sim>(s, comm, gpu_aware, setup.restart, setup.particles,
                               GridFieldSource<Real, Backend>{std::move(frames)});
}

}  // namespace drift::detail
