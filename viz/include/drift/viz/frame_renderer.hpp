// Off-screen VTK rendering of one FrameData into a PNG (rank 0 only): the speed of
// the velocity field as background with a colour bar, the particles as density on a
// log scale, each subdomain of the slice grid outlined and tinted by its load
// relative to the even share, and a line of text (step, t, N, ranks, max/mean).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "drift/frame.hpp"
#include "drift/scene.hpp"

namespace drift::viz {

/// Where the domain lands in the frame: pixel (x0 + (X - lo_x) * scale, y0 + (Y - lo_y)
/// * scale), pixel rows counted from the bottom; room is left for the text above and
/// the colour bar on the right.
struct FrameLayout {
  int width, height;  ///< the frame
  double x0, y0;      ///< pixel of the domain's lower-left corner
  double scale;       ///< pixels per domain unit
  int nx, ny;         ///< the density bins: the domain's size in pixels
  double px(double X, const Box& b) const { return x0 + (X - b.lo_x) * scale; }
  double py(double Y, const Box& b) const { return y0 + (Y - b.lo_y) * scale; }
};
FrameLayout layout_for(int width, int height, const Box& box);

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
