// Gridded fields and VTK, the library ParaView reads and writes with: .vti files that VTK
// writes in each of its encodings read back by drift bit for bit, and drift's own .vti
// read by VTK's reader with the values drift wrote.
#include <gtest/gtest.h>
#include <mpi.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>
#include <string>

#include <vtkDoubleArray.h>
#include <vtkFloatArray.h>
#include <vtkImageData.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkXMLImageDataReader.h>
#include <vtkXMLImageDataWriter.h>

#include "drift/grid.hpp"

namespace fs = std::filesystem;
using namespace drift;

namespace {

std::string temp_dir() {
  int rank = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  const std::string d = (fs::temp_directory_path() / ("drift-test-grid-vtk-" + std::to_string(rank))).string();
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

/// A 9 x 6 image with origin (-0.5, 0.25), spacing (0.125, 0.2): u = x + 2 y, v = x y, in a
/// vector of `comps` components (Float64 or Float32) and as scalars U and V.
template <class Array>
vtkNew<vtkImageData> image(int comps) {
  vtkNew<vtkImageData> img;
  img->SetDimensions(9, 6, 1);
  img->SetOrigin(-0.5, 0.25, 0);
  img->SetSpacing(0.125, 0.2, 1);
  vtkNew<Array> vel, u, v;
  vel->SetName("velocity");
  vel->SetNumberOfComponents(comps);
  vel->SetNumberOfTuples(img->GetNumberOfPoints());
  u->SetName("U");
  v->SetName("V");
  u->SetNumberOfTuples(img->GetNumberOfPoints());
  v->SetNumberOfTuples(img->GetNumberOfPoints());
  for (vtkIdType k = 0; k < img->GetNumberOfPoints(); ++k) {
    double p[3];
    img->GetPoint(k, p);
    const double a = p[0] + 2 * p[1], b = p[0] * p[1] + 1.0 / 3.0;
    vel->SetComponent(k, 0, a);
    vel->SetComponent(k, 1, b);
    if (comps == 3) vel->SetComponent(k, 2, 7.0);
    u->SetValue(k, a);
    v->SetValue(k, b);
  }
  img->GetPointData()->AddArray(vel);
  img->GetPointData()->AddArray(u);
  img->GetPointData()->AddArray(v);
  return img;
}

void expect_same(const GridSeries& s, vtkImageData* img, const std::string& what) {
  const GridGeometry& g = s.geometry();
  EXPECT_EQ(g.nx, 9) << what;
  EXPECT_EQ(g.ny, 6) << what;
  EXPECT_EQ(g.ox, -0.5) << what;
  EXPECT_EQ(g.oy, 0.25) << what;
  EXPECT_EQ(g.hx, 0.125) << what;
  EXPECT_EQ(g.hy, 0.2) << what;
  const GridFrame f = s.load(0);
  vtkDataArray* vel = img->GetPointData()->GetArray("velocity");
  for (vtkIdType k = 0; k < img->GetNumberOfPoints(); ++k) {
    ASSERT_EQ(f.u[std::size_t(k)], vel->GetComponent(k, 0)) << what << " node " << k;
    ASSERT_EQ(f.v[std::size_t(k)], vel->GetComponent(k, 1)) << what << " node " << k;
  }
}

/// The grid and frame drift writes for VTK's readers: 11 x 4 nodes from (1, -2), spacing
/// (0.1, 0.5); u = sin k, v = 1 / (1 + k) at node k.
GridGeometry drift_grid() {
  GridGeometry g;
  g.nx = 11;
  g.ny = 4;
  g.ox = 1;
  g.oy = -2;
  g.hx = 0.1;
  g.hy = 0.5;
  return g;
}
GridFrame drift_frame(const GridGeometry& g) {
  GridFrame f;
  for (std::size_t k = 0; k < g.nodes(); ++k) {
    f.u.push_back(std::sin(double(k)));
    f.v.push_back(1.0 / (1.0 + double(k)));
  }
  return f;
}

}  // namespace

TEST(GridVtk, DriftReadsWhatVtkWritesInEveryEncoding) {
  const std::string d = temp_dir();
  struct Mode {
    const char* name;
    int format;  // vtkXMLWriter::Ascii, Binary, Appended
    bool encode;  // appended: base64
    bool compress;
    int header;  // vtkXMLWriter::UInt32 or UInt64
  };
  const Mode modes[] = {
      {"ascii", vtkXMLWriter::Ascii, false, false, vtkXMLWriter::UInt32},
      {"binary", vtkXMLWriter::Binary, false, false, vtkXMLWriter::UInt32},
      {"binary-zlib", vtkXMLWriter::Binary, false, true, vtkXMLWriter::UInt64},
      {"appended-raw", vtkXMLWriter::Appended, false, false, vtkXMLWriter::UInt64},
      {"appended-raw-zlib", vtkXMLWriter::Appended, false, true, vtkXMLWriter::UInt32},
      {"appended-base64", vtkXMLWriter::Appended, true, false, vtkXMLWriter::UInt32},
      {"appended-base64-zlib", vtkXMLWriter::Appended, true, true, vtkXMLWriter::UInt64},
  };
  for (int comps : {2, 3})
    for (bool single : {false, true})
      for (const Mode& m : modes) {
        auto img = single ? image<vtkFloatArray>(comps) : image<vtkDoubleArray>(comps);
        const std::string file = d + "/" + m.name + std::to_string(comps) + (single ? "f" : "d") + ".vti";
        vtkNew<vtkXMLImageDataWriter> w;
        w->SetFileName(file.c_str());
        w->SetInputData(img);
        w->SetDataMode(m.format);
        w->SetEncodeAppendedData(m.encode);
        w->SetHeaderType(m.header);
        if (!m.compress) w->SetCompressorTypeToNone();
        else w->SetCompressorTypeToZLib();
        w->SetBlockSize(256);  // several compressed blocks
        ASSERT_EQ(w->Write(), 1) << file;
        expect_same(read_grid_series(file), img, file);
        GridArrays uv;
        uv.u = "U";
        uv.v = "V";
        expect_same(read_grid_series(file, uv), img, file + " (U, V)");
      }
}

TEST(GridVtk, VtkReadsWhatDriftWrites) {
  const std::string d = temp_dir();
  const GridGeometry g = drift_grid();
  const GridFrame f = drift_frame(g);
  write_vti(d + "/drift.vti", g, f);
  vtkNew<vtkXMLImageDataReader> r;
  r->SetFileName((d + "/drift.vti").c_str());
  r->Update();
  vtkImageData* img = r->GetOutput();
  int dims[3];
  img->GetDimensions(dims);
  EXPECT_EQ(dims[0], 11);
  EXPECT_EQ(dims[1], 4);
  EXPECT_EQ(dims[2], 1);
  double o[3], h[3];
  img->GetOrigin(o);
  img->GetSpacing(h);
  EXPECT_EQ(o[0], 1);
  EXPECT_EQ(o[1], -2);
  EXPECT_EQ(h[0], 0.1);
  EXPECT_EQ(h[1], 0.5);
  vtkDataArray* vel = img->GetPointData()->GetVectors();
  ASSERT_NE(vel, nullptr) << "the velocity is the point data's active vectors";
  EXPECT_STREQ(vel->GetName(), "velocity");
  EXPECT_EQ(vel->GetNumberOfComponents(), 3);
  for (std::size_t k = 0; k < g.nodes(); ++k) {
    EXPECT_EQ(vel->GetComponent(vtkIdType(k), 0), f.u[k]);
    EXPECT_EQ(vel->GetComponent(vtkIdType(k), 1), f.v[k]);
    EXPECT_EQ(vel->GetComponent(vtkIdType(k), 2), 0.0);
  }
}

#ifdef DRIFT_VTKHDF_DUMP
// VTK's HDF reader (the one ParaView opens .vtkhdf with) reads drift's .vtkhdf: the grid,
// the velocity as a 3-component point-data array, every value bit for bit (the values
// with VTK 9.3 and later: VTK 9.1 and 9.2 cannot read any 2D image's values).
TEST(GridVtk, VtkHdfReaderReadsWhatDriftWrites) {
  const std::string d = temp_dir();
  const GridGeometry g = drift_grid();
  const GridFrame f = drift_frame(g);
  write_vtkhdf(d + "/drift.vtkhdf", g, f);
  const std::string cmd = std::string(DRIFT_VTKHDF_DUMP) + " " + d + "/drift.vtkhdf 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  ASSERT_NE(p, nullptr);
  std::string out;
  char buf[4096];
  while (std::size_t n = std::fread(buf, 1, sizeof buf, p)) out.append(buf, n);
  ASSERT_EQ(pclose(p), 0) << out;
  std::istringstream in(out);
  std::string word, name;
  int dims[3], comps = 0;
  double o[3], h[3];
  long long tuples = 0;
  in >> word >> dims[0] >> dims[1] >> dims[2];
  in >> word >> o[0] >> o[1] >> o[2] >> word >> h[0] >> h[1] >> h[2];
  in >> word >> name;
  ASSERT_TRUE(in) << out.substr(0, 400);
  EXPECT_EQ(dims[0], 11);
  EXPECT_EQ(dims[1], 4);
  EXPECT_EQ(dims[2], 1);
  EXPECT_EQ(o[0], 1);
  EXPECT_EQ(o[1], -2);
  EXPECT_EQ(h[0], 0.1);
  EXPECT_EQ(h[1], 0.5);
  EXPECT_EQ(word, "point-array");
  EXPECT_EQ(name, "velocity");
  in >> word;
  if (word == "values") {  // VTK before 9.3 cannot read a 2D image's values (vtkhdf_dump.cpp)
    std::printf("%s", out.substr(out.find("values")).c_str());
    return;
  }
  in >> name >> comps >> tuples;
  EXPECT_EQ(word, "array");
  EXPECT_EQ(name, "velocity");
  EXPECT_EQ(comps, 3);
  ASSERT_EQ(tuples, 44);
  for (std::size_t k = 0; k < g.nodes(); ++k) {
    double u = 0, v = 0, w = 1;
    in >> u >> v >> w;
    EXPECT_EQ(u, f.u[k]) << "node " << k;
    EXPECT_EQ(v, f.v[k]) << "node " << k;
    EXPECT_EQ(w, 0.0) << "node " << k;
  }
}
#endif

TEST(GridVtk, ShippedGyreSeriesReadsAsVtkReadsIt) {
  // data/gyre (make_gyre.py: Float32, zlib) holds the values VTK's reader sees.
  const std::string d = std::string(DRIFT_DATA) + "/gyre/";
  const GridSeries s = read_grid_series(d + "gyre.pvd");
  ASSERT_EQ(s.frames(), 21u);
  EXPECT_EQ(s.times().back(), 1.0);
  for (std::size_t k : {std::size_t(0), std::size_t(7)}) {
    char name[32];
    std::snprintf(name, sizeof name, "gyre_%04zu.vti", k);
    vtkNew<vtkXMLImageDataReader> r;
    r->SetFileName((d + name).c_str());
    r->Update();
    vtkDataArray* vel = r->GetOutput()->GetPointData()->GetArray("velocity");
    ASSERT_NE(vel, nullptr);
    const GridFrame f = s.load(k);
    ASSERT_EQ(vtkIdType(f.u.size()), vel->GetNumberOfTuples());
    for (vtkIdType i = 0; i < vel->GetNumberOfTuples(); ++i) {
      ASSERT_EQ(f.u[std::size_t(i)], vel->GetComponent(i, 0));
      ASSERT_EQ(f.v[std::size_t(i)], vel->GetComponent(i, 1));
    }
  }
}
