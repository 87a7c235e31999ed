#include "hdf5_file.hpp"

#include "drift/detail/agree.hpp"

#include <fcntl.h>
#include <sys/resource.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <utility>

namespace drift::h5 {

void quiet() {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
}

std::string last_error() {
  std::string innermost, with_errno;
  auto walk = [](unsigned, const H5E_error2_t* e, void* data) -> herr_t {
    auto* out = static_cast<std::pair<std::string, std::string>*>(data);
    if (e->desc && *e->desc) {
      if (out->first.empty()) out->first = e->desc;  // walked from the innermost outwards
      if (out->second.empty() && std::strstr(e->desc, "errno")) out->second = e->desc;
    }
    return 0;
  };
  std::pair<std::string, std::string> found;
  H5Ewalk2(H5E_DEFAULT, H5E_WALK_UPWARD, walk, &found);
  H5Eclear2(H5E_DEFAULT);
  innermost = found.first;
  with_errno = found.second;
  // HDF5 writes system errors as "... errno = 28, error message = 'No space left on device' ...".
  if (const auto at = with_errno.find("error message = '"); at != std::string::npos) {
    const auto from = at + 17, to = with_errno.find('\'', from);
    if (to != std::string::npos) return with_errno.substr(from, to - from);
  }
  return innermost;
}

bool injected_fault() {
  // N and R from DRIFT_FAULT_HDF5_WRITE=N[@R]; N <= 0 (or unset): no fault.
  static const std::pair<long, int> at = [] {
    const char* v = std::getenv("DRIFT_FAULT_HDF5_WRITE");
    if (!v || !*v) return std::pair<long, int>{0, 0};
    char* end = nullptr;
    const long n = std::strtol(v, &end, 10);
    const int r = end && *end == '@' ? int(std::strtol(end + 1, nullptr, 10)) : 0;
    return std::pair<long, int>{n, r};
  }();
  if (at.first <= 0) return false;
  int rank = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  if (rank != at.second) return false;
  static long count = 0;
  return ++count == at.first;
}

bool Steps::agree(bool mine, const std::string& what) {
  if (!ok_) return false;
  std::string m;
  if (!mine) {
    std::string why = last_error();
    if (why.empty() && errno_ != 0) why = std::strerror(errno_);
    m = why.empty() ? what : what + ": " + why;
    if (m.empty()) m = "HDF5 output failed";
  }
  msg_ = first_failure(m, comm_);
  if (msg_.empty()) return true;
  ok_ = false;
  if (mode_ == writing) Id::abandon_all();
  return false;
}

namespace {
/// A size rounded up to whole KiB below 1 MiB, else to whole MiB.
std::string mib(std::uint64_t b) {
  return b < (1u << 20) ? std::to_string((b + 1023) >> 10) + " KiB"
                        : std::to_string((b + (1u << 20) - 1) >> 20) + " MiB";
}
}  // namespace

std::string room_for(const std::string& dir, std::uint64_t bytes, std::uint64_t file_size) {
  struct statvfs fs {};
  if (::statvfs(dir.c_str(), &fs) == 0) {
    const std::uint64_t avail = std::uint64_t(fs.f_bavail) * std::uint64_t(fs.f_frsize);
    if (avail < bytes)
      return "No space left on device ('" + dir + "' has " + mib(avail) + " free, the write needs about " +
             mib(bytes) + ")";
  }
  struct rlimit lim {};
  if (::getrlimit(RLIMIT_FSIZE, &lim) == 0 && lim.rlim_cur != RLIM_INFINITY &&
      std::uint64_t(lim.rlim_cur) < file_size)
    return "File too large (the file would reach about " + mib(file_size) +
           "; this process may write files up to " + mib(std::uint64_t(lim.rlim_cur)) + ": ulimit -f)";
  return "";
}

std::string reserve(const std::string& path, std::uint64_t offset, std::uint64_t bytes) {
#if defined(__linux__) && defined(FALLOC_FL_KEEP_SIZE)
  const int fd = ::open(path.c_str(), O_WRONLY | O_CLOEXEC);
  if (fd < 0) return std::string("cannot open the file to reserve its space: ") + std::strerror(errno);
  int r = 0;
  do {
    r = ::fallocate(fd, FALLOC_FL_KEEP_SIZE, off_t(offset), off_t(bytes));
  } while (r != 0 && errno == EINTR);
  const int err = r == 0 ? 0 : errno;
  ::close(fd);
  if (r == 0 || err == EOPNOTSUPP || err == ENOSYS) return "";
  return std::string(std::strerror(err)) + " (reserving " + mib(bytes) + " for the write failed)";
#else
  (void)path, (void)offset, (void)bytes;
  return "";
#endif
}

Id mpio_access(MPI_Comm comm) {
  Id p(H5Pcreate(H5P_FILE_ACCESS));
  H5Pset_fapl_mpio(p, comm, MPI_INFO_NULL);
  H5Pset_all_coll_metadata_ops(p, true);
  H5Pset_coll_metadata_write(p, true);
  return p;
}

Id serial_access() {
  Id p(H5Pcreate(H5P_FILE_ACCESS));
  H5Pset_fapl_sec2(p);
#if H5_VERSION_GE(1, 10, 7)
  H5Pset_file_locking(p, false, true);
#endif
  return p;
}

Id collective_transfer() {
  Id p(H5Pcreate(H5P_DATASET_XFER));
  H5Pset_dxpl_mpio(p, H5FD_MPIO_COLLECTIVE);
  return p;
}

namespace {
/// The file and memory selections of `n` elements at `offset` (none when n = 0).
bool select(hid_t file_space, hid_t mem_space, std::uint64_t offset, std::uint64_t n) {
  if (n == 0) return H5Sselect_none(file_space) >= 0 && H5Sselect_none(mem_space) >= 0;
  const hsize_t start = offset, count = n;
  return H5Sselect_hyperslab(file_space, H5S_SELECT_SET, &start, nullptr, &count, nullptr) >= 0;
}
}  // namespace

Id create_1d(hid_t loc, const char* name, hid_t type, std::uint64_t total) {
  const hsize_t dims = total;
  Id space(H5Screate_simple(1, &dims, nullptr));
  return Id(H5Dcreate2(loc, name, type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
}

Id create_zeros(hid_t loc, const char* name, std::uint64_t total) {
  const hsize_t dims = total;
  Id space(H5Screate_simple(1, &dims, nullptr));
  if (total == 0) return Id(H5Dcreate2(loc, name, H5T_NATIVE_DOUBLE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
  Id dcpl(H5Pcreate(H5P_DATASET_CREATE));
  const hsize_t chunk = std::min<hsize_t>(total, hsize_t(1) << 20);
  const double zero = 0;
  if (!dcpl.valid() || H5Pset_chunk(dcpl, 1, &chunk) < 0 || H5Pset_deflate(dcpl, 1) < 0 ||
      H5Pset_fill_value(dcpl, H5T_NATIVE_DOUBLE, &zero) < 0 || H5Pset_fill_time(dcpl, H5D_FILL_TIME_ALLOC) < 0 ||
      H5Pset_alloc_time(dcpl, H5D_ALLOC_TIME_EARLY) < 0)
    return Id();
  return Id(H5Dcreate2(loc, name, H5T_NATIVE_DOUBLE, space, H5P_DEFAULT, dcpl, H5P_DEFAULT));
}

bool write_part(hid_t ds, hid_t type, std::uint64_t offset, std::uint64_t n, const void* data, hid_t dxpl) {
  Id file_space(H5Dget_space(ds));
  const hsize_t mdims = n;
  Id mem_space(H5Screate_simple(1, &mdims, nullptr));
  if (!file_space.valid() || !select(file_space, mem_space, offset, n)) return false;
  static const std::uint64_t dummy = 0;  // some MPI-IO layers reject a null buffer
  return H5Dwrite(ds, type, mem_space, file_space, dxpl, n ? data : &dummy) >= 0;
}

bool read_part(hid_t ds, hid_t type, std::uint64_t offset, std::uint64_t n, void* data, hid_t dxpl) {
  Id file_space(H5Dget_space(ds));
  const hsize_t mdims = n;
  Id mem_space(H5Screate_simple(1, &mdims, nullptr));
  if (!file_space.valid() || !select(file_space, mem_space, offset, n)) return false;
  std::uint64_t dummy = 0;
  return H5Dread(ds, type, mem_space, file_space, dxpl, n ? data : &dummy) >= 0;
}

void write_array(Steps& step, hid_t loc, const char* name, hid_t type, std::uint64_t total,
                 std::uint64_t offset, std::uint64_t n, const void* data, hid_t dxpl, const std::string& what,
                 const std::uint64_t* checksum) {
  Id ds;
  step(what, [&] {
    ds = create_1d(loc, name, type, total);
    return ds.valid();
  });
  step(what, [&] { return write_part(ds, type, offset, n, data, dxpl); });
  if (checksum) step(what, [&] { return write_attr(ds, "checksum", *checksum); });
  step(what, [&] { return ds.reset(); });
}

std::int64_t length(hid_t ds) {
  Id space(H5Dget_space(ds));
  if (!space.valid() || H5Sget_simple_extent_ndims(space) != 1) return -1;
  hsize_t dims = 0;
  H5Sget_simple_extent_dims(space, &dims, nullptr);
  return std::int64_t(dims);
}

namespace {
bool write_attr_raw(hid_t obj, const char* name, hid_t type, const void* v) {
  Id space(H5Screate(H5S_SCALAR));
  if (H5Aexists(obj, name) > 0) H5Adelete(obj, name);
  Id a(H5Acreate2(obj, name, type, space, H5P_DEFAULT, H5P_DEFAULT));
  return a.valid() && H5Awrite(a, type, v) >= 0;
}
bool read_attr_raw(hid_t obj, const char* name, hid_t type, void* v) {
  if (H5Aexists(obj, name) <= 0) return false;
  Id a(H5Aopen(obj, name, H5P_DEFAULT));
  return a.valid() && H5Aread(a, type, v) >= 0;
}
}  // namespace

bool write_attr(hid_t obj, const char* name, std::int64_t v) {
  return write_attr_raw(obj, name, H5T_NATIVE_INT64, &v);
}
bool write_attr(hid_t obj, const char* name, std::uint64_t v) {
  return write_attr_raw(obj, name, H5T_NATIVE_UINT64, &v);
}
bool write_attr(hid_t obj, const char* name, double v) {
  return write_attr_raw(obj, name, H5T_NATIVE_DOUBLE, &v);
}
bool write_attr(hid_t obj, const char* name, const std::string& v) {
  Id type(H5Tcopy(H5T_C_S1));
  H5Tset_size(type, v.empty() ? 1 : v.size());
  H5Tset_strpad(type, H5T_STR_NULLPAD);
  const char zero = 0;
  return write_attr_raw(obj, name, type, v.empty() ? &zero : v.data());
}
bool write_attr_array(hid_t obj, const char* name, hid_t type, std::size_t n, const void* v) {
  const hsize_t dims[1] = {hsize_t(n)};
  Id space(H5Screate_simple(1, dims, nullptr));
  if (H5Aexists(obj, name) > 0) H5Adelete(obj, name);
  Id a(H5Acreate2(obj, name, type, space, H5P_DEFAULT, H5P_DEFAULT));
  return a.valid() && H5Awrite(a, type, v) >= 0;
}
bool read_attr_array(hid_t obj, const char* name, hid_t type, std::size_t n, void* v) {
  if (H5Aexists(obj, name) <= 0) return false;
  Id a(H5Aopen(obj, name, H5P_DEFAULT));
  Id space(a.valid() ? H5Aget_space(a) : H5I_INVALID_HID);
  return space.valid() && H5Sget_simple_extent_npoints(space) == hssize_t(n) && H5Aread(a, type, v) >= 0;
}
bool read_attr(hid_t obj, const char* name, std::int64_t& v) {
  return read_attr_raw(obj, name, H5T_NATIVE_INT64, &v);
}
bool read_attr(hid_t obj, const char* name, std::uint64_t& v) {
  return read_attr_raw(obj, name, H5T_NATIVE_UINT64, &v);
}
bool read_attr(hid_t obj, const char* name, double& v) {
  return read_attr_raw(obj, name, H5T_NATIVE_DOUBLE, &v);
}
bool read_attr(hid_t obj, const char* name, std::string& v) {
  if (H5Aexists(obj, name) <= 0) return false;
  Id a(H5Aopen(obj, name, H5P_DEFAULT));
  Id stored(H5Aget_type(a));
  if (!a.valid() || H5Tget_class(stored) != H5T_STRING || H5Tis_variable_str(stored) > 0) return false;
  const std::size_t size = H5Tget_size(stored);
  Id type(H5Tcopy(H5T_C_S1));
  H5Tset_size(type, size);
  H5Tset_strpad(type, H5T_STR_NULLPAD);
  std::string s(size, '\0');
  if (H5Aread(a, type, s.data()) < 0) return false;
  s.resize(std::strlen(s.c_str()));
  v = s;
  return true;
}

std::uint64_t checksum(const void* data, std::size_t elem_size, std::uint64_t offset, std::uint64_t n) {
  // splitmix64's finaliser: a bijective mix of each (bits, index) pair.
  const auto mix = [](std::uint64_t z) {
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  };
  const auto* bytes = static_cast<const unsigned char*>(data);
  std::uint64_t sum = 0;
  for (std::uint64_t i = 0; i < n; ++i) {
    std::uint64_t bits = 0;
    std::memcpy(&bits, bytes + i * elem_size, elem_size < 8 ? elem_size : 8);
    sum += mix(bits ^ mix(offset + i + 0x9e3779b97f4a7c15ULL));
  }
  return sum;
}

}  // namespace drift::h5
