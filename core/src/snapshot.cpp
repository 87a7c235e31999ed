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
    : comm_(comm), h5_(out_dir + "/particles.h5part"), xmf_(out_dir + "/particles.xdmf2") {
  h5::quiet();
  h5::Steps step(comm_, h5::Steps::writing);
  h5::Id fapl = h5::mpio_access(comm_);
  h5::Id file;
  std::error_code ec;
  if (restart_step >= 0 && fs::exists(h5_, ec)) {
    // Keep Step#0.. up to the restart step; later groups are unlinked.
    step("cannot open snapshot file '" + h5_ + "' to continue it", [&] {
      file = h5::Id(H5Fopen(h5_.c_str(), H5F_ACC_RDWR, fapl));
      return file.valid();
    });
    for (std::size_t k = 0; step.ok(); ++k) {
      const std::string g = group_name(k);
      if (H5Lexists(file, g.c_str(), H5P_DEFAULT) <= 0) break;
      Entry e{0, 0, 0};
      step("snapshot file '" + h5_ + "': " + g + " lacks its Step, TimeValue or x", [&] {
        h5::Id grp(H5Gopen2(file, g.c_str(), H5P_DEFAULT));
        h5::Id x(grp.valid() ? H5Dopen2(grp, "x", H5P_DEFAULT) : H5I_INVALID_HID);
        const std::int64_t n = x.valid() ? h5::length(x) : -1;
        e.count = n > 0 ? std::uint64_t(n) : 0;
        return n >= 0 && h5::read_attr(grp, "Step", e.step) && h5::read_attr(grp, "TimeValue", e.t);
      });
      if (!step.ok()) break;
      if (e.step > restart_step)
        step("cannot drop " + g + " from '" + h5_ + "'",
             [&] { return H5Ldelete(file, g.c_str(), H5P_DEFAULT) >= 0; });
      else
        steps_.push_back(e);
    }
  } else {
    step("cannot create snapshot file '" + h5_ + "'", [&] {
      file = h5::Id(H5Fcreate(h5_.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl));
      return file.valid();
    });
  }
  step("cannot close '" + h5_ + "'", [&] { return file.reset(); });
  if (!step.ok()) throw FatalError(step.message(), 3);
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
  const std::string what = "cannot write snapshot " + g + " to '" + h5_ + "'";
  {
    h5::Steps pre(comm_, h5::Steps::reading);
    std::string why;
    if (rank == 0) {
      // The arrays and the group's metadata; reserved beyond the file's end, so that a disk
      // that fills meanwhile cannot fail the parallel write.
      const std::uint64_t bytes = total * (24 + 8 * p.attributes.size()) + (256u << 10);
      std::error_code ec;
      const std::uint64_t now = fs::exists(h5_, ec) ? std::uint64_t(fs::file_size(h5_, ec)) : 0;
      why = h5::room_for(fs::path(h5_).parent_path().string(), bytes, now + bytes);
      if (why.empty()) why = h5::reserve(h5_, now, bytes);
    }
    pre.agree(why.empty(), what + ": " + why);
    if (!pre.ok()) throw Error(pre.message(), 3);
  }
  h5::Steps step(comm_, h5::Steps::writing);
  {
    h5::Id fapl = h5::mpio_access(comm_);
    h5::Id dxpl = h5::collective_transfer();
    h5::Id file, grp;
    step("cannot open snapshot file '" + h5_ + "'", [&] {
      file = h5::Id(H5Fopen(h5_.c_str(), H5F_ACC_RDWR, fapl));
      return file.valid();
    });
    step(what, [&] {
      grp = h5::Id(H5Gcreate2(file, g.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
      return grp.valid() && h5::write_attr(grp, "TimeValue", engine.time()) &&
             h5::write_attr(grp, "Step", std::int64_t(engine.step()));
    });
    h5::write_array(step, grp, "x", H5T_NATIVE_DOUBLE, total, offset, n, p.x.data(), dxpl, what);
    h5::write_array(step, grp, "y", H5T_NATIVE_DOUBLE, total, offset, n, p.y.data(), dxpl, what);
    h5::write_array(step, grp, "id", H5T_NATIVE_UINT64, total, offset, n, p.id.data(), dxpl, what);
    for (std::size_t a = 0; a < p.attributes.size(); ++a)
      h5::write_array(step, grp, p.attribute_names[a].c_str(), H5T_NATIVE_DOUBLE, total, offset, n,
                      p.attributes[a].data(), dxpl, what);
    // ParaView's H5Part reader takes its z coordinate from the dataset "z"; without one it
    // takes another array (id). Zeros, stored as filled chunks: a few bytes on disk.
    step(what, [&] {
      h5::Id z = h5::create_zeros(grp, "z", total);
      return z.valid() && z.reset();
    });
    step(what, [&] { return grp.reset(); });
    step("cannot close '" + h5_ + "'", [&] { return file.reset(); });
  }
  if (!step.ok()) throw FatalError(step.message(), 3);
  steps_.push_back({engine.step(), engine.time(), total});
  attributes_ = p.attribute_names;
  std::string err;
  if (rank == 0) try {
      write_xdmf();
    } catch (const Error& e) {
      err = e.what();
    }
  h5::Steps sidecar(comm_, h5::Steps::reading);
  sidecar.agree(err.empty(), err);
  if (!sidecar.ok()) throw Error(sidecar.message(), 3);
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
                  "    </Attribute>\n",
                  static_cast<long long>(e.step), e.t, n, n, n, file.c_str(), g.c_str(), n, file.c_str(),
                  g.c_str(), n, file.c_str(), g.c_str());
    x += buf;
    for (const std::string& a : attributes_) {
      std::snprintf(buf, sizeof buf,
                    "    <Attribute Name=\"%s\" AttributeType=\"Scalar\" Center=\"Node\">\n"
                    "     <DataItem Dimensions=\"%llu\" NumberType=\"Float\" Precision=\"8\" "
                    "Format=\"HDF\">%s:/%s/%s</DataItem>\n"
                    "    </Attribute>\n",
                    a.c_str(), n, file.c_str(), g.c_str(), a.c_str());
      x += buf;
    }
    x += "   </Grid>\n";
  }
  x += "  </Grid>\n </Domain>\n</Xdmf>\n";
  write_file_atomic(xmf_, x);
}

}  // namespace drift
