#include "drift/detail/frame.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace drift {

FrameLayout layout_for(int width, int height, const Box& b) {
  // The domain fits [4 %, 80 %] x [5 %, 90 %] of the frame, centred there.
  const double left = 0.04 * width, right = 0.80 * width, bottom = 0.05 * height, top = 0.90 * height;
  const double bw = b.hi_x - b.lo_x, bh = b.hi_y - b.lo_y;
  const double scale = std::min((right - left) / bw, (top - bottom) / bh);
  FrameLayout l{};
  l.width = width;
  l.height = height;
  l.scale = scale;
  l.nx = std::max(1, int(std::lround(bw * scale)));
  l.ny = std::max(1, int(std::lround(bh * scale)));
  l.scale = std::min(l.nx / bw, l.ny / bh);  // whole pixels per bin
  l.x0 = std::round(left + 0.5 * ((right - left) - l.nx));
  l.y0 = std::round(bottom + 0.5 * ((top - bottom) - l.ny));
  return l;
}

FrameData gather_frame(const Engine& e, int width, int height, int root) {
  MPI_Comm comm = e.comm();
  const Box box = e.scene().domain();
  const std::vector<std::uint64_t> mine = e.pixel_counts(width, height, box);
  FrameData f;
  const bool here = e.rank() == root;
  if (here) f.density.resize(mine.size());
  MPI_Reduce(mine.data(), here ? f.density.data() : nullptr, int(mine.size()), MPI_UINT64_T, MPI_SUM, root,
             comm);
  // The attribute of viz.color_by: summed per pixel on each rank from its particles (on
  // the host: O(N) a rank, where the density is binned on the device), then over ranks.
  const std::string& by = e.scene().viz_color_by;
  std::vector<double> sums, all_sums;
  double range[2] = {std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity()};
  if (!by.empty()) {
    const ParticleData p = e.local_particles();
    const auto at = std::find(p.attribute_names.begin(), p.attribute_names.end(), by);
    if (at == p.attribute_names.end()) throw Error("frame: the particles have no attribute '" + by + "'", 3);
    const std::vector<double>& a = p.attributes[std::size_t(at - p.attribute_names.begin())];
    sums.assign(mine.size(), 0.0);
    for (std::size_t i = 0; i < p.size(); ++i) {
      const int cx = cell_of(p.x[i], box.lo_x, box.hi_x, box.hi_x, width);
      const int cy = cell_of(p.y[i], box.lo_y, box.hi_y, box.hi_y, height);
      if (cx < 0 || cy < 0) continue;
      sums[std::size_t(cy) * std::size_t(width) + std::size_t(cx)] += a[i];
      range[0] = std::min(range[0], a[i]);
      range[1] = std::min(range[1], -a[i]);
    }
    if (here) all_sums.resize(sums.size());
    MPI_Reduce(sums.data(), here ? all_sums.data() : nullptr, int(sums.size()), MPI_DOUBLE, MPI_SUM, root, comm);
    double r[2];
    MPI_Reduce(range, r, 2, MPI_DOUBLE, MPI_MIN, root, comm);
    range[0] = r[0];
    range[1] = -r[1];
  }
  long long n = e.local_count();
  std::vector<long long> counts(here ? std::size_t(e.nranks()) : 0);
  MPI_Gather(&n, 1, MPI_LONG_LONG, here ? counts.data() : nullptr, 1, MPI_LONG_LONG, root, comm);
  if (!here) return {};
  f.width = width;
  f.height = height;
  f.box = box;
  f.xcuts = e.grid().xcuts();
  f.ycuts = e.grid().ycuts();
  f.px = e.grid().px();
  f.py = e.grid().py();
  f.rank_counts.assign(counts.begin(), counts.end());
  f.step = e.step();
  f.t = e.time();
  for (auto c : counts) f.total += std::uint64_t(c);
  const double mean = double(f.total) / double(e.nranks());
  const long long most = counts.empty() ? 0 : *std::max_element(counts.begin(), counts.end());
  f.max_over_mean = mean > 0 ? double(most) / mean : 1.0;
  const auto speeds = [&](int nx, int ny, double t) {
    std::vector<double> x(std::size_t(nx) * std::size_t(ny)), y(x.size()), u, v;
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        x[std::size_t(j) * std::size_t(nx) + std::size_t(i)] = box.lo_x + (i + 0.5) * (box.hi_x - box.lo_x) / nx;
        y[std::size_t(j) * std::size_t(nx) + std::size_t(i)] = box.lo_y + (j + 0.5) * (box.hi_y - box.lo_y) / ny;
      }
    e.sample_velocity(x, y, t, &u, &v);
    for (std::size_t k = 0; k < u.size(); ++k) u[k] = std::hypot(u[k], v[k]);
    return u;
  };
  f.speed = speeds(width, height, f.t);
  f.speed_max = 0;
  for (double s : speeds(64, 64, e.scene().t0)) f.speed_max = std::max(f.speed_max, s);
  if (!(f.speed_max > 0)) f.speed_max = 1;  // a still field
  if (!by.empty()) {
    f.color_by = by;
    f.attribute.assign(all_sums.size(), std::numeric_limits<double>::quiet_NaN());
    for (std::size_t k = 0; k < all_sums.size(); ++k)
      if (f.density[k] > 0) f.attribute[k] = all_sums[k] / double(f.density[k]);
    // No particle: any range. One value: a range around it, so that the bar has labels.
    f.attribute_lo = std::isfinite(range[0]) ? range[0] : 0.0;
    f.attribute_hi = std::isfinite(range[1]) ? range[1] : 1.0;
    if (!(f.attribute_hi > f.attribute_lo)) {
      const double pad = std::max(1e-12, 0.05 * std::fabs(f.attribute_lo));
      f.attribute_lo -= pad;
      f.attribute_hi += pad;
    }
  }
  return f;
}

}  // namespace drift
