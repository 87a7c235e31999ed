// Velocity fields given on a grid: the velocities (u, v) at the nodes of a uniform 2D grid,
// one frame (steady) or frames at increasing times (a time series). Read from VTK ImageData
// files (.vti, or a ParaView .pvd series of them) or given in code; interpolated in space
// (bilinear or bicubic) and linearly in time between frames. docs/FIELDS.md describes the
// files, the interpolation and what a periodic domain needs of the grid.
#pragma once

#include <mpi.h>

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "drift/engine.hpp"
#include "drift/scene.hpp"

namespace drift {

/// The nodes of a uniform grid: x_i = ox + i hx (i < nx), y_j = oy + j hy (j < ny).
struct GridGeometry {
  std::int64_t nx = 0, ny = 0;
  double ox = 0, oy = 0;
  double hx = 1, hy = 1;
  double x_hi() const { return ox + double(nx - 1) * hx; }
  double y_hi() const { return oy + double(ny - 1) * hy; }
  std::size_t nodes() const { return std::size_t(nx) * std::size_t(ny); }
  /// "[0, 1] x [0, 1] (33 x 33 nodes)"
  std::string describe() const;
  bool operator==(const GridGeometry& o) const {
    return nx == o.nx && ny == o.ny && ox == o.ox && oy == o.oy && hx == o.hx && hy == o.hy;
  }
  bool operator!=(const GridGeometry& o) const { return !(*this == o); }
};

/// One frame: u and v at the nodes, x fastest (node (i, j) at i + nx j).
struct GridFrame {
  std::vector<double> u, v;
};

/// Which point-data arrays of a file hold the velocity: `vector` (2 or 3 components; the
/// third is ignored), or the scalars `u` and `v` when both are given.
struct GridArrays {
  std::string vector = "velocity";
  std::string u, v;
  /// "array 'velocity'" or "arrays 'U' and 'V'"
  std::string describe() const;
};

/// A gridded field: its geometry, its frame times (one frame: steady) and a way to load
/// frame k. Frames read from files are loaded when the run needs them (only the frames
/// around the current time are held); frames given in code are held in memory.
class GridSeries {
 public:
  GridSeries() = default;
  /// A steady field (one frame) given in code; checked as a file's frame is.
  static GridSeries steady(const GridGeometry& g, GridFrame frame);
  /// A time series given in code: frames[k] at times[k] (increasing).
  static GridSeries in_memory(const GridGeometry& g, std::vector<double> times, std::vector<GridFrame> frames);
  /// A series loaded frame by frame: `load(k)` returns frame k (it may throw drift::Error);
  /// `where(k)` names it in messages.
  static GridSeries on_demand(const GridGeometry& g, std::vector<double> times,
                              std::function<GridFrame(std::size_t)> load,
                              std::function<std::string(std::size_t)> where);

  const GridGeometry& geometry() const { return geometry_; }
  const std::vector<double>& times() const { return times_; }
  std::size_t frames() const { return times_.size(); }
  bool is_steady() const { return times_.size() == 1; }
  /// Frame k, loaded (from a file) or copied (from memory), checked: the sizes match the
  /// geometry and every value is finite. Throws drift::Error naming the frame.
  GridFrame load(std::size_t k) const;
  /// Frame k's name in messages ("gyre_003.vti", "frame 3").
  std::string where(std::size_t k) const;
  /// Replaces frame k of a series held in memory (FieldEngine-style coupling); throws for a
  /// series read from files.
  void replace(std::size_t k, GridFrame frame);

 private:
  GridGeometry geometry_;
  std::vector<double> times_;
  std::shared_ptr<std::vector<GridFrame>> held_;  ///< frames in memory, or null
  std::function<GridFrame(std::size_t)> load_;
  std::function<std::string(std::size_t)> where_;
};

/// Checks a frame against its geometry: sizes and finite values (the first bad node named).
/// Throws drift::Error (exit code 2) starting with `where`.
void check_grid_frame(const GridGeometry& g, const GridFrame& f, const std::string& where);

/// Reads a gridded field from `path`: a VTK ImageData file (.vti, steady), a VTKHDF ImageData
/// file (.vtkhdf or .hdf, steady; needs drift built with HDF5), or a ParaView data file (.pvd)
/// listing such files with their `timestep`. The geometry and the times are read
/// now and checked (uniform 2D grid, the arrays present, every frame on the same grid, times
/// increasing); the frames' values when they are loaded. Throws drift::Error (exit code 2)
/// naming the file and the problem.
GridSeries read_grid_series(const std::string& path, const GridArrays& arrays = {});

/// Every stride-th node of `fine` in x and y, from node (0, 0): (nx - 1) / stride + 1 nodes
/// a side spaced stride h, the same frames (each loaded through `fine` when needed). Its
/// frames are named "gyre_0003.vti at field.stride = 2". stride 1 gives `fine` itself.
/// Throws drift::Error (exit code 2) for a stride below 1 or one that leaves fewer than 2
/// nodes a side.
GridSeries coarsen_grid(const GridSeries& fine, int stride);

/// Writes one frame as a VTK ImageData file (.vti: the 3-component point-data vector
/// `name` (w = 0), Float64, appended raw), which ParaView opens with its defaults.
void write_vti(const std::string& path, const GridGeometry& g, const GridFrame& frame,
               const std::string& name = "velocity");
/// Writes one frame as a VTKHDF ImageData file (.vtkhdf: the 3-component point-data vector
/// `name` (w = 0), Float64; layout in docs/FIELDS.md), which VTK's and ParaView's HDF reader
/// opens. Needs drift built with HDF5 (else drift::Error, exit code 2).
void write_vtkhdf(const std::string& path, const GridGeometry& g, const GridFrame& frame,
                  const std::string& name = "velocity");
/// Writes a ParaView data file (.pvd) listing `files` (relative to the .pvd's folder) at `times`.
void write_pvd(const std::string& path, const std::vector<double>& times, const std::vector<std::string>& files);

/// A field on a grid as the engine runs it: where `load_scene` found field.file, the
/// series read from it (read_grid_series with the scene's arrays), coarsened to
/// field.stride (coarsen_grid); scene keys documented in docs/FIELDS.md.
GridSeries read_scene_grid(const Scene& scene);

namespace detail {
/// The distinct nodes of a periodic axis of n nodes spaced h over a period L: n - 1 when the
/// last node repeats the first (n - 1 spacings span L), n when it is left out (n spacings
/// do), 0 when neither.
std::int64_t periodic_nodes(std::int64_t n, double h, double period);
/// Refuses a grid that does not cover the scene's domain (both boxes named), a periodic one
/// that does not span it, and too few nodes for the interpolation. `where` names the field.
void check_grid_covers(const GridGeometry& g, const Scene& s, const std::string& where);
/// Refuses a series whose frames do not span the run's times [t0, t0 + steps dt].
void check_grid_times(const GridSeries& series, const Scene& s, const std::string& where);
/// read_scene_grid on every rank of comm; a failure on any rank throws its message on all.
GridSeries read_scene_grid_on_every_rank(const Scene& s, MPI_Comm comm);
}  // namespace detail

/// An engine whose field is a gridded one, with the frames it holds.
class GridEngine : public Engine {
 public:
  /// The field's grid.
  virtual const GridGeometry& grid_geometry() const = 0;
  /// The frames' times (one frame: steady).
  virtual const std::vector<double>& grid_times() const = 0;
  /// Replaces frame k of a series given in code (host arrays of nx * ny doubles, x
  /// fastest), between steps: a solver hands over its latest velocities. Collective only
  /// in the sense that every rank holds the grid: call it on every rank with the same data.
  virtual void set_frame(std::size_t k, const GridFrame& frame) = 0;
  /// The same from device arrays (CUDA backend; host arrays on the OpenMP one) of nx * ny
  /// numbers in the run's precision (float or double).
  virtual void set_frame_device(std::size_t k, const void* u, const void* v) = 0;
  /// The bytes of grid frames this rank holds on its device now.
  virtual std::size_t grid_bytes() const = 0;
  /// Seconds the steps have waited for a frame to be read from disk.
  virtual double grid_wait_seconds() const = 0;
};

/// Creates an engine that advects the scene's particles in the gridded field `series`
/// (collective over `comm`, as make_engine). The scene's field.type reads "grid";
/// field.interpolation picks the scheme. The grid must cover the domain, and a time series
/// the run's time span [t0, t0 + steps dt]. Throws drift::Error, the same on every rank.
std::unique_ptr<GridEngine> make_engine(const Scene& scene, GridSeries series, MPI_Comm comm,
                                        const EngineSetup& setup = {});

}  // namespace drift
