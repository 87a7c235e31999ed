#include "drift/viz/display.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <cstring>
#include <thread>

#include <vtkNew.h>
#include <vtkRenderWindow.h>

// After VTK's headers: Xlib defines macros (Status, Bool) that VTK 9.2's vtksys uses as names.
#include <X11/Xlib.h>

#include "drift/error.hpp"
#include "drift/detail/program.hpp"

namespace drift::viz {

namespace {

volatile sig_atomic_t g_xvfb = -1;  // our Xvfb, for the signal and exit handlers

void stop_xvfb_now() {
  const pid_t p = pid_t(g_xvfb);
  if (p > 0) {
    ::kill(p, SIGTERM);
    g_xvfb = -1;
  }
}

void on_signal(int sig) {
  stop_xvfb_now();
  ::signal(sig, SIG_DFL);
  ::raise(sig);
}

/// Stops our Xvfb: SIGTERM, then SIGKILL if it has not gone after 2 s (an Xvfb busy
/// shutting down must not hang the run at its end).
void stop_and_reap(pid_t pid) {
  ::kill(pid, SIGTERM);
  for (int i = 0; i < 200; ++i) {
    if (::waitpid(pid, nullptr, WNOHANG) != 0) return;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ::kill(pid, SIGKILL);
  ::waitpid(pid, nullptr, 0);
}

/// Starts Xvfb on a free display; returns its pid and sets `name` (":N").
pid_t start_xvfb(const std::string& exe, int width, int height, std::string& name) {
  int fds[2];
  if (::pipe(fds) != 0) throw Error(std::string("cannot start Xvfb: pipe: ") + std::strerror(errno), 2);
  const std::string screen = std::to_string(width) + "x" + std::to_string(height) + "x24";
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid < 0) throw Error(std::string("cannot start Xvfb: fork: ") + std::strerror(errno), 2);
  if (pid == 0) {
    // Xvfb dies with drift, also when drift is killed (SIGKILL) and cannot stop it itself;
    // a parent already gone before the call leaves nothing to wait for.
    ::prctl(PR_SET_PDEATHSIG, SIGTERM);
    if (::getppid() != parent) ::_exit(127);
    ::close(fds[0]);
    const int null = ::open("/dev/null", O_RDWR);
    if (null >= 0) {
      ::dup2(null, 0);
      ::dup2(null, 1);
      ::dup2(null, 2);
    }
    ::setpgid(0, 0);  // a terminal's ^C goes to drift, which stops Xvfb itself
    // -noreset: an X server resets when its last client leaves, and the probe below is
    // a client; a reset between the probe and VTK's own connection would fail VTK's.
    const std::string fd = std::to_string(fds[1]);
    ::execl(exe.c_str(), "Xvfb", "-displayfd", fd.c_str(), "-nolisten", "tcp", "-noreset", "-screen", "0",
            screen.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  ::close(fds[1]);
  // Xvfb writes the display number when it is ready to accept clients.
  std::string number;
  pollfd p{fds[0], POLLIN, 0};
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (std::chrono::steady_clock::now() < deadline) {
    if (::poll(&p, 1, 100) > 0) {
      char buf[32];
      const ssize_t n = ::read(fds[0], buf, sizeof buf);
      if (n <= 0) break;
      number.append(buf, std::size_t(n));
      if (number.find('\n') != std::string::npos) break;
    }
    int status = 0;
    if (::waitpid(pid, &status, WNOHANG) == pid) break;
  }
  ::close(fds[0]);
  while (!number.empty() && (number.back() == '\n' || number.back() == ' ')) number.pop_back();
  if (number.empty() || number.find_first_not_of("0123456789") != std::string::npos) {
    stop_and_reap(pid);
    throw Error("cannot start Xvfb (" + exe + "): it did not report a display", 2);
  }
  name = ":" + number;
  return pid;
}

}  // namespace

bool x_display_answers(const std::string& name) {
  ::Display* d = XOpenDisplay(name.c_str());
  if (!d) return false;
  XCloseDisplay(d);
  return true;
}

std::unique_ptr<Display> Display::ensure(int width, int height) {
  {
    vtkNew<vtkRenderWindow> probe;  // the factory's choice; opens nothing yet
    const std::string cls = probe->GetClassName();
    if (cls.find("EGL") != std::string::npos) return std::unique_ptr<Display>(new Display("EGL", -1));
    if (cls.find("OSOpenGL") != std::string::npos) return std::unique_ptr<Display>(new Display("OSMesa", -1));
  }
  if (const char* d = std::getenv("DISPLAY"); d && *d) {
    if (x_display_answers(d)) return std::unique_ptr<Display>(new Display(std::string("X display ") + d, -1));
    throw Error(std::string("cannot render frames: DISPLAY is set to '") + d +
                    "' but that X display does not answer (unset DISPLAY to let drift start Xvfb)",
                2);
  }
  const std::string exe = find_program("Xvfb");
  if (exe.empty())
    throw Error(
        "cannot render frames: DISPLAY is unset and Xvfb is not on PATH (install xvfb, or set DISPLAY; "
        "this VTK renders through X only)",
        2);
  std::string name;
  const pid_t pid = start_xvfb(exe, width, height, name);
  g_xvfb = pid;
  static bool handlers = false;
  if (!handlers) {
    handlers = true;
    std::atexit(stop_xvfb_now);
    ::signal(SIGINT, on_signal);
    ::signal(SIGTERM, on_signal);
  }
  bool up = false;
  for (int i = 0; i < 100 && !up; ++i) {
    up = x_display_answers(name);
    if (!up) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  if (!up) {
    g_xvfb = -1;
    stop_and_reap(pid);
    throw Error("cannot render frames: the Xvfb started on " + name + " does not answer", 2);
  }
  ::setenv("DISPLAY", name.c_str(), 1);
  return std::unique_ptr<Display>(new Display("Xvfb " + name + " (started by drift)", pid));
}

Display::~Display() {
  if (xvfb_ > 0) {
    if (pid_t(g_xvfb) == xvfb_) g_xvfb = -1;
    stop_and_reap(xvfb_);
    ::unsetenv("DISPLAY");
  }
}

}  // namespace drift::viz
