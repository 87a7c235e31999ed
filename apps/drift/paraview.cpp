// `drift paraview` (paraview.hpp).
#include "paraview.hpp"

#include <cstdio>
#include <filesystem>
#include <sstream>

#include "drift/detail/palette.hpp"
#include "drift/error.hpp"
#include "drift/output.hpp"
#include "drift/scene.hpp"
#include "field_sample.hpp"

namespace drift::app {

namespace {

namespace fs = std::filesystem;

std::string rgb(const double (&c)[3]) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "[%.3f, %.3f, %.3f]", c[0], c[1], c[2]);
  return buf;
}

/// A Python string literal.
std::string quoted(const std::string& s) {
  std::string q = "'";
  for (char c : s) {
    if (c == '\\' || c == '\'') q += '\\';
    q += c;
  }
  return q + "'";
}

/// The script's text. The paths are relative to the script's folder, so that the run's
/// directory can move; a gridded field's file keeps the absolute path config.toml gives.
std::string script(const std::string& particles, const std::string& field) {
  std::ostringstream s;
  s << R"py(# ParaView script for the drift run in this folder (written by drift).
#   Explore it:    paraview --script=open_in_paraview.py      (from this folder, or give its path)
#   A picture:     pvbatch open_in_paraview.py --screenshot view.png [--time T] [--size W H]
# Particles are red, the field's speed is viridis, and the subdomain outlines are
# coloured by their load (particles over the even share: blue below 1, red above).
import argparse
import os
import sys

from paraview.simple import *  # noqa: F401,F403

HERE = os.path.dirname(os.path.abspath(__file__))
PARTICLES = )py" << quoted(particles) << R"py(
FIELD = )py" << (field.empty() ? std::string("None") : quoted(field)) << R"py(
PARTICLE_RGB = )py" << rgb(detail::kParticleRgb) << R"py(

parser = argparse.ArgumentParser(description="drift's run in ParaView")
parser.add_argument("--screenshot", help="write the view at --time to this PNG and stop")
parser.add_argument("--time", type=float, help="the time shown (default: the run's last output)")
parser.add_argument("--size", type=int, nargs=2, default=[1200, 900], help="the screenshot's width and height")
args, _ = parser.parse_known_args(sys.argv[1:])


def here(path):
    return path if os.path.isabs(path) else os.path.join(HERE, path)


def place_bar(bar, title, y):
    """A colour bar in the right-hand column, beside the domain."""
    bar.Title = title
    bar.ComponentTitle = ""
    bar.WindowLocation = "Any Location"
    bar.Orientation = "Vertical"
    bar.Position = [0.78, y]
    bar.ScalarBarLength = 0.33
    bar.HorizontalTitle = 1
    bar.ScalarBarThickness = 12
    bar.TitleFontSize = 10
    bar.LabelFontSize = 9
    bar.RangeLabelFormat = "%-#.3g"
    bar.TitleColor = bar.LabelColor = [1.0, 1.0, 1.0]


view = GetActiveViewOrCreate("RenderView")
view.InteractionMode = "2D"
view.CameraParallelProjection = 1
view.OrientationAxesVisibility = 0
try:
    view.UseColorPaletteForBackground = 0
except AttributeError:
    pass
view.Background = [0.08, 0.08, 0.10]

if FIELD:
    field = OpenDataFile(here(FIELD))
    RenameSource("field", field)
    shown = Show(field, view)
    ColorBy(shown, ("POINTS", "velocity", "Magnitude"))
    speed = GetColorTransferFunction("velocity")
    speed.ApplyPreset("Viridis (matplotlib)", True)
    speed.VectorMode = "Magnitude"
    # One colour range for the whole run: the largest speed of the first frame.
    field.UpdatePipeline(field.TimestepValues[0] if field.TimestepValues else 0.0)
    top = field.PointData["velocity"].GetRange(-1)[1]
    speed.RescaleTransferFunction(0.0, top if top > 0 else 1.0)
    speed.AutomaticRescaleRangeMode = "Never"
    shown.SetScalarBarVisibility(view, True)
    place_bar(GetScalarBar(speed, view), "speed", 0.05)

if PARTICLES.endswith(".pvd"):
    series = PVDReader(registrationName="drift run", FileName=here(PARTICLES))
    particles = ExtractBlock(registrationName="particles", Input=series, Selectors=["/Root/Block0"])
    decomposition = ExtractBlock(registrationName="decomposition", Input=series, Selectors=["/Root/Block1"])
else:
    particles = OpenDataFile(here(PARTICLES))
    RenameSource("particles", particles)
    decomposition = None
dots = Show(particles, view)
dots.ColorArrayName = ["POINTS", ""]
dots.SetRepresentationType("Points")
dots.AmbientColor = PARTICLE_RGB
dots.DiffuseColor = PARTICLE_RGB
dots.PointSize = 2
if decomposition is not None:
    boxes = Show(decomposition, view)
    boxes.SetRepresentationType("Wireframe")
    ColorBy(boxes, ("CELLS", "load"))
    load = GetColorTransferFunction("load")
    load.ApplyPreset("Cool to Warm", True)
    load.RescaleTransferFunction(0.5, 1.5)
    load.AutomaticRescaleRangeMode = "Never"
    boxes.LineWidth = 2
    boxes.SetScalarBarVisibility(view, True)
    place_bar(GetScalarBar(load, view), "load / even share", 0.55)

scene = GetAnimationScene()
scene.UpdateAnimationUsingDataTimeSteps()
times = list(GetTimeKeeper().TimestepValues or [0.0])
scene.AnimationTime = args.time if args.time is not None else times[-1]
ResetCamera(view)
# The domain in the left part of the view, the colour bars to its right.
camera = GetActiveCamera()
x, y, z = camera.GetFocalPoint()
shift = 0.28 * view.CameraParallelScale
camera.SetFocalPoint(x + shift, y, z)
px, py, pz = camera.GetPosition()
camera.SetPosition(px + shift, py, pz)
view.CameraParallelScale *= 1.08
if args.screenshot:
    SaveScreenshot(args.screenshot, view, ImageResolution=args.size)
    print("wrote " + args.screenshot)
else:
    Render(view)
)py";
  return s.str();
}

}  // namespace

std::string write_paraview_script(const std::string& out) {
  const std::string config = out + "/config.toml";
  std::error_code ec;
  if (!fs::is_regular_file(config, ec))
    throw Error("'" + out + "' holds no drift run (no config.toml)");
  std::string particles;
  if (fs::is_regular_file(out + "/particles.pvd", ec))
    particles = "particles.pvd";
  else if (fs::is_regular_file(out + "/particles.h5part", ec))
    particles = "particles.h5part";
  else
    throw Error("'" + out + "' holds no particle outputs for ParaView (run with output.pvtu_every or output.h5_every)");
  const Scene scene = load_scene(config);
  std::string field;
  if (scene.field_type == "grid") {
    field = scene.grid_field.file;
  } else if (scene.field_type != "user") {
    // A formula: its samples at the run's output times, on 256 nodes along the longer side.
    const std::int64_t every = scene.pvtu_every > 0 ? scene.pvtu_every : scene.h5_every;
    const double wx = scene.hi_x - scene.lo_x, wy = scene.hi_y - scene.lo_y;
    FieldSampleArgs fa;
    fa.scene_path = config;
    fa.nx = wx >= wy ? 256 : std::max<long long>(2, (long long)(256 * wx / wy));
    fa.ny = wy >= wx ? 256 : std::max<long long>(2, (long long)(256 * wy / wx));
    fa.frames = scene.steps / every + 1;
    fa.every = double(every) * scene.dt;
    fa.out = out + "/field/field.pvd";
    sample_field(fa);
    field = "field/field.pvd";
  }
  const std::string path = out + "/open_in_paraview.py";
  write_file_atomic(path, script(particles, field));
  return path;
}

int paraview(const ParaviewArgs& a) {
  try {
    const std::string path = write_paraview_script(a.out);
    std::fprintf(stderr,
                 "drift: wrote %s: open the run in ParaView with `paraview --script=%s`, or render it with "
                 "`pvbatch %s --screenshot view.png`\n",
                 path.c_str(), path.c_str(), path.c_str());
    return 0;
  } catch (const Error& e) {
    std::fprintf(stderr, "drift: error: %s\n", e.what());
    return e.exit_code();
  }
}

}  // namespace drift::app
