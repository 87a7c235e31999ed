#include "drift/detail/frame.hpp"

#include <algorithm>
#include <cmath>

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
  return f;
}

}  // namespace drift
