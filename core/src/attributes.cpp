// The built-in particle attributes and the columns a scene's attributes carry
// (drift/attributes.hpp).
#include "drift/attributes.hpp"

#include <algorithm>
#include <cstring>

#include "drift/scene.hpp"

namespace drift {

const std::vector<std::string>& builtin_attributes() {
  static const std::vector<std::string> names = {"age", "x0", "y0", "distance", "u", "v", "speed"};
  return names;
}

const char* to_string(AttributeType t) {
  switch (t) {
    case AttributeType::float64:
      return "float64";
    case AttributeType::float32:
      return "float32";
    case AttributeType::int64:
      return "int64";
    case AttributeType::int32:
      return "int32";
  }
  return "?";
}

bool parse_attribute_type(const std::string& name, AttributeType* out) {
  for (AttributeType t : {AttributeType::float64, AttributeType::float32, AttributeType::int64, AttributeType::int32})
    if (name == to_string(t)) {
      *out = t;
      return true;
    }
  return false;
}

CarriedLayout carried_layout(const Scene& s) {
  CarriedLayout l;
  const auto wants = [&](const char* name) {
    return std::find(s.attributes.begin(), s.attributes.end(), name) != s.attributes.end();
  };
  const auto add = [&](const std::string& name, int* column) {
    *column = l.count();
    l.names.push_back(name);
  };
  if (wants("age") || s.max_age > 0) add("release_step", &l.release_step);
  if (wants("x0")) add("x0", &l.x0);
  if (wants("y0")) add("y0", &l.y0);
  if (wants("distance")) add("distance", &l.distance);
  for (const AttributeSpec& a : s.user_attributes) {
    int column = 0;
    add(a.name + ":" + to_string(a.type), &column);
    if (l.user < 0) l.user = column;
    ++l.user_count;
  }
  return l;
}

std::vector<std::string> output_attributes(const Scene& s) {
  std::vector<std::string> names = s.attributes;
  for (const AttributeSpec& a : s.user_attributes) names.push_back(a.name);
  return names;
}

// Each type's value lies in the word's low bytes (the word's other bytes are zero), as
// AttributeRow reads and writes it on the device.
double attribute_value(AttributeType type, std::uint64_t w) {
  switch (type) {
    case AttributeType::float64: {
      double d;
      std::memcpy(&d, &w, sizeof d);
      return d;
    }
    case AttributeType::float32: {
      float f;
      std::memcpy(&f, &w, sizeof f);
      return double(f);
    }
    case AttributeType::int64: {
      std::int64_t i;
      std::memcpy(&i, &w, sizeof i);
      return double(i);
    }
    case AttributeType::int32: {
      std::int32_t i;
      std::memcpy(&i, &w, sizeof i);
      return double(i);
    }
  }
  return 0;
}

std::uint64_t attribute_word(AttributeType type, double v) {
  std::uint64_t w = 0;
  switch (type) {
    case AttributeType::float64:
      std::memcpy(&w, &v, sizeof v);
      break;
    case AttributeType::float32: {
      const float f = float(v);
      std::memcpy(&w, &f, sizeof f);
      break;
    }
    case AttributeType::int64: {
      const std::int64_t i = std::int64_t(v);
      std::memcpy(&w, &i, sizeof i);
      break;
    }
    case AttributeType::int32: {
      const std::int32_t i = std::int32_t(v);
      std::memcpy(&w, &i, sizeof i);
      break;
    }
  }
  return w;
}

}  // namespace drift
