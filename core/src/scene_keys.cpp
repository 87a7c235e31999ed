// The scene's table of keys (scene_keys.hpp): the rules of each kind of value (numbers,
// integers, choices, names, pairs, ...), the table itself, and the helpers messages share.
#include "scene_keys.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "drift/attributes.hpp"
#include "drift/error.hpp"
#include "drift/integrators.hpp"

namespace drift::scene_keys {

std::string show_number(double v) {
  std::ostringstream os;
  os << toml::value<double>(v);
  return os.str();
}

std::string short_number(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.10g", v);
  return b;
}

std::string show(const toml::node& n) {
  std::ostringstream os;
  if (auto str = n.as_string()) {
    os << '"' << str->get() << '"';
  } else if (auto a = n.as_array()) {
    os << '[';
    for (std::size_t i = 0; i < a->size(); ++i) os << (i ? ", " : "") << show(*a->get(i));
    os << ']';
  } else if (auto t = n.as_table()) {  // inline, as one line: { name = "C", type = "float64" }
    os << "{ ";
    bool first = true;
    for (const auto& [k, v] : *t) {
      os << (first ? "" : ", ") << k.str() << " = " << show(v);
      first = false;
    }
    os << " }";
  } else if (auto f = n.as_floating_point()) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.10g", f->get());
    os << buf;
  } else {
    n.visit([&](auto&& v) { os << v; });
  }
  std::string s = os.str();
  if (s.size() > 60) s = s.substr(0, 57) + "...";
  return s;
}

std::string join(const std::vector<std::string>& v, const char* sep) {
  std::string out;
  for (std::size_t i = 0; i < v.size(); ++i) out += (i ? sep : "") + v[i];
  return out;
}


void insert_path(toml::table& root, const std::string& path, toml::node&& value) {
  toml::table* t = &root;
  std::size_t start = 0;
  for (std::size_t dot; (dot = path.find('.', start)) != std::string::npos; start = dot + 1) {
    const std::string part = path.substr(start, dot - start);
    auto [it, fresh] = t->insert(part, toml::table{});
    t = it->second.as_table();
  }
  t->insert_or_assign(path.substr(start), std::move(value));
}

double as_number(const toml::node& n) {
  if (auto i = n.as_integer()) return double(i->get());
  if (auto f = n.as_floating_point()) return f->get();
  throw BadValue{"a number"};
}

namespace {

/// The built-in fields, "grid" (a field on a grid: drift/grid.hpp) and "user" (a field given
/// in code).
std::vector<std::string> field_type_names() {
  std::vector<std::string> n = FieldTypes::names();
  n.push_back(kGridFieldType);
  n.push_back(kUserFieldType);
  return n;
}

template <class Ref>
KeyRule number(std::string path, std::string accepted, std::string doc, Ref ref,
               std::function<bool(double)> ok) {
  return {path, accepted, doc,
          [=](const toml::node& n, Scene& s) {
            const double v = as_number(n);
            if (!std::isfinite(v) || !ok(v)) throw BadValue{accepted};
            ref(s) = v;
          },
          [=](toml::table& t, const Scene& s) {
            Scene c = s;
            insert_path(t, path, toml::value<double>(ref(c)));
          }};
}

template <class Ref>
KeyRule integer(std::string path, std::string accepted, std::string doc, Ref ref, std::int64_t lo,
                std::int64_t hi) {
  return {path, accepted, doc,
          [=](const toml::node& n, Scene& s) {
            // An integral float is an integer too (`--set particles.count=1e5`).
            std::int64_t v = 0;
            if (auto i = n.as_integer()) {
              v = i->get();
            } else if (auto f = n.as_floating_point();
                       f && std::isfinite(f->get()) && std::floor(f->get()) == f->get() && std::fabs(f->get()) < 9e18) {
              v = std::int64_t(f->get());
            } else {
              throw BadValue{accepted};
            }
            if (v < lo) throw BadValue{accepted};
            // The bound the text leaves unsaid (`an integer >= 1` up to 2^40).
            if (v > hi)
              throw BadValue{accepted.find(" to ") == std::string::npos ? accepted + " and at most " + std::to_string(hi)
                                                                        : accepted};
            using T = std::decay_t<decltype(ref(s))>;
            ref(s) = T(v);
          },
          [=](toml::table& t, const Scene& s) {
            Scene c = s;
            insert_path(t, path, toml::value<std::int64_t>(std::int64_t(ref(c))));
          }};
}

KeyRule choice(std::string path, std::vector<std::string> names, std::string doc,
               std::function<void(Scene&, const std::string&)> set,
               std::function<std::string(const Scene&)> get) {
  std::string accepted = "one of \"" + join(names, "\", \"") + "\"";
  return {path, accepted, doc,
          [=](const toml::node& n, Scene& s) {
            auto str = n.as_string();
            if (!str) throw BadValue{accepted};
            for (const auto& name : names)
              if (name == str->get()) return set(s, name);
            throw BadValue{accepted};
          },
          [=](toml::table& t, const Scene& s) { insert_path(t, path, toml::value<std::string>(get(s))); }};
}

template <class Ref>
KeyRule text(std::string path, std::string doc, Ref ref,
             const std::string accepted = "a file name (a string; \"\" = off)") {
  return {path, accepted, doc,
          [=](const toml::node& n, Scene& s) {
            auto str = n.as_string();
            if (!str) throw BadValue{accepted};
            ref(s) = str->get();
          },
          [=](toml::table& t, const Scene& s) {
            Scene c = s;
            insert_path(t, path, toml::value<std::string>(ref(c)));
          }};
}

template <class Ref>
KeyRule boolean(std::string path, std::string doc, Ref ref) {
  const std::string accepted = "true or false";
  return {path, accepted, doc,
          [=](const toml::node& n, Scene& s) {
            auto b = n.as_boolean();
            if (!b) throw BadValue{accepted};
            ref(s) = b->get();
          },
          [=](toml::table& t, const Scene& s) {
            Scene c = s;
            insert_path(t, path, toml::value<bool>(ref(c)));
          }};
}

template <class RefX, class RefY>
KeyRule pair(std::string path, std::string doc, RefX rx, RefY ry) {
  const std::string accepted = "an array of two finite numbers [x, y]";
  return {path, accepted, doc,
          [=](const toml::node& n, Scene& s) {
            auto a = n.as_array();
            if (!a || a->size() != 2) throw BadValue{accepted};
            const double x = as_number(*a->get(0)), y = as_number(*a->get(1));
            if (!std::isfinite(x) || !std::isfinite(y)) throw BadValue{accepted};
            rx(s) = x;
            ry(s) = y;
          },
          [=](toml::table& t, const Scene& s) {
            Scene c = s;
            insert_path(t, path, toml::array{rx(c), ry(c)});
          }};
}

/// An array of finite numbers in increasing order (possibly empty).
template <class Ref>
KeyRule increasing(std::string path, std::string accepted, std::string doc, Ref ref) {
  return {path, accepted, doc,
          [=](const toml::node& n, Scene& s) {
            auto a = n.as_array();
            if (!a) throw BadValue{accepted};
            std::vector<double> v;
            for (const auto& e : *a) {
              const double x = as_number(e);
              if (!std::isfinite(x) || (!v.empty() && !(v.back() < x))) throw BadValue{accepted};
              v.push_back(x);
            }
            ref(s) = std::move(v);
          },
          [=](toml::table& t, const Scene& s) {
            Scene c = s;
            toml::array a;
            for (double x : ref(c)) a.push_back(x);
            insert_path(t, path, std::move(a));
          }};
}

/// field.u / field.v: the uniform field's velocity (a number), or for field.type = "grid" the
/// name of the point-data array that holds it (a string).
template <class Ref, class Name>
KeyRule number_or_name(std::string path, std::string doc, Ref ref, Name name) {
  const std::string accepted = "a finite number (grid: the name of a point-data array, a string)";
  return {path, accepted, doc,
          [=](const toml::node& n, Scene& s) {
            if (auto str = n.as_string()) {
              if (str->get().empty()) throw BadValue{accepted};
              name(s) = str->get();
              return;
            }
            const double v = as_number(n);
            if (!std::isfinite(v)) throw BadValue{accepted};
            ref(s) = v;
          },
          [=](toml::table& t, const Scene& s) {
            Scene c = s;
            if (!name(c).empty())
              insert_path(t, path, toml::value<std::string>(name(c)));
            else
              insert_path(t, path, toml::value<double>(ref(c)));
          }};
}

/// particles.attributes: an array of distinct built-in attribute names.
template <class Ref>
KeyRule names(std::string path, std::string doc, Ref ref) {
  const std::string accepted = "an array of distinct names from \"" + join(builtin_attributes(), "\", \"") + "\"";
  return {path, accepted, doc,
          [=](const toml::node& n, Scene& s) {
            auto a = n.as_array();
            if (!a) throw BadValue{accepted};
            std::vector<std::string> v;
            for (const auto& e : *a) {
              auto str = e.as_string();
              if (!str) throw BadValue{accepted};
              const std::string name = str->get();
              const auto& known = builtin_attributes();
              if (std::find(known.begin(), known.end(), name) == known.end())
                throw BadValue{accepted + "; \"" + name + "\" is not one"};
              if (std::find(v.begin(), v.end(), name) != v.end())
                throw BadValue{accepted + "; \"" + name + "\" is named twice"};
              v.push_back(name);
            }
            ref(s) = std::move(v);
          },
          [=](toml::table& t, const Scene& s) {
            Scene c = s;
            toml::array a;
            for (const auto& x : ref(c)) a.push_back(x);
            insert_path(t, path, std::move(a));
          }};
}

/// A number > 0 whose absence (0) means "off": written to the resolved scene only when set.
template <class Ref>
KeyRule positive_or_unset(std::string path, std::string accepted, std::string doc, Ref ref) {
  return {path, accepted, doc,
          [=](const toml::node& n, Scene& s) {
            const double v = as_number(n);
            if (!std::isfinite(v) || !(v > 0)) throw BadValue{accepted};
            ref(s) = v;
          },
          [=](toml::table& t, const Scene& s) {
            Scene c = s;
            if (ref(c) > 0) insert_path(t, path, toml::value<double>(ref(c)));
          }};
}

}  // namespace

#define REF(member)        \
  [](Scene & s) -> auto& { \
    return s.member;       \
  }

const std::vector<KeyRule>& rules() {
  const auto positive = [](double v) { return v > 0; };
  const auto any = [](double) { return true; };
  const auto nonneg = [](double v) { return v >= 0; };
  static const std::vector<KeyRule> r = {
      integer("particles.count", "an integer >= 1",
              "number of particles at the start of the run", REF(initial.count), 0, std::int64_t(1) << 40),
      names("particles.attributes", "what each particle carries into the outputs beside id, x and y",
            REF(attributes)),
      positive_or_unset("particles.max_age", "a finite number > 0",
                        "particles older than this (time since their release) are removed (unset: never)",
                        REF(max_age)),
      integer("particles.seed", "an integer >= 0", "seed of the initial distribution", REF(initial.seed), 0,
              std::numeric_limits<std::int64_t>::max()),
      choice(
          "particles.distribution", {"gaussian", "uniform", "lattice"}, "initial distribution",
          [](Scene& s, const std::string& v) {
            s.initial.kind = v == "uniform"   ? Distribution::uniform
                             : v == "lattice" ? Distribution::lattice
                                              : Distribution::gaussian;
          },
          [](const Scene& s) { return to_string(s.initial.kind); }),
      pair("particles.mean", "gaussian: centre [x, y]", REF(initial.mean_x), REF(initial.mean_y)),
      number("particles.sigma", "a finite number > 0", "gaussian: standard deviation", REF(initial.sigma),
             positive),
      pair("particles.region_lo", "uniform/lattice: lower corner of the filled region (default: domain.lo)",
           REF(initial.region_lo_x), REF(initial.region_lo_y)),
      pair("particles.region_hi", "uniform/lattice: upper corner of the filled region (default: domain.hi)",
           REF(initial.region_hi_x), REF(initial.region_hi_y)),
      pair("domain.lo", "lower corner of the box", REF(lo_x), REF(lo_y)),
      pair("domain.hi", "upper corner of the box", REF(hi_x), REF(hi_y)),
      choice(
          "domain.boundary", {"closed", "periodic", "open"},
          "wall behaviour (open: particles that leave the box are removed)",
          [](Scene& s, const std::string& v) {
            s.boundary = v == "periodic" ? Boundary::periodic : v == "open" ? Boundary::open : Boundary::closed;
          },
          [](const Scene& s) { return to_string(s.boundary); }),
      choice(
          "field.type", field_type_names(), "velocity field (user: a field given in code, drift/user_field.hpp)",
          [](Scene& s, const std::string& v) { s.field_type = v; },
          [](const Scene& s) { return s.field_type; }),
      number_or_name("field.u", "uniform: x velocity; grid: the array of u (with field.v)", REF(field.u),
                     REF(grid_field.u)),
      number_or_name("field.v", "uniform: y velocity; grid: the array of v (with field.u)", REF(field.v),
                     REF(grid_field.v)),
      text("field.file", "grid: the .vti or .pvd file of the field (relative to the scene file's folder)",
           REF(grid_field.file), "a file name (a string)"),
      text("field.vector", "grid: the point-data vector array of the velocity (2 or 3 components)",
           REF(grid_field.vector), "an array name (a string)"),
      integer("field.stride", "an integer from 1 to 1024",
              "grid: keep every stride-th node of field.file in x and y (a coarser grid of the same data)",
              REF(grid_field.stride), 1, 1024),
      choice(
          "field.interpolation", {"linear", "cubic"},
          "grid: in space, bilinear (second order) or bicubic Catmull-Rom (third order); linear in time",
          [](Scene& s, const std::string& v) {
            s.interpolation = v == "cubic" ? Interpolation::cubic : Interpolation::linear;
          },
          [](const Scene& s) { return std::string(s.interpolation == Interpolation::cubic ? "cubic" : "linear"); }),
      number("field.period", "a finite number > 0", "vortex/rotation: period T", REF(field.period), positive),
      choice(
          "field.math", {"exact", "fast"},
          "vortex trigonometry: exact, or the GPU's fast float32 intrinsics (float32 on CUDA only; "
          "elsewhere exact)",
          [](Scene& s, const std::string& v) { s.field.fast_math = v == "fast"; },
          [](const Scene& s) { return std::string(s.field.fast_math ? "fast" : "exact"); }),
      number("field.amplitude", "a finite number", "rotation: speed", REF(field.amplitude), any),
      choice(
          "integrator", IntegratorTypes::names(), "time integrator",
          [](Scene& s, const std::string& v) { s.integrator = v; },
          [](const Scene& s) { return s.integrator; }),
      choice(
          "compensation", {"auto", "off", "kahan"},
          "position updates: plain, or Kahan-compensated (an extra number per coordinate keeps "
          "the rounding error; float32 with steps near the float spacing needs it), or auto: "
          "compensated where a step keeps fewer than half the precision's bits",
          [](Scene& s, const std::string& v) {
            s.compensation = v == "kahan" ? Compensation::kahan
                             : v == "off" ? Compensation::off
                                          : Compensation::auto_;
          },
          [](const Scene& s) { return to_string(s.compensation); }),
      number("adaptive.tolerance", "a finite number > 0",
             "rk45: largest local error per particle and sub-step (absolute, in domain units)",
             REF(integrator_params.tolerance), positive),
      integer("adaptive.max_substeps", "an integer from 1 to 1000000",
              "rk45: sub-steps per particle and step before the rest is taken unchecked",
              REF(integrator_params.max_substeps), 1, 1000000),
      choice(
          "precision", {"float64", "float32"}, "floating-point precision of the particles",
          [](Scene& s, const std::string& v) {
            s.precision = v == "float32" ? Precision::float32 : Precision::float64;
          },
          [](const Scene& s) { return to_string(s.precision); }),
      number("time.dt", "a finite number > 0", "time step", REF(dt), positive),
      number("time.t0", "a finite number", "start time", REF(t0), any),
      integer("time.steps", "an integer >= 0", "number of steps", REF(steps), 0,
              std::numeric_limits<std::int64_t>::max()),
      integer("decomposition.px", "an integer >= 0 (0 = automatic)", "columns of the slice grid", REF(px), 0,
              1 << 20),
      integer("decomposition.py", "an integer >= 0 (0 = automatic)", "rows per column", REF(py), 0, 1 << 20),
      increasing("decomposition.x_cuts", "an array of increasing finite numbers",
                 "the first grid's x-cuts between its columns (px - 1 of them; [] = equal columns)", REF(x_cuts)),
      increasing("decomposition.y_cuts", "an array of increasing finite numbers",
                 "the first grid's y-cuts between the rows of every column (py - 1 of them; [] = equal rows)",
                 REF(y_cuts)),
      integer("migration.exchange_every", "an integer >= 1", "steps between particle exchanges",
              REF(exchange_every), 1, 1 << 30),
      choice(
          "migration.gpu_aware", {"auto", "on", "off"},
          "hand device buffers to MPI (on), stage through pinned host memory (off), or ask MPI (auto)",
          [](Scene& s, const std::string& v) {
            s.gpu_aware = v == "on" ? GpuAwareMpi::on : v == "off" ? GpuAwareMpi::off : GpuAwareMpi::auto_;
          },
          [](const Scene& s) { return to_string(s.gpu_aware); }),
      choice(
          "migration.node_copy", {"auto", "on", "off"},
          "ranks of one node copy each other's device buffers through CUDA IPC (on), exchange through MPI "
          "(off), or copy when MPI is not CUDA-aware and every rank of the node can map its peers' memory (auto)",
          [](Scene& s, const std::string& v) {
            s.node_copy = v == "on" ? NodeCopy::on : v == "off" ? NodeCopy::off : NodeCopy::auto_;
          },
          [](const Scene& s) { return to_string(s.node_copy); }),
      choice(
          "migration.overlap", {"auto", "on", "off"},
          "complete each step's exchange behind the next step's advance of the particles that stay, then "
          "advance the arrivals (on), exchange before the next step (off), or overlap with the CUDA backend "
          "when balance.mode is \"off\" or \"every\" (auto); the results are the same",
          [](Scene& s, const std::string& v) {
            s.overlap = v == "on" ? Overlap::on : v == "off" ? Overlap::off : Overlap::auto_;
          },
          [](const Scene& s) { return to_string(s.overlap); }),
      choice(
          "memory.defrag", {"compact", "interval", "auto"}, "how holes left by leavers are removed",
          [](Scene& s, const std::string& v) {
            s.defrag = v == "interval" ? DefragMode::interval
                       : v == "auto"   ? DefragMode::auto_
                                       : DefragMode::compact;
          },
          [](const Scene& s) { return to_string(s.defrag); }),
      choice(
          "memory.order", {"slots", "cells", "auto"},
          "the live particles' order after a re-sort and the initial exchange: as they were, by cell of "
          "the rank's subdomain, or auto (cells on several ranks, slots on one)",
          [](Scene& s, const std::string& v) {
            s.order = v == "cells" ? MemoryOrder::cells : v == "slots" ? MemoryOrder::slots : MemoryOrder::auto_;
          },
          [](const Scene& s) { return to_string(s.order); }),
      integer("memory.sort_interval", "an integer >= 1",
              "interval: steps between re-sorts; auto: the first interval", REF(sort_interval), 1, 1 << 30),
      choice(
          "balance.mode", {"off", "every", "threshold", "auto"},
          "slice-grid load balance: never, every balance.every steps, when a rank deviates from "
          "the even share by more than balance.threshold, or when the time lost to imbalance "
          "exceeds the cost of a balance",
          [](Scene& s, const std::string& v) {
            s.balance.mode = v == "every"       ? BalanceMode::every
                             : v == "threshold" ? BalanceMode::threshold
                             : v == "auto"      ? BalanceMode::auto_
                                                : BalanceMode::off;
          },
          [](const Scene& s) { return to_string(s.balance.mode); }),
      integer("balance.every", "an integer >= 1", "every: steps between balances", REF(balance.every), 1,
              1 << 30),
      number("balance.threshold", "a finite number > 0",
             "threshold: the largest tolerated |N_i - N/P| / (N/P)", REF(balance.threshold), positive),
      number("balance.tolerance", "a finite number > 0",
             "a cut is final within this fraction of the even share", REF(balance.tolerance), positive),
      integer("balance.cells", "an integer from 2 to 65536", "cells per histogram pass", REF(balance.cells),
              2, 65536),
      integer("balance.max_levels", "an integer from 1 to 64",
              "histogram passes per axis (recursive refinement)", REF(balance.max_levels), 1, 64),
      number("balance.min_width", "a finite number in (0, 1)",
             "narrowest subdomain as a fraction of the domain side", REF(balance.min_width),
             [](double v) { return v > 0 && v < 1; }),
      choice(
          "balance.histogram", {"privatized", "atomic", "reduction"},
          "how cells are counted on the device: private per-block/per-thread counts, global "
          "atomics, or the paper's table reduction (all give the same counts)",
          [](Scene& s, const std::string& v) {
            s.balance.histogram = v == "atomic"      ? HistogramMethod::atomic
                                  : v == "reduction" ? HistogramMethod::reduction
                                                     : HistogramMethod::privatized;
          },
          [](const Scene& s) { return to_string(s.balance.histogram); }),
      choice(
          "balance.weight", {"count", "time"},
          "what a balance evens out: the particles per rank, or their work (each rank's particles "
          "weighted by the advance time per particle it measured since the last balance)",
          [](Scene& s, const std::string& v) {
            s.balance.weight = v == "time" ? BalanceWeight::time : BalanceWeight::count;
          },
          [](const Scene& s) { return to_string(s.balance.weight); }),
      number("accuracy.tolerance", "a finite number >= 0",
             "drift plan: the largest position error at the end of the run (0 = unset)",
             REF(accuracy_tolerance), nonneg),
      text("output.initial_csv", "write id,x,y of the initial state to this file in OUT", REF(initial_csv)),
      text("output.final_csv", "write id,x,y of the final state to this file in OUT", REF(final_csv)),
      integer("output.h5_every", "an integer >= 0",
              "steps between H5Part snapshots of all particles in OUT/particles.h5part (0 = off)",
              REF(h5_every), 0, std::numeric_limits<std::int64_t>::max()),
      integer("checkpoint.every", "an integer >= 0", "steps between checkpoints (0 = off)",
              REF(checkpoint_every), 0, std::numeric_limits<std::int64_t>::max()),
      integer("checkpoint.keep", "an integer from 1 to 1000000", "complete checkpoints kept (the newest)",
              REF(checkpoint_keep), 1, 1000000),
      text("checkpoint.dir", "directory of the checkpoints (relative to OUT unless absolute)",
           REF(checkpoint_dir), "a non-empty directory name (a string)"),
      integer("output.pvtu_every", "an integer >= 0",
              "steps between ParaView outputs: OUT/pvtu/ pieces per rank and OUT/particles.pvd (0 = off)",
              REF(pvtu_every), 0, std::numeric_limits<std::int64_t>::max()),
      integer(
          "viz.every", "an integer >= 0",
          "steps between PNG frames of the field, the particles and the slice grid in OUT/frames (0 = off)",
          REF(viz_every), 0, std::numeric_limits<std::int64_t>::max()),
      integer("viz.width", "an integer from 64 to 8192", "frame width in pixels", REF(viz_width), 64, 8192),
      integer("viz.height", "an integer from 64 to 8192", "frame height in pixels", REF(viz_height), 64,
              8192),
      boolean("viz.required",
              "with no way to render (no display, no Xvfb): stop the run (true) or turn frames off (false)",
              REF(viz_required)),
      boolean("viz.movie", "at the end of the run, make OUT/movie.mp4 of its frames (drift movie; needs ffmpeg)",
              REF(viz_movie)),
      text("viz.color_by",
           "colour the frames' particles by this attribute (of particles.attributes or an [[attribute]]; its mean in "
           "each pixel, with its own colour bar) instead of their density (\"\")",
           REF(viz_color_by), "an attribute's name (a string; \"\" = the particles' density)"),
      integer("viz.fps", "an integer from 1 to 240", "the movie's frames per second", REF(viz_fps), 1, 240),
      boolean("output.balance_chart", "at the end of the run, draw OUT/balance.png (drift chart balance)",
              REF(balance_chart)),
      number("output.progress_seconds", "a finite number >= 0", "seconds between progress lines (0 = off)",
             REF(progress_seconds), nonneg),
      releases(),
      user_attribute_tables(),
  };
  return r;
}
#undef REF

const KeyRule* find_rule(const std::string& path) {
  for (const auto& r : rules())
    if (r.path == path) return &r;
  return nullptr;
}

std::string known_under(const std::string& path) {
  const auto dot = path.find('.');
  const std::string prefix = dot == std::string::npos ? "" : path.substr(0, dot + 1);
  std::vector<std::string> names, tables, top;
  for (const auto& r : rules()) {
    if (prefix.empty() || r.path.rfind(prefix, 0) == 0) names.push_back(r.path);
    const auto d = r.path.find('.');
    if (d == std::string::npos)
      top.push_back(r.path);
    else if (std::find(tables.begin(), tables.end(), r.path.substr(0, d)) == tables.end())
      tables.push_back(r.path.substr(0, d));
  }
  if (!names.empty()) return "known keys: " + join(names);
  return "there is no table [" + path.substr(0, dot) + "]; the tables are " + join(tables) +
         ", and the top-level keys " + join(top);
}

void collect_leaves(const toml::table& t, const std::string& prefix,
                    std::vector<std::pair<std::string, const toml::node*>>& out) {
  for (const auto& [k, v] : t) {
    const std::string path = prefix + std::string(k.str());
    if (auto sub = v.as_table(); sub && !find_rule(path))
      collect_leaves(*sub, path + ".", out);
    else
      out.emplace_back(path, &v);
  }
}

toml::table parse_override_value(const std::string& text) {
  try {
    toml::table t = toml::parse("v = " + text);
    if (t.get("v") && t.size() == 1) return t;
  } catch (const toml::parse_error&) {
  }
  toml::table t;
  t.insert("v", text);
  return t;
}

}  // namespace drift::scene_keys
