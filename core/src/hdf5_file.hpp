// Small RAII layer over the HDF5 C API for the checkpoint and snapshot writers
// (private to drift::core). HDF5 reports failures per rank, while most calls of
// parallel HDF5 are collective: Steps makes every rank take the same path.
#pragma once

#include <hdf5.h>
#include <mpi.h>

#include <cerrno>
#include <cstdint>
#include <string>
#include <vector>

namespace drift::h5 {

/// An HDF5 identifier closed by the matching H5?close when it goes out of scope.
class Id {
 public:
  Id() = default;
  explicit Id(hid_t id) : id_(id) {}
  Id(const Id&) = delete;
  Id& operator=(const Id&) = delete;
  Id(Id&& o) noexcept : id_(o.id_) { o.id_ = H5I_INVALID_HID; }
  Id& operator=(Id&& o) noexcept {
    if (this != &o) {
      reset();
      id_ = o.id_;
      o.id_ = H5I_INVALID_HID;
    }
    return *this;
  }
  ~Id() { reset(); }
  /// From now on no Id closes its object (see abandon_files).
  static void abandon_all() { abandoned() = true; }
  hid_t get() const { return id_; }
  operator hid_t() const { return id_; }
  bool valid() const { return id_ >= 0; }
  /// Closes now; returns false if the close failed (a file's close flushes it).
  bool reset() {
    if (id_ < 0) return true;
    if (abandoned()) {
      id_ = H5I_INVALID_HID;
      return false;
    }
    herr_t r = 0;
    switch (H5Iget_type(id_)) {
      case H5I_FILE:
        r = H5Fclose(id_);
        break;
      case H5I_GROUP:
        r = H5Gclose(id_);
        break;
      case H5I_DATASET:
        r = H5Dclose(id_);
        break;
      case H5I_DATASPACE:
        r = H5Sclose(id_);
        break;
      case H5I_DATATYPE:
        r = H5Tclose(id_);
        break;
      case H5I_ATTR:
        r = H5Aclose(id_);
        break;
      case H5I_GENPROP_LST:
        r = H5Pclose(id_);
        break;
      default:
        r = H5Idec_ref(id_);
        break;
    }
    id_ = H5I_INVALID_HID;
    return r >= 0;
  }

 private:
  static bool& abandoned() {
    static bool a = false;
    return a;
  }
  hid_t id_ = H5I_INVALID_HID;
};

/// Turns off HDF5's printing of error stacks (drift reports one message instead).
void quiet();

/// The innermost message of HDF5's current error stack (the system error, when there is
/// one, e.g. "No space left on device"); "" when the stack is empty.
std::string last_error();

/// Fault injection for the tests (docs/TESTING.md): with DRIFT_FAULT_HDF5_WRITE=N[@R] in the
/// environment, the N-th step of the writing sequences of rank R (default 0) reports a full
/// disk after its call succeeded, as HDF5 does when a write fails on one rank only.
bool injected_fault();

/// A sequence of HDF5 calls made in step on every rank. Each step runs only while all
/// steps so far succeeded on every rank, and its outcome is agreed at once (one
/// allreduce), so the collective calls stay matched whatever fails where: no rank
/// goes on to a collective call that another rank skips.
///
/// Once a step of a writing sequence failed, parallel HDF5 cannot close the file
/// collectively (its ranks would wait in different internal collectives): the files
/// are abandoned (Id::abandon_all) and the caller throws FatalError so that the job
/// is stopped. A reading sequence closes normally.
class Steps {
 public:
  enum Mode { reading, writing };
  Steps(MPI_Comm comm, Mode mode) : comm_(comm), mode_(mode) {}
  /// Runs `f` (returning true on success) if every step so far succeeded everywhere;
  /// on failure anywhere, records `what` with HDF5's reason from the lowest failing rank.
  template <class F>
  bool operator()(const std::string& what, F&& f) {
    if (!ok_) return false;
    errno = 0;
    bool mine = f();
    errno_ = errno;
    if (mine && mode_ == writing && injected_fault()) {  // after the call, which ran as on every rank
      mine = false;
      errno_ = ENOSPC;
    }
    return agree(mine, what);
  }
  /// Agrees on an outcome computed elsewhere (e.g. on rank 0 only).
  bool agree(bool mine, const std::string& what);
  bool ok() const { return ok_; }
  /// The failure, the same text on every rank ("" while all is well).
  const std::string& message() const { return msg_; }

 private:
  MPI_Comm comm_;
  Mode mode_;
  int errno_ = 0;  ///< errno after the last step (MPI-IO failures often leave HDF5's stack bare)
  bool ok_ = true;
  std::string msg_;
};

/// Why a file of `bytes` more cannot be written in `dir` ("" when it fits): the free
/// space of the file system and this process's file-size limit (RLIMIT_FSIZE), checked
/// before a write so that the common case of a full disk fails cleanly.
std::string room_for(const std::string& dir, std::uint64_t bytes, std::uint64_t file_size);

/// Reserves the disk blocks of `bytes` from `offset` on in the existing file `path` without
/// changing its size (Linux fallocate with FALLOC_FL_KEEP_SIZE; one process), so that a
/// parallel HDF5 write that stays within them cannot meet a full disk when another process
/// fills it meanwhile: inside parallel HDF5 such a failure can leave the ranks waiting in
/// different collectives. "" on success, and where the file system cannot reserve (the
/// room check is then the only guard); otherwise why, e.g. "No space left on device".
std::string reserve(const std::string& path, std::uint64_t offset, std::uint64_t bytes);
/// File access through MPI-IO on `comm` (collective opens, creates and closes).
Id mpio_access(MPI_Comm comm);
/// File access for one process (POSIX I/O, no file locking).
Id serial_access();
/// Collective data transfers.
Id collective_transfer();

/// Creates a 1-D dataset of `total` elements (collective).
Id create_1d(hid_t loc, const char* name, hid_t type, std::uint64_t total);
/// Creates a 1-D float64 dataset of `total` zeros that takes almost no room on disk:
/// chunked, deflated, its chunks filled with the fill value 0 when they are allocated,
/// so that no rank writes it (collective). For readers that need a third coordinate.
Id create_zeros(hid_t loc, const char* name, std::uint64_t total);
/// Writes this rank's `n` elements at `offset` (collective with dxpl; a rank with n = 0
/// takes part with an empty selection).
bool write_part(hid_t ds, hid_t type, std::uint64_t offset, std::uint64_t n, const void* data, hid_t dxpl);
/// Reads `n` elements at `offset` (collective with dxpl).
bool read_part(hid_t ds, hid_t type, std::uint64_t offset, std::uint64_t n, void* data, hid_t dxpl);
/// A global 1-D dataset of `total` elements, this rank's `n` at `offset`, in agreed
/// steps (create, write, the optional uint64 attribute "checksum", close); `what` is the
/// message of a failure.
void write_array(Steps& step, hid_t loc, const char* name, hid_t type, std::uint64_t total,
                 std::uint64_t offset, std::uint64_t n, const void* data, hid_t dxpl, const std::string& what,
                 const std::uint64_t* checksum = nullptr);

/// The length of a 1-D dataset; -1 if it is not 1-D.
std::int64_t length(hid_t ds);

bool write_attr(hid_t obj, const char* name, std::int64_t v);
bool write_attr(hid_t obj, const char* name, std::uint64_t v);
bool write_attr(hid_t obj, const char* name, double v);
bool write_attr(hid_t obj, const char* name, const std::string& v);
/// A 1-D attribute of n elements of `type`; reading fails unless it holds n.
bool write_attr_array(hid_t obj, const char* name, hid_t type, std::size_t n, const void* v);
bool read_attr_array(hid_t obj, const char* name, hid_t type, std::size_t n, void* v);
bool read_attr(hid_t obj, const char* name, std::int64_t& v);
bool read_attr(hid_t obj, const char* name, std::uint64_t& v);
bool read_attr(hid_t obj, const char* name, double& v);
bool read_attr(hid_t obj, const char* name, std::string& v);

/// An order-aware checksum of a 1-D array: the wrapping sum over its elements of
/// mix(bits(element), global index). A sum, so every rank adds its slab and the ranks
/// combine with MPI_SUM whatever the split.
std::uint64_t checksum(const void* data, std::size_t elem_size, std::uint64_t offset, std::uint64_t n);

}  // namespace drift::h5
