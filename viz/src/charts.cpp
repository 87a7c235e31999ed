#include "drift/viz/charts.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <vector>

#include <vtkAxis.h>
#include <vtkChartLegend.h>
#include <vtkChartXY.h>
#include <vtkContextActor.h>
#include <vtkContextScene.h>
#include <vtkDoubleArray.h>
#include <vtkNew.h>
#include <vtkPNGWriter.h>
#include <vtkPen.h>
#include <vtkPlot.h>
#include <vtkPlotPoints.h>
#include <vtkRenderWindow.h>
#include <vtkRenderer.h>
#include <vtkStringArray.h>
#include <vtkTable.h>
#include <vtkTextProperty.h>
#include <vtkWindowToImageFilter.h>

#include <csv.h>
#include <nlohmann/json.hpp>

#include "drift/error.hpp"

namespace drift::viz {

namespace {

/// A CSV with a header line: the column names and the rows as strings.
struct Csv {
  std::vector<std::string> names;
  std::vector<std::vector<std::string>> rows;
  int column(const std::string& path, const std::string& name) const {
    const int c = find(name);
    if (c < 0) throw Error("'" + path + "' has no column '" + name + "'", 2);
    return c;
  }
  /// The column's index, or -1 where the file has none.
  int find(const std::string& name) const {
    for (std::size_t i = 0; i < names.size(); ++i)
      if (names[i] == name) return int(i);
    return -1;
  }
};

/// libcsv's callbacks: a field, then the end of a row.
struct CsvReading {
  Csv* csv;
  std::vector<std::string> row;
  bool header = true;
  static void field(void* text, std::size_t n, void* self) {
    static_cast<CsvReading*>(self)->row.emplace_back(static_cast<const char*>(text), n);
  }
  static void end_of_row(int, void* self) {
    auto* r = static_cast<CsvReading*>(self);
    (r->header ? r->csv->names : r->csv->rows.emplace_back()) = std::move(r->row);
    r->header = false;
    r->row.clear();
  }
};

/// RFC 4180 CSV (quoted fields with commas, quotes and line breaks in them; LF or CRLF
/// line ends), read with libcsv. Every row must have the header's number of fields.
Csv read_csv(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error("cannot read '" + path + "'", 2);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  Csv c;
  CsvReading r{&c, {}};
  csv_parser p;
  if (csv_init(&p, CSV_STRICT | CSV_STRICT_FINI | CSV_APPEND_NULL) != 0) throw Error("cannot start libcsv", 3);
  const bool ok = csv_parse(&p, text.data(), text.size(), CsvReading::field, CsvReading::end_of_row, &r) ==
                      text.size() &&
                  csv_fini(&p, CsvReading::field, CsvReading::end_of_row, &r) == 0;
  const std::string why = ok ? "" : csv_strerror(csv_error(&p));
  csv_free(&p);
  if (!ok) throw Error("'" + path + "' is not valid CSV: " + why, 2);
  if (c.names.empty()) throw Error("'" + path + "' is empty", 2);
  for (std::size_t i = 0; i < c.rows.size(); ++i)
    if (c.rows[i].size() != c.names.size())
      throw Error("'" + path + "': row " + std::to_string(i + 1) + " has " + std::to_string(c.rows[i].size()) +
                      " fields, the header " + std::to_string(c.names.size()),
                  2);
  return c;
}

double number(const std::string& s) {
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  return end && *end == '\0' ? v : NAN;
}

vtkSmartPointer<vtkTable> table(const char* xname, const char* yname, const std::vector<double>& x,
                                const std::vector<double>& y) {
  auto t = vtkSmartPointer<vtkTable>::New();
  vtkNew<vtkDoubleArray> xa, ya;
  xa->SetName(xname);
  ya->SetName(yname);
  for (std::size_t i = 0; i < x.size(); ++i) {
    xa->InsertNextValue(x[i]);
    ya->InsertNextValue(y[i]);
  }
  t->AddColumn(xa);
  t->AddColumn(ya);
  return t;
}

/// A chart in a plain off-screen render window: a context actor holding the chart's
/// scene, and no interactor (vtkContextView would make one, and an X interactor is
/// of no use off screen).
struct Canvas {
  vtkNew<vtkRenderWindow> window;
  vtkNew<vtkRenderer> renderer;
  vtkNew<vtkContextActor> actor;
  vtkNew<vtkContextScene> scene;
  vtkNew<vtkChartXY> chart;
  Canvas(int w, int h, const std::string& title) {
    window->SetOffScreenRendering(1);
    window->SetSize(w, h);
    window->AddRenderer(renderer);
    renderer->SetBackground(1, 1, 1);
    actor->SetScene(scene);
    renderer->AddActor(actor);
    scene->SetRenderer(renderer);
    scene->AddItem(chart);
    chart->SetTitle(title);
    chart->GetTitleProperties()->SetFontSize(18);
    chart->SetShowLegend(true);
  }
  void write(const std::string& png) {
    window->Render();
    vtkNew<vtkWindowToImageFilter> grab;
    grab->SetInput(window);
    grab->SetInputBufferTypeToRGB();
    grab->ReadFrontBufferOff();
    grab->Update();
    vtkNew<vtkPNGWriter> w;
    w->SetFileName(png.c_str());
    w->SetInputConnection(grab->GetOutputPort());
    w->Write();
    std::error_code ec;
    if (w->GetErrorCode() != 0 || !std::filesystem::exists(png, ec))
      throw Error("cannot write '" + png + "'", 3);
  }
};

const unsigned char kPalette[][3] = {{31, 119, 180},  {255, 127, 14}, {44, 160, 44},   {214, 39, 40},
                                     {148, 103, 189}, {140, 86, 75},  {227, 119, 194}, {127, 127, 127}};

/// Adds one line through (x, y) sorted by x, so that it joins neighbours, with a marker
/// at each point; returns it for styling.
vtkPlot* add_sorted_line(Canvas& cv, const std::string& name, const char* xname, const std::vector<double>& x,
                         const std::vector<double>& y, int colour) {
  std::vector<std::size_t> idx(x.size());
  for (std::size_t i = 0; i < idx.size(); ++i) idx[i] = i;
  std::sort(idx.begin(), idx.end(), [&](std::size_t a, std::size_t b) { return x[a] < x[b]; });
  std::vector<double> xs, ys;
  for (auto i : idx) {
    xs.push_back(x[i]);
    ys.push_back(y[i]);
  }
  vtkPlot* p = cv.chart->AddPlot(vtkChart::LINE);
  p->SetInputData(table(xname, name.c_str(), xs, ys), 0, 1);
  const unsigned char* c = kPalette[colour % 8];
  p->SetColor(c[0], c[1], c[2], 255);
  p->SetWidth(2.0);
  if (auto* pts = vtkPlotPoints::SafeDownCast(p)) pts->SetMarkerStyle(vtkPlotPoints::CIRCLE);
  return p;
}

}  // namespace

std::string chart_balance(const std::string& csv, const std::string& png, int width, int height) {
  const Csv c = read_csv(csv);
  const int step = c.column(csv, "step"), mm = c.column(csv, "max_over_min"),
            mean = c.column(csv, "max_over_mean"), bal = c.column(csv, "balanced");
  std::vector<double> s1, v1, s2, v2, sb, vb, sa, va;
  const int alive = c.find("alive");  // the particles in the run (balance.csv from 2026-12 on)
  std::size_t infinite = 0;
  double first_mean = NAN, first_min = NAN;  // step 0: the grid before any balance
  double top = 1;                            // the largest value after step 0
  for (const auto& r : c.rows) {
    const double s = number(r[std::size_t(step)]);
    const double a = number(r[std::size_t(mm)]), b = number(r[std::size_t(mean)]);
    if (s == 0) {
      first_mean = b;
      first_min = a;
    }
    if (std::isfinite(a)) {
      s1.push_back(s);
      v1.push_back(a);
      if (s > 0) top = std::max(top, a);
    } else if (std::isinf(a)) {
      ++infinite;  // a rank without particles
    }
    if (alive >= 0 && std::size_t(alive) < r.size()) {
      sa.push_back(s);
      va.push_back(number(r[std::size_t(alive)]));
    }
    if (std::isfinite(b)) {
      s2.push_back(s);
      v2.push_back(b);
      if (s > 0) top = std::max(top, b);
      if (r[std::size_t(bal)] == "1") {
        sb.push_back(s);
        vb.push_back(b);
      }
    }
  }
  if (s2.empty()) throw Error("'" + csv + "' has no rows", 2);
  // What the picture leaves out, said in its title and returned.
  std::vector<std::string> notes;
  char buf[160];
  const double first = std::max(std::isfinite(first_min) ? first_min : 0.0, std::isfinite(first_mean) ? first_mean : 0.0);
  const bool clip = s2.size() > 2 && first > 1.5 * top;  // step 0 would flatten the rest
  if (clip) {
    std::snprintf(buf, sizeof buf, "step 0 (before any balance) off the scale: max/mean %.3g, max/min %.3g", first_mean,
                  first_min);
    notes.push_back(buf);
  }
  if (infinite) {
    std::snprintf(buf, sizeof buf, "max/min infinite at %zu step(s), where a rank holds no particles: not drawn",
                  infinite);
    notes.push_back(buf);
  }
  const bool mark = sb.size() <= 40;  // more markers than that form a solid band
  if (!mark) {
    std::snprintf(buf, sizeof buf, "%zu balances, too many to mark", sb.size());
    notes.push_back(buf);
  }
  std::string title = "load over the ranks (" + std::filesystem::path(csv).filename().string() + ")";
  for (const auto& n : notes) title += "\n" + n;
  Canvas cv(width, height, title);
  const auto add = [&](const std::vector<double>& x, const std::vector<double>& y, const char* name,
                       int colour, int type) {
    if (x.empty()) return;
    vtkPlot* p = cv.chart->AddPlot(type);
    p->SetInputData(table("step", name, x, y), 0, 1);
    p->SetColor(kPalette[colour][0], kPalette[colour][1], kPalette[colour][2], 255);
    p->SetWidth(2.0);
    if (auto* pts = vtkPlotPoints::SafeDownCast(p)) pts->SetMarkerSize(7);
  };
  add(s1, v1, "max/min", 0, vtkChart::LINE);
  add(s2, v2, "max/mean", 1, vtkChart::LINE);
  if (mark) add(sb, vb, "balanced", 3, vtkChart::POINTS);
  // Particles that come and go: their count on the right axis, where it changes.
  if (!va.empty() && *std::min_element(va.begin(), va.end()) != *std::max_element(va.begin(), va.end())) {
    vtkPlot* p = cv.chart->AddPlot(vtkChart::LINE);
    p->SetInputData(table("step", "particles in the run", sa, va), 0, 1);
    p->SetColor(kPalette[2][0], kPalette[2][1], kPalette[2][2], 255);
    p->SetWidth(2.0);
    cv.chart->SetPlotCorner(p, 1);
    vtkAxis* right = cv.chart->GetAxis(vtkAxis::RIGHT);
    right->SetTitle("particles in the run");
    right->SetBehavior(vtkAxis::FIXED);
    right->SetRange(0, 1.05 * *std::max_element(va.begin(), va.end()));
  }
  cv.chart->GetAxis(vtkAxis::BOTTOM)->SetTitle("step");
  vtkAxis* y = cv.chart->GetAxis(vtkAxis::LEFT);
  y->SetTitle("particles per rank: ratio");
  // A log scale where the ratios span a decade or more; below, a log axis has no ticks
  // to label between 1 and 10.
  const double shown = clip ? top : std::max(top, first);
  y->SetLogScale(shown > 10);
  if (clip || shown <= 10) {
    y->SetBehavior(vtkAxis::FIXED);
    // the ratios are 1 or more; a run on one rank has them all 1, and an empty range
    // makes VTK's axis fail (vtkMath::Jacobi warnings)
    const double pad = std::max(0.04 * (shown - 1), 0.02);
    y->SetRange(shown > 10 ? 0.95 : 1 - pad, shown > 10 ? shown * 1.15 : shown + pad);
  }
  cv.chart->GetLegend()->SetHorizontalAlignment(vtkChartLegend::RIGHT);
  cv.chart->GetLegend()->SetVerticalAlignment(vtkChartLegend::TOP);
  cv.write(png);
  std::string summary;
  for (const auto& n : notes) summary += (summary.empty() ? "" : "; ") + n;
  return summary;
}

namespace {
nlohmann::json read_json(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw Error("cannot read '" + path + "'", 2);
  try {
    return nlohmann::json::parse(in);
  } catch (const std::exception& e) {
    throw Error("'" + path + "' is not JSON: " + e.what(), 2);
  }
}

std::string short_number(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3g", v);
  return b;
}

/// A plan's pick where the chart draws it: the CSV's run of the same integrator, precision
/// and steps (measured), or, without one, the plan's own prediction.
struct Pick {
  std::string label;
  double x = 0, y = 0, tolerance = 0;
  bool measured = false;
};
}  // namespace

std::string chart_accuracy(const std::string& csv, const std::string& scene, const std::string& png,
                           bool against_dt, const std::vector<std::string>& plans, int width, int height) {
  const Csv c = read_csv(csv);
  const int sc = c.column(csv, "scene"), in = c.column(csv, "integrator"), pr = c.column(csv, "precision"),
            secs = c.column(csv, "seconds"), np = c.column(csv, "particles"), dt = c.column(csv, "dt"),
            err = c.column(csv, "max_error"), be = c.column(csv, "backend");
  // The cost of a run: its wall time per particle over the whole span (what a user waits
  // for), or its dt.
  const auto x_of = [&](const std::vector<std::string>& r) {
    return against_dt ? number(r[std::size_t(dt)]) : number(r[std::size_t(secs)]) / number(r[std::size_t(np)]);
  };
  std::map<std::string, std::pair<std::vector<double>, std::vector<double>>> series;
  std::vector<std::string> order;
  std::string backend;
  for (const auto& r : c.rows) {
    if (int(r.size()) < int(c.names.size()) || r[std::size_t(sc)] != scene) continue;
    const double x = x_of(r), y = number(r[std::size_t(err)]);
    if (!(x > 0) || !(y > 0) || !std::isfinite(y)) continue;  // log axes
    const std::string key = r[std::size_t(in)] + " " + r[std::size_t(pr)];
    if (!series.count(key)) order.push_back(key);
    series[key].first.push_back(x);
    series[key].second.push_back(y);
    backend = r[std::size_t(be)];
  }
  if (order.empty()) throw Error("'" + csv + "' has no rows for scene '" + scene + "'", 2);
  // The plans' picks on the chart, and what the summary says of each.
  const int st = c.column(csv, "steps");
  std::vector<Pick> picks;
  std::string summary;
  double x_lo = HUGE_VAL, x_hi = 0;
  for (const auto& [key, xy] : series)
    for (double x : xy.first) {
      x_lo = std::min(x_lo, x);
      x_hi = std::max(x_hi, x);
    }
  for (const auto& path : plans) {
    const nlohmann::json j = read_json(path);
    const auto need = [&](const nlohmann::json& o, const char* k) -> const nlohmann::json& {
      if (!o.is_object() || !o.contains(k)) throw Error("'" + path + "' is not drift plan --json output: no '" + k + "'", 2);
      return o[k];
    };
    const double tol = need(j, "tolerance").get<double>();
    const nlohmann::json& rec = need(j, "recommended");
    std::string said = "tolerance " + short_number(tol) + ": ";
    if (rec.is_null()) {
      summary += (summary.empty() ? "" : "; ") + said + "no pick (" + path + ")";
      continue;
    }
    Pick k;
    k.tolerance = tol;
    const std::string integ = need(rec, "integrator").get<std::string>(), prec = need(rec, "precision").get<std::string>();
    const std::int64_t steps = need(rec, "steps").get<std::int64_t>();
    const double dt_pick = need(rec, "dt").get<double>();
    for (const auto& r : c.rows) {
      if (int(r.size()) < int(c.names.size()) || r[std::size_t(sc)] != scene) continue;
      if (r[std::size_t(in)] != integ || r[std::size_t(pr)] != prec || number(r[std::size_t(st)]) != double(steps))
        continue;
      k.x = x_of(r);
      k.y = number(r[std::size_t(err)]);
      k.measured = k.x > 0 && k.y > 0 && std::isfinite(k.y);
      if (k.measured) break;
    }
    if (!k.measured) {  // the plan's prediction: its error, and its time per particle
      const double n = need(j, "particles").get<double>();
      k.x = against_dt ? dt_pick : need(rec, "predicted_seconds").get<double>() / n;
      k.y = need(rec, "predicted_error").get<double>();
    }
    k.label = "plan, tolerance " + short_number(tol) + ": " + integ + " " + prec + ", " + std::to_string(steps) +
              " steps" + (k.measured ? "" : " (predicted)");
    said += integ + " " + prec + ", " + std::to_string(steps) + " steps, error " + short_number(k.y) +
            (k.measured ? " measured" : " predicted");
    summary += (summary.empty() ? "" : "; ") + said;
    picks.push_back(k);
  }
  Canvas cv(width, height,
            (against_dt ? "error against dt: " : "work against precision: ") + scene + " (" + backend + ")");
  // Colour by integrator (by precision when there is one integrator); the line says
  // the precision: solid float64, dashed float32, dash-dot +fast, dotted +kahan.
  std::map<std::string, int> integrators;
  for (const auto& key : order) integrators.emplace(key.substr(0, key.find(' ')), 0);
  std::map<std::string, int> colours;
  for (const auto& key : order) {
    const std::string integrator = key.substr(0, key.find(' '));
    const std::string by = integrators.size() > 1 ? integrator : key;
    if (!colours.count(by)) colours[by] = int(colours.size()) % 8;
    const int k = colours[by];
    auto& [x, y] = series[key];
    // The legend's swatches are solid whatever the line: the line style is in the label,
    // and the marker differs by precision too.
    const bool kahan = key.find("+kahan") != std::string::npos, fast = key.find("+fast") != std::string::npos,
               f32 = key.find("float32") != std::string::npos;
    const std::string label = key + (kahan ? " (dotted)" : fast ? " (dash-dot)" : f32 ? " (dashed)" : "");
    vtkPlot* p = add_sorted_line(cv, label, against_dt ? "dt" : "s per particle", x, y, k);
    auto* pts = vtkPlotPoints::SafeDownCast(p);
    if (kahan) {
      p->GetPen()->SetLineType(vtkPen::DOT_LINE);
      if (pts) pts->SetMarkerStyle(vtkPlotPoints::CROSS);
    } else if (fast) {
      p->GetPen()->SetLineType(vtkPen::DASH_DOT_LINE);
      if (pts) pts->SetMarkerStyle(vtkPlotPoints::DIAMOND);
    } else if (f32) {
      p->GetPen()->SetLineType(vtkPen::DASH_LINE);
      if (pts) pts->SetMarkerStyle(vtkPlotPoints::SQUARE);
    }
  }
  // Each pick a large black marker (a plus where it is the plan's prediction), its
  // tolerance a thin grey line across the chart: the pick is the leftmost point below it.
  for (const Pick& k : picks) {
    vtkPlot* line = cv.chart->AddPlot(vtkChart::LINE);
    line->SetInputData(table("x", ("tolerance " + short_number(k.tolerance)).c_str(), {x_lo, x_hi},
                             {k.tolerance, k.tolerance}),
                       0, 1);
    line->SetColor(120, 120, 120, 255);
    line->SetWidth(1.0);
    line->GetPen()->SetLineType(vtkPen::DASH_LINE);
    line->SetLegendVisibility(false);
    vtkPlot* p = cv.chart->AddPlot(vtkChart::POINTS);
    p->SetInputData(table("x", k.label.c_str(), {k.x}, {k.y}), 0, 1);
    p->SetColor(0, 0, 0, 255);
    p->SetWidth(3.0);
    if (auto* pts = vtkPlotPoints::SafeDownCast(p)) {
      pts->SetMarkerStyle(k.measured ? vtkPlotPoints::DIAMOND : vtkPlotPoints::PLUS);
      pts->SetMarkerSize(16);
    }
  }
  // The legend beside the chart, where it hides no line or pick.
  cv.chart->GetLegend()->SetInline(false);
  cv.chart->GetLegend()->SetVerticalAlignment(vtkChartLegend::CENTER);
  cv.chart->GetLegend()->SetHorizontalAlignment(vtkChartLegend::RIGHT);
  cv.chart->GetAxis(vtkAxis::BOTTOM)->SetTitle(against_dt ? "dt" : "wall time per particle over the run (s)");
  cv.chart->GetAxis(vtkAxis::BOTTOM)->SetLogScale(true);
  cv.chart->GetAxis(vtkAxis::LEFT)->SetTitle("largest position error");
  cv.chart->GetAxis(vtkAxis::LEFT)->SetLogScale(true);
  cv.write(png);
  return summary;
}

namespace {

/// One line per key, in the order met.
void add_lines(Canvas& cv, std::map<std::string, std::pair<std::vector<double>, std::vector<double>>>& lines,
               const std::vector<std::string>& order, const char* xname) {
  int k = 0;
  for (const auto& key : order) add_sorted_line(cv, key, xname, lines[key].first, lines[key].second, k++);
}
}  // namespace

void chart_histogram(const std::string& json, const std::string& png, int width, int height) {
  const nlohmann::json j = read_json(json);
  std::map<std::string, std::pair<std::vector<double>, std::vector<double>>> lines;
  std::vector<std::string> order;
  for (const auto& r : j.value("results", nlohmann::json::array())) {
    const std::string m = r.value("method", "");
    if (!lines.count(m)) order.push_back(m);
    lines[m].first.push_back(r.value("cells", 0.0));
    lines[m].second.push_back(r.value("seconds", 0.0) * 1e3);
  }
  if (order.empty()) throw Error("'" + json + "' has no histogram results", 2);
  Canvas cv(width, height,
            "counting " + std::to_string(j.value("particles", 0ULL)) + " particles into cells (" +
                j.value("device", std::string("?")) + ")");
  add_lines(cv, lines, order, "cells");
  cv.chart->GetAxis(vtkAxis::BOTTOM)->SetTitle("cells");
  cv.chart->GetAxis(vtkAxis::BOTTOM)->SetLogScale(true);
  cv.chart->GetAxis(vtkAxis::LEFT)->SetTitle("ms");
  cv.chart->GetAxis(vtkAxis::LEFT)->SetLogScale(true);
  cv.write(png);
}

void chart_step(const std::string& json, const std::string& png, double baseline, int width, int height) {
  const nlohmann::json j = read_json(json);
  std::map<std::string, std::pair<std::vector<double>, std::vector<double>>> lines;
  std::vector<std::string> order;
  double lo = 1e300, hi = 0;
  for (const auto& r : j.value("results", nlohmann::json::array())) {
    const std::string p = r.value("precision", "");
    if (!lines.count(p)) order.push_back(p);
    const double n = r.value("particles", 0.0);
    lines[p].first.push_back(n);
    lines[p].second.push_back(r.value("advance_particle_steps_per_second", 0.0));
    lo = std::min(lo, n);
    hi = std::max(hi, n);
  }
  if (order.empty()) throw Error("'" + json + "' has no step results", 2);
  if (baseline > 0) {
    order.push_back("reference kernel");
    lines["reference kernel"] = {{lo, hi}, {baseline, baseline}};
  }
  Canvas cv(width, height,
            "RK4 vortex advance, " + std::to_string(j.value("steps_per_launch", 1)) +
                " step(s) per launch (" + j.value("device", std::string("?")) + ")");
  add_lines(cv, lines, order, "particles");
  cv.chart->GetAxis(vtkAxis::BOTTOM)->SetTitle("particles");
  cv.chart->GetAxis(vtkAxis::BOTTOM)->SetLogScale(true);
  cv.chart->GetAxis(vtkAxis::LEFT)->SetTitle("particle-steps per second");
  cv.write(png);
}

std::string chart_csv(const std::string& csv, const CsvChart& spec, const std::string& png, int width,
                      int height) {
  const Csv c = read_csv(csv);
  if (spec.y.empty()) throw Error("drift chart csv: name at least one --y column", 2);
  const int xc = c.column(csv, spec.x);
  std::vector<int> yc, gc;
  for (const auto& n : spec.y) yc.push_back(c.column(csv, n));
  for (const auto& n : spec.group) gc.push_back(c.column(csv, n));
  std::vector<std::pair<int, std::string>> filters;
  for (const auto& w : spec.where) {
    const auto eq = w.find('=');
    if (eq == std::string::npos)
      throw Error("drift chart csv: --where wants COLUMN=VALUE, not '" + w + "'", 2);
    filters.emplace_back(c.column(csv, w.substr(0, eq)), w.substr(eq + 1));
  }
  std::map<std::string, std::string> renames;
  for (const auto& r : spec.rename) {
    const auto eq = r.find('=');
    if (eq == std::string::npos || eq == 0)
      throw Error("drift chart csv: --rename wants OLD=NEW, not '" + r + "'", 2);
    renames[r.substr(0, eq)] = r.substr(eq + 1);
  }
  // A category axis when some x is not a number.
  bool categorical = false;
  for (const auto& r : c.rows)
    if (int(r.size()) > xc && !std::isfinite(number(r[std::size_t(xc)]))) categorical = true;
  std::vector<std::string> categories;
  std::map<std::string, std::pair<std::vector<double>, std::vector<double>>> lines;
  std::vector<std::string> order;
  std::size_t left_out = 0, points = 0;
  for (const auto& r : c.rows) {
    bool keep = true;
    for (const auto& [col, values] : filters) {  // VALUE may list alternatives: a|b
      bool any = false;
      std::stringstream ss(values);
      for (std::string v; std::getline(ss, v, '|');) any = any || r[std::size_t(col)] == v;
      keep = keep && any;
    }
    if (!keep) continue;
    double x = 0;
    if (categorical) {
      const std::string& v = r[std::size_t(xc)];
      auto it = std::find(categories.begin(), categories.end(), v);
      if (it == categories.end()) it = categories.insert(categories.end(), v);
      x = double(it - categories.begin());
    } else {
      x = number(r[std::size_t(xc)]);
    }
    std::string base;
    for (int g : gc) base += (base.empty() ? "" : " ") + r[std::size_t(g)];
    for (std::size_t k = 0; k < yc.size(); ++k) {
      const double y = number(r[std::size_t(yc[k])]);
      if (!std::isfinite(x) || !std::isfinite(y) || (spec.log_x && !(x > 0)) || (spec.log_y && !(y > 0))) {
        ++left_out;  // not a finite number, or not > 0 on a log axis
        continue;
      }
      ++points;
      std::string key = yc.size() > 1 || base.empty() ? (base.empty() ? spec.y[k] : base + " " + spec.y[k]) : base;
      if (const auto it = renames.find(key); it != renames.end()) key = it->second;
      if (!lines.count(key)) order.push_back(key);
      lines[key].first.push_back(x);
      lines[key].second.push_back(y);
    }
  }
  if (order.empty()) throw Error("'" + csv + "' has no rows to draw", 2);
  Canvas cv(width, height, spec.title.empty() ? std::filesystem::path(csv).filename().string() : spec.title);
  double lo_y = HUGE_VAL, hi_y = 0;
  for (const auto& key : order)
    for (double v : lines[key].second) {
      lo_y = std::min(lo_y, v);
      hi_y = std::max(hi_y, v);
    }
  const double log_base = spec.log_y ? std::log10(lo_y) - 0.3 : 0.0;
  int k = 0;
  for (const auto& key : order) {
    if (categorical) {
      // Grouped bars: a bar per series in each category, side by side. VTK draws bars on
      // a log axis from 1, so a log scale is drawn by hand: the bars' heights are
      // log10(value) above a base below the smallest value, the ticks name the decades.
      std::vector<double> ys = lines[key].second;
      if (spec.log_y)
        for (double& v : ys) v = std::log10(v) - log_base;
      vtkPlot* p = cv.chart->AddPlot(vtkChart::BAR);
      p->SetInputData(table(spec.x.c_str(), key.c_str(), lines[key].first, ys), 0, 1);
      const unsigned char* col = kPalette[k++ % 8];
      p->SetColor(col[0], col[1], col[2], 255);
    } else {
      add_sorted_line(cv, key, spec.x.c_str(), lines[key].first, lines[key].second, k++);
    }
  }
  vtkAxis* xa = cv.chart->GetAxis(vtkAxis::BOTTOM);
  if (categorical) {
    vtkNew<vtkDoubleArray> at;
    vtkNew<vtkStringArray> names;
    for (std::size_t i = 0; i < categories.size(); ++i) {
      at->InsertNextValue(double(i));
      names->InsertNextValue(categories[i]);
    }
    xa->SetCustomTickPositions(at, names);
    xa->SetBehavior(vtkAxis::FIXED);
    xa->SetRange(-0.5, double(categories.size()) - 0.5);
  }
  xa->SetTitle(spec.x_label.empty() ? spec.x : spec.x_label);
  vtkAxis* ya = cv.chart->GetAxis(vtkAxis::LEFT);
  ya->SetTitle(spec.y_label.empty() ? (spec.y.size() == 1 ? spec.y[0] : std::string()) : spec.y_label);
  // Log axes get the data's range with a margin (VTK's automatic log range can cut it).
  const auto fit_log = [&](vtkAxis* axis, bool use_x) {
    double lo = HUGE_VAL, hi = 0;
    for (const auto& key : order)
      for (double v : use_x ? lines[key].first : lines[key].second) {
        lo = std::min(lo, v);
        hi = std::max(hi, v);
      }
    axis->SetLogScale(true);
    axis->SetBehavior(vtkAxis::FIXED);
    axis->SetUnscaledRange(lo / 1.3, hi * 1.3);
  };
  if (spec.log_x && !categorical) fit_log(xa, true);
  if (spec.log_y && categorical) {
    vtkNew<vtkDoubleArray> at;
    vtkNew<vtkStringArray> labels;
    for (int d = int(std::ceil(log_base)); d <= int(std::ceil(std::log10(hi_y))); ++d)
      for (const double m : {1.0, 2.0, 5.0}) {
        const double v = m * std::pow(10.0, d);
        if (std::log10(v) < log_base || v > hi_y * 1.5) continue;
        char buf[32];
        std::snprintf(buf, sizeof buf, "%g", v);
        at->InsertNextValue(std::log10(v) - log_base);
        labels->InsertNextValue(buf);
      }
    ya->SetCustomTickPositions(at, labels);
    ya->SetBehavior(vtkAxis::FIXED);
    ya->SetRange(0, std::log10(hi_y) - log_base + 0.15);
  } else if (spec.log_y) {
    fit_log(ya, false);
  }
  cv.write(png);
  std::string names;
  for (const auto& key : order) names += (names.empty() ? "" : "; ") + key;
  std::string summary = std::to_string(order.size()) + (order.size() == 1 ? " line" : " lines") + " (" + names +
                        "), " + std::to_string(points) + " points";
  if (left_out)
    summary += ", " + std::to_string(left_out) + " values left out (not finite" +
               (spec.log_x || spec.log_y ? ", or not > 0 on a log axis)" : ")");
  return summary;
}

}  // namespace drift::viz
