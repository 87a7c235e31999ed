// ParaView output under mpiexec: the .pvtu read back through VTK's parallel reader
// holds every particle once, with one piece per rank that has particles; the
// decomposition has one quad per rank; the .pvd lists every output.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <set>

#include <vtkCellData.h>
#include <vtkDataArray.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkUnstructuredGrid.h>
#include <vtkXMLPUnstructuredGridReader.h>
#include <vtkXMLUnstructuredGridReader.h>

#include "drift/viz/pvtu_writer.hpp"
#include "helpers.hpp"

namespace drift::test {
namespace {

namespace fs = std::filesystem;

TEST(Pvtu, EveryParticleOnceAndOnePiecePerNonEmptyRank) {
  int rank = 0, size = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  std::string dir = (fs::temp_directory_path() / ("drift-pvtu-" + std::to_string(::getpid()))).string();
  int len = int(dir.size());
  MPI_Bcast(&len, 1, MPI_INT, 0, MPI_COMM_WORLD);
  dir.resize(std::size_t(len));
  MPI_Bcast(dir.data(), len, MPI_CHAR, 0, MPI_COMM_WORLD);
  if (rank == 0) fs::create_directories(dir);
  // A tight blob in one corner: with several ranks most of them hold nothing.
  const Scene s = scene(R"(
[particles]
count = 3000
mean = [0.1, 0.1]
sigma = 0.01
[field]
type = "vortex"
)");
  auto e = make_engine(s, BackendKind::omp, MPI_COMM_WORLD);
  viz::PvtuSeries series(MPI_COMM_WORLD, dir);
  series.write(*e);
  e->advance(5);
  series.write(*e);
  const int nonempty_mine = e->local_count() > 0 ? 1 : 0;
  int nonempty = 0;
  MPI_Allreduce(&nonempty_mine, &nonempty, 1, MPI_INT, MPI_SUM, MPI_COMM_WORLD);
  MPI_Barrier(MPI_COMM_WORLD);
  if (rank == 0) {
    vtkNew<vtkXMLPUnstructuredGridReader> r;
    r->SetFileName((dir + "/pvtu/particles_000005.pvtu").c_str());
    r->Update();
    vtkUnstructuredGrid* g = r->GetOutput();
    EXPECT_EQ(g->GetNumberOfPoints(), 3000);
    EXPECT_EQ(g->GetNumberOfCells(), 3000);
    EXPECT_EQ(r->GetNumberOfPieces(), nonempty);
    EXPECT_LT(nonempty, size + (size == 1 ? 1 : 0));
    vtkDataArray* ids = g->GetPointData()->GetArray("id");
    ASSERT_NE(ids, nullptr);
    std::set<long long> seen;
    for (vtkIdType i = 0; i < ids->GetNumberOfTuples(); ++i) seen.insert((long long)ids->GetTuple1(i));
    EXPECT_EQ(seen.size(), 3000u);
    EXPECT_EQ(*seen.begin(), 0);
    EXPECT_EQ(*seen.rbegin(), 2999);
    EXPECT_NE(g->GetPointData()->GetArray("velocity"), nullptr);
    EXPECT_NE(g->GetPointData()->GetArray("rank"), nullptr);

    vtkNew<vtkXMLUnstructuredGridReader> d;
    d->SetFileName((dir + "/pvtu/decomposition_000005.vtu").c_str());
    d->Update();
    EXPECT_EQ(d->GetOutput()->GetNumberOfCells(), size);
    vtkDataArray* count = d->GetOutput()->GetCellData()->GetArray("count");
    ASSERT_NE(count, nullptr);
    double sum = 0;
    for (vtkIdType i = 0; i < count->GetNumberOfTuples(); ++i) sum += count->GetTuple1(i);
    EXPECT_EQ(sum, 3000.0);

    std::ifstream pvd(dir + "/particles.pvd");
    const std::string text((std::istreambuf_iterator<char>(pvd)), std::istreambuf_iterator<char>());
    EXPECT_NE(text.find("file=\"pvtu/particles_000000.pvtu\""), std::string::npos) << text;
    EXPECT_NE(text.find("file=\"pvtu/particles_000005.pvtu\""), std::string::npos) << text;
    EXPECT_NE(text.find("file=\"pvtu/decomposition_000005.vtu\""), std::string::npos) << text;
    // Appended raw binary, compressed, 64-bit headers.
    std::ifstream piece(dir + "/pvtu/particles_000005_0.vtu", std::ios::binary);
    std::string head(400, '\0');
    piece.read(head.data(), 400);
    EXPECT_NE(head.find("header_type=\"UInt64\""), std::string::npos) << head;
    EXPECT_NE(head.find("compressor=\"vtkZLibDataCompressor\""), std::string::npos) << head;
    fs::remove_all(dir);
  }
}

}  // namespace
}  // namespace drift::test
