// `drift bench`: micro-benchmarks of the library's kernels on one rank.
#pragma once

#include <mpi.h>

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "drift/engine.hpp"

namespace drift::app {

struct HistogramBenchArgs {
  std::size_t particles = 16777216;  ///< the paper's Fig. 16 size
  std::vector<int> cells = {10, 1024};
  int reps = 10;
  std::string backend = "auto";
  std::string json;  ///< write the results here too (empty = no file)
};

struct StepBenchArgs {
  std::vector<double> particles = {1e6, 1e7, 1e8};
  std::vector<std::string> precisions = {"float64", "float32"};
  int steps = 50;
  int fused = 1;                 ///< migration.exchange_every: steps per launch
  std::string field = "vortex";  ///< field.type: vortex, or rotation / uniform (no trigonometry per particle)
  double dt = 0.001;             ///< time.dt (the vortex's near stages need dt <= 1/64)
  std::string order;             ///< memory.order (slots, cells); empty = the scene's (auto)
  std::int64_t grid = 1024;      ///< grid fields: nodes a side
  std::string interpolation = "linear";  ///< grid fields: field.interpolation
  std::string backend = "auto";
  std::string json;
};

/// Runs the RK4 vortex (or another field) on rank 0 alone for each size and precision and prints the
/// particle-steps/s overall and by phase, with the advance's memory traffic as a
/// fraction of the copy bandwidth measured in the same run. Returns the exit code.
int bench_step(MPI_Comm comm, const StepBenchArgs& a);
/// An engine of `user-vortex` or `user-rotation` (user_fields.hpp): a built-in field's
/// arithmetic through the user door.
std::unique_ptr<Engine> make_user_field_engine(const std::string& name, const Scene& scene, BackendKind backend,
                                               MPI_Comm comm);

struct AccuracyBenchArgs {
  std::vector<std::string> scenes = {"vortex", "rotation", "uniform"};
  std::vector<std::string> integrators = {"euler", "heun", "rk4", "dp5", "rk45"};
  std::vector<std::string> precisions = {"float64", "float32"};
  std::vector<int> steps = {25, 50, 100, 200, 400, 800, 1600};  ///< steps over the scene's time span
  std::vector<int> periods = {1};  ///< multiples of the scene's time span, each with the same dt
  std::uint64_t particles = 10000;
  std::string backend = "auto";
  std::string csv;  ///< write the rows here too (empty = no file)
};

/// Work against precision (rank 0 alone): for each scene, integrator, precision and
/// step count, the largest error against the exact answer (vortex: the start, at
/// t = T; rotation and uniform: their exact paths) and the wall time per
/// particle-step. Prints a table; returns the exit code.
int bench_accuracy(MPI_Comm comm, const AccuracyBenchArgs& a);

struct FrameBenchArgs {
  std::vector<double> particles = {1e4, 1e6, 1e8};
  int width = 1024, height = 1024;  ///< the frame (the bins are the domain's pixels in it)
  int reps = 10;
  std::string backend = "auto";
  std::string json;
};

/// What a frame costs the ranks before rendering (rank 0 alone): binning the particles
/// into the frame's pixels on the device, copying the bins to the host and the reduce,
/// for each N (drift::gather_frame). Rendering depends on the image only. Returns the
/// exit code.
int bench_frame(MPI_Comm comm, const FrameBenchArgs& a);

struct CommBenchArgs {
  std::vector<double> bytes = {8, 1e3, 1e4, 1e5, 1e6, 1e7, 6.4e7};
  int reps = 20;
  std::string json;
};

/// MPI ping-pong between ranks 0 and 1 (host buffers) for each message size, and the
/// fit t(bytes) = alpha + bytes / beta of the one-way times (least squares): the
/// latency and bandwidth a model of the exchange's cost needs. Needs 2 or more ranks.
int bench_comm(MPI_Comm comm, const CommBenchArgs& a);

/// Times every histogram method for each cell count on rank 0 and prints a table
/// (paper Fig. 16). Returns the exit code.
int bench_histogram(MPI_Comm comm, const HistogramBenchArgs& a);

}  // namespace drift::app
