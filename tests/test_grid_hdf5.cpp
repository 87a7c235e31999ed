// Gridded fields in VTKHDF ImageData files (.vtkhdf): drift reads back what it writes bit
// for bit, on its own and in a .pvd series beside .vti frames, and refuses bad files with
// their exact messages (exit code 2). The files that VTK's own reader opens are checked in
// test_grid_vtk.
#include <gtest/gtest.h>
#include <hdf5.h>
#include <mpi.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "drift/error.hpp"
#include "drift/grid.hpp"
#include "helpers.hpp"

namespace fs = std::filesystem;
using namespace drift;

namespace {

/// A folder of this rank's own.
std::string temp_dir(const std::string& name) {
  int rank = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  const std::string d =
      (fs::temp_directory_path() / ("drift-test-grid-hdf5-" + name + "-" + std::to_string(rank))).string();
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

GridGeometry geometry() {
  GridGeometry g;
  g.nx = 7;
  g.ny = 5;
  g.ox = -1;
  g.oy = 0.5;
  g.hx = 0.25;
  g.hy = 0.125;
  return g;
}

GridFrame frame(double phase) {
  const GridGeometry g = geometry();
  GridFrame f;
  for (std::size_t k = 0; k < g.nodes(); ++k) {
    f.u.push_back(std::sin(double(k) + phase));
    f.v.push_back(1.0 / (3.0 + double(k) + phase));
  }
  return f;
}

/// The message and exit code of reading `path`.
std::string err(const std::string& path, const GridArrays& a = {}) {
  try {
    read_grid_series(path, a).load(0);
  } catch (const Error& e) {
    EXPECT_EQ(e.exit_code(), 2) << e.what();
    return e.what();
  }
  return "(no error)";
}

/// Opens `path` for writing with HDF5 and hands the /VTKHDF group to `edit`.
template <class F>
void edit_vtkhdf(const std::string& path, F edit) {
  const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  ASSERT_GE(file, 0);
  const hid_t root = H5Gopen2(file, "VTKHDF", H5P_DEFAULT);
  edit(root);
  H5Gclose(root);
  H5Fclose(file);
}

void write_string_attr(hid_t obj, const char* name, const std::string& v) {
  H5Adelete(obj, name);
  const hid_t type = H5Tcopy(H5T_C_S1);
  H5Tset_size(type, v.size());
  const hid_t space = H5Screate(H5S_SCALAR);
  const hid_t a = H5Acreate2(obj, name, type, space, H5P_DEFAULT, H5P_DEFAULT);
  H5Awrite(a, type, v.data());
  H5Aclose(a);
  H5Sclose(space);
  H5Tclose(type);
}

void write_int_attr(hid_t obj, const char* name, const std::vector<long long>& v) {
  H5Adelete(obj, name);
  const hsize_t n = v.size();
  const hid_t space = H5Screate_simple(1, &n, nullptr);
  const hid_t a = H5Acreate2(obj, name, H5T_NATIVE_LLONG, space, H5P_DEFAULT, H5P_DEFAULT);
  H5Awrite(a, H5T_NATIVE_LLONG, v.data());
  H5Aclose(a);
  H5Sclose(space);
}

}  // namespace

TEST(GridHdf5, WhatDriftWritesReadsBackBitForBit) {
  const std::string d = temp_dir("back");
  const GridGeometry g = geometry();
  write_vtkhdf(d + "/a.vtkhdf", g, frame(0));
  const GridSeries one = read_grid_series(d + "/a.vtkhdf");
  EXPECT_TRUE(one.is_steady());
  EXPECT_EQ(one.geometry(), g);
  EXPECT_EQ(one.load(0).u, frame(0).u);
  EXPECT_EQ(one.load(0).v, frame(0).v);
  // A series may list .vtkhdf and .vti frames side by side.
  write_vti(d + "/b.vti", g, frame(1));
  write_vtkhdf(d + "/c.vtkhdf", g, frame(2));
  write_pvd(d + "/s.pvd", {0, 0.5, 1.5}, {"a.vtkhdf", "b.vti", "c.vtkhdf"});
  const GridSeries s = read_grid_series(d + "/s.pvd");
  EXPECT_EQ(s.times(), (std::vector<double>{0, 0.5, 1.5}));
  for (std::size_t k = 0; k < 3; ++k) {
    EXPECT_EQ(s.load(k).u, frame(double(k)).u) << k;
    EXPECT_EQ(s.load(k).v, frame(double(k)).v) << k;
  }
  // Two scalars, in float32, with a leading z of one node: VTKHDF's other spellings.
  edit_vtkhdf(d + "/a.vtkhdf", [&](hid_t root) {
    const hid_t pd = H5Gopen2(root, "PointData", H5P_DEFAULT);
    const hsize_t dims[3] = {1, hsize_t(g.ny), hsize_t(g.nx)};
    const hid_t space = H5Screate_simple(3, dims, nullptr);
    for (const char* name : {"U", "V"}) {
      const hid_t ds = H5Dcreate2(pd, name, H5T_IEEE_F32LE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
      std::vector<float> f(g.nodes());
      for (std::size_t k = 0; k < f.size(); ++k) f[k] = float(name[0] == 'U' ? frame(0).u[k] : frame(0).v[k]);
      H5Dwrite(ds, H5T_NATIVE_FLOAT, H5S_ALL, H5S_ALL, H5P_DEFAULT, f.data());
      H5Dclose(ds);
    }
    H5Sclose(space);
    H5Gclose(pd);
  });
  GridArrays uv;
  uv.u = "U";
  uv.v = "V";
  const GridFrame f = read_grid_series(d + "/a.vtkhdf", uv).load(0);
  for (std::size_t k = 0; k < g.nodes(); ++k) {
    EXPECT_EQ(f.u[k], double(float(frame(0).u[k])));
    EXPECT_EQ(f.v[k], double(float(frame(0).v[k])));
  }
}

TEST(GridHdf5, BadFilesAreRefusedNamingFileAndProblem) {
  const std::string d = temp_dir("bad");
  const GridGeometry g = geometry();
  const std::string f = "field.file '" + d;
  std::ofstream(d + "/text.vtkhdf") << "not HDF5\n";
  EXPECT_EQ(err(d + "/text.vtkhdf"), f + "/text.vtkhdf': not an HDF5 file");
  {
    const hid_t file = H5Fcreate((d + "/plain.vtkhdf").c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    H5Fclose(file);
  }
  EXPECT_EQ(err(d + "/plain.vtkhdf"), f +
                                          "/plain.vtkhdf': an HDF5 file without a /VTKHDF group: not a VTKHDF file "
                                          "(docs/FIELDS.md gives the layout)");
  const auto variant = [&](const std::string& name, auto edit) {
    write_vtkhdf(d + "/" + name, g, frame(0));
    edit_vtkhdf(d + "/" + name, edit);
    return err(d + "/" + name);
  };
  EXPECT_EQ(variant("ug.vtkhdf", [](hid_t root) { write_string_attr(root, "Type", "UnstructuredGrid"); }),
            f + "/ug.vtkhdf': a VTKHDF UnstructuredGrid, not ImageData; drift reads uniform grids (resample it, e.g. "
                "with ParaView's Resample To Image)");
  EXPECT_EQ(variant("v3.vtkhdf", [](hid_t root) { write_int_attr(root, "Version", {3, 0}); }),
            f + "/v3.vtkhdf': VTKHDF version 3.0; drift reads versions 1.x and 2.x");
  EXPECT_EQ(variant("cube.vtkhdf", [](hid_t root) { write_int_attr(root, "WholeExtent", {0, 6, 0, 4, 0, 2}); }),
            f + "/cube.vtkhdf': a 3D grid (7 x 5 x 3 nodes); drift's fields are 2D (one layer of nodes in z)");
  EXPECT_EQ(variant("shape.vtkhdf", [](hid_t root) { write_int_attr(root, "WholeExtent", {0, 7, 0, 4, 0, 0}); }),
            f + "/shape.vtkhdf': point-data array 'velocity' has shape (5, 7, 3); a grid of 8 x 5 nodes needs (5, 8) "
                "for a scalar or (5, 8, components) for a vector");
  write_vtkhdf(d + "/ok.vtkhdf", g, frame(0));
  GridArrays speed;
  speed.vector = "speed";
  EXPECT_EQ(err(d + "/ok.vtkhdf", speed),
            f + "/ok.vtkhdf': no point-data array 'speed' (point-data arrays present: 'velocity' (3 components))");
  EXPECT_EQ(variant("nan.vtkhdf",
                    [&](hid_t root) {
                      const hid_t ds = H5Dopen2(root, "PointData/velocity", H5P_DEFAULT);
                      std::vector<double> uvw(3 * g.nodes(), 0.5);
                      uvw[3 * 9 + 1] = NAN;  // v at node (2, 1)
                      H5Dwrite(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, uvw.data());
                      H5Dclose(ds);
                    }),
            f + "/nan.vtkhdf': v is not finite at node (2, 1) (got nan)");
  // A truncated file: HDF5 finds its end missing.
  fs::copy_file(d + "/ok.vtkhdf", d + "/cut.vtkhdf");
  fs::resize_file(d + "/cut.vtkhdf", fs::file_size(d + "/ok.vtkhdf") / 2);
  EXPECT_EQ(err(d + "/cut.vtkhdf").rfind(f + "/cut.vtkhdf': cannot be opened (truncated or damaged)", 0), 0u)
      << err(d + "/cut.vtkhdf");
  // A series whose frames are neither .vti nor .vtkhdf.
  write_pvd(d + "/h5.pvd", {0, 1}, {"ok.vtkhdf", "ok.h5"});
  std::ofstream(d + "/ok.h5") << "x";
  EXPECT_EQ(err(d + "/h5.pvd"), f + "/h5.pvd', frame '" + d + "/ok.h5': a series lists .vti or .vtkhdf files, not .h5");
}
