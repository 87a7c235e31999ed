// A build without parallel HDF5: checkpoints and snapshots are refused with one
// clear message (the driver checks hdf5_built() before a run starts).
#include "drift/checkpoint.hpp"
#include "drift/error.hpp"
#include "drift/grid.hpp"
#include "drift/snapshot.hpp"
#include "grid_file.hpp"

namespace drift {

namespace {
[[noreturn]] void no_hdf5() {
  throw Error(
      "this build of drift has no HDF5 output (configure where parallel HDF5 is found: "
      "Debian's libhdf5-openmpi-dev)",
      2);
}
}  // namespace

bool hdf5_built() {
  return false;
}
std::string hdf5_version() {
  return "";
}
std::string write_checkpoint(const Engine&, const std::string&, int) {
  no_hdf5();
}
Restart read_checkpoint(const std::string&, const Scene&, MPI_Comm) {
  no_hdf5();
}
std::vector<std::string> list_checkpoints(const std::string&) {
  no_hdf5();
}
SnapshotSeries::SnapshotSeries(MPI_Comm comm, const std::string&, std::int64_t) : comm_(comm) {
  no_hdf5();
}
void SnapshotSeries::write(const Engine&) {
  no_hdf5();
}
void SnapshotSeries::write_xdmf() const {}

namespace detail {
namespace {
[[noreturn]] void no_vtkhdf(const std::string& where) {
  throw Error(where + ": a .vtkhdf file needs drift built with HDF5 (configure where parallel HDF5 is found: "
              "Debian's libhdf5-openmpi-dev), or give the field as .vti files",
              2);
}
}  // namespace
GridGeometry read_vtkhdf_geometry(const std::string&, const GridArrays&, const std::string& where) {
  no_vtkhdf(where);
}
GridFrame read_vtkhdf_frame(const std::string&, const GridArrays&, const GridGeometry*, const std::string& where,
                            GridGeometry*) {
  no_vtkhdf(where);
}
}  // namespace detail
void write_vtkhdf(const std::string& path, const GridGeometry&, const GridFrame&, const std::string&) {
  detail::no_vtkhdf("grid file '" + path + "'");
}

}  // namespace drift
