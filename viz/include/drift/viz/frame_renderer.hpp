// Off-screen VTK rendering of one FrameData into a PNG (rank 0 only): the speed of
// the velocity field as background (viridis) with a colour bar, the particles as density
// on a log scale (red, lighter where denser), each subdomain of the slice grid outlined,
// each rank's load over the even share as a bar, and a line of text (step, t, N, ranks,
// max/mean). The colours: drift/detail/palette.hpp.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "drift/detail/frame.hpp"
#include "drift/scene.hpp"

namespace drift::viz {

/// The colour of the subdomain outlines, exactly (unlit, no antialiasing).
constexpr unsigned char kCutColour[3] = {255, 255, 255};

class FrameRenderer {
 public:
  /// The render window is created once (off screen); the display must be usable
  /// (viz::Display::ensure).
  FrameRenderer(const Scene& scene, int width, int height);
  ~FrameRenderer();
  /// Renders the frame and writes it to `png`; throws drift::Error (exit code 3) when
  /// the file cannot be written.
  void render(const FrameData& frame, const std::string& png);
  const FrameLayout& layout() const { return layout_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  FrameLayout layout_;
};

}  // namespace drift::viz
