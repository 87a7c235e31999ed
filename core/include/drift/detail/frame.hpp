// What the in-situ viewer needs of a step, gathered on one rank: particle counts
// binned into the frame's pixels on each rank's own device and summed with
// MPI_Reduce (bounded by the image, not by N), the slice grid and each rank's
// count. No VTK here: drift::viz renders a FrameData.
#pragma once

#include <mpi.h>

#include <cstdint>
#include <vector>

#include "drift/domain.hpp"
#include "drift/engine.hpp"
#include "drift/detail/histogram.hpp"
#include "drift/detail/particles.hpp"

namespace drift {

/// The bin map of a frame: particle i counts in the pixel holding it (row-major, row 0
/// at the bottom, nx x ny pixels over the box); particles outside the box do not count.
template <class Real>
struct PixelBins {
  const Real *x, *y;
  const int* dest;
  double lo_x, lo_y, hi_x, hi_y;
  int nx, ny;
  template <class Emit>
  DRIFT_INLINE void operator()(std::size_t i, Emit&& emit) const {
    if (dest[i] == kHole) return;
    const int cx = cell_of(double(x[i]), lo_x, hi_x, hi_x, nx);
    const int cy = cell_of(double(y[i]), lo_y, hi_y, hi_y, ny);
    if (cx >= 0 && cy >= 0) emit(cy * nx + cx);
  }
};

struct FrameData {
  int width = 0, height = 0;           ///< pixels
  Box box{};                           ///< the domain the pixels cover
  std::vector<std::uint64_t> density;  ///< particles per pixel, row-major, row 0 at the bottom
  std::vector<double> xcuts, ycuts;    ///< the slice grid (SliceGrid's layout)
  int px = 1, py = 1;
  std::vector<std::int64_t> rank_counts;  ///< particles per rank
  std::int64_t step = 0;
  double t = 0;
  std::uint64_t total = 0;
  double max_over_mean = 1;
  /// The field's speed at the centre of each pixel at t (row-major, as density), and its
  /// largest speed over the domain at the scene's t0 on a 64 x 64 sample (the colour
  /// range, the same in every frame of a run); evaluated by the engine on its backend.
  std::vector<double> speed;
  double speed_max = 1;
  /// With viz.color_by: the attribute's name, its mean over the particles of each pixel
  /// (row-major, as density; NaN where there are none) and its least and largest value
  /// over all particles now (the colour range).
  std::string color_by;
  std::vector<double> attribute;
  double attribute_lo = 0, attribute_hi = 1;
};

/// Where the domain lands in the frame: pixel (x0 + (X - lo_x) * scale, y0 + (Y - lo_y)
/// * scale), pixel rows counted from the bottom; room is left for the text above and
/// the colour bar on the right.
struct FrameLayout {
  int width, height;  ///< the frame
  double x0, y0;      ///< pixel of the domain's lower-left corner
  double scale;       ///< pixels per domain unit
  int nx, ny;         ///< the density bins: the domain's size in pixels
  double px(double X, const Box& b) const { return x0 + (X - b.lo_x) * scale; }
  double py(double Y, const Box& b) const { return y0 + (Y - b.lo_y) * scale; }
};
FrameLayout layout_for(int width, int height, const Box& box);

/// Bins every rank's particles into width x height pixels over the domain and sums the
/// counts on `root`, with the grid, the per-rank counts, step and t (collective; the
/// other ranks get an empty FrameData). Moves O(width x height) numbers, not O(N). The
/// speed is sampled on `root` only.
FrameData gather_frame(const Engine& engine, int width, int height, int root = 0);

}  // namespace drift
