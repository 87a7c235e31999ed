// The in-situ viewer of a run: every viz.every steps each rank bins its particles
// into the frame's pixels, the bins are summed on rank 0 (drift::gather_frame) and
// rank 0 renders OUT/frames/frame_<step>.png. Only rank 0 touches VTK.
#pragma once

#include <mpi.h>

#include <memory>
#include <string>

#include "drift/engine.hpp"

namespace drift::viz {

class Display;
class FrameRenderer;

class Viewer {
 public:
  /// Collective. Rank 0 makes sure it can render (viz::Display) and creates
  /// OUT/frames. When it cannot: with viz.required, throws drift::Error (exit code 2)
  /// on every rank; otherwise rank 0 prints one warning and frames are off.
  Viewer(const Scene& scene, const std::string& out_dir, MPI_Comm comm);
  ~Viewer();
  bool on() const { return on_; }
  /// How frames are rendered, or why they are off (rank 0).
  const std::string& status() const { return status_; }

  /// Collective: gathers and renders the engine's current state. Throws drift::Error
  /// (exit code 3) on every rank when the frame cannot be written.
  void frame(const Engine& engine);

  std::int64_t frames() const { return frames_; }
  double gather_seconds() const { return gather_s_; }  ///< total, this rank
  double render_seconds() const { return render_s_; }  ///< total, rank 0

 private:
  MPI_Comm comm_;
  int rank_ = 0;
  bool on_ = false;
  std::string dir_, status_;
  std::unique_ptr<Display> display_;
  std::unique_ptr<FrameRenderer> renderer_;
  int width_ = 0, height_ = 0;
  std::int64_t frames_ = 0;
  double gather_s_ = 0, render_s_ = 0;
};

}  // namespace drift::viz
