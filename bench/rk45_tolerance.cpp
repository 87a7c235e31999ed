// How rk45's global error follows adaptive.tolerance (docs/ACCURACY.md, "rk45's tolerance"):
// the library's own Rk45 and Dp5 (drift/integrators.hpp) on the host, one particle at a time.
//   1. the vortex (T = 8) to T/2 and T, 4,096 particles of data/scenes/vortex.toml's Gaussian
//      (mean (0.5, 0.75), sigma 0.08; its own draws), global dt 0.1 ... 0.8, tolerance 1e-5 ...
//      1e-11, against DP5 with 25,600 fixed steps;
//   2. test_accuracy's cases: 64 lattice particles, the vortex to T/2 and the rotation field
//      (T = 1) to t = 0.8 against its exact path, global dt 0.2.
// Prints the error over the tolerance. Build and run:
//   g++ -O2 -std=c++17 -Icore/include bench/rk45_tolerance.cpp -o /tmp/rk45 && /tmp/rk45
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "drift/integrators.hpp"

using namespace drift;
using P = Vec2<double>;

struct Rotation {  // fields.hpp's rotation field with amplitude 1
  double T;
  P velocity(double, double, double t) const { return {-std::cos(M_PI * t / T), std::sin(M_PI * t / T)}; }
};

template <class F, class I>
std::vector<P> run(const F& f, const I& integ, std::vector<P> p, double t_end, int n) {
  const double dt = t_end / n;
  const Stages<int> unused{};
  for (P& q : p)
    for (int k = 0; k < n; ++k) {
      const P d = integ.increment(f, unused, q, k * dt, dt);
      q = {q.x + d.x, q.y + d.y};
    }
  return p;
}

double max_distance(const std::vector<P>& a, const std::vector<P>& b) {
  double e = 0;
  for (std::size_t i = 0; i < a.size(); ++i) e = std::max(e, std::hypot(a[i].x - b[i].x, a[i].y - b[i].y));
  return e;
}

int main() {
  FieldParams fp;
  fp.period = 8.0;
  const VortexField<double> vortex(fp);
  IntegratorParams ip;
  const Dp5 dp5(ip);

  std::mt19937_64 g(2013);
  std::normal_distribution<double> nd(0, 0.08);
  std::vector<P> blob;
  while (blob.size() < 4096) {
    const double x = 0.5 + nd(g), y = 0.75 + nd(g);
    if (x > 0 && x < 1 && y > 0 && y < 1) blob.push_back({x, y});
  }
  std::printf("1. vortex, 4096 Gaussian particles: error / tolerance\n");
  for (double t_end : {4.0, 8.0}) {
    const std::vector<P> ref = run(vortex, dp5, blob, t_end, 25600);
    for (double dt : {0.1, 0.2, 0.4, 0.8}) {
      std::printf("t %.0f dt %.1f:", t_end, dt);
      for (double tol : {1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11}) {
        ip.tolerance = tol;
        const double e = max_distance(run(vortex, Rk45(ip), blob, t_end, int(std::lround(t_end / dt))), ref);
        std::printf(" %.0e:%.0f", tol, e / tol);
      }
      std::printf("\n");
    }
  }

  std::vector<P> lattice, square;
  for (int j = 0; j < 8; ++j)
    for (int i = 0; i < 8; ++i) {
      lattice.push_back({0.3 + 0.3 * (i + 0.5) / 8, 0.55 + 0.3 * (j + 0.5) / 8});
      square.push_back({(i + 0.5) / 8, (j + 0.5) / 8});
    }
  const std::vector<P> vref = run(vortex, dp5, lattice, 4.0, 12800);
  std::vector<P> exact;
  for (const P& a : square)
    exact.push_back({a.x - std::sin(M_PI * 0.8) / M_PI, a.y + (1 - std::cos(M_PI * 0.8)) / M_PI});
  std::printf("2. 64 lattice particles, dt 0.2: tolerance, vortex error (/ tol), rotation error (/ tol)\n");
  for (double tol : {1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11, 1e-12}) {
    ip.tolerance = tol;
    const double ev = max_distance(run(vortex, Rk45(ip), lattice, 4.0, 20), vref);
    const double er = max_distance(run(Rotation{1.0}, Rk45(ip), square, 0.8, 4), exact);
    std::printf("%.0e %.3e (%.1f) %.3e (%.3f)\n", tol, ev, ev / tol, er, er / tol);
  }
}
