// A validated run configuration. Every key, its type, default and accepted
// values live in one table in scene.cpp; README.md lists them for users.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "drift/attributes.hpp"
#include "drift/balance.hpp"
#include "drift/defrag.hpp"
#include "drift/domain.hpp"
#include "drift/fields.hpp"
#include "drift/initial.hpp"
#include "drift/integrators.hpp"

namespace drift {

enum class Precision { float64, float32 };
/// Position updates: plain additions, or Kahan-compensated ones (a second number per
/// coordinate carries the rounding error; for float32 with tiny steps), or whichever the
/// scene needs (auto_: drift/compensation.hpp; an engine runs with off or kahan).
enum class Compensation { off, kahan, auto_ };
/// Whether MPI is handed device buffers directly (CUDA-aware MPI) or host staging buffers.
enum class GpuAwareMpi { auto_, on, off };
/// Whether the ranks of one node copy each other's exchange buffers device to device.
enum class NodeCopy { auto_, on, off };
/// Whether a step's exchange completes behind the next step's advance of the particles
/// that stay (whose arrivals are advanced after it).
enum class Overlap { auto_, on, off };

/// How a gridded field is interpolated in space (field.interpolation): bilinear (second
/// order) or bicubic Catmull-Rom (third order).
enum class Interpolation { linear, cubic };

/// A gridded field's file, arrays and the nodes kept (field.file, field.vector, field.u,
/// field.v, field.stride).
struct GridFieldKeys {
  std::string file;  ///< resolved against the scene file's folder when relative
  std::string vector = "velocity";
  std::string u, v;  ///< scalar arrays (both or neither); empty = the vector
  int stride = 1;    ///< field.stride: every stride-th node of the file in x and y is kept
};

/// Where a [[release]] table puts its particles: at one point, evenly along a segment
/// (particle k of n at (k + 1/2) / n of the way), or uniformly at random in a box (from the
/// scene's seed and the particle's id, as the initial uniform distribution).
enum class ReleaseShape { point, segment, box };

/// One [[release]] table: `count` particles at each of the steps `first_step`,
/// `first_step + every`, ... up to `last_step` (drift/release.hpp numbers them).
struct ReleaseSpec {
  ReleaseShape shape = ReleaseShape::point;
  double x0 = 0, y0 = 0;  ///< point: `at`; segment: `from`; box: `lo`
  double x1 = 0, y1 = 0;  ///< segment: `to`; box: `hi`
  std::int64_t count = 0;
  std::int64_t every = 0;
  double start = 0;  ///< time of the first release (default: time.t0)
  double stop = 0;   ///< no release after this time (default: infinity, the whole run)
  std::int64_t first_step = 0, last_step = 0;  ///< resolved from start and stop
};

struct Scene {
  std::string source;  ///< file the scene came from (for messages)
  std::string name;    ///< file stem, used for the default output directory

  InitialSpec initial;  ///< particles.*; the box fields are filled from domain.*
  double lo_x = 0, lo_y = 0, hi_x = 1, hi_y = 1;
  Boundary boundary = Boundary::closed;

  /// particles.attributes: the built-in values each particle carries into the outputs
  /// (drift/attributes.hpp lists them), in the order of the outputs' columns.
  std::vector<std::string> attributes;
  double max_age = 0;  ///< particles.max_age: particles older than this are removed (0 = never)
  std::vector<ReleaseSpec> releases;  ///< [[release]] tables, in the file's order
  /// [[attribute]] tables: the user attributes each particle carries (after the built-ins
  /// in the outputs), in the file's order.
  std::vector<AttributeSpec> user_attributes;

  std::string field_type = "vortex";
  FieldParams field;
  GridFieldKeys grid_field;                          ///< field.type = "grid"
  Interpolation interpolation = Interpolation::linear;  ///< field.type = "grid"
  std::string integrator = "rk4";
  IntegratorParams integrator_params;  ///< adaptive.*
  Precision precision = Precision::float64;
  Compensation compensation = Compensation::auto_;

  double dt = 0.01;
  double t0 = 0.0;
  std::int64_t steps = 800;

  int px = 0, py = 0;  ///< 0 = chosen from the rank count
  /// decomposition.x_cuts / y_cuts: the first slice grid's interior cuts (x between the
  /// columns, y between the rows of every column); empty = equal cells. They fix px / py.
  std::vector<double> x_cuts, y_cuts;
  int exchange_every = 1;
  GpuAwareMpi gpu_aware = GpuAwareMpi::auto_;
  NodeCopy node_copy = NodeCopy::auto_;
  Overlap overlap = Overlap::auto_;

  DefragMode defrag = DefragMode::auto_;
  MemoryOrder order = MemoryOrder::auto_;  ///< resolve_order() gives the one a run uses
  int sort_interval = 100;

  BalanceOptions balance;

  double accuracy_tolerance = 0;  ///< accuracy.tolerance: the error `drift plan` must meet (0 = unset)

  std::string initial_csv, final_csv;          ///< file names under the output directory; empty = off
  std::int64_t h5_every = 0;                   ///< output.h5_every: H5Part snapshot period in steps (0 = off)
  std::int64_t checkpoint_every = 0;           ///< checkpoint.every: steps between checkpoints (0 = off)
  int checkpoint_keep = 2;                     ///< checkpoint.keep: complete checkpoints kept
  std::string checkpoint_dir = "checkpoints";  ///< checkpoint.dir: relative to the output directory
  double progress_seconds = 2.0;               ///< progress line period on rank 0; 0 = off

  std::int64_t pvtu_every = 0;  ///< output.pvtu_every: steps between ParaView outputs (0 = off)
  std::int64_t viz_every = 0;   ///< viz.every: steps between PNG frames (0 = off)
  int viz_width = 1024, viz_height = 1024;
  bool viz_required = false;  ///< viz.required: no way to render stops the run (else frames go off)
  bool viz_movie = false;     ///< viz.movie: OUT/movie.mp4 of the frames at the end of the run
  /// viz.color_by: an attribute the frames colour the particles by (its mean in each
  /// pixel); "" = their density.
  std::string viz_color_by;
  int viz_fps = 24;           ///< viz.fps: the movie's frames per second
  bool balance_chart = false;  ///< output.balance_chart: OUT/balance.png at the end of the run

  Box domain() const { return {lo_x, lo_y, hi_x, hi_y}; }
  /// Whether particles can leave the run: an open boundary or a largest age.
  bool removes() const { return boundary == Boundary::open || max_age > 0; }
};

/// Parses and validates TOML text; `overrides` are "dotted.key=value" strings applied
/// on top (the value is read as TOML, or as a string when it is not valid TOML).
/// Throws drift::Error (exit code 2) naming the key or file and what is accepted.
Scene parse_scene(const std::string& toml_text, const std::string& source,
                  const std::vector<std::string>& overrides = {});

/// A scene built or changed in code, checked by the same rules as a TOML scene (the same
/// messages, naming the key); returns it with every key resolved. Throws drift::Error
/// (exit code 2).
Scene validate_scene(const Scene& scene);

/// A scene built in code, key by key, with the keys, rules and messages of a TOML scene:
///   Scene s = SceneBuilder("gyre").set("time.dt", 0.01).set("particles.count", 1000).build();
/// A key set twice keeps its last value. build() throws drift::Error (exit code 2) naming
/// the key and what it accepts, as for a scene file called `name`.
class SceneBuilder {
 public:
  explicit SceneBuilder(std::string name = "scene") : name_(std::move(name)) {}
  SceneBuilder& set(const std::string& key, double value);
  SceneBuilder& set(const std::string& key, long long value);
  SceneBuilder& set(const std::string& key, int value) { return set(key, static_cast<long long>(value)); }
  SceneBuilder& set(const std::string& key, bool value);
  SceneBuilder& set(const std::string& key, const std::string& value);
  SceneBuilder& set(const std::string& key, const char* value) { return set(key, std::string(value)); }
  SceneBuilder& set(const std::string& key, const std::vector<double>& value);
  /// The scene as TOML text (what build() parses).
  std::string toml() const;
  Scene build() const;

 private:
  SceneBuilder& put(const std::string& key, std::string toml_value);
  std::string name_;
  std::vector<std::pair<std::string, std::string>> entries_;  ///< key, value as TOML
};

/// field.type of a scene whose field is given in code (drift/user_field.hpp).
constexpr const char* kUserFieldType = "user";
/// field.type of a field given on a grid (drift/grid.hpp).
constexpr const char* kGridFieldType = "grid";

/// The largest scene file read_scene_file reads (16 MiB).
constexpr std::size_t kMaxSceneBytes = std::size_t(16) << 20;

/// The bytes of a scene file (at most kMaxSceneBytes, with at least one key); throws drift::Error (exit code 2) naming the file and the reason.
std::string read_scene_file(const std::string& path);

/// Reads the file and calls parse_scene.
Scene load_scene(const std::string& path, const std::vector<std::string>& overrides = {});

/// The fully resolved scene (every key, defaults included) as TOML.
std::string to_toml(const Scene& s);

/// The keys whose values differ between a checkpoint's scene and the scene of a restart
/// and would change the trajectories (particles, domain, field, integrator, precision,
/// time step), each as "key: SAVED in the checkpoint, NOW now". The step count, the
/// decomposition, balancing, memory, migration and output keys may change.
std::vector<std::string> restart_mismatches(const Scene& saved, const Scene& now);

/// Every accepted key with its default and a one-line description, for `drift info --keys`.
std::string describe_keys();

const char* to_string(Precision p);
const char* to_string(Compensation c);
const char* to_string(Boundary b);
const char* to_string(Distribution d);
const char* to_string(DefragMode m);
const char* to_string(GpuAwareMpi g);
const char* to_string(NodeCopy c);
const char* to_string(MemoryOrder o);
const char* to_string(Overlap o);
const char* to_string(BalanceMode m);
const char* to_string(HistogramMethod m);
const char* to_string(BalanceWeight w);

}  // namespace drift
