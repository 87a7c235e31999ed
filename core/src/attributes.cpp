// The built-in particle attributes and the columns a scene's attributes carry
// (drift/attributes.hpp).
#include "drift/attributes.hpp"

#include <algorithm>

#include "drift/scene.hpp"

namespace drift {

const std::vector<std::string>& builtin_attributes() {
  static const std::vector<std::string> names = {"age", "x0", "y0", "u", "v", "speed"};
  return names;
}

CarriedLayout carried_layout(const Scene& s) {
  CarriedLayout l;
  const auto wants = [&](const char* name) {
    return std::find(s.attributes.begin(), s.attributes.end(), name) != s.attributes.end();
  };
  const auto add = [&](const char* name, int* column) {
    *column = l.count();
    l.names.push_back(name);
  };
  if (wants("age") || s.max_age > 0) add("release_step", &l.release_step);
  if (wants("x0")) add("x0", &l.x0);
  if (wants("y0")) add("y0", &l.y0);
  return l;
}

}  // namespace drift
