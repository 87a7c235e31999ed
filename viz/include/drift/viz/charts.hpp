// Charts as PNG, drawn with VTK's chart classes off screen (a display must be usable:
// viz::Display::ensure). Each reads a CSV the project writes.
#pragma once

#include <string>
#include <vector>

namespace drift::viz {

/// Max/min and max/mean of the particles per rank against the step, from a run's
/// balance.csv (log scale; balance steps are marked, up to 40 of them). What it leaves
/// out it says in the title and returns ("" when nothing): steps where a rank is empty
/// (max/min infinite), a step 0 that would flatten the rest (off the scale), balances
/// too many to mark. Throws drift::Error (2: unreadable CSV, 3: the PNG cannot be written).
std::string chart_balance(const std::string& csv, const std::string& png, int width = 1024, int height = 640);

/// From `drift bench accuracy --csv`: for `scene`, the largest error (log) against the
/// run's wall time per particle (seconds / particles, log; `against_dt`: against dt
/// instead, where methods fail as dt grows), one line per integrator and precision
/// (float32 dashed), the legend beside the chart.
/// `plans` (files of `drift plan --json`) each mark their pick: at the CSV's run of the same
/// integrator, precision and steps (measured), else at the plan's prediction; with its
/// tolerance as a line. Returns what it marked ("tolerance 1e-06: rk4 float64, 400 steps,
/// error 3.1e-07 measured; ..."; "" for no plans).
std::string chart_accuracy(const std::string& csv, const std::string& scene, const std::string& png,
                           bool against_dt = false, const std::vector<std::string>& plans = {}, int width = 1400,
                           int height = 760);

/// From `drift bench histogram --json` (paper Fig. 16): the time of each counting
/// method against the number of cells (log-log).
void chart_histogram(const std::string& json, const std::string& png, int width = 1024, int height = 640);

/// From `drift bench step --json`: the advance's particle-steps/s against N, one line
/// per precision, with `baseline` (particle-steps/s of a reference kernel, 0 = none)
/// as a flat line.
void chart_step(const std::string& json, const std::string& png, double baseline = 0, int width = 1024,
                int height = 640);

/// Any CSV: one or more y columns against an x column, one line per value of the
/// `group` columns (or per y column when there are several). Rows are kept when every
/// `where` entry (COLUMN=VALUE) matches. A non-numeric x is a category: each value met
/// gets a tick of its own, in the order met, and the series are drawn as grouped bars.
/// The CSV is RFC 4180 (quoted fields, LF or CRLF), read with libcsv.
struct CsvChart {
  std::string x;
  std::vector<std::string> y;
  std::vector<std::string> group;
  std::vector<std::string> where;
  std::vector<std::string> rename;  ///< OLD=NEW: a line's name in the legend
  bool log_x = false, log_y = false;
  std::string title, x_label, y_label;
};
/// Returns what it drew: "2 lines (a; b), 6 points", and how many values it left out.
std::string chart_csv(const std::string& csv, const CsvChart& spec, const std::string& png, int width = 1024,
                      int height = 640);

}  // namespace drift::viz
