// The public face of the distributed particle engine: one object per rank,
// created collectively on a communicator, running the scene's step (docs/API.md).
#pragma once

#include <mpi.h>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "drift/compensation.hpp"
#include "drift/defrag.hpp"
#include "drift/scene.hpp"
#include "drift/slice_grid.hpp"
#include "drift/timers.hpp"

namespace drift {

enum class BackendKind { automatic = 0, cuda, omp };

/// Particles copied to the host, in float64, with their attributes (particles.attributes):
/// attributes[a][i] is attribute attribute_names[a] of particle i.
struct ParticleData {
  std::vector<std::uint64_t> id;
  std::vector<double> x, y;
  std::vector<std::string> attribute_names;
  std::vector<std::vector<double>> attributes;
  std::size_t size() const { return id.size(); }
};

/// Particles a user gives instead of those particles.* would generate: this rank's share
/// (any split over the ranks, e.g. all of them on rank 0 and none elsewhere). ids are any
/// distinct 64-bit numbers; positions lie inside the domain.
struct InitialParticles {
  std::vector<std::uint64_t> id;
  std::vector<double> x, y;
  std::size_t size() const { return id.size(); }
};

/// Particles exactly as stored, in float64 (a float32 value converts exactly): x and y
/// without their compensation folded in, and cx, cy (empty unless the run compensates).
/// Converting back to the run's precision gives the stored bits.
/// The carried columns (CarriedLayout: the release step, x0, y0) as their words:
/// carried[a][i] is column carried_names[a] of particle i.
struct ParticleState {
  std::vector<std::uint64_t> id;
  std::vector<double> x, y, cx, cy;
  std::vector<std::string> carried_names;
  std::vector<std::vector<std::uint64_t>> carried;
  std::size_t size() const { return id.size(); }
};

/// Counters of the particle exchanges since the start.
struct MigrationStats {
  std::int64_t exchanges = 0;
  std::int64_t sent = 0;      ///< particles this rank sent
  std::int64_t received = 0;  ///< particles this rank received
  std::int64_t messages = 0;     ///< point-to-point MPI messages this rank sent
  std::int64_t node_copies = 0;  ///< runs this rank copied from node peers' device buffers
  std::int64_t handle_exchanges = 0;  ///< exchanges in which the node's buffer handles travelled
  std::int64_t window_exchanges = 0;  ///< one-off exchanges whose node copies went in rounds through windows
  std::int64_t overlapped = 0;        ///< exchanges completed behind the next advance (migration.overlap)
  std::int64_t buffer_bytes = 0;       ///< memory the exchange holds after the last one
  std::int64_t buffer_bytes_peak = 0;  ///< the most it held after any exchange
  bool gpu_aware = false;        ///< device buffers handed to MPI directly
  bool node_copy = false;        ///< the ranks of this node copy each other's buffers (CUDA IPC)
  bool overlap = false;          ///< the steps' exchanges complete behind the next advance
};

/// The load after one step (one allreduce): the counts' spread over the ranks.
struct LoadRecord {
  std::int64_t step;
  double t;
  std::int64_t max, min;  ///< particles on the fullest and the emptiest rank
  double max_over_mean;
  bool balanced;               ///< the balancer ran in this step (the counts are after it)
  double step_seconds = 0;     ///< the slowest rank's wall time for the step(s) of this record
  double balance_seconds = 0;  ///< the slowest rank's wall time for the balance, when one ran
  /// Particles in the run after this step, and those released and removed since the start
  /// (alive = particles.count + released - removed).
  std::int64_t alive = 0, released = 0, removed = 0;
};

/// What a restart needs to continue a run (a checkpoint holds it). The trajectories
/// depend only on the particles, the step and the scene; the grid and the schedulers'
/// state let the run go on balancing and re-sorting as it was.
struct EngineState {
  std::int64_t step = 0;
  ParticleState particles;  ///< this rank's share: any split of the run's particles
  bool compensated = false;  ///< the run compensates its positions (particles carry cx, cy)
  /// The slice grid; used when it has the layout the ranks of the restart choose, else the
  /// restart balances afresh.
  int px = 0, py = 0;
  std::vector<double> xcuts, ycuts;
  int resort_interval = 0;                    ///< 0 = the scene's
  double balance_lost = 0, balance_cost = 0;  ///< balance.mode = auto: the rule's account
  std::vector<LoadRecord> load;               ///< the load history so far
};

/// This rank's particle arrays where the backend keeps them (device memory on CUDA, host
/// memory on OpenMP), for a user's own kernels. Not owning; valid until the next call that
/// changes the engine (advance, rebalance, set_field). The first `slots` entries are slots:
/// a slot with owner[i] == kHoleOwner holds no particle; every other slot is a live
/// particle of this rank. Exactly one of x64/x32 (and y64/y32) is set, by the run's
/// precision; cx, cy are the compensation terms (null unless the run compensates), and the
/// position is x + cx.
struct DeviceView {
  std::size_t slots = 0;
  const std::uint64_t* id = nullptr;
  const int* owner = nullptr;
  const double *x64 = nullptr, *y64 = nullptr, *cx64 = nullptr, *cy64 = nullptr;
  const float *x32 = nullptr, *y32 = nullptr, *cx32 = nullptr, *cy32 = nullptr;
  bool on_device = false;  ///< the pointers are CUDA device memory
};
/// DeviceView::owner of an empty slot.
constexpr int kHoleOwner = 2147483647;

/// How make_engine sets the engine up; the defaults generate particles.* on the backend
/// chosen automatically.
struct EngineSetup {
  BackendKind backend = BackendKind::automatic;  ///< or cuda, omp
  const EngineState* restart = nullptr;         ///< continue a saved run (read_checkpoint)
  const InitialParticles* particles = nullptr;  ///< start from these (checked: check_initial_particles)
};

class Engine {
 public:
  virtual ~Engine() = default;

  /// Runs `n` steps (collective).
  virtual void advance(std::int64_t n) = 0;

  virtual std::int64_t step() const = 0;
  /// Simulated time t0 + step * dt.
  virtual double time() const = 0;
  /// Live particles on this rank.
  virtual std::int64_t local_count() const = 0;
  /// Live particles on all ranks (collective).
  virtual std::int64_t global_count() const = 0;
  /// Slots in use on this rank (live particles plus holes not yet removed).
  virtual std::int64_t local_slots() const = 0;
  /// Slots this rank's store has room for before it must grow.
  virtual std::int64_t local_capacity() const = 0;

  /// This rank's live particles, in storage order.
  virtual ParticleData local_particles() const = 0;
  /// This rank's live particles exactly as stored, in storage order.
  virtual ParticleState local_state() const = 0;
  /// What a checkpoint saves: the step, this rank's particles, the grid and the
  /// schedulers' state.
  virtual EngineState state() const = 0;
  /// This rank's particles binned into nx x ny pixels over `box` (row-major, row 0 at
  /// the bottom), counted on the backend's device; only the counts come to the host.
  virtual std::vector<std::uint64_t> pixel_counts(int nx, int ny, const Box& box) const = 0;
  /// This rank's arrays where the backend keeps them, for the user's kernels (DeviceView).
  virtual DeviceView device_view() const = 0;
  /// The run's velocity field at the points (x[i], y[i]) at time t, evaluated on this
  /// rank's backend (the field may hold device data); not collective.
  virtual void sample_velocity(const std::vector<double>& x, const std::vector<double>& y, double t,
                               std::vector<double>* u, std::vector<double>* v) const = 0;
  /// All particles on `root`, sorted by id (collective; the other ranks get an empty set).
  virtual ParticleData gather_particles(int root) const = 0;

  /// Moves the slice-grid cuts so that every rank holds the even share (to the scene's
  /// balance.tolerance) and moves the particles to their new owners (collective). With
  /// balance.weight = "time" the share is of work: rebalance_weighted with this rank's
  /// measured advance time per particle over the mean.
  virtual void rebalance() = 0;
  /// As rebalance, with each of this rank's particles counting `relative_cost` times
  /// (each rank its own; 1 on every rank evens out the particle counts).
  virtual void rebalance_weighted(double relative_cost) = 0;
  /// The load after every step so far (and after setup, as step 0).
  virtual const std::vector<LoadRecord>& load_history() const = 0;

  virtual const SliceGrid& grid() const = 0;
  virtual const PhaseTimers& timers() const = 0;
  /// The phases (pack, transfer, mpi, unpack, resort) of the exchanges inside balances:
  /// balance_migrate split up, kept apart from the steps' own exchanges.
  virtual const PhaseTimers& balance_exchange_timers() const = 0;
  virtual const MigrationStats& migration_stats() const = 0;
  virtual const ResortScheduler& resort() const = 0;
  virtual const Scene& scene() const = 0;
  virtual int rank() const = 0;
  virtual int nranks() const = 0;
  /// The engine's own duplicate of the communicator it was given.
  virtual MPI_Comm comm() const = 0;

  /// The compensation rule's figures for this run (drift/compensation.hpp), with the field's
  /// top speed sampled at the start.
  virtual const CompensationJudgement& compensation_judgement() const = 0;
  /// Whether the positions are compensated: compensation = "kahan", or "auto" where the rule
  /// finds a stall (on a restart: as the checkpoint ran).
  virtual bool compensates() const = 0;

  virtual std::string backend_name() const = 0;
  virtual std::string device_name() const = 0;
};

/// An engine whose field is a user's functor F (drift/user_field.hpp makes one).
template <class F>
class FieldEngine : public Engine {
 public:
  /// The field of the steps from now on (a solver's new parameters or data); every rank
  /// gives the same field. Not collective.
  virtual void set_field(const F& field) = 0;
  virtual const F& field() const = 0;
};

/// Creates the engine of the scene's built-in field (collective over `comm`, which is
/// duplicated) and sets up the initial state: particles generated from (seed, id), or the
/// user's `setup.particles`, moved to their owners; or, with `setup.restart`, the saved
/// particles moved to their owners and the saved step. Throws drift::Error, the same on
/// every rank, for a scene that does not validate, bad initial particles, a backend that
/// is not available or a scene/rank mismatch.
std::unique_ptr<Engine> make_engine(const Scene& scene, MPI_Comm comm, const EngineSetup& setup = {});
/// The same with the backend and the restart as arguments.
std::unique_ptr<Engine> make_engine(const Scene& scene, BackendKind backend, MPI_Comm comm,
                                    const EngineState* restart = nullptr);

/// Checks a user's initial particles against the scene (collective): on every rank the
/// same drift::Error (exit code 2) naming the first bad particle, for arrays of different
/// lengths, a non-finite position, a position outside the domain, an id given twice, or a
/// total that is not particles.count.
void check_initial_particles(const Scene& scene, const InitialParticles& particles, MPI_Comm comm);
/// The same checks of a saved state's particles (EngineSetup::restart; make_engine runs
/// them), with messages that start "restart: ". Their total must be `alive` (the saved load
/// history's last count, for a run whose particles come and go), or particles.count when
/// `alive` is -1.
void check_restart_particles(const Scene& scene, const ParticleState& particles, MPI_Comm comm,
                             std::int64_t alive = -1);

/// Whether this build contains the CUDA backend.
bool cuda_backend_built();
/// Number of CUDA devices visible (0 without the CUDA backend or without a GPU).
int cuda_device_count();
/// Name of CUDA device `i`, or "" when there is none.
std::string cuda_device_name(int i);
/// The backend `automatic` resolves to here: cuda when built and a GPU is visible.
BackendKind resolve_backend(BackendKind requested);
const char* to_string(BackendKind b);
/// "cuda" or "omp"; anything else (the CLI checks the spelling) is automatic.
BackendKind parse_backend_kind(const std::string& name);

}  // namespace drift
