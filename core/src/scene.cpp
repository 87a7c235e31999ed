// Scene parsing and validation: one table of keys (KeyRule, scene_keys.hpp) drives the
// parsing, the error messages, the resolved config.toml and `drift info --keys`; the rules
// that tie keys together are checked here, after every key has been read.
#include "drift/scene.hpp"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <filesystem>
#include <cstdio>
#include <cstring>
#include <functional>
#include <limits>
#include <map>
#include <sstream>

#include "drift/attributes.hpp"
#include "drift/error.hpp"
#include "drift/integrators.hpp"
#include "scene_keys.hpp"

namespace drift {

const char* to_string(Precision p) {
  return p == Precision::float64 ? "float64" : "float32";
}
const char* to_string(Boundary b) {
  return b == Boundary::periodic ? "periodic" : b == Boundary::open ? "open" : "closed";
}
const char* to_string(Distribution d) {
  return d == Distribution::uniform ? "uniform" : d == Distribution::gaussian ? "gaussian" : "lattice";
}
const char* to_string(DefragMode m) {
  return m == DefragMode::compact ? "compact" : m == DefragMode::interval ? "interval" : "auto";
}
const char* to_string(MemoryOrder o) {
  return o == MemoryOrder::cells ? "cells" : o == MemoryOrder::slots ? "slots" : "auto";
}
const char* to_string(GpuAwareMpi g) {
  return g == GpuAwareMpi::auto_ ? "auto" : g == GpuAwareMpi::on ? "on" : "off";
}
const char* to_string(NodeCopy c) {
  return c == NodeCopy::auto_ ? "auto" : c == NodeCopy::on ? "on" : "off";
}
const char* to_string(Overlap o) { return o == Overlap::auto_ ? "auto" : o == Overlap::on ? "on" : "off"; }

const char* to_string(BalanceMode m) {
  return m == BalanceMode::off         ? "off"
         : m == BalanceMode::every     ? "every"
         : m == BalanceMode::threshold ? "threshold"
                                       : "auto";
}

const char* to_string(Compensation c) {
  return c == Compensation::kahan ? "kahan" : c == Compensation::off ? "off" : "auto";
}

const char* to_string(HistogramMethod m) {
  return m == HistogramMethod::atomic      ? "atomic"
         : m == HistogramMethod::reduction ? "reduction"
                                           : "privatized";
}

const char* to_string(BalanceWeight w) {
  return w == BalanceWeight::time ? "time" : "count";
}

using namespace scene_keys;

Scene parse_scene(const std::string& text, const std::string& source,
                  const std::vector<std::string>& overrides) {
  toml::table root;
  try {
    root = toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    const auto& b = e.source().begin;
    throw Error(source + ":" + std::to_string(b.line) + ":" + std::to_string(b.column) +
                ": malformed TOML: " + std::string(e.description()));
  }
  for (const auto& o : overrides) {
    const auto eq = o.find('=');
    if (eq == std::string::npos || eq == 0) throw Error("--set '" + o + "': expected key=value");
    const std::string key = o.substr(0, eq);
    if (!find_rule(key))
      throw Error("--set '" + o + "': unknown key '" + key + "' (" + known_under(key) + ")");
    const toml::table holder = parse_override_value(o.substr(eq + 1));
    // Replace whatever the file had at this path, creating tables on the way.
    toml::table* t = &root;
    std::size_t start = 0;
    for (std::size_t dot; (dot = key.find('.', start)) != std::string::npos; start = dot + 1) {
      const std::string part = key.substr(start, dot - start);
      auto* existing = t->get(part);
      if (!existing || !existing->is_table()) t->insert_or_assign(part, toml::table{});
      t = t->get(part)->as_table();
    }
    holder.get("v")->visit([&](auto&& v) { t->insert_or_assign(key.substr(start), v); });
  }

  Scene s;
  s.source = source;
  {
    auto slash = source.find_last_of('/');
    std::string stem = slash == std::string::npos ? source : source.substr(slash + 1);
    if (auto dot = stem.rfind('.'); dot != std::string::npos && dot > 0) stem = stem.substr(0, dot);
    s.name = stem.empty() ? "scene" : stem;
  }
  s.initial.region_lo_x = std::numeric_limits<double>::quiet_NaN();  // default: the domain
  s.initial.region_hi_x = std::numeric_limits<double>::quiet_NaN();

  std::vector<std::pair<std::string, const toml::node*>> leaves;
  collect_leaves(root, "", leaves);
  for (const auto& [path, node] : leaves) {
    const KeyRule* rule = find_rule(path);
    if (!rule) throw Error(source + ": unknown key '" + path + "' (" + known_under(path) + ")");
    try {
      rule->apply(*node, s);
    } catch (const BadValue& bad) {
      throw Error(source + ": key '" + path + "' must be " + bad.what + " (got " + show(*node) + ")");
    } catch (const BadPart& bad) {
      throw Error(source + ": key '" + bad.key + "' must be " + bad.what + " (got " + bad.got + ")");
    }
  }

  // Rules that tie keys together.
  if (s.grid_field.u.empty() != s.grid_field.v.empty())
    throw Error(source + ": keys 'field.u' and 'field.v' name the grid's scalar arrays together: give both names " +
                "or neither (got " + (s.grid_field.u.empty() ? "field.v = \"" + s.grid_field.v : "field.u = \"" + s.grid_field.u) +
                "\" alone)");
  if (!s.grid_field.u.empty() && s.field_type != kGridFieldType)
    throw Error(source + ": keys 'field.u' and 'field.v' are array names only for field.type = \"grid\" (field.type = \"" +
                s.field_type + "\" takes numbers)");
  if (s.grid_field.vector.empty())
    throw Error(source + ": key 'field.vector' must be an array name (a non-empty string)");
  // A grid's file is found beside the scene file that names it.
  if (!s.grid_field.file.empty()) {
    namespace fs = std::filesystem;
    const fs::path file(s.grid_field.file);
    std::error_code ec;
    if (file.is_relative() && fs::is_regular_file(source, ec))
      s.grid_field.file = fs::absolute(fs::path(source).parent_path() / file, ec).lexically_normal().string();
  }
  if (!(s.lo_x < s.hi_x) || !(s.lo_y < s.hi_y))
    throw Error(source + ": keys 'domain.lo' and 'domain.hi' must satisfy lo < hi on both axes");
  if (!std::isfinite(s.hi_x - s.lo_x) || !std::isfinite(s.hi_y - s.lo_y))
    throw Error(source + ": keys 'domain.lo' and 'domain.hi' must span a box of finite width and height (got " +
                show_number(s.hi_x - s.lo_x) + " x " + show_number(s.hi_y - s.lo_y) + ")");
  if (s.initial.kind == Distribution::gaussian &&
      !(s.initial.mean_x >= s.lo_x && s.initial.mean_x <= s.hi_x && s.initial.mean_y >= s.lo_y &&
        s.initial.mean_y <= s.hi_y))
    throw Error(source + ": key 'particles.mean' must lie inside the domain for a gaussian distribution (got [" +
                show_number(s.initial.mean_x) + ", " + show_number(s.initial.mean_y) + "])");
  if (std::isnan(s.initial.region_lo_x)) {
    s.initial.region_lo_x = s.lo_x;
    s.initial.region_lo_y = s.lo_y;
  }
  if (std::isnan(s.initial.region_hi_x)) {
    s.initial.region_hi_x = s.hi_x;
    s.initial.region_hi_y = s.hi_y;
  }
  const auto& in = s.initial;
  if (!(in.region_lo_x < in.region_hi_x && in.region_lo_y < in.region_hi_y && in.region_lo_x >= s.lo_x &&
        in.region_lo_y >= s.lo_y && in.region_hi_x <= s.hi_x && in.region_hi_y <= s.hi_y))
    throw Error(source +
                ": keys 'particles.region_lo' and 'particles.region_hi' must span a "
                "non-empty rectangle inside the domain");
  // An axis's cuts: strictly inside the box, and as many cells as its count key says.
  const auto check_cuts = [&](const std::vector<double>& cuts, double lo, double hi, const char* axis,
                              const char* count_key, int count, const char* cells) {
    const std::string key = std::string("decomposition.") + axis + "_cuts";
    for (double c : cuts)
      if (!(lo < c && c < hi))
        throw Error(source + ": key '" + key + "' must lie strictly inside the domain on " + axis + " (got " +
                    show(toml::value<double>(c)) + ")");
    if (!cuts.empty() && count > 0 && count != int(cuts.size()) + 1)
      throw Error(source + ": key '" + count_key + "' = " + std::to_string(count) + " does not match the " +
                  std::to_string(cuts.size() + 1) + " " + cells + " of '" + key + "'");
  };
  check_cuts(s.x_cuts, s.lo_x, s.hi_x, "x", "decomposition.px", s.px, "columns");
  check_cuts(s.y_cuts, s.lo_y, s.hi_y, "y", "decomposition.py", s.py, "rows");
  if (s.checkpoint_dir.empty())
    throw Error(source + ": key 'checkpoint.dir' must be a non-empty directory name (a string)");
  if (s.balance.weight == BalanceWeight::time &&
      (s.balance.mode == BalanceMode::threshold || s.balance.mode == BalanceMode::auto_))
    throw Error(source + ": key 'balance.weight' = \"time\" needs balance.mode = \"every\" or \"off\" (the " +
                to_string(s.balance.mode) +
                " trigger judges particle counts, which a work balance leaves unequal)");
  if (s.overlap == Overlap::on &&
      (s.balance.mode == BalanceMode::threshold || s.balance.mode == BalanceMode::auto_))
    throw Error(source + ": key 'migration.overlap' = \"on\" needs balance.mode = \"every\" or \"off\" (the " +
                to_string(s.balance.mode) + " trigger reads each step's load before the next step starts)");
  if (s.initial.count == 0 && s.releases.empty())
    throw Error(source + ": key 'particles.count' must be an integer >= 1 (got 0): a run starts empty only with a [[release]] "
                "table");
  // User attributes: names apart from the outputs' other columns, and room for their columns.
  for (std::size_t i = 0; i < s.user_attributes.size(); ++i) {
    const std::string& name = s.user_attributes[i].name;
    const std::string key = "attribute[" + std::to_string(i + 1) + "].name";
    const auto& builtin = builtin_attributes();
    if (name == "id" || name == "x" || name == "y" || std::find(builtin.begin(), builtin.end(), name) != builtin.end())
      throw Error(source + ": key '" + key + "' must differ from id, x, y and the built-in attributes \"" +
                  join(builtin, "\", \"") + "\" (got \"" + name + "\")");
    for (std::size_t j = 0; j < i; ++j)
      if (s.user_attributes[j].name == name)
        throw Error(source + ": key '" + key + "' must differ from the other attributes' names (got \"" + name +
                    "\", also attribute[" + std::to_string(j + 1) + "].name)");
  }
  if (!s.viz_color_by.empty()) {
    const std::vector<std::string> names = output_attributes(s);
    if (std::find(names.begin(), names.end(), s.viz_color_by) == names.end())
      throw Error(source + ": key 'viz.color_by' must name an attribute of the run (" +
                  (names.empty() ? std::string("it has none: list one in particles.attributes or an [[attribute]]")
                                 : "\"" + join(names, "\", \"") + "\"") +
                  ") (got \"" + s.viz_color_by + "\")");
  }
  if (carried_layout(s).count() > kMaxCarriedColumns)
    throw Error(source + ": key 'attribute' must leave at most " + std::to_string(kMaxCarriedColumns) +
                " carried columns (got " + std::to_string(carried_layout(s).count()) + ": " +
                join(carried_layout(s).names, ", ") + ")");
  // Each release: inside the domain, in the run's time, resolved to its steps.
  for (std::size_t i = 0; i < s.releases.size(); ++i) {
    ReleaseSpec& r = s.releases[i];
    const std::string at = "release[" + std::to_string(i + 1) + "]";
    const bool periodic = s.boundary == Boundary::periodic;
    const auto inside = [&](double x, double y) {
      return x >= s.lo_x && y >= s.lo_y && (periodic ? x < s.hi_x && y < s.hi_y : x <= s.hi_x && y <= s.hi_y);
    };
    const char* first = r.shape == ReleaseShape::point ? ".at" : r.shape == ReleaseShape::segment ? ".from" : ".lo";
    const char* second = r.shape == ReleaseShape::segment ? ".to" : ".hi";
    const std::string box = "the domain [" + short_number(s.lo_x) + ", " + short_number(s.hi_x) + "] x [" +
                            short_number(s.lo_y) + ", " + short_number(s.hi_y) + "]";
    if (!inside(r.x0, r.y0))
      throw Error(source + ": key '" + at + first + "' must lie inside " + box + " (got [" + short_number(r.x0) +
                  ", " + short_number(r.y0) + "])");
    if (r.shape != ReleaseShape::point && !inside(r.x1, r.y1))
      throw Error(source + ": key '" + at + second + "' must lie inside " + box + " (got [" + short_number(r.x1) +
                  ", " + short_number(r.y1) + "])");
    const double end = s.t0 + double(s.steps) * s.dt;
    if (std::isnan(r.start)) r.start = s.t0;
    const std::string run = "the run's time [" + short_number(s.t0) + ", " + short_number(end) + "]";
    if (!(r.start >= s.t0 && r.start <= end))
      throw Error(source + ": key '" + at + ".start' must lie in " + run + " (got " + short_number(r.start) + ")");
    if (!(r.stop >= r.start))
      throw Error(source + ": key '" + at + ".stop' must be at or after its start " + short_number(r.start) +
                  " (got " + short_number(r.stop) + ")");
    // The steps: the first at or after start, the last at or before stop (to rounding).
    r.first_step = std::int64_t(std::ceil((r.start - s.t0) / s.dt - 1e-9));
    if (r.first_step < 0) r.first_step = 0;
    r.last_step = std::isfinite(r.stop) ? std::int64_t(std::floor((r.stop - s.t0) / s.dt + 1e-9))
                                        : std::numeric_limits<std::int64_t>::max();
  }
  s.initial.box_lo_x = s.lo_x;
  s.initial.box_lo_y = s.lo_y;
  s.initial.box_hi_x = s.hi_x;
  s.initial.box_hi_y = s.hi_y;
  return s;
}

std::string read_scene_file(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) throw Error("cannot read scene file '" + path + "': " + std::strerror(errno));
  std::string text;
  char buf[65536];
  // At most one byte past the limit: /dev/zero or a wrong file must not fill the memory.
  for (std::size_t n; text.size() <= kMaxSceneBytes && (n = std::fread(buf, 1, sizeof buf, f)) > 0;)
    text.append(buf, n);
  const int err = std::ferror(f) ? errno : 0;
  std::fclose(f);
  if (err) throw Error("cannot read scene file '" + path + "': " + std::strerror(err));
  if (text.size() > kMaxSceneBytes)
    throw Error("scene file '" + path + "' is larger than " + std::to_string(kMaxSceneBytes >> 20) +
                " MiB: a scene is a short TOML file");
  // Only blanks and comments: no key at all, which would run on every default unasked.
  bool any = false;
  for (std::size_t i = 0; i < text.size() && !any;) {
    const char c = text[i];
    if (c == '#') {
      const std::size_t nl = text.find('\n', i);
      i = nl == std::string::npos ? text.size() : nl + 1;
    } else if (c == ' ' || c == '\t' || c == '\r' || c == '\n') {
      ++i;
    } else {
      any = true;
    }
  }
  if (!any)
    throw Error("scene file '" + path + "' holds no keys (`drift info --keys` lists them; a scene of defaults "
                "needs one key, e.g. particles.count = 4096)");
  return text;
}

Scene load_scene(const std::string& path, const std::vector<std::string>& overrides) {
  return parse_scene(read_scene_file(path), path, overrides);
}

namespace {
std::string toml_double(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char b[40];
  std::snprintf(b, sizeof b, "%.17g", v);
  std::string t = b;
  if (t.find_first_of(".eE") == std::string::npos) t += ".0";
  return t;
}
}  // namespace

SceneBuilder& SceneBuilder::put(const std::string& key, std::string value) {
  for (auto& e : entries_)
    if (e.first == key) {
      e.second = std::move(value);
      return *this;
    }
  entries_.emplace_back(key, std::move(value));
  return *this;
}
SceneBuilder& SceneBuilder::set(const std::string& key, double value) { return put(key, toml_double(value)); }
SceneBuilder& SceneBuilder::set(const std::string& key, long long value) { return put(key, std::to_string(value)); }
SceneBuilder& SceneBuilder::set(const std::string& key, bool value) { return put(key, value ? "true" : "false"); }
SceneBuilder& SceneBuilder::set(const std::string& key, const std::string& value) {
  std::ostringstream os;
  os << toml::value<std::string>(value);
  return put(key, os.str());
}
SceneBuilder& SceneBuilder::set(const std::string& key, const std::vector<double>& value) {
  std::string t = "[";
  for (std::size_t i = 0; i < value.size(); ++i) t += (i ? ", " : "") + toml_double(value[i]);
  return put(key, t + "]");
}
std::string SceneBuilder::toml() const {
  std::string t;
  for (const auto& e : entries_) {
    if (!find_rule(e.first))
      throw Error(name_ + ": unknown key '" + e.first + "' (" + known_under(e.first) + ")");
    t += e.first + " = " + e.second + "\n";
  }
  return t;
}
Scene SceneBuilder::build() const {
  return parse_scene(toml(), name_);
}

Scene validate_scene(const Scene& s) {
  Scene v = parse_scene(to_toml(s), s.source);
  v.source = s.source;
  v.name = s.name;
  return v;
}

std::string to_toml(const Scene& s) {
  toml::table t;
  for (const auto& r : rules()) r.emit(t, s);
  std::ostringstream os;
  os << "# drift resolved scene (from " << s.source << ")\n" << t << "\n";
  return os.str();
}

std::vector<std::string> restart_mismatches(const Scene& saved, const Scene& now) {
  // Keys that shape the trajectories: the rest (steps, decomposition, balance, memory,
  // migration, output, checkpoint, accuracy) may change between a run and its restart.
  static const std::vector<std::string> fixed = {"particles.", "domain.",      "field.",       "release",     "attribute",
                                                 "integrator", "compensation", "adaptive.",
                                                 "precision",  "time.dt",      "time.t0"};
  std::vector<std::string> out;
  for (const auto& r : rules()) {
    bool must_match = false;
    for (const auto& f : fixed) must_match = must_match || r.path.rfind(f, 0) == 0;
    if (!must_match) continue;
    toml::table a, b;
    r.emit(a, saved);
    r.emit(b, now);
    if (a == b) continue;
    const toml::node* na = a.at_path(r.path).node();
    const toml::node* nb = b.at_path(r.path).node();
    out.push_back(r.path + ": " + (na ? show(*na) : "?") + " in the checkpoint, " + (nb ? show(*nb) : "?") +
                  " now");
  }
  return out;
}

std::string describe_keys() {
  Scene defaults = parse_scene("", "defaults");
  toml::table t;
  std::ostringstream os;
  for (const auto& r : rules()) {
    toml::table one;
    r.emit(one, defaults);
    const toml::node* n = one.at_path(r.path).node();
    os << r.path << " = " << (n ? show(*n) : "(none)") << "\n    " << r.doc << "; " << r.accepted << "\n";
  }
  return os.str();
}

}  // namespace drift
