// compensation = "auto": whether a scene's position updates need Kahan compensation.
//
// A step adds a displacement d to a coordinate near X and rounds the sum to X's spacing s
// (the distance from X to the next number of the run's precision). The sum keeps d to
// about log2(d / s) bits. When that is only a few bits, each step rounds away the same
// share of itself again and again, and the particles lag behind or stop (the float32
// stall: docs/ACCURACY.md). The rule takes the field's top speed sampled at the run's
// start, d = speed * dt, X = the domain's largest |coordinate|, and turns compensation on
// where a step keeps fewer than half the precision's bits (12 of float32's 24, 26 of
// float64's 53).
#pragma once

#include <string>

namespace drift {

struct Scene;

/// What the rule found for a scene (judge_compensation).
struct CompensationJudgement {
  bool stalls = false;   ///< a step keeps fewer than `needed` bits: compensation helps
  double step = 0;       ///< the largest displacement of a step: speed * dt
  double spacing = 0;    ///< the spacing of the run's precision at the largest coordinate
  double bits = 0;       ///< log2(step / spacing): the bits of a step a position keeps (0: still)
  int needed = 0;        ///< half the precision's significand bits (12 or 26)
  std::string reason;    ///< one line: the figures above in words
};

/// The rule for `scene` (its precision, dt and domain) with the field's top speed `speed`
/// (a still field, speed 0, is not judged to stall: a field that only starts later, such as
/// a solver's, is compensated only when asked).
CompensationJudgement judge_compensation(const Scene& scene, double speed);

}  // namespace drift
