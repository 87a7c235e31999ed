// Small helpers shared by the tests.
#pragma once

#include <gtest/gtest.h>
#include <mpi.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "drift/engine.hpp"
#include "drift/scene.hpp"

namespace drift::test {

/// A scene from TOML text plus --set style overrides, through the validating parser.
inline Scene scene(const std::string& toml, const std::vector<std::string>& sets = {}) {
  return parse_scene(toml, "test", sets);
}

/// An engine's particles (sorted by id) on every rank of `comm` (collective).
inline ParticleData gather_everywhere(Engine& e, MPI_Comm comm) {
  ParticleData p = e.gather_particles(0);
  long long n = (long long)p.size();
  MPI_Bcast(&n, 1, MPI_LONG_LONG, 0, comm);
  p.id.resize(std::size_t(n));
  p.x.resize(std::size_t(n));
  p.y.resize(std::size_t(n));
  MPI_Bcast(p.id.data(), int(n), MPI_UINT64_T, 0, comm);
  MPI_Bcast(p.x.data(), int(n), MPI_DOUBLE, 0, comm);
  MPI_Bcast(p.y.data(), int(n), MPI_DOUBLE, 0, comm);
  const std::vector<std::string> names = output_attributes(e.scene());  // the same on every rank
  p.attribute_names = names;
  p.attributes.resize(names.size());
  for (auto& a : p.attributes) {
    a.resize(std::size_t(n));
    MPI_Bcast(a.data(), int(n), MPI_DOUBLE, 0, comm);
  }
  return p;
}

/// Runs the scene's steps on `comm` and returns all particles (sorted by id) on every rank.
inline ParticleData run_and_gather(const Scene& s, MPI_Comm comm, BackendKind b = BackendKind::omp) {
  auto e = make_engine(s, b, comm);
  e->advance(s.steps);
  return gather_everywhere(*e, comm);
}

/// Largest distance between the same ids of two sets sorted by id; with `period` > 0
/// distances are taken between periodic images.
inline double max_distance(const ParticleData& a, const ParticleData& b, double period = 0) {
  double m = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    double dx = a.x[i] - b.x[i], dy = a.y[i] - b.y[i];
    if (period > 0) {
      dx -= period * std::round(dx / period);
      dy -= period * std::round(dy / period);
    }
    m = std::fmax(m, std::hypot(dx, dy));
  }
  return m;
}

/// Least-squares slope of log(err) against log(dt).
inline double slope(const std::vector<double>& dt, const std::vector<double>& err) {
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  const double n = double(dt.size());
  for (std::size_t i = 0; i < dt.size(); ++i) {
    const double x = std::log(dt[i]), y = std::log(err[i]);
    sx += x;
    sy += y;
    sxx += x * x;
    sxy += x * y;
  }
  return (n * sxy - sx * sy) / (n * sxx - sx * sx);
}

inline int world_rank() {
  int r = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &r);
  return r;
}
inline int world_size() {
  int s = 1;
  MPI_Comm_size(MPI_COMM_WORLD, &s);
  return s;
}

/// Same ids, same float64 bits.
inline void expect_bitwise_equal(const ParticleData& a, const ParticleData& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a.id[i], b.id[i]);
    ASSERT_EQ(a.x[i], b.x[i]) << "id " << a.id[i];
    ASSERT_EQ(a.y[i], b.y[i]) << "id " << a.id[i];
  }
  ASSERT_EQ(a.attribute_names, b.attribute_names);
  for (std::size_t k = 0; k < a.attributes.size(); ++k)
    EXPECT_EQ(std::memcmp(a.attributes[k].data(), b.attributes[k].data(), a.size() * sizeof(double)), 0)
        << a.attribute_names[k] << " differs";
}

}  // namespace drift::test
