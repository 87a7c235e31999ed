#include "bench.hpp"

#include <cstdio>

#include <nlohmann/json.hpp>

#include "drift/benchmarks.hpp"
#include "drift/error.hpp"
#include "drift/output.hpp"

namespace drift::app {

namespace {
drift::BackendKind parse_backend(const std::string& b) {
  return b == "cuda" ? drift::BackendKind::cuda : b == "omp" ? drift::BackendKind::omp : drift::BackendKind::automatic;
}
}  // namespace

int bench_histogram(MPI_Comm comm, const HistogramBenchArgs& a) {
  int rank = 0;
  MPI_Comm_rank(comm, &rank);
  if (rank != 0) return 0;
  try {
    const BackendKind backend = resolve_backend(parse_backend(a.backend));
    nlohmann::json j;
    j["benchmark"] = "histogram";
    j["backend"] = to_string(backend);
    j["device"] = backend == BackendKind::cuda ? cuda_device_name(0) : std::string("host");
    j["particles"] = a.particles;
    j["repetitions"] = a.reps;
    std::printf("drift bench histogram: %zu particles, %s backend (%s), best of %d\n", a.particles,
                to_string(backend), j["device"].get<std::string>().c_str(), a.reps);
    std::printf("%8s  %-10s  %10s  %14s  %9s  %s\n", "cells", "method", "ms", "particles/s", "vs atomic",
                "counts");
    for (int cells : a.cells) {
      const auto r = benchmark_histogram(backend, a.particles, cells, a.reps);
      double atomic = 0;
      for (const auto& m : r)
        if (m.method == "atomic") atomic = m.seconds;
      for (const auto& m : r) {
        const double rate = m.seconds > 0 ? double(a.particles) / m.seconds : 0.0;
        const double speedup = m.seconds > 0 ? atomic / m.seconds : 0.0;
        const bool ok = m.agrees && m.counted == a.particles;
        std::printf("%8d  %-10s  %10.4f  %14.4g  %8.2fx  %s\n", cells, m.method.c_str(), m.seconds * 1e3, rate,
                    speedup, ok ? "ok" : "MISMATCH");
        j["results"].push_back({{"cells", cells},
                                {"method", m.method},
                                {"seconds", m.seconds},
                                {"particles_per_second", rate},
                                {"speedup_vs_atomic", speedup},
                                {"counts_agree", ok}});
        if (!ok) throw Error("histogram method '" + m.method + "' counted differently", 3);
      }
    }
    if (!a.json.empty()) write_file_atomic(a.json, j.dump(2) + "\n");
  } catch (const Error& e) {
    std::fprintf(stderr, "drift: error: %s\n", e.what());
    return e.exit_code();
  }
  return 0;
}

}  // namespace drift::app
