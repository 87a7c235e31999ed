// VTKHDF ImageData files (.vtkhdf) of gridded fields, read and written by one process with
// HDF5 in the layout of VTK's HDF reader (vtkHDFReader: VTK 9.1 and later, ParaView 5.10
// and later; docs.vtk.org, "VTKHDF file format"). The layout, as docs/FIELDS.md gives it:
//   /VTKHDF             group; attributes Version = [1, 0], Type = "ImageData",
//                       WholeExtent = [0, nx-1, 0, ny-1, 0, 0], Origin, Spacing, Direction
//   /VTKHDF/PointData/  one dataset per array: (ny, nx, c) for a vector of c components,
//                       (ny, nx) for a scalar, x fastest; any float or integer type
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>

#include "drift/error.hpp"
#include "drift/grid.hpp"
#include "grid_file.hpp"
#include "hdf5_file.hpp"

namespace drift {

namespace {

namespace fs = std::filesystem;

/// A string attribute, fixed or variable length; "" when absent or not a string.
std::string string_attr(hid_t obj, const char* name) {
  if (H5Aexists(obj, name) <= 0) return "";
  h5::Id a(H5Aopen(obj, name, H5P_DEFAULT));
  h5::Id stored(a.valid() ? H5Aget_type(a) : H5I_INVALID_HID);
  if (!stored.valid() || H5Tget_class(stored) != H5T_STRING) return "";
  if (H5Tis_variable_str(stored) > 0) {
    h5::Id type(H5Tcopy(H5T_C_S1));
    H5Tset_size(type, H5T_VARIABLE);
    char* text = nullptr;
    if (H5Aread(a, type, &text) < 0 || !text) return "";
    std::string s(text);
    H5free_memory(text);
    return s;
  }
  std::string s;
  return h5::read_attr(obj, name, s) ? s : "";
}

/// An open .vtkhdf ImageData file: its grid and its point-data arrays.
struct VtkHdf {
  h5::Id file, root, points;
  GridGeometry geometry;
  detail::ArrayListing listing;
  std::vector<std::vector<hsize_t>> shapes;  ///< of listing.point, in order
};

/// The names of a group's links (its datasets), in name order.
std::vector<std::string> links(hid_t group) {
  std::vector<std::string> names;
  H5G_info_t info{};
  if (H5Gget_info(group, &info) < 0) return names;
  for (hsize_t k = 0; k < info.nlinks; ++k) {
    const ssize_t len = H5Lget_name_by_idx(group, ".", H5_INDEX_NAME, H5_ITER_INC, k, nullptr, 0, H5P_DEFAULT);
    if (len < 0) continue;
    std::string name(std::size_t(len) + 1, '\0');
    H5Lget_name_by_idx(group, ".", H5_INDEX_NAME, H5_ITER_INC, k, name.data(), name.size(), H5P_DEFAULT);
    name.resize(std::size_t(len));
    names.push_back(name);
  }
  return names;
}

VtkHdf open_vtkhdf(const std::string& path, const std::string& where) {
  h5::quiet();
  VtkHdf f;
  if (H5Fis_hdf5(path.c_str()) <= 0) {
    h5::last_error();
    throw Error(where + ": not an HDF5 file");
  }
  h5::Id fapl = h5::serial_access();
  f.file = h5::Id(H5Fopen(path.c_str(), H5F_ACC_RDONLY, fapl));
  if (!f.file.valid()) {
    const std::string why = h5::last_error();
    throw Error(where + ": cannot be opened (truncated or damaged)" + (why.empty() ? "" : ": " + why));
  }
  if (H5Lexists(f.file, "VTKHDF", H5P_DEFAULT) <= 0)
    throw Error(where + ": an HDF5 file without a /VTKHDF group: not a VTKHDF file (docs/FIELDS.md gives the layout)");
  f.root = h5::Id(H5Gopen2(f.file, "VTKHDF", H5P_DEFAULT));
  std::int64_t version[2] = {0, 0};
  if (!h5::read_attr_array(f.root, "Version", H5T_NATIVE_INT64, 2, version))
    throw Error(where + ": /VTKHDF has no Version attribute of 2 integers");
  if (version[0] < 1 || version[0] > 2)
    throw Error(where + ": VTKHDF version " + std::to_string(version[0]) + "." + std::to_string(version[1]) +
                "; drift reads versions 1.x and 2.x");
  const std::string type = string_attr(f.root, "Type");
  if (type != "ImageData")
    throw Error(where + ": a VTKHDF " + (type.empty() ? "file without a Type" : type) +
                ", not ImageData; drift reads uniform grids (resample it, e.g. with ParaView's Resample To Image)");
  double ext[6] = {0, 0, 0, 0, 0, 0}, origin[3] = {0, 0, 0}, spacing[3] = {1, 1, 1}, direction[9];
  if (!h5::read_attr_array(f.root, "WholeExtent", H5T_NATIVE_DOUBLE, 6, ext))
    throw Error(where + ": /VTKHDF has no WholeExtent attribute of 6 integers");
  if (!h5::read_attr_array(f.root, "Origin", H5T_NATIVE_DOUBLE, 3, origin))
    throw Error(where + ": /VTKHDF has no Origin attribute of 3 numbers");
  if (!h5::read_attr_array(f.root, "Spacing", H5T_NATIVE_DOUBLE, 3, spacing))
    throw Error(where + ": /VTKHDF has no Spacing attribute of 3 numbers");
  const bool directed = h5::read_attr_array(f.root, "Direction", H5T_NATIVE_DOUBLE, 9, direction);
  h5::last_error();
  f.geometry = detail::image_geometry(ext, origin, spacing, directed ? direction : nullptr, where);
  const auto nx = hsize_t(f.geometry.nx), ny = hsize_t(f.geometry.ny);
  if (H5Lexists(f.root, "PointData", H5P_DEFAULT) > 0) {
    f.points = h5::Id(H5Gopen2(f.root, "PointData", H5P_DEFAULT));
    for (const std::string& name : links(f.points)) {
      h5::Id ds(H5Dopen2(f.points, name.c_str(), H5P_DEFAULT));
      h5::Id space(ds.valid() ? H5Dget_space(ds) : H5I_INVALID_HID);
      const int rank = space.valid() ? H5Sget_simple_extent_ndims(space) : -1;
      std::vector<hsize_t> dims(std::size_t(rank > 0 ? rank : 0));
      if (rank > 0) H5Sget_simple_extent_dims(space, dims.data(), nullptr);
      // (ny, nx): a scalar; (ny, nx, c): c components; either with a leading z of 1 node.
      if ((dims.size() == 4 && dims[0] == 1) || (dims.size() == 3 && dims[0] == 1 && dims[1] == ny && dims[2] == nx))
        dims.erase(dims.begin());
      if (dims.size() < 2 || dims.size() > 3 || dims[0] != ny || dims[1] != nx) {
        std::string shape;
        for (const hsize_t d : dims) shape += (shape.empty() ? "" : ", ") + std::to_string(d);
        throw Error(where + ": point-data array '" + name + "' has shape (" + shape + "); a grid of " +
                    std::to_string(nx) + " x " + std::to_string(ny) + " nodes needs (" + std::to_string(ny) + ", " +
                    std::to_string(nx) + ") for a scalar or (" + std::to_string(ny) + ", " + std::to_string(nx) +
                    ", components) for a vector");
      }
      f.listing.point.emplace_back(name, dims.size() == 3 ? int(dims[2]) : 1);
      f.shapes.push_back(dims);
    }
  }
  if (H5Lexists(f.root, "CellData", H5P_DEFAULT) > 0) {
    h5::Id cells(H5Gopen2(f.root, "CellData", H5P_DEFAULT));
    f.listing.cell = links(cells);
  }
  h5::last_error();
  return f;
}

/// Point-data array `name` as doubles (HDF5 converts the stored type).
std::vector<double> values(const VtkHdf& f, const std::string& name, std::size_t count, const std::string& where) {
  h5::Id ds(H5Dopen2(f.points, name.c_str(), H5P_DEFAULT));
  h5::Id type(ds.valid() ? H5Dget_type(ds) : H5I_INVALID_HID);
  const H5T_class_t c = type.valid() ? H5Tget_class(type) : H5T_NO_CLASS;
  if (c != H5T_FLOAT && c != H5T_INTEGER)
    throw Error(where + ": point-data array '" + name + "' does not hold numbers (an HDF5 float or integer type)");
  std::vector<double> v(count);
  if (H5Dread(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()) < 0) {
    const std::string why = h5::last_error();
    throw Error(where + ": cannot read point-data array '" + name + "' (truncated or damaged)" +
                (why.empty() ? "" : ": " + why));
  }
  return v;
}

}  // namespace

namespace detail {

GridGeometry read_vtkhdf_geometry(const std::string& path, const GridArrays& want, const std::string& where) {
  const VtkHdf f = open_vtkhdf(path, where);
  find_grid_arrays(f.listing, want, where);
  return f.geometry;
}

GridFrame read_vtkhdf_frame(const std::string& path, const GridArrays& want, const GridGeometry* expect,
                            const std::string& where, GridGeometry* geometry) {
  const VtkHdf f = open_vtkhdf(path, where);
  if (expect && f.geometry != *expect)
    throw Error(where + ": its grid " + f.geometry.describe() + " differs from the series' first frame's " +
                expect->describe());
  if (geometry) *geometry = f.geometry;
  const std::vector<std::size_t> arrays = find_grid_arrays(f.listing, want, where);
  const std::size_t n = f.geometry.nodes();
  GridFrame frame;
  if (arrays.size() == 2) {
    frame.u = values(f, f.listing.point[arrays[0]].first, n, where);
    frame.v = values(f, f.listing.point[arrays[1]].first, n, where);
  } else {
    const auto& [name, comps] = f.listing.point[arrays[0]];
    frame = frame_of_vector(values(f, name, n * std::size_t(comps), where), n, std::size_t(comps));
  }
  return frame;
}

}  // namespace detail

void write_vtkhdf(const std::string& path, const GridGeometry& g, const GridFrame& frame, const std::string& name) {
  check_grid_frame(g, frame, "write_vtkhdf '" + path + "'");
  h5::quiet();
  const std::string tmp = path + ".tmp";
  const auto fail = [&](const std::string& what) {
    const std::string why = h5::last_error();
    std::remove(tmp.c_str());
    throw Error("cannot write grid file '" + path + "': " + what + (why.empty() ? "" : ": " + why), 3);
  };
  {
    h5::Id fapl = h5::serial_access();
    h5::Id file(H5Fcreate(tmp.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl));
    if (!file.valid()) fail("cannot create it");
    h5::Id root(H5Gcreate2(file, "VTKHDF", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
    const std::int64_t version[2] = {1, 0}, extent[6] = {0, g.nx - 1, 0, g.ny - 1, 0, 0};
    const double origin[3] = {g.ox, g.oy, 0}, spacing[3] = {g.hx, g.hy, 1}, direction[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    if (!root.valid() || !h5::write_attr_array(root, "Version", H5T_NATIVE_INT64, 2, version) ||
        !h5::write_attr(root, "Type", std::string("ImageData")) ||
        !h5::write_attr_array(root, "WholeExtent", H5T_NATIVE_INT64, 6, extent) ||
        !h5::write_attr_array(root, "Origin", H5T_NATIVE_DOUBLE, 3, origin) ||
        !h5::write_attr_array(root, "Spacing", H5T_NATIVE_DOUBLE, 3, spacing) ||
        !h5::write_attr_array(root, "Direction", H5T_NATIVE_DOUBLE, 9, direction))
      fail("cannot write /VTKHDF");
    h5::Id points(H5Gcreate2(root, "PointData", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
    const std::size_t n = g.nodes();
    std::vector<double> uvw(3 * n, 0.0);
    for (std::size_t k = 0; k < n; ++k) {
      uvw[3 * k] = frame.u[k];
      uvw[3 * k + 1] = frame.v[k];
    }
    // (z, y, x, components) with one z node: VTK's reader takes a rank-3 dataset for a
    // scalar of (z, y, x) and misreads a (y, x, 3) vector.
    const hsize_t dims[4] = {1, hsize_t(g.ny), hsize_t(g.nx), 3};
    h5::Id space(H5Screate_simple(4, dims, nullptr));
    h5::Id ds(points.valid() ? H5Dcreate2(points, name.c_str(), H5T_IEEE_F64LE, space, H5P_DEFAULT, H5P_DEFAULT,
                                          H5P_DEFAULT)
                             : H5I_INVALID_HID);
    if (!ds.valid() || H5Dwrite(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, uvw.data()) < 0 ||
        !ds.reset() || !points.reset() || !root.reset())
      fail("cannot write /VTKHDF/PointData/" + name);
    if (!file.reset()) fail("cannot close it (disk full?)");
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    std::remove(tmp.c_str());
    throw Error("cannot write grid file '" + path + "': " + ec.message(), 3);
  }
}

}  // namespace drift
