// H5Part snapshots and their XDMF sidecar; layout in docs/OUTPUT.md.
#include "drift/snapshot.hpp"

#include <cstdio>
#include <filesystem>

#include "drift/error.hpp"
#include "drift/output.hpp"
#include "hdf5_file.hpp"

namespace drift {

namespace fs = std::filesystem;

namespace {
std::string group_name(std::size_t k) {
  return "Step#" + std::to_string(k);
}
}  // namespace

SnapshotSeries::SnapshotSeries(MPI_Comm comm, const std::string& out_dir, std::int64_t restart_step)
    : comm_(comm), h5_(out_dir + "/particles.h5part"), xmf_(out_dir + "/particles.xmf") {
  h5::quiet();
  h5::Status status;
  std::error_code ec;
  if (restart_step >= 0 && fs::exists(h5_, ec)) {
    // Keep Step#0.. up to the restart step; later groups are unlinked.
    h5::Id fapl = h5::mpio_access(comm_);
    h5::Id file(H5Fopen(h5_.c_str(), H5F_ACC_RDWR, fapl));
    status.check(file.valid(), "cannot open snapshot file '" + h5_ + "' to continue it");
    for (std::size_t k = 0; file.valid(); ++k) {
      const std::string g = group_name(k);
      if (H5Lexists(file, g.c_str(), H5P_DEFAULT) <= 0) break;
      h5::Id grp(H5Gopen2(file, g.c_str(), H5P_DEFAULT));
      Entry e{0, 0, 0};
      status.check(h5::read_attr(grp, "Step", e.step) && h5::read_attr(grp, "TimeValue", e.t),
                   "snapshot file '" + h5_ + "': " + g + " lacks its Step or TimeValue");
      const std::int64_t n = h5::length(grp, "x");
      e.count = n > 0 ? std::uint64_t(n) : 0;
      grp.reset();
      if (!status.ok()) break;
      if (e.step > restart_step) {
        status.check(H5Ldelete(file, g.c_str(), H5P_DEFAULT) >= 0,
                     "cannot drop " + g + " from '" + h5_ + "'");
        continue;
      }
      steps_.push_back(e);
    }
    status.check(file.reset(), "cannot close '" + h5_ + "'");
  } else {
    h5::Id fapl = h5::mpio_access(comm_);
    h5::Id file(H5Fcreate(h5_.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl));
    status.check(file.valid(), "cannot create snapshot file '" + h5_ + "'");
    status.check(file.reset(), "cannot close '" + h5_ + "'");
  }
  if (const std::string err = status.agree(comm_); !err.empty()) throw Error(err, 3);
}

void SnapshotSeries::write(const Engine& engine) {
  const ParticleData p = engine.local_particles();
  std::uint64_t n = p.size(), offset = 0, total = 0;
  MPI_Exscan(&n, &offset, 1, MPI_UINT64_T, MPI_SUM, comm_);
  int rank = 0;
  MPI_Comm_rank(comm_, &rank);
  if (rank == 0) offset = 0;
  MPI_Allreduce(&n, &total, 1, MPI_UINT64_T, MPI_SUM, comm_);

  const std::string g = group_name(steps_.size());
  h5::Status status;
  {
    h5::Id fapl = h5::mpio_access(comm_);
    h5::Id file(H5Fopen(h5_.c_str(), H5F_ACC_RDWR, fapl));
    status.check(file.valid(), "cannot open snapshot file '" + h5_ + "'");
    h5::Id grp(H5Gcreate2(file, g.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
    status.check(grp.valid(), "cannot create " + g + " in '" + h5_ + "'");
    h5::Id dxpl = h5::collective_transfer();
    const std::string what = "cannot write snapshot " + g + " to '" + h5_ + "'";
    status.check(h5::write_attr(grp, "TimeValue", engine.time()) &&
                     h5::write_attr(grp, "Step", std::int64_t(engine.step())),
                 what);
    status.check(h5::write_slab(grp, "x", H5T_NATIVE_DOUBLE, total, offset, n, p.x.data(), dxpl), what);
    status.check(h5::write_slab(grp, "y", H5T_NATIVE_DOUBLE, total, offset, n, p.y.data(), dxpl), what);
    status.check(h5::write_slab(grp, "id", H5T_NATIVE_UINT64, total, offset, n, p.id.data(), dxpl), what);
    grp.reset();
    status.check(file.reset(), "cannot close '" + h5_ + "'");
  }
  if (const std::string err = status.agree(comm_); !err.empty()) throw Error(err, 3);
  steps_.push_back({engine.step(), engine.time(), total});
  std::string err;
  if (rank == 0) try {
      write_xdmf();
    } catch (const Error& e) {
      err = e.what();
    }
  h5::Status x;
  x.check(err.empty(), err);
  if (const std::string e = x.agree(comm_); !e.empty()) throw Error(e, 3);
}

void SnapshotSeries::write_xdmf() const {
  const std::string file = fs::path(h5_).filename().string();
  std::string x =
      "<?xml version=\"1.0\" ?>\n"
      "<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n"
      "<Xdmf Version=\"2.0\">\n"
      " <Domain>\n"
      "  <Grid Name=\"particles\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
  char buf[1024];
  for (std::size_t k = 0; k < steps_.size(); ++k) {
    const Entry& e = steps_[k];
    const std::string g = group_name(k);
    const unsigned long long n = e.count;
    std::snprintf(buf, sizeof buf,
                  "   <Grid Name=\"step %lld\" GridType=\"Uniform\">\n"
                  "    <Time Value=\"%.17g\"/>\n"
                  "    <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"%llu\"/>\n"
                  "    <Geometry GeometryType=\"XY\">\n"
                  "     <DataItem ItemType=\"Function\" Function=\"JOIN($0, $1)\" Dimensions=\"%llu 2\">\n"
                  "      <DataItem Dimensions=\"%llu\" NumberType=\"Float\" Precision=\"8\" "
                  "Format=\"HDF\">%s:/%s/x</DataItem>\n"
                  "      <DataItem Dimensions=\"%llu\" NumberType=\"Float\" Precision=\"8\" "
                  "Format=\"HDF\">%s:/%s/y</DataItem>\n"
                  "     </DataItem>\n"
                  "    </Geometry>\n"
                  "    <Attribute Name=\"id\" AttributeType=\"Scalar\" Center=\"Node\">\n"
                  "     <DataItem Dimensions=\"%llu\" NumberType=\"UInt\" Precision=\"8\" "
                  "Format=\"HDF\">%s:/%s/id</DataItem>\n"
                  "    </Attribute>\n"
                  "   </Grid>\n",
                  static_cast<long long>(e.step), e.t, n, n, n, file.c_str(), g.c_str(), n, file.c_str(),
                  g.c_str(), n, file.c_str(), g.c_str());
    x += buf;
  }
  x += "  </Grid>\n </Domain>\n</Xdmf>\n";
  write_file_atomic(xmf_, x);
}

}  // namespace drift
