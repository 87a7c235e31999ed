// Gridded fields (drift/grid.hpp): interpolation orders, files read back, the checks of
// bad input with their exact messages, trajectories against the analytic field, psi kept
// along paths of a cellular flow, independence of the rank count, frames replaced between
// steps and frames that vanish mid-run.
#include <gtest/gtest.h>
#include <mpi.h>
#include <omp.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "drift/detail/backend_omp.hpp"
#include "drift/detail/grid_engine.hpp"
#include "drift/detail/grid_field.hpp"
#include "drift/error.hpp"
#include "drift/fields.hpp"
#include "drift/grid.hpp"
#include "helpers.hpp"

namespace fs = std::filesystem;
using namespace drift;

namespace {

int world_rank() {
  int r = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &r);
  return r;
}

/// A folder of this test's own, the same on every rank (made by rank 0).
std::string temp_dir(const std::string& name) {
  const std::string d = (fs::temp_directory_path() / ("drift-test-grid-" + name)).string();
  if (world_rank() == 0) {
    fs::remove_all(d);
    fs::create_directories(d);
  }
  MPI_Barrier(MPI_COMM_WORLD);
  return d;
}

const double kPi = 3.14159265358979323846;

/// The vortex's steady pattern at full amplitude (a = 2).
Vec2<double> vortex(double x, double y) {
  const double sx = std::sin(kPi * x), cx = std::cos(kPi * x), sy = std::sin(kPi * y), cy = std::cos(kPi * y);
  return {-2 * sx * sx * sy * cy, 2 * sx * cx * sy * sy};
}

/// The cellular flow of psi = sin(pi x) sin(pi y) / pi: u = dpsi/dy, v = -dpsi/dx.
Vec2<double> cellular(double x, double y) {
  return {std::sin(kPi * x) * std::cos(kPi * y), -std::cos(kPi * x) * std::sin(kPi * y)};
}
double psi(double x, double y) { return std::sin(kPi * x) * std::sin(kPi * y) / kPi; }

template <class F>
GridFrame sample(const GridGeometry& g, F f, double scale = 1) {
  GridFrame fr;
  fr.u.resize(g.nodes());
  fr.v.resize(g.nodes());
  for (std::int64_t j = 0; j < g.ny; ++j)
    for (std::int64_t i = 0; i < g.nx; ++i) {
      const Vec2<double> w = f(g.ox + double(i) * g.hx, g.oy + double(j) * g.hy);
      fr.u[std::size_t(j * g.nx + i)] = scale * w.x;
      fr.v[std::size_t(j * g.nx + i)] = scale * w.y;
    }
  return fr;
}

GridGeometry unit_grid(std::int64_t n) {
  GridGeometry g;
  g.nx = g.ny = n;
  g.hx = g.hy = 1.0 / double(n - 1);
  return g;
}

/// The largest velocity error of the interpolated grid at random points of [lo, hi]^2.
template <class Real, class F>
double interpolation_error(const GridGeometry& g, F f, bool cubic, int periodic_nodes = 0, double lo = 0,
                           double hi = 1) {
  const GridFrame fr = sample(g, f);
  std::vector<Vec2<Real>> uv(g.nodes());
  for (std::size_t k = 0; k < uv.size(); ++k) uv[k] = {Real(fr.u[k]), Real(fr.v[k])};
  detail::GridLayout<Real> l{Real(g.ox), Real(g.oy), Real(1 / g.hx), Real(1 / g.hy), int(g.nx), int(g.ny),
                             periodic_nodes, periodic_nodes, cubic};
  const detail::GridFrameView<Real, false> linear{uv.data()};
  const detail::GridFrameView<Real, true> bicubic{uv.data()};
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(lo, hi);
  double err = 0;
  for (int k = 0; k < 4000; ++k) {
    const Real x = Real(u(rng)), y = Real(u(rng));
    const Vec2<Real> got = cubic ? bicubic.velocity(l, x, y) : linear.velocity(l, x, y);
    const Vec2<double> want = f(double(x), double(y));
    err = std::fmax(err, std::hypot(double(got.x) - want.x, double(got.y) - want.y));
  }
  return err;
}

template <class Real>
double measured_order(bool cubic, const std::vector<std::int64_t>& sizes) {
  std::vector<double> h, e;
  for (std::int64_t n : sizes) {
    h.push_back(1.0 / double(n - 1));
    e.push_back(interpolation_error<Real>(unit_grid(n), vortex, cubic));
  }
  const double p = test::slope(h, e);
  if (world_rank() == 0)
    std::printf("  %s %s: errors %.3g (n = %lld) .. %.3g (n = %lld), order %.2f\n",
                sizeof(Real) == 8 ? "float64" : "float32", cubic ? "cubic" : "linear", e.front(),
                (long long)sizes.front(), e.back(), (long long)sizes.back(), p);
  return p;
}

void write_text(const std::string& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

std::string error_of(const std::function<void()>& fn, int* code = nullptr) {
  try {
    fn();
  } catch (const Error& e) {
    if (code) *code = e.exit_code();
    return e.what();
  }
  return "(no error)";
}

Scene grid_scene(const std::vector<std::string>& sets = {}) {
  std::vector<std::string> all = {"field.type=\"grid\"", "particles.count=500", "particles.distribution=\"uniform\"",
                                  "particles.region_lo=[0.1,0.1]", "particles.region_hi=[0.9,0.9]"};
  all.insert(all.end(), sets.begin(), sets.end());
  return test::scene("", all);
}

}  // namespace

// ---- interpolation alone ----------------------------------------------------------------

TEST(GridInterpolation, BilinearIsSecondOrderAndBicubicThird) {
  EXPECT_NEAR(measured_order<double>(false, {33, 65, 129, 257, 513}), 2.0, 0.15);
  EXPECT_NEAR(measured_order<double>(true, {33, 65, 129, 257, 513}), 3.0, 0.2);
  // float32: while the interpolation error stays above the float spacing.
  EXPECT_NEAR(measured_order<float>(false, {33, 65, 129, 257}), 2.0, 0.15);
  EXPECT_NEAR(measured_order<float>(true, {17, 33, 65}), 3.0, 0.3);
}

TEST(GridInterpolation, ExactWherePolynomialsAreAndAtTheWalls) {
  // Bilinear reproduces a + b x + c y + d x y; bicubic (with its extrapolated ghosts) every
  // quadratic, also in the cells along the walls.
  const auto bilinear = [](double x, double y) { return Vec2<double>{1 + 2 * x - 3 * y + 0.5 * x * y, x * y - 2}; };
  const auto quadratic = [](double x, double y) {
    return Vec2<double>{1 + x - y + 2 * x * x - 0.5 * y * y + 3 * x * y, x * x + y * y};
  };
  EXPECT_LT(interpolation_error<double>(unit_grid(9), bilinear, false), 1e-14);
  EXPECT_LT(interpolation_error<double>(unit_grid(9), quadratic, true), 1e-13);
}

TEST(GridInterpolation, PeriodicAxesWrapWithEitherLayout) {
  // sin(2 pi x) cos(2 pi y) on a periodic unit box: nodes at 0..1 with the last repeating
  // the first (m = n - 1), or 0..1-h without it (m = n); evaluated across the seam too.
  const auto f = [](double x, double y) {
    return Vec2<double>{std::sin(2 * kPi * x) * std::cos(2 * kPi * y), std::cos(2 * kPi * x)};
  };
  for (bool cubic : {false, true}) {
    GridGeometry repeat = unit_grid(65);
    GridGeometry open;
    open.nx = open.ny = 64;
    open.hx = open.hy = 1.0 / 64;
    EXPECT_EQ(detail::periodic_nodes(repeat.nx, repeat.hx, 1.0), 64);
    EXPECT_EQ(detail::periodic_nodes(open.nx, open.hx, 1.0), 64);
    const double a = interpolation_error<double>(repeat, f, cubic, 64, 0.0, 1.0);
    const double b = interpolation_error<double>(open, f, cubic, 64, 0.0, 1.0);
    EXPECT_LT(a, cubic ? 2e-4 : 3e-3);
    EXPECT_NEAR(a, b, 1e-12) << "the two layouts hold the same nodes";
  }
}

// ---- files ------------------------------------------------------------------------------

/// The cell of f as grid_cell found it before it worked on an int: floor(f), clamped to
/// [0, n - 2] on a closed axis (m = 0), wrapped into [0, m) on a periodic one.
template <class Real>
void expect_cells_as_floor(int n, int m) {
  std::vector<Real> fs = {Real(-3.5), Real(-1e-30), Real(-0.0), Real(0), Real(0.5), Real(n - 2), Real(n - 1),
                          Real(n - 1) + Real(0.25), Real(n + 5), Real(-2 * n) + Real(0.75)};
  if (m == 0)
    for (Real big : {Real(1e12), Real(-1e12), Real(3e9)}) fs.push_back(big);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-2.0 * n, 3.0 * n);
  for (int k = 0; k < 2000; ++k) fs.push_back(Real(u(rng)));
  for (Real f : fs) {
    Real c = std::floor(f);
    if (m == 0) c = c < Real(0) ? Real(0) : c > Real(n - 2) ? Real(n - 2) : c;
    const Real want_t = f - c;
    int want_i = int(c);
    if (m > 0) want_i = ((want_i % m) + m) % m;
    Real t = -1;
    const int i = detail::grid_cell(f, n, m, &t);
    ASSERT_EQ(i, want_i) << "f = " << f << ", n = " << n << ", m = " << m;
    // To the bit, but for the sign of a zero offset: at f = -0.0 the reference gives +0.0 and
    // grid_cell -0.0 in a build for the compiler's default CPU, and the two agree in one for
    // -march=native; a zero offset weighs the nodes alike either way.
    if (t == Real(0) && want_t == Real(0)) continue;
    ASSERT_EQ(std::memcmp(&t, &want_t, sizeof t), 0) << "f = " << f << ": t = " << t << ", want " << want_t;
  }
  // A NaN coordinate gives a cell inside the grid (its offset NaN), never an index outside.
  Real t = 0;
  const int i = detail::grid_cell(std::numeric_limits<Real>::quiet_NaN(), n, m, &t);
  EXPECT_GE(i, 0);
  EXPECT_LT(i, m > 0 ? m : n - 1);
  EXPECT_TRUE(std::isnan(t));
}

TEST(GridInterpolation, CellsAreTheFloorClampedOrWrapped) {
  for (int m : {0, 16, 17}) {
    expect_cells_as_floor<double>(17, m);
    expect_cells_as_floor<float>(17, m);
  }
  expect_cells_as_floor<double>(4097, 0);
  expect_cells_as_floor<float>(4097, 4096);
}

TEST(GridFiles, VtiAndPvdReadBackBitwise) {
  const std::string d = temp_dir("files");
  GridGeometry g;
  g.nx = 7;
  g.ny = 5;
  g.ox = -1;
  g.oy = 0.5;
  g.hx = 0.25;
  g.hy = 1.0 / 3;
  std::vector<double> times = {0.0, 0.5, 2.0};
  std::vector<std::string> files;
  std::vector<GridFrame> frames;
  for (std::size_t k = 0; k < times.size(); ++k) {
    frames.push_back(sample(g, vortex, 1.0 + double(k)));
    files.push_back("f" + std::to_string(k) + ".vti");
    if (world_rank() == 0) write_vti(d + "/" + files.back(), g, frames.back());
  }
  if (world_rank() == 0) write_pvd(d + "/s.pvd", times, files);
  MPI_Barrier(MPI_COMM_WORLD);
  const GridSeries one = read_grid_series(d + "/f1.vti");
  EXPECT_EQ(one.geometry(), g);
  EXPECT_TRUE(one.is_steady());
  EXPECT_EQ(one.load(0).u, frames[1].u);
  EXPECT_EQ(one.load(0).v, frames[1].v);
  const GridSeries s = read_grid_series(d + "/s.pvd");
  EXPECT_EQ(s.times(), times);
  for (std::size_t k = 0; k < times.size(); ++k) {
    EXPECT_EQ(s.load(k).u, frames[k].u);
    EXPECT_EQ(s.load(k).v, frames[k].v);
  }
  EXPECT_EQ(s.where(2), "field.file '" + d + "/s.pvd', frame '" + d + "/f2.vti'");
}

TEST(GridFiles, BadFilesAreRefusedNamingFileAndProblem) {
  const std::string d = temp_dir("bad");
  const GridGeometry g = unit_grid(5);
  GridFrame ok = sample(g, vortex);
  if (world_rank() == 0) {
    write_vti(d + "/ok.vti", g, ok);
    write_text(d + "/text.vti", "this is not XML\n");
    write_text(d + "/mesh.vti",
               "<?xml version=\"1.0\"?><VTKFile type=\"RectilinearGrid\"><RectilinearGrid/></VTKFile>");
    write_text(d + "/cube.vti",
               "<VTKFile type=\"ImageData\"><ImageData WholeExtent=\"0 3 0 3 0 2\" Origin=\"0 0 0\" "
               "Spacing=\"1 1 1\"><Piece Extent=\"0 3 0 3 0 2\"/></ImageData></VTKFile>");
    write_text(d + "/ascii.vti",
               "<VTKFile type=\"ImageData\"><ImageData WholeExtent=\"0 1 0 1 0 0\" Origin=\"0 0 0\" "
               "Spacing=\"1 1 1\"><Piece Extent=\"0 1 0 1 0 0\"><PointData>"
               "<DataArray type=\"Float64\" Name=\"U\" format=\"ascii\">0 1 2 3</DataArray>"
               "<DataArray type=\"Float64\" Name=\"V\" format=\"ascii\">0 1 nan 3</DataArray>"
               "</PointData><CellData><DataArray type=\"Float32\" Name=\"velocity\" NumberOfComponents=\"3\" "
               "format=\"ascii\">0 0 0</DataArray></CellData></Piece></ImageData></VTKFile>");
    GridFrame bad = ok;
    bad.v[7] = NAN;  // node (2, 1)
    GridGeometry other = g;
    other.nx = 6;
    other.hx = 0.2;
    write_vti(d + "/other.vti", other, sample(other, vortex));
    write_pvd(d + "/grids.pvd", {0, 1}, {"ok.vti", "other.vti"});
    write_pvd(d + "/back.pvd", {1, 0}, {"ok.vti", "ok.vti"});
    write_text(d + "/same.pvd",
               "<VTKFile type=\"Collection\"><Collection><DataSet timestep=\"0\" file=\"ok.vti\"/>"
               "<DataSet timestep=\"0\" file=\"ok.vti\"/></Collection></VTKFile>");
  }
  MPI_Barrier(MPI_COMM_WORLD);
  const auto err = [](const std::string& path, const GridArrays& a = {}) {
    int code = 0;
    std::string m = error_of([&] { read_grid_series(path, a); }, &code);
    EXPECT_EQ(code, 2) << m;
    return m;
  };
  const std::string f = "field.file '" + d;
  EXPECT_EQ(err(d + "/none.vti"), f + "/none.vti': no such file");
  EXPECT_EQ(err(d + "/ok.txt"), f + "/ok.txt': no such file");
  fs::copy_file(d + "/ok.vti", d + "/ok" + std::to_string(world_rank()) + ".h5");
  EXPECT_EQ(err(d + "/ok" + std::to_string(world_rank()) + ".h5"),
            f + "/ok" + std::to_string(world_rank()) +
                ".h5': not a VTK ImageData file (.vti or .vtkhdf) or a ParaView data file (.pvd) listing "
                "them");
  EXPECT_EQ(err(d + "/text.vti").rfind(f + "/text.vti': not a VTK XML file (", 0), 0u);
  EXPECT_EQ(err(d + "/mesh.vti"), f +
                                      "/mesh.vti': a RectilinearGrid has non-uniform spacing; drift reads uniform "
                                      "grids (ImageData, .vti): resample it, e.g. with ParaView's Resample To Image");
  EXPECT_EQ(err(d + "/cube.vti"),
            f + "/cube.vti': a 3D grid (4 x 4 x 3 nodes); drift's fields are 2D (one layer of nodes in z)");
  EXPECT_EQ(err(d + "/ascii.vti"), f +
                                       "/ascii.vti': no point-data array 'velocity' (point-data arrays present: 'U' "
                                       "(1 components), 'V' (1 components)); 'velocity' is cell data, and drift "
                                       "needs values at the nodes (point data)");
  GridArrays uv;
  uv.u = "U";
  uv.v = "V";
  EXPECT_EQ(err(d + "/ascii.vti", uv), f + "/ascii.vti': v is not finite at node (0, 1) (got nan)");
  EXPECT_EQ(err(d + "/grids.pvd"), f + "/grids.pvd', frame '" + d +
                                       "/other.vti': its grid [0, 1] x [0, 1] (6 x 5 nodes) differs from the first "
                                       "frame's [0, 1] x [0, 1] (5 x 5 nodes)");
  EXPECT_EQ(err(d + "/back.pvd"), f + "/back.pvd': timesteps must increase down the collection (0 follows 1)");
  EXPECT_EQ(err(d + "/same.pvd"),
            f + "/same.pvd': two data sets at timestep 0 (a series of pieces or parts); drift reads one file per time");
  // A truncated file: its appended data end early.
  if (world_rank() == 0) {
    const auto size = fs::file_size(d + "/ok.vti");
    fs::copy_file(d + "/ok.vti", d + "/cut.vti");
    fs::resize_file(d + "/cut.vti", size - 100);
  }
  MPI_Barrier(MPI_COMM_WORLD);
  EXPECT_EQ(err(d + "/cut.vti"),
            f + "/cut.vti', array 'velocity': its data end early (the file is truncated or damaged)");
}

TEST(GridFiles, NonFiniteValuesGivenInCodeAreNamed) {
  const GridGeometry g = unit_grid(4);
  GridFrame f = sample(g, vortex);
  f.u[13] = INFINITY;
  EXPECT_EQ(error_of([&] { GridSeries::steady(g, f); }), "field: frame 0: u is not finite at node (1, 3) (got inf)");
  EXPECT_EQ(error_of([&] { GridSeries::in_memory(g, {0, 1}, {sample(g, vortex), sample(g, vortex)}); }),
            "(no error)");
  EXPECT_EQ(error_of([&] { GridSeries::in_memory(g, {1, 1}, {sample(g, vortex), sample(g, vortex)}); }),
            "field: frame times must increase (frame 1 at 1 follows frame 0 at 1)");
}

// ---- the grid against the scene ---------------------------------------------------------

TEST(GridScene, GridMustCoverDomainAndSeriesTheRun) {
  GridGeometry g = unit_grid(9);
  g.ox = 0.1;
  const GridSeries small = GridSeries::steady(g, sample(g, vortex));
  EXPECT_EQ(error_of([&] { make_engine(grid_scene(), small, MPI_COMM_WORLD); }),
            "field: the grid [0.1, 1.1] x [0, 1] (9 x 9 nodes) does not cover the domain [0, 1] x [0, 1]");
  const GridGeometry h = unit_grid(9);
  GridGeometry shifted = h;
  shifted.hx = 0.13;
  EXPECT_EQ(error_of([&] {
              make_engine(grid_scene({"domain.boundary=\"periodic\""}), GridSeries::steady(shifted, sample(shifted, vortex)),
                          MPI_COMM_WORLD);
            }),
            "field: the grid [0, 1.04] x [0, 1] (9 x 9 nodes) does not fit the domain [0, 1] x [0, 1], which is "
            "periodic: the grid must start at domain.lo and its nodes span one period, either with the last node "
            "repeating the first ((n - 1) spacings = the width) or without it (n spacings = the width)");
  const GridSeries series = GridSeries::in_memory(h, {0, 1, 2}, {sample(h, vortex), sample(h, vortex), sample(h, vortex)});
  EXPECT_EQ(error_of([&] { make_engine(grid_scene({"time.dt=0.01", "time.steps=300"}), series, MPI_COMM_WORLD); }),
            "field: the run's times 0 to 3 (time.t0 + time.steps x time.dt) are not all within the series' frames: "
            "the first frame is at 0, the last at 2");
  const GridGeometry tiny = unit_grid(3);
  EXPECT_EQ(error_of([&] {
              make_engine(grid_scene({"field.interpolation=\"cubic\""}), GridSeries::steady(tiny, sample(tiny, vortex)),
                          MPI_COMM_WORLD);
            }),
            "field: field.interpolation = \"cubic\" needs at least 4 x 4 nodes (got 3 x 3)");
  EXPECT_EQ(error_of([&] { make_engine(grid_scene(), MPI_COMM_WORLD); }),
            "test: field.type = \"grid\" needs field.file (a .vti or .pvd file), or the grid given in code "
            "(drift/grid.hpp)");
  EXPECT_EQ(error_of([&] { test::scene("field.u = \"U\"\n"); }),
            "test: keys 'field.u' and 'field.v' name the grid's scalar arrays together: give both names or neither "
            "(got field.u = \"U\" alone)");
  EXPECT_EQ(error_of([&] { test::scene("field.u = \"U\"\nfield.v = \"V\"\n"); }),
            "test: keys 'field.u' and 'field.v' are array names only for field.type = \"grid\" (field.type = "
            "\"vortex\" takes numbers)");
}

TEST(GridFiles, StrideKeepsEveryNthNodeOfTheFile) {
  const std::string d = temp_dir("stride");
  GridGeometry g = unit_grid(9);
  g.ny = 7;  // 9 x 7 nodes, spacing 1/8: every 2nd keeps 5 x 4, every 4th 3 x 2
  g.hy = 1.0 / 6;
  const std::vector<double> times = {0.0, 1.0};
  const std::vector<GridFrame> frames = {sample(g, vortex), sample(g, cellular)};
  if (world_rank() == 0) {
    write_vti(d + "/a.vti", g, frames[0]);
    write_vti(d + "/b.vti", g, frames[1]);
    write_pvd(d + "/s.pvd", times, {"a.vti", "b.vti"});
  }
  MPI_Barrier(MPI_COMM_WORLD);
  const GridSeries fine = read_grid_series(d + "/s.pvd");
  const GridSeries two = coarsen_grid(fine, 2);
  EXPECT_EQ(two.geometry().nx, 5);
  EXPECT_EQ(two.geometry().ny, 4);
  EXPECT_DOUBLE_EQ(two.geometry().hx, 0.25);
  EXPECT_DOUBLE_EQ(two.geometry().hy, 1.0 / 3);
  EXPECT_EQ(two.times(), times);
  for (std::size_t k = 0; k < 2; ++k) {
    const GridFrame f = two.load(k);
    for (std::int64_t j = 0; j < 4; ++j)
      for (std::int64_t i = 0; i < 5; ++i) {
        EXPECT_EQ(f.u[std::size_t(i + 5 * j)], frames[k].u[std::size_t(2 * i + 9 * 2 * j)]);
        EXPECT_EQ(f.v[std::size_t(i + 5 * j)], frames[k].v[std::size_t(2 * i + 9 * 2 * j)]);
      }
  }
  EXPECT_EQ(two.where(1), "field.file '" + d + "/s.pvd', frame '" + d + "/b.vti' at field.stride = 2");
  EXPECT_EQ(coarsen_grid(fine, 1).geometry(), g);
  EXPECT_EQ(error_of([&] { coarsen_grid(fine, 7); }),
            "field.file '" + d + "/s.pvd', frame '" + d + "/a.vti' at field.stride = 7: every 7th node of its 9 x 7 "
            "leaves 2 x 1 (a grid needs at least 2 x 2)");
  // From a scene: the engine runs the coarse grid; every 3rd node of 9 (0, 3, 6) stops short of
  // the wall at 1, which the message says.
  if (world_rank() == 0) write_vti(d + "/c.vti", unit_grid(9), sample(unit_grid(9), vortex));
  MPI_Barrier(MPI_COMM_WORLD);
  const std::string file = "field.file=\"" + d + "/c.vti\"";
  auto e = make_engine(grid_scene({file, "field.stride=4"}), MPI_COMM_WORLD);
  auto* grid = dynamic_cast<GridEngine*>(e.get());
  ASSERT_NE(grid, nullptr);
  EXPECT_EQ(grid->grid_geometry().nx, 3);
  EXPECT_DOUBLE_EQ(grid->grid_geometry().hx, 0.5);
  int code = 0;
  EXPECT_EQ(error_of([&] { make_engine(grid_scene({file, "field.stride=3"}), MPI_COMM_WORLD); }, &code),
            "field.file '" + d + "/c.vti' at field.stride = 3: the grid [0, 0.75] x [0, 0.75] (3 x 3 nodes) does not "
            "cover the domain [0, 1] x [0, 1]");
  EXPECT_EQ(code, 2);
  EXPECT_EQ(error_of([&] { test::scene("[field]\nstride = 0\n"); }),
            "test: key 'field.stride' must be an integer from 1 to 1024 (got 0)");
  // The resolved scene keeps the stride.
  EXPECT_EQ(parse_scene(to_toml(grid_scene({file, "field.stride=4"})), "again").grid_field.stride, 4);
}

TEST(GridScene, FieldFileIsFoundBesideTheSceneFile) {
  const std::string d = temp_dir("beside");
  if (world_rank() == 0) write_text(d + "/s.toml", "[field]\ntype = \"grid\"\nfile = \"data/g.vti\"\n");
  MPI_Barrier(MPI_COMM_WORLD);
  const Scene s = load_scene(d + "/s.toml");
  EXPECT_EQ(s.grid_field.file, (fs::path(d) / "data/g.vti").string());
  // The resolved scene (config.toml) keeps the absolute path and the array names.
  const Scene again = parse_scene(to_toml(s), "again");
  EXPECT_EQ(again.grid_field.file, s.grid_field.file);
  const Scene named = test::scene("[field]\ntype = \"grid\"\nu = \"U\"\nv = \"V\"\ninterpolation = \"cubic\"\n");
  const Scene back = parse_scene(to_toml(named), "back");
  EXPECT_EQ(back.grid_field.u, "U");
  EXPECT_EQ(back.grid_field.v, "V");
  EXPECT_EQ(back.interpolation, Interpolation::cubic);
}

// ---- engines ----------------------------------------------------------------------------

namespace {

/// The vortex sampled on n x n nodes every `every` in time over [0, span].
GridSeries vortex_series(std::int64_t n, double every, double span, double period) {
  const GridGeometry g = unit_grid(n);
  std::vector<double> times;
  std::vector<GridFrame> frames;
  for (int k = 0; double(k) * every <= span + 1e-12; ++k) {
    const double t = double(k) * every;
    times.push_back(t);
    frames.push_back(sample(g, vortex, std::cos(kPi * t / period)));
  }
  return GridSeries::in_memory(g, times, std::move(frames));
}

ParticleData run_grid(const Scene& s, const GridSeries& series, MPI_Comm comm) {
  auto e = make_engine(s, series, comm);
  e->advance(s.steps);
  return test::gather_everywhere(*e, comm);
}

}  // namespace

TEST(GridEngine, VortexTrajectoriesConvergeToTheAnalyticRun) {
  // Half a period of the vortex (the farthest from the start): the grid and the frame
  // spacing halved together, the error against the analytic field falls about 4 times.
  const Scene analytic =
      test::scene("", {"particles.count=400", "field.period=4", "time.dt=0.005", "time.steps=400"});
  const ParticleData ref = test::run_and_gather(analytic, MPI_COMM_SELF);
  for (const char* scheme : {"linear", "cubic"}) {
    std::vector<double> h, e;
    for (std::int64_t n : {17, 33, 65, 129}) {
      const double every = 0.5 * 16.0 / double(n - 1);
      Scene s = analytic;
      s = test::scene(to_toml(analytic), {"field.type=\"grid\"", std::string("field.interpolation=\"") + scheme + "\""});
      const ParticleData p = run_grid(s, vortex_series(n, every, 2.0, 4.0), MPI_COMM_SELF);
      h.push_back(1.0 / double(n - 1));
      e.push_back(test::max_distance(ref, p));
    }
    const double order = test::slope(h, e);
    if (world_rank() == 0)
      std::printf("  %s: trajectory errors %.3g (17^2, frames every %.3g) .. %.3g (129^2), order %.2f\n", scheme,
                  e.front(), 0.5, e.back(), order);
    // Linear in time bounds both schemes at second order.
    EXPECT_NEAR(order, 2.0, 0.3) << scheme;
  }
}

TEST(GridEngine, CellularFlowKeepsPsiAlongPathsToTheInterpolationsOrder) {
  const Scene base = test::scene("", {"particles.count=300", "particles.distribution=\"uniform\"",
                                      "particles.region_lo=[0.05,0.05]", "particles.region_hi=[0.95,0.95]",
                                      "field.type=\"grid\"", "time.dt=0.002", "time.steps=500"});
  for (const char* scheme : {"linear", "cubic"}) {
    std::vector<double> h, e;
    for (std::int64_t n : {17, 33, 65}) {
      const Scene s = test::scene(to_toml(base), {std::string("field.interpolation=\"") + scheme + "\""});
      const GridGeometry g = unit_grid(n);
      auto engine = make_engine(s, GridSeries::steady(g, sample(g, cellular)), MPI_COMM_SELF);
      const ParticleData p0 = engine->gather_particles(0);
      engine->advance(s.steps);
      const ParticleData p1 = engine->gather_particles(0);
      double worst = 0;
      for (std::size_t k = 0; k < p0.size(); ++k)
        worst = std::fmax(worst, std::fabs(psi(p1.x[k], p1.y[k]) - psi(p0.x[k], p0.y[k])));
      h.push_back(1.0 / double(n - 1));
      e.push_back(worst);
    }
    const double order = test::slope(h, e);
    if (world_rank() == 0)
      std::printf("  %s: |psi drift| %.3g (17^2) .. %.3g (65^2), order %.2f\n", scheme, e.front(), e.back(), order);
    EXPECT_GT(order, std::string(scheme) == "cubic" ? 2.6 : 1.8) << scheme;
  }
}

TEST(GridEngine, ResultsDoNotDependOnTheRankCount) {
  // A series (frames spanning launches) with Kahan compensation off and on, both schemes:
  // every rank count gives the bits of one rank. One rank advances more particles than a
  // frame has nodes (2000, 33^2) and blends the frames once for each stage time; on three
  // ranks each particle blends the nodes it loads.
  for (const char* scheme : {"linear", "cubic"})
    for (const char* comp : {"off", "kahan"}) {
      const Scene s = grid_scene({"time.dt=0.01", "time.steps=150", "particles.count=2000",
                                  std::string("field.interpolation=\"") + scheme + "\"",
                                  std::string("compensation=\"") + comp + "\"", "migration.exchange_every=4",
                                  "balance.mode=\"every\"", "balance.every=40"});
      const GridSeries series = vortex_series(33, 0.25, 1.5, 8.0);
      const ParticleData all = run_grid(s, series, MPI_COMM_WORLD);
      const ParticleData one = run_grid(s, series, MPI_COMM_SELF);
      ASSERT_EQ(all.size(), one.size());
      EXPECT_EQ(all.id, one.id);
      EXPECT_EQ(all.x, one.x) << scheme << " " << comp;
      EXPECT_EQ(all.y, one.y) << scheme << " " << comp;
    }
}

TEST(GridEngine, ResultsDoNotDependOnTheThreadCount) {
  const Scene s = grid_scene({"time.dt=0.01", "time.steps=100", "particles.count=3000",
                              "field.interpolation=\"cubic\""});
  const GridSeries series = vortex_series(33, 0.25, 1.0, 8.0);
  const int threads = omp_get_max_threads();
  EngineSetup omp;
  omp.backend = BackendKind::omp;
  const auto run = [&](int n) {
    auto e = make_engine(s, series, MPI_COMM_SELF, omp);
    omp_set_num_threads(n);  // after make_engine, which may share the cores between ranks
    e->advance(s.steps);
    return e->gather_particles(0);
  };
  const ParticleData one = run(1), two = run(2), three = run(3);
  omp_set_num_threads(threads);
  EXPECT_EQ(one.x, two.x);
  EXPECT_EQ(one.y, two.y);
  EXPECT_EQ(one.x, three.x);
  EXPECT_EQ(one.y, three.y);
}

TEST(GridEngine, FramesReplacedBetweenSteps) {
  // A solver's coupling: a steady grid given in code, replaced between steps.
  for (const char* precision : {"float64", "float32"}) {
    const Scene s = grid_scene({std::string("precision=\"") + precision + "\""});
    const GridGeometry g = unit_grid(5);
    const auto uniform = [](double u, double v) {
      return [u, v](double, double) { return Vec2<double>{u, v}; };
    };
    auto e = make_engine(s, GridSeries::steady(g, sample(g, uniform(0.1, 0.0))), MPI_COMM_WORLD);
    std::vector<double> u, v;
    e->sample_velocity({0.3}, {0.6}, 0.0, &u, &v);
    EXPECT_NEAR(u[0], 0.1, 1e-7);
    e->advance(1);
    e->set_frame(0, sample(g, uniform(-0.2, 0.3)));
    e->sample_velocity({0.3}, {0.6}, e->time(), &u, &v);
    EXPECT_NEAR(u[0], -0.2, 1e-7);
    EXPECT_NEAR(v[0], 0.3, 1e-7);
    // From arrays in the backend's memory (host memory on the OpenMP backend, which this
    // test, compiled by the host compiler, can fill), in the run's precision.
    const GridFrame f = sample(g, uniform(0.05, -0.4));
    if (e->backend_name() != "omp") {
      e->set_frame(0, f);
    } else if (std::string(precision) == "float64") {
      e->set_frame_device(0, f.u.data(), f.v.data());
    } else {
      const std::vector<float> fu(f.u.begin(), f.u.end()), fv(f.v.begin(), f.v.end());
      e->set_frame_device(0, fu.data(), fv.data());
    }
    const ParticleData before = test::gather_everywhere(*e, MPI_COMM_WORLD);
    e->advance(10);
    const ParticleData after = test::gather_everywhere(*e, MPI_COMM_WORLD);
    for (std::size_t k = 0; k < before.size(); ++k) {
      EXPECT_NEAR(after.x[k] - before.x[k], 0.05 * 10 * s.dt, 1e-6);
      EXPECT_NEAR(after.y[k] - before.y[k], -0.4 * 10 * s.dt, 1e-6);
    }
    EXPECT_EQ(error_of([&] { e->set_frame(1, f); }), "field: frame 1 does not exist (the series has 1)");
  }
}

TEST(GridEngine, ASeriesHoldsOnlyTheFramesAroundTheTimeAndSamplesAnyTime) {
  const std::string d = temp_dir("held");
  const GridGeometry g = unit_grid(17);
  std::vector<double> times;
  std::vector<std::string> files;
  for (int k = 0; k <= 20; ++k) {
    times.push_back(k / 10.0);
    files.push_back("f" + std::to_string(k) + ".vti");
    if (world_rank() == 0) write_vti(d + "/" + files.back(), g, sample(g, vortex, std::cos(kPi * times.back() / 8)));
  }
  if (world_rank() == 0) write_pvd(d + "/s.pvd", times, files);
  MPI_Barrier(MPI_COMM_WORLD);
  const Scene s = grid_scene({"field.file=\"" + d + "/s.pvd\"", "time.dt=0.01", "time.steps=200"});
  auto e = make_engine(s, MPI_COMM_WORLD);
  auto* grid = dynamic_cast<GridEngine*>(e.get());
  ASSERT_NE(grid, nullptr);
  EXPECT_EQ(grid->grid_times().size(), 21u);
  std::vector<double> u0, v0, u, v;
  e->sample_velocity({0.3}, {0.6}, 0.0, &u0, &v0);
  e->advance(100);
  // Of 21 frames at most 10 in memory: the two around the time, those read ahead (2 on the
  // host, 4 on a device), three blended for the step's stage times (500 particles, 289
  // nodes) and one spare.
  EXPECT_LE(grid->grid_bytes(), 10 * g.nodes() * 2 * sizeof(double));
  // A time far from the frames held: loaded for the call, the same value.
  e->sample_velocity({0.3}, {0.6}, 0.0, &u, &v);
  EXPECT_EQ(u, u0);
  EXPECT_EQ(v, v0);
  // A frame that vanishes before the run reads it (beyond the frames read ahead: up to 4
  // after the two held) stops the run with exit code 3, on every rank, at the step that
  // needs it.
  MPI_Barrier(MPI_COMM_WORLD);
  if (world_rank() == 0) fs::remove(d + "/f19.vti");
  MPI_Barrier(MPI_COMM_WORLD);
  int code = 0;
  const std::string m = error_of([&] { e->advance(100); }, &code);
  EXPECT_EQ(code, 3);
  EXPECT_EQ(m, "field.file '" + d + "/s.pvd', frame '" + d + "/f19.vti': cannot read '" + d +
                   "/f19.vti': No such file or directory");
  EXPECT_EQ(e->step(), 180);
}

/// Two frames blended once for a stage time (GridFrames::blend_for, when a launch advances
/// at least as many particles as a frame has nodes) give the velocities of the two frames
/// blended at each node a particle loads, to the last bit: in both precisions, bilinear and
/// bicubic, closed and periodic. A stage time on a frame reads that frame alone. A time
/// blended for the launch before is kept (the same memory), until a frame is replaced.
template <class Real>
void expect_blends_agree(bool cubic, bool periodic) {
  const GridGeometry g = unit_grid(periodic ? 16 : 17);
  GridGeometry gp = g;
  if (periodic) gp.hx = gp.hy = 1.0 / 16;  // 16 spacings a period, without the repeated node
  const GridGeometry& geo = periodic ? gp : g;
  std::vector<GridFrame> frames;
  for (double a : {1.0, -0.7, 0.4}) frames.push_back(sample(geo, vortex, a));
  const GridSeries series = GridSeries::in_memory(geo, {0.0, 0.3, 1.0}, std::move(frames));
  std::vector<std::string> sets = {std::string("field.interpolation=\"") + (cubic ? "cubic" : "linear") + "\""};
  if (periodic) sets.push_back("domain.boundary=\"periodic\"");
  const Scene s = grid_scene(sets);
  detail::GridFrames<Real, OmpBackend> held(series, s, MPI_COMM_SELF);
  // One step within a frame interval (3 stage times), and two steps across frame 1's time
  // (5 distinct ones: the end of the first step is the start of the second).
  detail::LaunchSpan one, two;
  one.t0 = 0.2;
  one.t1 = 0.3;
  one.stage_times = {0.2, 0.25, 0.3};
  two.t0 = 0.25;
  two.t1 = 0.45;
  two.stage_times = {0.25, 0.3, 0.35, 0.35, 0.4, 0.45};
  auto check = [&](const detail::LaunchSpan& span, bool blended) {
    const detail::GridField<Real> f = held.view();
    std::mt19937_64 rng(3);
    std::uniform_real_distribution<double> u(0, 1);
    for (double t : span.stage_times) {
      const auto once = f.at(t);  // blended once when `blended`; at t = 0.3 frame 1 alone
      EXPECT_EQ(once.f.nodes.two, !blended && t != 0.3) << "t = " << t;
      detail::GridSlice<Real, false, true> at_nodes{f.g, {f.around(t)}};
      detail::GridSlice<Real, true, true> at_nodes_cubic{f.g, {f.around(t)}};
      for (int k = 0; k < 500; ++k) {
        const Real x = Real(u(rng)), y = Real(u(rng));
        const Vec2<Real> a = cubic ? f.template as<true>().at(t).velocity(x, y) : once.velocity(x, y);
        const Vec2<Real> b = cubic ? at_nodes_cubic.velocity(x, y) : at_nodes.velocity(x, y);
        ASSERT_EQ(std::memcmp(&a, &b, sizeof a), 0) << "t = " << t << " at (" << x << ", " << y << ")";
      }
    }
  };
  const Vec2<Real>* first_at_025 = nullptr;
  for (const detail::LaunchSpan* launch : {&one, &two}) {
    for (std::size_t slots : {std::size_t(10), std::size_t(geo.nodes())}) {
      detail::LaunchSpan span = *launch;
      span.slots = slots;
      held.prepare(span);
      const bool blended = slots >= geo.nodes();
      EXPECT_EQ(held.single_frame_slices(), blended);
      check(span, blended);
      if (blended && launch == &one) first_at_025 = held.view().at(0.25).f.nodes.uv;
      // 0.25, blended for `one`, is kept for `two`
      if (blended && launch == &two) {
        EXPECT_EQ(held.view().at(0.25).f.nodes.uv, first_at_025);
      }
    }
  }
  // A frame replaced: every time blended from it is blended again.
  held.replace(1, sample(geo, vortex, 2.5));
  held.replace(0, sample(geo, vortex, -1.5));
  detail::LaunchSpan span = two;
  span.slots = geo.nodes();
  held.prepare(span);
  EXPECT_TRUE(held.single_frame_slices());
  check(span, true);
}

TEST(GridEngine, FramesBlendedOnceGiveTheVelocitiesOfFramesBlendedAtEachNode) {
  for (bool cubic : {false, true})
    for (bool periodic : {false, true}) {
      SCOPED_TRACE(std::string(cubic ? "cubic" : "linear") + (periodic ? ", periodic" : ", closed"));
      expect_blends_agree<double>(cubic, periodic);
      expect_blends_agree<float>(cubic, periodic);
    }
}
