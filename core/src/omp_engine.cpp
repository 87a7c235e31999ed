// The OpenMP instantiation of the engine (host compiler).
#include <omp.h>

#include <fstream>

#include "drift/backend_omp.hpp"
#include "drift/simulation.hpp"

namespace drift {

std::string OmpBackend::device_name() {
  std::string model = "CPU";
  std::ifstream in("/proc/cpuinfo");
  for (std::string line; std::getline(in, line);)
    if (line.rfind("model name", 0) == 0) {
      model = line.substr(line.find(':') + 2);
      break;
    }
  return model + " (" + std::to_string(omp_get_max_threads()) + " OpenMP threads)";
}

std::unique_ptr<Engine> make_omp_engine(const Scene& scene, MPI_Comm comm) {
  if (scene.precision == Precision::float32)
    return std::make_unique<Simulation<float, OmpBackend>>(scene, comm, false);
  return std::make_unique<Simulation<double, OmpBackend>>(scene, comm, false);
}

}  // namespace drift
