#include "drift/viz/viewer.hpp"

#include <malloc.h>

#include <algorithm>
#include <chrono>
#include <cstdio>

#include "drift/detail/agree.hpp"
#include "drift/error.hpp"
#include "drift/detail/frame.hpp"
#include "drift/output.hpp"
#include "drift/viz/display.hpp"
#include "drift/viz/frame_renderer.hpp"

namespace drift::viz {

namespace {
using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

}  // namespace

Viewer::Viewer(const Scene& scene, const std::string& out_dir, MPI_Comm comm)
    : comm_(comm), dir_(out_dir + "/frames") {
  MPI_Comm_rank(comm_, &rank_);
  std::string err;
  if (rank_ == 0) {
    try {
      display_ = Display::ensure(scene.viz_width, scene.viz_height);
      prepare_output_dir(dir_);
      renderer_ = std::make_unique<FrameRenderer>(scene, scene.viz_width, scene.viz_height);
      status_ = "frames every " + std::to_string(scene.viz_every) + " steps into " + dir_ + "/ (" +
                display_->description() + ")";
    } catch (const Error& e) {
      err = e.what();
    }
  }
  err = first_failure(err, comm_);
  if (!err.empty()) {
    renderer_.reset();
    display_.reset();
    if (scene.viz_required) throw Error(err + " (viz.required = true)", 2);
    if (rank_ == 0)
      std::fprintf(stderr, "drift: warning: %s; frames are off (viz.required = false)\n", err.c_str());
    status_ = "off: " + err;
    return;
  }
  on_ = true;
  // A frame allocates and frees images of a few bytes a pixel (counts, positions,
  // velocities, colours): tens of megabytes at 1024². Above glibc's default threshold
  // each comes from a fresh mmap and costs its page faults again, frame after frame (half
  // of a 1024² frame's time); from the heap it is reused.
  const std::size_t image = std::size_t(scene.viz_width) * std::size_t(scene.viz_height) * 8;
  ::mallopt(M_MMAP_THRESHOLD, int(std::min<std::size_t>(std::max<std::size_t>(image * 2, 1u << 20), 32u << 20)));  // glibc's most
  ::mallopt(M_TRIM_THRESHOLD, int(std::min<std::size_t>(image * 16, 512u << 20)));
  const FrameLayout l = layout_for(scene.viz_width, scene.viz_height, scene.domain());
  width_ = l.nx;
  height_ = l.ny;
}

Viewer::~Viewer() {
  renderer_.reset();  // the render window goes before the display it uses
  display_.reset();
}

void Viewer::frame(const Engine& engine) {
  if (!on_) return;
  const auto t0 = Clock::now();
  const FrameData f = gather_frame(engine, width_, height_, 0);
  gather_s_ += since(t0);
  std::string err;
  if (rank_ == 0) {
    const auto t1 = Clock::now();
    char name[64];
    std::snprintf(name, sizeof name, "/frame_%06lld.png", static_cast<long long>(engine.step()));
    try {
      renderer_->render(f, dir_ + name);
    } catch (const Error& e) {
      err = e.what();
    }
    render_s_ += since(t1);
  }
  err = first_failure(err, comm_);
  if (!err.empty()) throw Error(err, 3);
  ++frames_;
}

}  // namespace drift::viz
