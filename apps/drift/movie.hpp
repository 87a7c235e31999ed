// `drift movie OUT`: the frames of a run (OUT/frames/frame_*.png) as a movie, by ffmpeg.
#pragma once

#include <string>

namespace drift::app {

struct MovieArgs {
  std::string out;  ///< the run's output directory
  int fps = 24;
  std::string file;  ///< default OUT/movie.mp4
};

/// Runs ffmpeg (.mp4, .mov, .mkv: H.264; .webm: VP9; .gif; odd frame sizes padded to
/// even) into a temporary file renamed at the end. Returns what it wrote ("FILE (N frames
/// at F fps)"); throws drift::Error: exit code 2 for no frames, an unknown extension or
/// no ffmpeg on PATH, 3 when ffmpeg fails.
std::string make_movie(const MovieArgs& a);

/// The command: make_movie, its result or error printed. Returns the exit code.
int movie(const MovieArgs& a);

}  // namespace drift::app
