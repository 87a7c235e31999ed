// Particle attributes: the values a particle carries into the outputs beside id, x and y
// (particles.attributes). Each built-in is either carried (a column of the store that
// travels with the particle through every exchange, re-sort, balance and checkpoint) or
// derived when an output asks for it from what is carried, the step and the field:
//   age       time since the particle's release (derived from the carried release step,
//             exactly (step - release step) * time.dt)
//   x0, y0    where it was released (carried)
//   u, v      the field's velocity at the particle at the output's time (derived)
//   speed     |(u, v)| there (derived)
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace drift {

struct Scene;

/// The built-in attributes, in the order `drift info --keys` lists them.
const std::vector<std::string>& builtin_attributes();

/// The store's carried columns of a scene, each one 64-bit word a particle. The release
/// step is carried for `age` and for particles.max_age; x0 and y0 for themselves.
struct CarriedLayout {
  std::vector<std::string> names;  ///< "release_step", "x0", "y0": those carried, in column order
  int release_step = -1, x0 = -1, y0 = -1;  ///< each one's column, -1 when not carried
  int count() const { return int(names.size()); }
};
CarriedLayout carried_layout(const Scene& scene);

}  // namespace drift
