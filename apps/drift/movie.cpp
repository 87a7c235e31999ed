#include "movie.hpp"

#include <spawn.h>
#include <sys/wait.h>

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <vector>

#include "drift/detail/program.hpp"
#include "drift/error.hpp"

extern char** environ;

namespace drift::app {

namespace fs = std::filesystem;

std::string make_movie(const MovieArgs& a) {
  const std::string frames = a.out + "/frames";
  std::size_t count = 0;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(frames, ec)) {
    const std::string n = e.path().filename().string();
    count += n.rfind("frame_", 0) == 0 && e.path().extension() == ".png";
  }
  if (count == 0) {
    throw Error("no frames in '" + frames + "' (run the scene with viz.every > 0)");
  }
  const std::string file = a.file.empty() ? a.out + "/movie.mp4" : a.file;
  std::string ext = fs::path(file).extension().string();
  for (char& c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));
  static const char* const formats[] = {".mp4", ".mov", ".mkv", ".webm", ".gif"};
  if (std::find(std::begin(formats), std::end(formats), ext) == std::end(formats)) {
    throw Error("--output '" + file + "': drift movie writes .mp4, .mov, .mkv (H.264), .webm (VP9) or .gif");
  }
  const std::string ffmpeg = drift::find_program("ffmpeg");
  if (ffmpeg.empty()) {
    throw Error("drift movie needs ffmpeg on PATH (Debian: apt-get install ffmpeg)");
  }
  const std::string pattern = frames + "/frame_*.png", fps = std::to_string(a.fps);
  // The frames are named by step, so a glob (in name order) rather than a numbered sequence.
  std::vector<std::string> args = {"ffmpeg",     "-y",    "-loglevel",     "error", "-framerate",
                                   fps,          "-pattern_type", "glob", "-i",     pattern};
  const std::string even = "pad=ceil(iw/2)*2:ceil(ih/2)*2";  // H.264 and VP9 in 4:2:0 want even sizes
  std::string format;
  if (ext == ".mp4" || ext == ".mov" || ext == ".mkv") {
    format = ext == ".mp4" ? "mp4" : ext == ".mov" ? "mov" : "matroska";
    args.insert(args.end(), {"-vf", even, "-c:v", "libx264", "-preset", "veryfast", "-pix_fmt", "yuv420p"});
  } else if (ext == ".webm") {
    format = "webm";
    args.insert(args.end(), {"-vf", even, "-c:v", "libvpx-vp9", "-b:v", "0", "-crf", "32", "-pix_fmt", "yuv420p"});
  } else {
    format = "gif";  // one palette for the whole movie, from its own frames
    args.insert(args.end(), {"-vf", "split[a][b];[a]palettegen[p];[b][p]paletteuse", "-loop", "0"});
  }
  // Into a temporary file, renamed when ffmpeg succeeded: never a partial movie.
  const std::string tmp = file + ".tmp";
  args.insert(args.end(), {"-f", format, tmp});
  std::vector<char*> argv;
  for (auto& s : args) argv.push_back(s.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  if (::posix_spawn(&pid, ffmpeg.c_str(), nullptr, nullptr, argv.data(), environ) != 0) {
    throw Error("cannot start ffmpeg");
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0 || !fs::exists(tmp, ec)) {
    fs::remove(tmp, ec);
    throw Error("ffmpeg could not make '" + file + "' from " + std::to_string(count) +
                    " frames (see its message above)",
                3);
  }
  fs::rename(tmp, file, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw Error("cannot write '" + file + "': " + ec.message(), 3);
  }
  return file + " (" + std::to_string(count) + " frames at " + std::to_string(a.fps) + " fps)";
}

int movie(const MovieArgs& a) {
  try {
    std::fprintf(stderr, "drift: wrote %s\n", make_movie(a).c_str());
    return 0;
  } catch (const Error& e) {
    std::fprintf(stderr, "drift: error: %s\n", e.what());
    return e.exit_code();
  }
}

}  // namespace drift::app
