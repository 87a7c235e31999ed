#include "drift/viz/pvtu_writer.hpp"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <regex>

#include <vtkCellArray.h>
#include <vtkCellData.h>
#include <vtkCellType.h>
#include <vtkDoubleArray.h>
#include <vtkIntArray.h>
#include <vtkMPI.h>
#include <vtkMPICommunicator.h>
#include <vtkMPIController.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkTypeUInt64Array.h>
#include <vtkUnstructuredGrid.h>
#include <vtkXMLPUnstructuredGridWriter.h>
#include <vtkXMLUnstructuredGridWriter.h>

#include "drift/detail/agree.hpp"
#include "drift/error.hpp"
#include "drift/fields.hpp"
#include "drift/output.hpp"

namespace drift::viz {

namespace {

template <class W>
void appended_compressed(W* w) {
  w->SetDataModeToAppended();
  w->EncodeAppendedDataOff();  // raw binary
  w->SetCompressorTypeToZLib();
  w->SetHeaderTypeToUInt64();
}

std::string step_name(const char* stem, std::int64_t step, const char* ext) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "%s_%06lld.%s", stem, static_cast<long long>(step), ext);
  return buf;
}

}  // namespace

/// The entries of an earlier particles.pvd (as this writer writes it) before `step`; none
/// when there is no such file.
std::vector<PvtuSeries::Entry> PvtuSeries::entries_before(const std::string& pvd, std::int64_t step) {
  std::vector<Entry> kept;
  std::ifstream in(pvd);
  const std::regex particles(R"re(timestep="([^"]+)" group="" part="0" file="(pvtu/particles_([0-9]+)\.pvtu)")re");
  const std::regex boxes(R"re(part="1" file="(pvtu/decomposition_[0-9]+\.vtu)")re");
  std::smatch m;
  for (std::string line; std::getline(in, line);) {
    if (std::regex_search(line, m, particles)) {
      if (std::stoll(m[3].str()) < step) kept.push_back({std::stod(m[1].str()), m[2].str(), ""});
    } else if (std::regex_search(line, m, boxes) && !kept.empty() && kept.back().decomposition.empty()) {
      kept.back().decomposition = m[1].str();
    }
  }
  kept.erase(std::remove_if(kept.begin(), kept.end(), [](const Entry& e) { return e.decomposition.empty(); }),
             kept.end());
  return kept;
}

PvtuSeries::PvtuSeries(MPI_Comm comm, const std::string& out_dir, std::int64_t restart_step)
    : comm_(comm), out_(out_dir), dir_(out_dir + "/pvtu") {
  int rank = 0;
  MPI_Comm_rank(comm_, &rank);
  std::string err;
  if (rank == 0) try {
      prepare_output_dir(dir_);
      if (restart_step >= 0) entries_ = entries_before(out_ + "/particles.pvd", restart_step);
    } catch (const Error& e) {
      err = e.what();
    }
  err = first_failure(err, comm_);
  if (!err.empty()) throw Error(err, 3);
}

void PvtuSeries::write(const Engine& e) {
  int rank = 0;
  MPI_Comm_rank(comm_, &rank);
  const ParticleData p = e.local_particles();
  const std::string particles = step_name("particles", e.step(), "pvtu");
  const std::string decomposition = step_name("decomposition", e.step(), "vtu");

  // The ranks with particles write one piece each (all of rank 0's when nobody has any).
  const long long n = (long long)p.size();
  long long total = 0;
  MPI_Allreduce(&n, &total, 1, MPI_LONG_LONG, MPI_SUM, comm_);
  const bool writes = n > 0 || (total == 0 && rank == 0);
  MPI_Comm pieces;
  MPI_Comm_split(comm_, writes ? 0 : MPI_UNDEFINED, rank, &pieces);
  std::string err;
  if (writes) {
    int k = 0, K = 1;
    MPI_Comm_rank(pieces, &k);
    MPI_Comm_size(pieces, &K);
    vtkNew<vtkPoints> pts;
    pts->SetDataTypeToDouble();
    pts->SetNumberOfPoints(n);
    vtkNew<vtkTypeUInt64Array> ids;
    ids->SetName("id");
    ids->SetNumberOfTuples(n);
    vtkNew<vtkIntArray> ranks;
    ranks->SetName("rank");
    ranks->SetNumberOfTuples(n);
    vtkNew<vtkDoubleArray> vel;
    vel->SetName("velocity");
    vel->SetNumberOfComponents(3);
    vel->SetNumberOfTuples(n);
    std::vector<double> u, v;
    e.sample_velocity(p.x, p.y, e.time(), &u, &v);
    for (vtkIdType i = 0; i < n; ++i) {
      pts->SetPoint(i, p.x[std::size_t(i)], p.y[std::size_t(i)], 0);
      ids->SetValue(i, p.id[std::size_t(i)]);
      ranks->SetValue(i, rank);
      vel->SetTuple3(i, u[std::size_t(i)], v[std::size_t(i)], 0);
    }
    vtkNew<vtkCellArray> cells;
    for (vtkIdType i = 0; i < n; ++i) cells->InsertNextCell(1, &i);
    vtkNew<vtkUnstructuredGrid> ug;
    ug->SetPoints(pts);
    ug->SetCells(VTK_VERTEX, cells);
    ug->GetPointData()->AddArray(ids);
    ug->GetPointData()->AddArray(ranks);
    ug->GetPointData()->AddArray(vel);
    for (std::size_t a = 0; a < p.attributes.size(); ++a) {  // particles.attributes
      vtkNew<vtkDoubleArray> values;
      values->SetName(p.attribute_names[a].c_str());
      values->SetNumberOfTuples(n);
      for (vtkIdType i = 0; i < n; ++i) values->SetValue(i, p.attributes[a][std::size_t(i)]);
      ug->GetPointData()->AddArray(values);
    }

    MPI_Comm world = pieces;  // the controller's communicator: the piece writers only
    vtkMPICommunicatorOpaqueComm opaque(&world);
    vtkNew<vtkMPICommunicator> communicator;
    communicator->InitializeExternal(&opaque);
    vtkNew<vtkMPIController> controller;
    controller->SetCommunicator(communicator);
    vtkNew<vtkXMLPUnstructuredGridWriter> w;
    w->SetController(controller);
    w->SetInputData(ug);
    w->SetFileName((dir_ + "/" + particles).c_str());
    w->SetNumberOfPieces(K);
    w->SetStartPiece(k);
    w->SetEndPiece(k);
    w->SetGhostLevel(0);
    appended_compressed(w.Get());
    if (w->Write() != 1 || w->GetErrorCode() != 0) err = "cannot write '" + dir_ + "/" + particles + "'";
    MPI_Comm_free(&pieces);
  }

  // The decomposition, from rank 0.
  std::vector<long long> counts(rank == 0 ? std::size_t(e.nranks()) : 0);
  MPI_Gather(&n, 1, MPI_LONG_LONG, rank == 0 ? counts.data() : nullptr, 1, MPI_LONG_LONG, 0, comm_);
  if (rank == 0 && err.empty()) {
    const SliceGrid& g = e.grid();
    vtkNew<vtkPoints> pts;
    vtkNew<vtkCellArray> quads;
    vtkNew<vtkIntArray> r_arr;
    r_arr->SetName("rank");
    vtkNew<vtkTypeUInt64Array> c_arr;
    c_arr->SetName("count");
    vtkNew<vtkDoubleArray> l_arr;
    l_arr->SetName("load");
    const double mean = double(total) / e.nranks();
    for (int r = 0; r < g.size(); ++r) {
      const Box b = g.subdomain(r);
      const vtkIdType q[4] = {
          pts->InsertNextPoint(b.lo_x, b.lo_y, 0), pts->InsertNextPoint(b.hi_x, b.lo_y, 0),
          pts->InsertNextPoint(b.hi_x, b.hi_y, 0), pts->InsertNextPoint(b.lo_x, b.hi_y, 0)};
      quads->InsertNextCell(4, q);
      r_arr->InsertNextValue(r);
      c_arr->InsertNextValue(std::uint64_t(counts[std::size_t(r)]));
      l_arr->InsertNextValue(mean > 0 ? double(counts[std::size_t(r)]) / mean : 1.0);
    }
    vtkNew<vtkUnstructuredGrid> ug;
    ug->SetPoints(pts);
    ug->SetCells(VTK_QUAD, quads);
    ug->GetCellData()->AddArray(r_arr);
    ug->GetCellData()->AddArray(c_arr);
    ug->GetCellData()->AddArray(l_arr);
    vtkNew<vtkXMLUnstructuredGridWriter> w;
    w->SetInputData(ug);
    w->SetFileName((dir_ + "/" + decomposition).c_str());
    appended_compressed(w.Get());
    if (w->Write() != 1 || w->GetErrorCode() != 0) err = "cannot write '" + dir_ + "/" + decomposition + "'";
  }
  err = first_failure(err, comm_);
  if (!err.empty()) throw Error(err, 3);

  // The time series, rewritten whole through a rename.
  entries_.push_back({e.time(), "pvtu/" + particles, "pvtu/" + decomposition});
  if (rank == 0) try {
      std::string x =
          "<?xml version=\"1.0\"?>\n"
          "<VTKFile type=\"Collection\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n"
          "  <Collection>\n";
      char line[512];
      for (const auto& en : entries_) {
        std::snprintf(line, sizeof line,
                      "    <DataSet timestep=\"%.17g\" group=\"\" part=\"0\" file=\"%s\"/>\n"
                      "    <DataSet timestep=\"%.17g\" group=\"\" part=\"1\" file=\"%s\"/>\n",
                      en.t, en.particles.c_str(), en.t, en.decomposition.c_str());
        x += line;
      }
      x += "  </Collection>\n</VTKFile>\n";
      write_file_atomic(out_ + "/particles.pvd", x);
    } catch (const Error& ex) {
      err = ex.what();
    }
  err = first_failure(err, comm_);
  if (!err.empty()) throw Error(err, 3);
}

}  // namespace drift::viz
