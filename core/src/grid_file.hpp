// What the readers of gridded-field files share (private to drift::core): the checks of an
// ImageData grid and of the arrays a scene asks for, with one wording for every format, and
// the VTKHDF reader that read_grid_series calls (vtkhdf.cpp; without HDF5 it refuses).
#pragma once

#include <cstddef>
#include <string>
#include <utility>
#include <vector>

#include "drift/grid.hpp"

namespace drift::detail {

/// A file's point-data arrays (name, components) and the names of its cell-data arrays.
struct ArrayListing {
  std::vector<std::pair<std::string, int>> point;
  std::vector<std::string> cell;
};

/// Where in listing.point the arrays `want` names are: the vector, or u then v. Throws
/// naming the arrays present (and saying when the name is cell data).
std::vector<std::size_t> find_grid_arrays(const ArrayListing& listing, const GridArrays& want,
                                          const std::string& where);

/// The grid of an ImageData extent (6 node indices), origin, spacing and direction (9 numbers,
/// or null for the identity), checked: 2D, at least 2 x 2 nodes, aligned with x and y.
GridGeometry image_geometry(const double extent[6], const double origin[3], const double spacing[3],
                            const double* direction, const std::string& where);

/// A frame from a point-data vector of c components a node (u and v its first two).
GridFrame frame_of_vector(const std::vector<double>& values, std::size_t nodes, std::size_t c);

/// The grid of a .vtkhdf ImageData file, with the arrays `want` names checked (one process).
GridGeometry read_vtkhdf_geometry(const std::string& path, const GridArrays& want, const std::string& where);

/// A .vtkhdf file's frame. `expect`: the series' grid, which the file must hold; null to
/// take the file's grid into `*geometry`.
GridFrame read_vtkhdf_frame(const std::string& path, const GridArrays& want, const GridGeometry* expect,
                            const std::string& where, GridGeometry* geometry = nullptr);

}  // namespace drift::detail
