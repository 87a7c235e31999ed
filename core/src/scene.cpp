// Scene parsing and validation: one table of keys (KeyRule) drives the
// parsing, the error messages, the resolved config.toml and `drift info --keys`.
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

#define TOML_HEADER_ONLY 1
#define TOML_EXCEPTIONS 1
#include <toml++/toml.h>

#include "drift/attributes.hpp"
#include "drift/error.hpp"
#include "drift/integrators.hpp"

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

namespace {

/// The built-in fields, "grid" (a field on a grid: drift/grid.hpp) and "user" (a field given
/// in code).
std::vector<std::string> field_type_names() {
  std::vector<std::string> n = FieldTypes::names();
  n.push_back(kGridFieldType);
  n.push_back(kUserFieldType);
  return n;
}

/// A value that failed its rule; the caller adds the key and the source.
struct BadValue {
  std::string what;
};
/// A value inside a key's value that failed its rule (a key of a [[release]] table): the
/// caller adds the source.
struct BadPart {
  std::string key, what, got;
};

std::string show_number(double v) {
  std::ostringstream os;
  os << toml::value<double>(v);
  return os.str();
}

/// A number as a message shows it: 10 significant digits, no trailing zeros (0.2, 1, 1e-07).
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

std::string join(const std::vector<std::string>& v, const char* sep = ", ") {
  std::string out;
  for (std::size_t i = 0; i < v.size(); ++i) out += (i ? sep : "") + v[i];
  return out;
}

struct KeyRule {
  std::string path;      // dotted key
  std::string accepted;  // what values are accepted, for messages and docs
  std::string doc;       // one line for `drift info --keys`
  std::function<void(const toml::node&, Scene&)> apply;
  std::function<void(toml::table&, const Scene&)> emit;
};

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

/// The [[release]] tables: each one a point (at), a segment (from, to) or a box (lo, hi),
/// a count, a period in steps and optional start and stop times. A bad key names its
/// table: release[2].count (counted from 1).
KeyRule releases() {
  const std::string accepted = "an array of tables [[release]]";
  const std::string doc =
      "particles released during the run: at = [x, y] (a point), from/to (a segment) or lo/hi (a box); "
      "count, every (steps); start and stop (times; default: the whole run)";
  return {"release", accepted, doc,
          [=](const toml::node& n, Scene& s) {
            auto a = n.as_array();
            if (!a) throw BadValue{accepted};
            s.releases.clear();
            for (std::size_t i = 0; i < a->size(); ++i) {
              const std::string at = "release[" + std::to_string(i + 1) + "]";
              auto t = a->get(i)->as_table();
              if (!t) throw BadValue{accepted + " (entry " + std::to_string(i + 1) + " is not a table)"};
              ReleaseSpec r;
              r.start = std::numeric_limits<double>::quiet_NaN();
              r.stop = std::numeric_limits<double>::infinity();
              bool has_count = false, has_every = false;
              int shapes = 0;
              const auto point = [&](const std::string& key, const toml::node& v, double* x, double* y) {
                auto p = v.as_array();
                const std::string want = "an array of two finite numbers [x, y]";
                if (!p || p->size() != 2 || !(p->get(0)->is_number() && p->get(1)->is_number()))
                  throw BadPart{at + "." + key, want, show(v)};
                *x = as_number(*p->get(0));
                *y = as_number(*p->get(1));
                if (!std::isfinite(*x) || !std::isfinite(*y)) throw BadPart{at + "." + key, want, show(v)};
              };
              const auto whole = [&](const std::string& key, const toml::node& v) {
                const std::string want = "an integer >= 1";
                double d = 0;
                if (auto k = v.as_integer())
                  d = double(k->get());
                else if (auto f = v.as_floating_point())
                  d = f->get();
                else
                  throw BadPart{at + "." + key, want, show(v)};
                if (!(std::isfinite(d) && std::floor(d) == d && d >= 1 && d < 9e15))
                  throw BadPart{at + "." + key, want, show(v)};
                return std::int64_t(d);
              };
              const auto time = [&](const std::string& key, const toml::node& v) {
                if (!v.is_number()) throw BadPart{at + "." + key, "a finite number (a time)", show(v)};
                const double d = as_number(v);
                if (!std::isfinite(d)) throw BadPart{at + "." + key, "a finite number (a time)", show(v)};
                return d;
              };
              bool from = false, to = false, lo = false, hi = false;
              for (const auto& [k, v] : *t) {
                const std::string key(k.str());
                if (key == "at") {
                  point(key, v, &r.x0, &r.y0);
                  r.shape = ReleaseShape::point;
                  ++shapes;
                } else if (key == "from") {
                  point(key, v, &r.x0, &r.y0);
                  from = true;
                } else if (key == "to") {
                  point(key, v, &r.x1, &r.y1);
                  to = true;
                } else if (key == "lo") {
                  point(key, v, &r.x0, &r.y0);
                  lo = true;
                } else if (key == "hi") {
                  point(key, v, &r.x1, &r.y1);
                  hi = true;
                } else if (key == "count") {
                  r.count = whole(key, v);
                  has_count = true;
                } else if (key == "every") {
                  r.every = whole(key, v);
                  has_every = true;
                } else if (key == "start") {
                  r.start = time(key, v);
                } else if (key == "stop") {
                  r.stop = time(key, v);
                } else {
                  throw BadPart{at + "." + key, "one of the keys at, from, to, lo, hi, count, every, start, stop",
                                "an unknown key"};
                }
              }
              if (from || to) {
                if (!(from && to)) throw BadPart{at + (from ? ".to" : ".from"), "given with '" + at + (from ? ".from'" : ".to'") + " (a segment)", "nothing"};
                r.shape = ReleaseShape::segment;
                ++shapes;
              }
              if (lo || hi) {
                if (!(lo && hi)) throw BadPart{at + (lo ? ".hi" : ".lo"), "given with '" + at + (lo ? ".lo'" : ".hi'") + " (a box)", "nothing"};
                if (!(r.x0 < r.x1 && r.y0 < r.y1))
                  throw BadPart{at + ".hi", "above '" + at + ".lo' on both axes (a box)",
                                "[" + short_number(r.x1) + ", " + short_number(r.y1) + "]"};
                r.shape = ReleaseShape::box;
                ++shapes;
              }
              if (shapes != 1)
                throw BadPart{at, "one place: at = [x, y], from and to (a segment) or lo and hi (a box)",
                              shapes == 0 ? "none" : std::to_string(shapes) + " of them"};
              if (!has_count) throw BadPart{at + ".count", "an integer >= 1 (particles per release)", "nothing"};
              if (!has_every) throw BadPart{at + ".every", "an integer >= 1 (steps between releases)", "nothing"};
              s.releases.push_back(r);
            }
          },
          [=](toml::table& t, const Scene& s) {
            if (s.releases.empty()) return;
            toml::array a;
            for (const ReleaseSpec& r : s.releases) {
              toml::table e;
              if (r.shape == ReleaseShape::point) {
                e.insert("at", toml::array{r.x0, r.y0});
              } else if (r.shape == ReleaseShape::segment) {
                e.insert("from", toml::array{r.x0, r.y0});
                e.insert("to", toml::array{r.x1, r.y1});
              } else {
                e.insert("lo", toml::array{r.x0, r.y0});
                e.insert("hi", toml::array{r.x1, r.y1});
              }
              e.insert("count", std::int64_t(r.count));
              e.insert("every", std::int64_t(r.every));
              if (std::isfinite(r.start)) e.insert("start", r.start);
              if (std::isfinite(r.stop)) e.insert("stop", r.stop);
              a.push_back(std::move(e));
            }
            t.insert_or_assign("release", std::move(a));
          }};
}

/// The [[attribute]] tables: each one a user attribute with a name, a type (float64,
/// float32, int64, int32) and the value each particle starts with. A bad key names its
/// table: attribute[2].type (counted from 1).
KeyRule user_attribute_tables() {
  const std::string accepted = "an array of tables [[attribute]]";
  const std::string doc =
      "values each particle carries beside the built-ins: name, type (\"float64\", \"float32\", \"int64\", "
      "\"int32\"; default float64) and initial (the value a particle starts with; default 0)";
  return {"attribute", accepted, doc,
          [=](const toml::node& n, Scene& s) {
            auto a = n.as_array();
            if (!a) throw BadValue{accepted};
            s.user_attributes.clear();
            for (std::size_t i = 0; i < a->size(); ++i) {
              const std::string at = "attribute[" + std::to_string(i + 1) + "]";
              auto t = a->get(i)->as_table();
              if (!t) throw BadValue{accepted + " (entry " + std::to_string(i + 1) + " is not a table)"};
              AttributeSpec spec;
              bool has_name = false;
              const toml::node* initial = nullptr;
              for (const auto& [k, v] : *t) {
                const std::string key(k.str());
                if (key == "name") {
                  const std::string want = "a name of letters, digits and '_' that starts with a letter";
                  auto str = v.as_string();
                  if (!str) throw BadPart{at + ".name", want, show(v)};
                  const std::string name = str->get();
                  bool ok = !name.empty() && std::isalpha(static_cast<unsigned char>(name[0]));
                  for (char c : name) ok = ok && (std::isalnum(static_cast<unsigned char>(c)) || c == '_');
                  if (!ok) throw BadPart{at + ".name", want, show(v)};
                  spec.name = name;
                  has_name = true;
                } else if (key == "type") {
                  const std::string want = "one of \"float64\", \"float32\", \"int64\", \"int32\"";
                  auto str = v.as_string();
                  if (!str || !parse_attribute_type(str->get(), &spec.type)) throw BadPart{at + ".type", want, show(v)};
                } else if (key == "initial") {
                  if (!v.is_number()) throw BadPart{at + ".initial", "a number", show(v)};
                  initial = &v;
                } else {
                  throw BadPart{at + "." + key, "one of the keys name, type, initial", "an unknown key"};
                }
              }
              if (!has_name) throw BadPart{at + ".name", "given (the attribute's name in the outputs)", "nothing"};
              if (initial) {  // after the type, whichever order the table has
                const double v = as_number(*initial);
                const bool integral = spec.type == AttributeType::int64 || spec.type == AttributeType::int32;
                const double limit = spec.type == AttributeType::int32   ? 2147483647.0
                                     : spec.type == AttributeType::int64 ? 9007199254740992.0
                                     : spec.type == AttributeType::float32 ? double(std::numeric_limits<float>::max())
                                                                           : std::numeric_limits<double>::max();
                const std::string want = integral ? std::string("an integer of magnitude at most ") + short_number(limit) +
                                                        " (an " + to_string(spec.type) + " attribute)"
                                                  : std::string("a finite number a ") + to_string(spec.type) + " holds";
                if (!(std::isfinite(v) && std::fabs(v) <= limit && (!integral || std::floor(v) == v)))
                  throw BadPart{at + ".initial", want, show(*initial)};
                spec.initial = v;
              }
              s.user_attributes.push_back(spec);
            }
          },
          [=](toml::table& t, const Scene& s) {
            if (s.user_attributes.empty()) return;
            toml::array a;
            for (const AttributeSpec& u : s.user_attributes) {
              toml::table e;
              e.insert("name", u.name);
              e.insert("type", std::string(to_string(u.type)));
              if (u.type == AttributeType::int64 || u.type == AttributeType::int32)
                e.insert("initial", std::int64_t(u.initial));
              else
                e.insert("initial", u.initial);
              a.push_back(std::move(e));
            }
            t.insert_or_assign("attribute", std::move(a));
          }};
}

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

/// What a message about the unknown key `path` lists: the keys of its table, or, when
/// the table itself is unknown, the tables and the top-level keys.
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

/// The value of `--set key=text` as a table {v = value}: TOML when it parses, else a string.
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

}  // namespace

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
