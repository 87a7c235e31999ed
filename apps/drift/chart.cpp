// `drift chart` (chart.hpp).
#include "chart.hpp"

#include <cstdio>
#include <filesystem>

#include "drift/error.hpp"
#ifdef DRIFT_HAVE_VIZ
#include "drift/viz/display.hpp"
#endif

namespace drift::app {

int chart(MPI_Comm comm, const ChartArgs& a) {
  int rank = 0;
  MPI_Comm_rank(comm, &rank);
  if (rank != 0) return 0;
#ifdef DRIFT_HAVE_VIZ
  try {
    std::string csv = a.input;
    if (std::filesystem::is_directory(csv) && a.kind == "balance") csv += "/balance.csv";
    std::string png = a.png;
    if (png.empty()) {
      std::filesystem::path p(csv);
      png = (p.parent_path() /
             (p.stem().string() + (a.kind == "accuracy" ? "-" + a.scene + "-" + a.against : "") + ".png"))
                .string();
    }
    auto display = drift::viz::Display::ensure(1024, 768);
    std::string drawn;  // what the chart says it drew or left out
    if (a.kind == "balance") {
      drawn = drift::viz::chart_balance(csv, png);
      if (!drawn.empty()) drawn = " (" + drawn + ")";
    } else if (a.kind == "histogram") {
      drift::viz::chart_histogram(csv, png);
    } else if (a.kind == "step") {
      drift::viz::chart_step(csv, png, a.baseline);
    } else if (a.kind == "csv") {
      drawn = ": " + drift::viz::chart_csv(csv, a.csv, png);
    } else {
      drawn = drift::viz::chart_accuracy(csv, a.scene, png, a.against == "dt", a.plans);
      if (!drawn.empty()) drawn = " (" + drawn + ")";
    }
    std::fprintf(stderr, "drift: wrote %s%s\n", png.c_str(), drawn.c_str());
    return 0;
  } catch (const drift::Error& e) {
    std::fprintf(stderr, "drift: error: %s\n", e.what());
    return e.exit_code();
  }
#else
  (void)a;
  std::fprintf(stderr,
               "drift: error: drift chart needs VTK, but this build of drift has none (libvtk9-dev)\n");
  return 2;
#endif
}

}  // namespace drift::app
