// A display VTK can render into, on a machine without one. Debian's VTK renders
// only through X and aborts the process when it cannot open a display, so this is
// checked first: $DISPLAY when it answers, else an Xvfb of our own
// (`Xvfb -displayfd N -nolisten tcp -noreset`), stopped at exit, on error and on
// SIGINT/SIGTERM. A VTK built with OSMesa or EGL needs none of this.
#pragma once

#include <sys/types.h>

#include <memory>
#include <string>

namespace drift::viz {

class Display {
 public:
  /// Makes rendering possible or throws drift::Error (exit code 2) saying why not.
  /// `width` x `height` sizes the Xvfb screen when one is started.
  static std::unique_ptr<Display> ensure(int width, int height);
  ~Display();
  Display(const Display&) = delete;
  Display& operator=(const Display&) = delete;

  /// How frames are rendered: "EGL", "OSMesa", "X display :0" or "Xvfb :N (started by drift)".
  const std::string& description() const { return what_; }

 private:
  Display(std::string what, pid_t xvfb) : what_(std::move(what)), xvfb_(xvfb) {}
  std::string what_;
  pid_t xvfb_ = -1;  ///< our Xvfb, or -1
};

/// Whether the X display `name` answers (XOpenDisplay).
bool x_display_answers(const std::string& name);

}  // namespace drift::viz
