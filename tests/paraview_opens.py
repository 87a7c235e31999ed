# ParaView (pvpython/pvbatch) opens what drift writes, each file with the reader that
# ParaView picks by itself, and finds the points, arrays and times drift wrote.
#   pvbatch tests/paraview_opens.py RUN_DIR PARTICLES STEPS_WRITTEN GRID.pvd FRAMES SCREENSHOT.png
import os
import sys

from paraview.simple import OpenDataFile, ExtractBlock, Show, GetActiveViewOrCreate, SaveScreenshot, ResetCamera

run, particles, written, grid, grid_frames, png = sys.argv[1:7]
particles, written, grid_frames = int(particles), int(written), int(grid_frames)
failures = []


def check(what, ok, detail=""):
    print(("ok   " if ok else "FAIL ") + what + ("" if ok else ": " + detail))
    if not ok:
        failures.append(what)


def opened(path, reader):
    r = OpenDataFile(path)
    check(path + " opens", r is not None, "OpenDataFile returned None")
    if r is None:
        return None
    check(path + " opens with " + reader, r.GetXMLName() == reader, "picked " + r.GetXMLName())
    return r


def at_last_time(r):
    times = list(r.TimestepValues) if r.TimestepValues else [0.0]
    r.UpdatePipeline(times[-1])
    return times, r.GetDataInformation()


def check_snapshots(name, r, arrays):
    """A snapshot series: its times, every particle, points at (x, y, 0), its arrays."""
    times, info = at_last_time(r)
    b = info.GetBounds()
    check("%s: %d times" % (name, written), len(times) == written, str(times))
    check("%s: %d points" % (name, particles), info.GetNumberOfPoints() == particles, str(info.GetNumberOfPoints()))
    check("%s: z = 0" % name, b[4] == 0.0 and b[5] == 0.0, str(b))
    check("%s: x, y inside the unit box" % name, 0 <= b[0] <= b[1] <= 1 and 0 <= b[2] <= b[3] <= 1, str(b))
    check("%s: arrays %s" % (name, ", ".join(sorted(arrays))), set(arrays) <= {a.Name for a in r.PointData},
          str([a.Name for a in r.PointData]))


# The H5Part snapshots: z a coordinate of zeros, not the id.
r = opened(run + "/particles.h5part", "H5PartReader")
if r:
    check_snapshots("h5part", r, {"id", "x", "y", "age", "speed"})

# The XDMF sidecar, with ParaView's XDMF 2 reader (its Xdmf3 reader would crash on it).
r = opened(run + "/particles.xdmf2", "XdmfReader")
if r:
    check_snapshots("xdmf2", r, {"id", "age", "speed"})

# The PVTU series: particles (block 0) and the decomposition (block 1) over time.
r = opened(run + "/particles.pvd", "PVDReader")
if r:
    times, info = at_last_time(r)
    check("pvd: %d times" % written, len(times) == written, str(times))
    p = ExtractBlock(Input=r, Selectors=["/Root/Block0"])
    p.UpdatePipeline(times[-1])
    check("pvd: %d particles" % particles, p.GetDataInformation().GetNumberOfPoints() == particles,
          str(p.GetDataInformation().GetNumberOfPoints()))
    check("pvd: particle arrays id, rank, velocity, age, speed",
          {"id", "rank", "velocity", "age", "speed"} <= {a.Name for a in p.PointData},
          str([a.Name for a in p.PointData]))
    d = ExtractBlock(Input=r, Selectors=["/Root/Block1"])
    d.UpdatePipeline(times[-1])
    check("pvd: decomposition cells carry count, load, rank",
          {"count", "load", "rank"} <= {a.Name for a in d.CellData}, str([a.Name for a in d.CellData]))

# A gridded field as drift writes it (a .pvd series of .vti frames).
r = opened(grid, "PVDReader")
if r:
    times, info = at_last_time(r)
    check("grid: %d frames" % grid_frames, len(times) == grid_frames, str(times))
    names = {a.Name: a.GetNumberOfComponents() for a in r.PointData}
    check("grid: a 3-component velocity", names.get("velocity") == 3, str(names))
    check("grid: an image", info.GetDataSetTypeAsString() in ("vtkImageData", "vtkUniformGrid"),
          info.GetDataSetTypeAsString())

# The run's own ParaView script: it loads, renders, and the picture is not empty.
if len(sys.argv) > 7:
    script = sys.argv[7]
    with open(script) as f:
        code = compile(f.read(), script, "exec")
    sys.argv = [script, "--screenshot", png]
    exec(code, {"__name__": "__main__", "__file__": script})
else:
    r = OpenDataFile(run + "/particles.h5part")
    view = GetActiveViewOrCreate("RenderView")
    Show(r, view)
    ResetCamera(view)
    SaveScreenshot(png, view, ImageResolution=[400, 300])

from vtkmodules.vtkIOImage import vtkPNGReader  # noqa: E402

img = vtkPNGReader()
img.SetFileName(png)
img.Update()
out = img.GetOutput()
dims = out.GetDimensions()
check("screenshot written", dims[0] > 0 and dims[1] > 0, str(dims))
if dims[0] > 0:
    pix = out.GetPointData().GetScalars()
    colours = {pix.GetTuple(i)[:3] for i in range(0, pix.GetNumberOfTuples(), 7)}
    check("screenshot shows something (more than 8 colours)", len(colours) > 8, str(len(colours)))

print("%d failure(s)" % len(failures))
sys.stdout.flush()
# Without ParaView's teardown: with Xvfb it ends in a GLX error that sets the exit code.
os._exit(1 if failures else 0)
