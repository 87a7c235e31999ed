// The rules of the scene's arrays of tables (scene_keys.hpp): [[release]] and [[attribute]].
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

namespace drift::scene_keys {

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

}  // namespace drift::scene_keys
