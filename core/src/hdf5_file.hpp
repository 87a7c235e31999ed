// Small RAII layer over the HDF5 C API for the checkpoint and snapshot writers
// (private to drift::core). Every call's failure is recorded, not thrown, so that
// all ranks go through the same sequence of collective HDF5 calls whatever fails;
// the caller agrees on the outcome with one allreduce at the end (H5Ok::agree).
#pragma once

#include <hdf5.h>
#include <mpi.h>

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
  hid_t get() const { return id_; }
  operator hid_t() const { return id_; }
  bool valid() const { return id_ >= 0; }
  /// Closes now; returns false if the close failed (a file's close flushes it).
  bool reset() {
    if (id_ < 0) return true;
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
  hid_t id_ = H5I_INVALID_HID;
};

/// Turns off HDF5's printing of error stacks (drift reports one message instead).
void quiet();

/// The innermost message of HDF5's current error stack (the system error, when there is
/// one, e.g. "No space left on device"); "" when the stack is empty.
std::string last_error();

/// The first failure on this rank, and the agreement of all ranks on the outcome.
class Status {
 public:
  /// Records `what` (with HDF5's reason) if `ok` is false and nothing failed before.
  bool check(bool ok, const std::string& what);
  bool ok() const { return msg_.empty(); }
  const std::string& message() const { return msg_; }
  /// Collective: "" when every rank succeeded, else the message of the lowest failing rank.
  std::string agree(MPI_Comm comm) const;

 private:
  std::string msg_;
};

/// File access through MPI-IO on `comm` (collective opens, creates and closes).
Id mpio_access(MPI_Comm comm);
/// File access for one process (POSIX I/O, no file locking).
Id serial_access();
/// Collective data transfers.
Id collective_transfer();

/// Writes a 1-D dataset `name` of `total` elements of `type`, this rank's `n` at `offset`
/// (collective; a rank with n = 0 takes part with an empty selection).
bool write_slab(hid_t loc, const char* name, hid_t type, std::uint64_t total, std::uint64_t offset,
                std::uint64_t n, const void* data, hid_t dxpl);
/// Reads `n` elements at `offset` of the 1-D dataset `name` (collective with dxpl).
bool read_slab(hid_t loc, const char* name, hid_t type, std::uint64_t offset, std::uint64_t n, void* data,
               hid_t dxpl);
/// The length of the 1-D dataset `name`; -1 if it is missing or not 1-D.
std::int64_t length(hid_t loc, const char* name);

bool write_attr(hid_t obj, const char* name, std::int64_t v);
bool write_attr(hid_t obj, const char* name, std::uint64_t v);
bool write_attr(hid_t obj, const char* name, double v);
bool write_attr(hid_t obj, const char* name, const std::string& v);
bool read_attr(hid_t obj, const char* name, std::int64_t& v);
bool read_attr(hid_t obj, const char* name, std::uint64_t& v);
bool read_attr(hid_t obj, const char* name, double& v);
bool read_attr(hid_t obj, const char* name, std::string& v);

/// An order-aware checksum of a 1-D array: the wrapping sum over its elements of
/// mix(bits(element), global index). A sum, so every rank adds its slab and the ranks
/// combine with MPI_SUM whatever the split.
std::uint64_t checksum(const void* data, std::size_t elem_size, std::uint64_t offset, std::uint64_t n);

}  // namespace drift::h5
