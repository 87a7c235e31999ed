#include "movie.hpp"

#include <spawn.h>
#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <vector>

#include "drift/detail/program.hpp"

extern char** environ;

namespace drift::app {

namespace fs = std::filesystem;

int movie(const MovieArgs& a) {
  const std::string frames = a.out + "/frames";
  std::size_t count = 0;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(frames, ec)) {
    const std::string n = e.path().filename().string();
    count += n.rfind("frame_", 0) == 0 && e.path().extension() == ".png";
  }
  if (count == 0) {
    std::fprintf(stderr, "drift: error: no frames in '%s' (run the scene with viz.every > 0)\n",
                 frames.c_str());
    return 2;
  }
  const std::string ffmpeg = drift::find_program("ffmpeg");
  if (ffmpeg.empty()) {
    std::fprintf(stderr, "drift: error: drift movie needs ffmpeg on PATH (Debian: apt-get install ffmpeg)\n");
    return 2;
  }
  const std::string file = a.file.empty() ? a.out + "/movie.mp4" : a.file;
  const std::string pattern = frames + "/frame_*.png", fps = std::to_string(a.fps);
  // The frames are named by step, so a glob (in name order) rather than a numbered sequence.
  std::vector<std::string> args = {
      "ffmpeg",     "-y",      "-loglevel",     "error",
      "-framerate", fps,       "-pattern_type", "glob",
      "-i",         pattern,   "-vf",           "pad=ceil(iw/2)*2:ceil(ih/2)*2",  // H.264 wants even sizes
      "-c:v",       "libx264", "-pix_fmt",      "yuv420p",
      file};
  std::vector<char*> argv;
  for (auto& s : args) argv.push_back(s.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  if (::posix_spawn(&pid, ffmpeg.c_str(), nullptr, nullptr, argv.data(), environ) != 0) {
    std::fprintf(stderr, "drift: error: cannot start ffmpeg\n");
    return 2;
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0 || !fs::exists(file, ec)) {
    std::fprintf(stderr, "drift: error: ffmpeg could not make '%s' from %zu frames (see its message above)\n",
                 file.c_str(), count);
    return 3;
  }
  std::fprintf(stderr, "drift: wrote %s (%zu frames at %d fps)\n", file.c_str(), count, a.fps);
  return 0;
}

}  // namespace drift::app
