// Particle attributes: the values a particle carries into the outputs beside id, x and y.
//
// Built-in attributes (particles.attributes) are either carried (a column of the store that
// travels with the particle through every exchange, re-sort, balance and checkpoint) or
// derived when an output asks for it from what is carried, the step and the field:
//   age       time since the particle's release (derived from the carried release step,
//             exactly (step - release step) * time.dt)
//   x0, y0    where it was released (carried)
//   distance  the length of the path travelled since the release: the sum of each step's
//             displacement |dx| before a wall or a periodic wrap applies (carried)
//   u, v      the field's velocity at the particle at the output's time (derived)
//   speed     |(u, v)| there (derived)
//
// User attributes ([[attribute]] tables, Scene::user_attributes) are carried too: a name, a
// type and the value a particle starts with. A run keeps them as they are unless the code
// that made its engine gives an update functor (drift/attribute_row.hpp).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace drift {

struct Scene;

/// The built-in attributes, in the order `drift info --keys` lists them.
const std::vector<std::string>& builtin_attributes();

/// The types a user attribute may have. Each is kept in one 64-bit word a particle.
enum class AttributeType { float64, float32, int64, int32 };
/// "float64", "float32", "int64", "int32".
const char* to_string(AttributeType t);
/// The type named so; false when there is none.
bool parse_attribute_type(const std::string& name, AttributeType* out);

/// One user attribute: its name in the outputs, its type and the value each particle
/// starts with (at step 0 and at its release).
struct AttributeSpec {
  std::string name;
  AttributeType type = AttributeType::float64;
  double initial = 0;
};

/// The most carried columns a run may have (built-in and user attributes together).
inline constexpr int kMaxCarriedColumns = 16;

/// The store's carried columns of a scene, each one 64-bit word a particle. The release
/// step is carried for `age` and for particles.max_age; x0, y0 and distance for
/// themselves; then the user attributes in the order of their tables.
struct CarriedLayout {
  /// "release_step", "x0", "y0", "distance", then "NAME:TYPE" for each user attribute:
  /// those carried, in column order (the names a checkpoint stores them under).
  std::vector<std::string> names;
  int release_step = -1, x0 = -1, y0 = -1, distance = -1;  ///< each one's column, -1 when not carried
  int user = -1;       ///< the first user attribute's column; -1 when there are none
  int user_count = 0;  ///< user attributes
  int count() const { return int(names.size()); }
};
CarriedLayout carried_layout(const Scene& scene);

/// The names of the attributes a scene writes beside id, x and y, in the outputs' order:
/// particles.attributes, then the user attributes.
std::vector<std::string> output_attributes(const Scene& scene);

/// A user attribute's value as the outputs write it (float64) from its word.
double attribute_value(AttributeType type, std::uint64_t word);
/// The word that holds value v of a user attribute of this type.
std::uint64_t attribute_word(AttributeType type, double v);

}  // namespace drift
