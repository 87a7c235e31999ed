// Checkpoint writing and reading (parallel HDF5); layout in docs/OUTPUT.md.
#include "drift/checkpoint.hpp"

#include "drift/attributes.hpp"
#include "drift/release.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>

#include "drift/error.hpp"
#include "drift/version.hpp"
#include "hdf5_file.hpp"

namespace drift {

namespace fs = std::filesystem;

bool hdf5_built() {
  return true;
}

std::string hdf5_version() {
  unsigned major = 0, minor = 0, release = 0;
  H5get_libversion(&major, &minor, &release);
  return std::to_string(major) + "." + std::to_string(minor) + "." + std::to_string(release);
}

namespace {

constexpr const char* kFormat = "drift-checkpoint";

/// What a checkpoint says besides its particles (which have checksums of their own): the
/// root attributes, the grid and the load history. Its hash is the attribute
/// header_checksum (format version 2), so that an edited step, count or scene is found.
struct Header {
  std::int64_t step = 0, ranks = 0, compensated = 0, resort_interval = 0, px = 0, py = 0;
  std::uint64_t count = 0;
  double time = 0, balance_lost = 0, balance_cost = 0;
  std::string precision, scene;
  std::vector<double> xcuts, ycuts;
  std::vector<LoadRecord> load;
  std::int64_t version = kCheckpointFormatVersion;  ///< the layout: version 3 adds the load's counts

  /// FNV-1a over the fields' bytes in a fixed order.
  std::uint64_t hash() const {
    std::uint64_t h = 0xcbf29ce484222325ull;
    const auto bytes = [&](const void* p, std::size_t n) {
      const auto* c = static_cast<const unsigned char*>(p);
      for (std::size_t i = 0; i < n; ++i) h = (h ^ c[i]) * 0x100000001b3ull;
    };
    const auto num = [&](auto v) { bytes(&v, sizeof v); };
    const auto str = [&](const std::string& v) {
      num(std::uint64_t(v.size()));
      bytes(v.data(), v.size());
    };
    num(step), num(ranks), num(compensated), num(resort_interval), num(px), num(py), num(count);
    num(time), num(balance_lost), num(balance_cost);
    str(precision), str(scene);
    num(std::uint64_t(xcuts.size()));
    for (double v : xcuts) num(v);
    num(std::uint64_t(ycuts.size()));
    for (double v : ycuts) num(v);
    num(std::uint64_t(load.size()));
    for (const LoadRecord& r : load) {
      num(r.step), num(r.t), num(r.max), num(r.min), num(r.max_over_mean), num(std::int64_t(r.balanced));
      num(r.step_seconds), num(r.balance_seconds);
      if (version >= 3) num(r.alive), num(r.released), num(r.removed);
    }
    return h;
  }
};

std::string checkpoint_name(std::int64_t step) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "checkpoint_%012lld.h5", static_cast<long long>(step));
  return buf;
}

/// The step in a checkpoint file name, or -1 when the name is not one.
std::int64_t step_of(const std::string& name) {
  const std::string pre = "checkpoint_", post = ".h5";
  if (name.size() <= pre.size() + post.size() || name.rfind(pre, 0) != 0 ||
      name.compare(name.size() - post.size(), post.size(), post) != 0)
    return -1;
  const std::string digits = name.substr(pre.size(), name.size() - pre.size() - post.size());
  if (digits.empty() || digits.find_first_not_of("0123456789") != std::string::npos) return -1;
  return std::stoll(digits);
}

/// fsync of a file or directory by path; false (errno set) on failure.
bool sync_path(const std::string& path, bool directory) {
  const int fd = ::open(path.c_str(), directory ? O_RDONLY | O_DIRECTORY : O_RDONLY);
  if (fd < 0) return false;
  const bool ok = ::fsync(fd) == 0;
  const int err = errno;
  ::close(fd);
  errno = err;
  return ok;
}

template <class T>
std::uint64_t global_checksum(const std::vector<T>& v, std::uint64_t offset, MPI_Comm comm) {
  std::uint64_t mine = h5::checksum(v.data(), sizeof(T), offset, v.size()), all = 0;
  MPI_Allreduce(&mine, &all, 1, MPI_UINT64_T, MPI_SUM, comm);
  return all;
}

/// h5::write_array with the message "cannot write WHERE NAME".
void write_array(h5::Steps& step, hid_t loc, const std::string& where, const char* name, hid_t type,
                 std::uint64_t total, std::uint64_t offset, std::uint64_t n, const void* data, hid_t dxpl,
                 const std::uint64_t* checksum = nullptr) {
  h5::write_array(step, loc, name, type, total, offset, n, data, dxpl, "cannot write " + where + name,
                  checksum);
}

/// A small array written whole by rank 0 (the others take part with nothing).
template <class T>
void write_small(h5::Steps& step, hid_t loc, const std::string& where, const char* name, hid_t type,
                 const std::vector<T>& v, int rank, hid_t dxpl) {
  write_array(step, loc, where, name, type, v.size(), 0, rank == 0 ? v.size() : 0, v.data(), dxpl);
}

/// Creates a group in one agreed step.
h5::Id make_group(h5::Steps& step, hid_t loc, const char* name) {
  h5::Id g;
  step("cannot create group /" + std::string(name), [&] {
    g = h5::Id(H5Gcreate2(loc, name, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
    return g.valid();
  });
  return g;
}

}  // namespace

std::vector<std::string> list_checkpoints(const std::string& dir) {
  std::vector<std::pair<std::int64_t, std::string>> found;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::int64_t s = step_of(e.path().filename().string());
    if (s >= 0 && e.is_regular_file(ec)) found.emplace_back(s, e.path().string());
  }
  std::sort(found.begin(), found.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
  std::vector<std::string> out;
  for (auto& f : found) out.push_back(std::move(f.second));
  return out;
}

std::string write_checkpoint(const Engine& engine, const std::string& dir, int keep) {
  h5::quiet();
  MPI_Comm comm = engine.comm();
  const int rank = engine.rank();
  const EngineState st = engine.state();
  const ParticleState& p = st.particles;
  const bool compensated = st.compensated;
  const std::string path = dir + "/" + checkpoint_name(st.step), tmp = path + ".tmp";

  // Checks before HDF5 starts fail cleanly; so does the rename after it closed the file.
  h5::Steps pre(comm, h5::Steps::reading);
  {
    std::error_code ec;
    if (rank == 0) fs::create_directories(dir, ec);
    pre.agree(
        rank != 0 || (!ec && fs::is_directory(dir)),
        "cannot create checkpoint directory '" + dir + "'" + (ec ? ": " + ec.message() : std::string()));
  }

  std::uint64_t n = p.size(), offset = 0, total = 0;
  MPI_Exscan(&n, &offset, 1, MPI_UINT64_T, MPI_SUM, comm);
  if (rank == 0) offset = 0;  // MPI_Exscan leaves rank 0's result undefined
  MPI_Allreduce(&n, &total, 1, MPI_UINT64_T, MPI_SUM, comm);
  std::vector<std::uint64_t> sums = {global_checksum(p.id, offset, comm), global_checksum(p.x, offset, comm),
                                     global_checksum(p.y, offset, comm)};
  if (compensated) {
    sums.push_back(global_checksum(p.cx, offset, comm));
    sums.push_back(global_checksum(p.cy, offset, comm));
  }
  std::vector<std::uint64_t> carried_sums;
  for (const auto& c : p.carried) carried_sums.push_back(global_checksum(c, offset, comm));

  {
    // A full disk is found before parallel HDF5 starts (after a failure inside a parallel
    // HDF5 write the job cannot go on: FatalError below). Rank 0 creates the file alone
    // and reserves its blocks, so that a disk that fills meanwhile cannot fail the write.
    std::string why;
    if (rank == 0) {
      // The arrays, the load history, the scene text and HDF5's own metadata (a few KiB).
      const std::uint64_t bytes = total * (compensated ? 40 : 24) + total * 8 * p.carried.size() + st.load.size() * 88 +
                                  to_toml(engine.scene()).size() + (st.xcuts.size() + st.ycuts.size()) * 8 +
                                  (256u << 10);
      why = h5::room_for(dir, bytes, bytes);
      if (why.empty()) {
        h5::Id fapl = h5::serial_access();
        h5::Id file(H5Fcreate(tmp.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl));
        if (!file.valid() || !file.reset()) why = "cannot create it: " + h5::last_error();
      }
      if (why.empty()) why = h5::reserve(tmp, 0, bytes);
      if (!why.empty()) std::remove(tmp.c_str());
    }
    pre.agree(why.empty(), "cannot write checkpoint '" + path + "': " + why);
    if (!pre.ok()) throw Error(pre.message() + "; the last complete checkpoint is kept", 3);
  }

  h5::Steps step(comm, h5::Steps::writing);
  {
    h5::Id fapl = h5::mpio_access(comm);
    h5::Id dxpl = h5::collective_transfer();
    h5::Id file;
    step("cannot open checkpoint '" + tmp + "'", [&] {
      file = h5::Id(H5Fopen(tmp.c_str(), H5F_ACC_RDWR, fapl));
      return file.valid();
    });
    const auto attr = [&](const char* name, auto v) {
      step("cannot write attribute '" + std::string(name) + "' to '" + tmp + "'",
           [&] { return h5::write_attr(file, name, v); });
    };
    attr("format", std::string(kFormat));
    attr("format_version", kCheckpointFormatVersion);
    attr("drift_version", std::string(DRIFT_VERSION));
    attr("step", std::int64_t(st.step));
    attr("time", engine.time());
    attr("count", total);
    attr("ranks", std::int64_t(engine.nranks()));
    attr("precision", std::string(to_string(engine.scene().precision)));
    attr("compensated", std::int64_t(compensated ? 1 : 0));
    attr("scene", to_toml(engine.scene()));
    attr("resort_interval", std::int64_t(st.resort_interval));
    attr("balance_lost", st.balance_lost);
    attr("balance_cost", st.balance_cost);
    {
      Header h;
      h.step = st.step, h.ranks = engine.nranks(), h.compensated = compensated ? 1 : 0;
      h.resort_interval = st.resort_interval, h.px = st.px, h.py = st.py, h.count = total;
      h.time = engine.time(), h.balance_lost = st.balance_lost, h.balance_cost = st.balance_cost;
      h.precision = to_string(engine.scene().precision), h.scene = to_toml(engine.scene());
      h.xcuts = st.xcuts, h.ycuts = st.ycuts, h.load = st.load;
      attr("header_checksum", h.hash());
    }

    {
      h5::Id g = make_group(step, file, "particles");
      const std::string at = "/particles/";
      write_array(step, g, at, "id", H5T_NATIVE_UINT64, total, offset, n, p.id.data(), dxpl, &sums[0]);
      write_array(step, g, at, "x", H5T_NATIVE_DOUBLE, total, offset, n, p.x.data(), dxpl, &sums[1]);
      write_array(step, g, at, "y", H5T_NATIVE_DOUBLE, total, offset, n, p.y.data(), dxpl, &sums[2]);
      if (compensated) {
        write_array(step, g, at, "cx", H5T_NATIVE_DOUBLE, total, offset, n, p.cx.data(), dxpl, &sums[3]);
        write_array(step, g, at, "cy", H5T_NATIVE_DOUBLE, total, offset, n, p.cy.data(), dxpl, &sums[4]);
      }
      for (std::size_t a = 0; a < p.carried.size(); ++a)
        write_array(step, g, at, p.carried_names[a].c_str(), H5T_NATIVE_UINT64, total, offset, n,
                    p.carried[a].data(), dxpl, &carried_sums[a]);
      step("cannot close /particles", [&] { return g.reset(); });
    }
    {
      h5::Id g = make_group(step, file, "grid");
      step("cannot write /grid", [&] {
        return h5::write_attr(g, "px", std::int64_t(st.px)) && h5::write_attr(g, "py", std::int64_t(st.py));
      });
      write_small(step, g, "/grid/", "xcuts", H5T_NATIVE_DOUBLE, st.xcuts, rank, dxpl);
      write_small(step, g, "/grid/", "ycuts", H5T_NATIVE_DOUBLE, st.ycuts, rank, dxpl);
      step("cannot close /grid", [&] { return g.reset(); });
    }
    {
      // The load history, one array per column of balance.csv.
      const std::size_t L = st.load.size();
      std::vector<std::int64_t> lstep(L), lmax(L), lmin(L), lbal(L), lalive(L), lrel(L), lrem(L);
      std::vector<double> lt(L), lmean(L), lsec(L), lbsec(L);
      for (std::size_t i = 0; i < L; ++i) {
        const LoadRecord& r = st.load[i];
        lalive[i] = r.alive;
        lrel[i] = r.released;
        lrem[i] = r.removed;
        lstep[i] = r.step;
        lmax[i] = r.max;
        lmin[i] = r.min;
        lbal[i] = r.balanced ? 1 : 0;
        lt[i] = r.t;
        lmean[i] = r.max_over_mean;
        lsec[i] = r.step_seconds;
        lbsec[i] = r.balance_seconds;
      }
      h5::Id g = make_group(step, file, "load");
      const std::string at = "/load/";
      write_small(step, g, at, "step", H5T_NATIVE_INT64, lstep, rank, dxpl);
      write_small(step, g, at, "t", H5T_NATIVE_DOUBLE, lt, rank, dxpl);
      write_small(step, g, at, "max", H5T_NATIVE_INT64, lmax, rank, dxpl);
      write_small(step, g, at, "min", H5T_NATIVE_INT64, lmin, rank, dxpl);
      write_small(step, g, at, "max_over_mean", H5T_NATIVE_DOUBLE, lmean, rank, dxpl);
      write_small(step, g, at, "balanced", H5T_NATIVE_INT64, lbal, rank, dxpl);
      write_small(step, g, at, "step_seconds", H5T_NATIVE_DOUBLE, lsec, rank, dxpl);
      write_small(step, g, at, "balance_seconds", H5T_NATIVE_DOUBLE, lbsec, rank, dxpl);
      write_small(step, g, at, "alive", H5T_NATIVE_INT64, lalive, rank, dxpl);
      write_small(step, g, at, "released", H5T_NATIVE_INT64, lrel, rank, dxpl);
      write_small(step, g, at, "removed", H5T_NATIVE_INT64, lrem, rank, dxpl);
      step("cannot close /load", [&] { return g.reset(); });
    }

    // Everything else is on disk before the flag that says the file is complete.
    step("cannot flush checkpoint '" + tmp + "'", [&] { return H5Fflush(file, H5F_SCOPE_GLOBAL) >= 0; });
    attr("complete", std::int64_t(1));
    step("cannot close checkpoint '" + tmp + "'", [&] { return file.reset(); });
  }

  if (!step.ok()) {
    if (rank == 0) std::remove(tmp.c_str());
    throw FatalError(step.message() + "; the last complete checkpoint is kept", 3);
  }
  {
    std::string why;
    if (rank == 0) {
      if (!sync_path(tmp, false))
        why = "cannot sync checkpoint '" + tmp + "': " + std::strerror(errno);
      else if (std::rename(tmp.c_str(), path.c_str()) != 0)
        why = "cannot rename '" + tmp + "' to '" + path + "': " + std::strerror(errno);
      else
        sync_path(dir, true);
    }
    pre.agree(why.empty(), why);
    if (!pre.ok()) {
      if (rank == 0) std::remove(tmp.c_str());
      throw Error(pre.message() + "; the last complete checkpoint is kept", 3);
    }
  }

  // The new checkpoint is complete: now the old ones beyond `keep` may go, and any
  // temporary file an interrupted write left behind.
  if (rank == 0) {
    const std::vector<std::string> all = list_checkpoints(dir);
    for (std::size_t i = std::size_t(keep); i < all.size(); ++i) std::remove(all[i].c_str());
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(dir, ec)) {
      const std::string name = e.path().filename().string();
      if (name.size() > 4 && name.compare(name.size() - 4, 4, ".tmp") == 0 &&
          step_of(name.substr(0, name.size() - 4)) >= 0)
        std::remove(e.path().c_str());
    }
  }
  MPI_Barrier(comm);
  return path;
}

namespace {

/// Why `path` cannot be a checkpoint for `scene`, or "" (one process, serial access).
std::string check_header(const std::string& path, const Scene& scene) {
  const std::string head = "checkpoint '" + path + "'";
  std::error_code ec;
  if (!fs::exists(path, ec)) return head + " does not exist";
  if (fs::is_directory(path, ec)) return head + " is a directory";
  if (H5Fis_hdf5(path.c_str()) <= 0) {
    h5::last_error();
    return head + " is not an HDF5 file";
  }
  h5::Id fapl = h5::serial_access();
  h5::Id file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, fapl));
  if (!file.valid()) {
    const std::string why = h5::last_error();
    return head + " cannot be opened (truncated or damaged)" + (why.empty() ? "" : ": " + why);
  }
  std::string format, scene_text;
  std::int64_t version = 0, complete = 0;
  if (!h5::read_attr(file, "format", format) || format != kFormat)
    return head + " is not a drift checkpoint (no format attribute \"" + kFormat + "\")";
  if (!h5::read_attr(file, "format_version", version) || version < 1 || version > kCheckpointFormatVersion)
    return head + " has format version " + std::to_string(version) + "; this drift reads versions 1 to " +
           std::to_string(kCheckpointFormatVersion);
  if (!h5::read_attr(file, "complete", complete) || complete != 1)
    return head + " is incomplete (its write did not finish)";
  if (!h5::read_attr(file, "scene", scene_text)) return head + " has no scene";
  // Both sides through the same TOML printing, so that only real differences count.
  Scene saved, now;
  try {
    saved = parse_scene(scene_text, path);
    now = parse_scene(to_toml(scene), scene.source);
  } catch (const Error& e) {
    return head + " holds a scene this drift cannot read: " + e.what();
  }
  const std::vector<std::string> diff = restart_mismatches(saved, now);
  if (!diff.empty()) {
    std::string m = head + " was written for another scene (";
    for (std::size_t i = 0; i < diff.size(); ++i) m += (i ? "; " : "") + diff[i];
    return m + ")";
  }
  return "";
}

/// Whether the file at `path` opens and says it is complete (one process).
bool is_complete(const std::string& path) {
  h5::Id fapl = h5::serial_access();
  h5::Id file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, fapl));
  std::int64_t complete = 0;
  const bool ok = file.valid() && h5::read_attr(file, "complete", complete) && complete == 1;
  h5::last_error();
  return ok;
}

/// Broadcasts a string from rank 0.
std::string bcast(std::string s, MPI_Comm comm) {
  long long n = (long long)s.size();
  MPI_Bcast(&n, 1, MPI_LONG_LONG, 0, comm);
  s.resize(std::size_t(n));
  MPI_Bcast(s.data(), int(n), MPI_CHAR, 0, comm);
  return s;
}

/// Reads `n` elements at `offset` of the 1-D dataset `name`, which must hold `total`,
/// in agreed steps; with `checksum`, also its checksum attribute.
void read_array(h5::Steps& step, hid_t loc, const std::string& where, const char* name, hid_t type,
                std::int64_t total, std::uint64_t offset, std::uint64_t n, void* data, hid_t dxpl,
                std::uint64_t* checksum = nullptr) {
  const std::string what = where + name;
  h5::Id ds;
  step("cannot read " + what, [&] {
    ds = h5::Id(H5Lexists(loc, name, H5P_DEFAULT) > 0 ? H5Dopen2(loc, name, H5P_DEFAULT) : H5I_INVALID_HID);
    return ds.valid();
  });
  step(what + " does not hold " + std::to_string(total) + " elements",
       [&] { return h5::length(ds) == total; });
  step("cannot read " + what, [&] { return h5::read_part(ds, type, offset, n, data, dxpl); });
  if (checksum) step(what + " has no checksum", [&] { return h5::read_attr(ds, "checksum", *checksum); });
  step("cannot close " + what, [&] { return ds.reset(); });
}

/// A small array read whole on every rank.
template <class T>
void read_small(h5::Steps& step, hid_t loc, const std::string& where, const char* name, hid_t type,
                std::vector<T>& v, hid_t dxpl) {
  std::int64_t len = -1;
  step("cannot read " + where + name, [&] {
    h5::Id ds(H5Lexists(loc, name, H5P_DEFAULT) > 0 ? H5Dopen2(loc, name, H5P_DEFAULT) : H5I_INVALID_HID);
    len = ds.valid() ? h5::length(ds) : -1;
    return len >= 0;
  });
  if (!step.ok()) return;
  v.resize(std::size_t(len));
  read_array(step, loc, where, name, type, len, 0, std::uint64_t(len), v.data(), dxpl);
}

h5::Id open_group(h5::Steps& step, hid_t loc, const std::string& head, const char* name) {
  h5::Id g;
  step(head + " has no group /" + name, [&] {
    g = h5::Id(H5Lexists(loc, name, H5P_DEFAULT) > 0 ? H5Gopen2(loc, name, H5P_DEFAULT) : H5I_INVALID_HID);
    return g.valid();
  });
  return g;
}

}  // namespace

namespace {

/// Reads and verifies one checkpoint (collective); every rank throws the same drift::Error.
Restart read_one(const std::string& path, const Scene& scene, MPI_Comm comm) {
  int rank = 0, size = 1;
  MPI_Comm_rank(comm, &rank);
  MPI_Comm_size(comm, &size);
  std::string err;
  if (rank == 0) err = check_header(path, scene);
  err = bcast(err, comm);
  if (!err.empty()) throw Error(err, 2);

  const std::string head = "checkpoint '" + path + "'";
  Restart out;
  out.path = path;
  EngineState& st = out.state;
  h5::Steps step(comm, h5::Steps::reading);
  struct {
    std::int64_t version = 0;
    std::uint64_t stored = 0;
    Header h;
  } header;
  std::vector<std::uint64_t> stored(5, 0), carried_stored;
  bool compensated = false;
  std::uint64_t total = 0, first = 0, n = 0;
  {
    h5::Id fapl = h5::mpio_access(comm);
    h5::Id dxpl = h5::collective_transfer();
    h5::Id file;
    step(head + " cannot be opened", [&] {
      file = h5::Id(H5Fopen(path.c_str(), H5F_ACC_RDONLY, fapl));
      return file.valid();
    });
    std::int64_t saved_step = 0, ranks = 0, comp = 0, interval = 0, px = 0, py = 0;
    step(head + " lacks a root attribute", [&] {
      return h5::read_attr(file, "step", saved_step) && h5::read_attr(file, "count", total) &&
             h5::read_attr(file, "ranks", ranks) && h5::read_attr(file, "compensated", comp) &&
             h5::read_attr(file, "resort_interval", interval) &&
             h5::read_attr(file, "balance_lost", st.balance_lost) &&
             h5::read_attr(file, "balance_cost", st.balance_cost) &&
             h5::read_attr(file, "format_version", header.version) && h5::read_attr(file, "time", header.h.time) &&
             h5::read_attr(file, "precision", header.h.precision) && h5::read_attr(file, "scene", header.h.scene);
    });
    if (header.version >= 2)
      step(head + " lacks its header checksum", [&] { return h5::read_attr(file, "header_checksum", header.stored); });
    // Before any allocation: more particles than the scene can have had by then is a damaged
    // or foreign file (the exact count follows from the load history, below).
    const std::uint64_t most = scene.initial.count + released_through(scene, saved_step);
    step(head + " holds " + std::to_string(total) + " particles; the scene has " +
             (scene.removes() || !scene.releases.empty() ? "at most " + std::to_string(most) + " by step " +
                                                               std::to_string(saved_step)
                                                         : std::to_string(scene.initial.count)),
         [&] { return scene.removes() ? total <= most : total == most; });
    if (!step.ok()) throw Error(step.message(), 2);
    st.step = saved_step;
    st.resort_interval = int(interval);
    out.count = total;
    out.saved_ranks = int(ranks);
    compensated = comp != 0;
    st.compensated = compensated;

    first = total * std::uint64_t(rank) / std::uint64_t(size);
    n = total * std::uint64_t(rank + 1) / std::uint64_t(size) - first;
    ParticleState& p = st.particles;
    p.id.resize(n);
    p.x.resize(n);
    p.y.resize(n);
    p.cx.resize(compensated ? n : 0);
    p.cy.resize(compensated ? n : 0);
    p.carried_names = carried_layout(scene).names;
    p.carried.assign(p.carried_names.size(), std::vector<std::uint64_t>(n));
    carried_stored.assign(p.carried.size(), 0);
    const std::int64_t N = std::int64_t(total);
    {
      h5::Id g = open_group(step, file, head, "particles");
      const std::string at = head + ": /particles/";
      read_array(step, g, at, "id", H5T_NATIVE_UINT64, N, first, n, p.id.data(), dxpl, &stored[0]);
      read_array(step, g, at, "x", H5T_NATIVE_DOUBLE, N, first, n, p.x.data(), dxpl, &stored[1]);
      read_array(step, g, at, "y", H5T_NATIVE_DOUBLE, N, first, n, p.y.data(), dxpl, &stored[2]);
      if (compensated) {
        read_array(step, g, at, "cx", H5T_NATIVE_DOUBLE, N, first, n, p.cx.data(), dxpl, &stored[3]);
        read_array(step, g, at, "cy", H5T_NATIVE_DOUBLE, N, first, n, p.cy.data(), dxpl, &stored[4]);
      }
      for (std::size_t a = 0; a < p.carried.size(); ++a)
        read_array(step, g, at, p.carried_names[a].c_str(), H5T_NATIVE_UINT64, N, first, n, p.carried[a].data(),
                   dxpl, &carried_stored[a]);
    }
    {
      h5::Id g = open_group(step, file, head, "grid");
      step(head + ": /grid lacks px or py",
           [&] { return h5::read_attr(g, "px", px) && h5::read_attr(g, "py", py); });
      read_small(step, g, head + ": /grid/", "xcuts", H5T_NATIVE_DOUBLE, st.xcuts, dxpl);
      read_small(step, g, head + ": /grid/", "ycuts", H5T_NATIVE_DOUBLE, st.ycuts, dxpl);
      st.px = int(px);
      st.py = int(py);
    }
    {
      h5::Id g = open_group(step, file, head, "load");
      const std::string at = head + ": /load/";
      std::vector<std::int64_t> lstep, lmax, lmin, lbal;
      std::vector<double> lt, lmean, lsec, lbsec;
      read_small(step, g, at, "step", H5T_NATIVE_INT64, lstep, dxpl);
      read_small(step, g, at, "t", H5T_NATIVE_DOUBLE, lt, dxpl);
      read_small(step, g, at, "max", H5T_NATIVE_INT64, lmax, dxpl);
      read_small(step, g, at, "min", H5T_NATIVE_INT64, lmin, dxpl);
      read_small(step, g, at, "max_over_mean", H5T_NATIVE_DOUBLE, lmean, dxpl);
      read_small(step, g, at, "balanced", H5T_NATIVE_INT64, lbal, dxpl);
      read_small(step, g, at, "step_seconds", H5T_NATIVE_DOUBLE, lsec, dxpl);
      read_small(step, g, at, "balance_seconds", H5T_NATIVE_DOUBLE, lbsec, dxpl);
      std::vector<std::int64_t> lalive, lrel, lrem;
      if (header.version >= 3) {
        read_small(step, g, at, "alive", H5T_NATIVE_INT64, lalive, dxpl);
        read_small(step, g, at, "released", H5T_NATIVE_INT64, lrel, dxpl);
        read_small(step, g, at, "removed", H5T_NATIVE_INT64, lrem, dxpl);
      }
      const std::size_t L = lstep.size();
      // Version 2 has no counts: its runs kept particles.count.
      if (header.version < 3) {
        lalive.assign(L, std::int64_t(scene.initial.count));
        lrel.assign(L, 0);
        lrem.assign(L, 0);
      }
      step(head + ": the arrays of /load differ in length", [&] {
        return lt.size() == L && lmax.size() == L && lmin.size() == L && lmean.size() == L &&
               lbal.size() == L && lsec.size() == L && lbsec.size() == L && lalive.size() == L &&
               lrel.size() == L && lrem.size() == L;
      });
      if (step.ok())
        for (std::size_t i = 0; i < L; ++i) {
          LoadRecord r{lstep[i], lt[i], lmax[i], lmin[i], lmean[i], lbal[i] != 0, lsec[i], lbsec[i]};
          r.alive = lalive[i];
          r.released = lrel[i];
          r.removed = lrem[i];
          st.load.push_back(r);
        }
      const std::uint64_t alive = st.load.empty() ? scene.initial.count : std::uint64_t(st.load.back().alive);
      step(head + " holds " + std::to_string(total) + " particles; its load history says " +
               std::to_string(alive) + " were alive at step " + std::to_string(saved_step),
           [&] { return total == alive; });
    }
  }
  if (!step.ok()) throw Error(step.message(), 2);

  if (header.version >= 2) {
    Header& h = header.h;
    h.step = st.step, h.ranks = out.saved_ranks, h.compensated = compensated ? 1 : 0;
    h.resort_interval = st.resort_interval, h.px = st.px, h.py = st.py, h.count = total;
    h.balance_lost = st.balance_lost, h.balance_cost = st.balance_cost;
    h.xcuts = st.xcuts, h.ycuts = st.ycuts, h.load = st.load, h.version = header.version;
    if (h.hash() != header.stored)
      throw Error(head + ": checksum mismatch in the header (step, count, scene, grid or load history; the file "
                         "is damaged)",
                  2);
  }

  // The checksums, each rank over its slab, summed over the ranks.
  const ParticleState& p = st.particles;
  const std::vector<std::pair<const char*, std::uint64_t>> sums = [&] {
    std::vector<std::pair<const char*, std::uint64_t>> s = {{"id", global_checksum(p.id, first, comm)},
                                                            {"x", global_checksum(p.x, first, comm)},
                                                            {"y", global_checksum(p.y, first, comm)}};
    if (compensated) {
      s.emplace_back("cx", global_checksum(p.cx, first, comm));
      s.emplace_back("cy", global_checksum(p.cy, first, comm));
    }
    return s;
  }();
  for (std::size_t f = 0; f < sums.size(); ++f)
    if (sums[f].second != stored[f])
      throw Error(head + ": checksum mismatch in /particles/" + sums[f].first + " (the file is damaged)", 2);
  for (std::size_t a = 0; a < p.carried.size(); ++a)
    if (global_checksum(p.carried[a], first, comm) != carried_stored[a])
      throw Error(head + ": checksum mismatch in /particles/" + p.carried_names[a] + " (the file is damaged)", 2);
  return out;
}

}  // namespace

Restart read_checkpoint(const std::string& where, const Scene& scene, MPI_Comm comm) {
  h5::quiet();
  int rank = 0;
  MPI_Comm_rank(comm, &rank);
  // Rank 0 lists the candidates: the file, or a directory's complete checkpoints newest
  // first. A directory restart takes the newest that verifies and says which it skipped.
  std::error_code ec;
  const bool dir = fs::is_directory(where, ec);
  std::string err, list;
  if (rank == 0) {
    if (!dir) {
      list = where;
    } else {
      for (const auto& f : list_checkpoints(where)) {
        if (is_complete(f))
          list += f + '\n';
        else
          std::fprintf(stderr, "drift: warning: skipping incomplete checkpoint '%s'\n", f.c_str());
      }
      if (list.empty()) err = "no complete checkpoint in directory '" + where + "' (looked for checkpoint_<step>.h5)";
    }
  }
  err = bcast(err, comm);
  if (!err.empty()) throw Error(err, 2);
  list = bcast(list, comm);
  std::vector<std::string> candidates;
  for (std::size_t start = 0; start < list.size();) {
    std::size_t end = list.find('\n', start);
    if (end == std::string::npos) end = list.size();
    candidates.push_back(list.substr(start, end - start));
    start = end + 1;
  }
  std::string reasons;
  for (const std::string& path : candidates) {
    try {
      return read_one(path, scene, comm);
    } catch (const Error& e) {
      if (!dir || e.exit_code() != 2) throw;
      if (rank == 0) std::fprintf(stderr, "drift: warning: skipping %s\n", e.what());
      reasons += std::string(reasons.empty() ? "" : "; ") + e.what();
    }
  }
  throw Error("no checkpoint in directory '" + where + "' verifies (" + reasons + ")", 2);
}

}  // namespace drift
