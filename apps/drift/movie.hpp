// `drift movie OUT`: the frames of a run (OUT/frames/frame_*.png) as an MP4, by ffmpeg.
#pragma once

#include <string>

namespace drift::app {

struct MovieArgs {
  std::string out;  ///< the run's output directory
  int fps = 24;
  std::string file;  ///< default OUT/movie.mp4
};

/// Runs ffmpeg (H.264, yuv420p; odd frame sizes padded to even). Returns the exit code:
/// 2 when there are no frames or no ffmpeg on PATH, 3 when ffmpeg fails.
int movie(const MovieArgs& a);

}  // namespace drift::app
