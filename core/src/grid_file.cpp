// The checks every gridded-field file reader shares (grid_file.hpp).
#include "grid_file.hpp"

#include "drift/error.hpp"

namespace drift::detail {

std::vector<std::size_t> find_grid_arrays(const ArrayListing& listing, const GridArrays& want,
                                          const std::string& where) {
  const auto find = [&](const std::string& name, int comps_lo, int comps_hi) {
    for (std::size_t k = 0; k < listing.point.size(); ++k)
      if (listing.point[k].first == name) {
        const int c = listing.point[k].second;
        if (c < comps_lo || c > comps_hi)
          throw Error(where + ": point-data array '" + name + "' has " + std::to_string(c) + " components; " +
                      (comps_hi == 1 ? "a scalar array needs 1" : "a velocity vector needs 2 or 3"));
        return k;
      }
    std::string present;
    for (const auto& a : listing.point)
      present += (present.empty() ? "" : ", ") + ("'" + a.first + "' (" + std::to_string(a.second) + " components)");
    std::string cells;
    for (const auto& c : listing.cell)
      if (c == name) cells = "; '" + name + "' is cell data, and drift needs values at the nodes (point data)";
    throw Error(where + ": no point-data array '" + name + "' (point-data arrays present: " +
                (present.empty() ? "none" : present) + ")" + cells);
  };
  if (!want.u.empty()) return {find(want.u, 1, 1), find(want.v, 1, 1)};
  return {find(want.vector, 2, 3)};
}

GridGeometry image_geometry(const double ext[6], const double origin[3], const double spacing[3],
                            const double* direction, const std::string& where) {
  if (direction) {
    const double id[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    for (int k = 0; k < 9; ++k)
      if (direction[k] != id[k])
        throw Error(where + ": a rotated grid (Direction not the identity) is not supported; drift's grids are "
                    "aligned with x and y");
  }
  const std::int64_t nx = std::int64_t(ext[1] - ext[0]) + 1, ny = std::int64_t(ext[3] - ext[2]) + 1,
                     nz = std::int64_t(ext[5] - ext[4]) + 1;
  if (nz != 1)
    throw Error(where + ": a 3D grid (" + std::to_string(nx) + " x " + std::to_string(ny) + " x " + std::to_string(nz) +
                " nodes); drift's fields are 2D (one layer of nodes in z)");
  if (nx < 2 || ny < 2)
    throw Error(where + ": a grid of " + std::to_string(nx) + " x " + std::to_string(ny) +
                " nodes; a 2D field needs at least 2 nodes on x and on y");
  GridGeometry g;
  g.nx = nx;
  g.ny = ny;
  g.hx = spacing[0];
  g.hy = spacing[1];
  g.ox = origin[0] + ext[0] * spacing[0];
  g.oy = origin[1] + ext[2] * spacing[1];
  return g;
}

GridFrame frame_of_vector(const std::vector<double>& values, std::size_t nodes, std::size_t c) {
  GridFrame frame;
  frame.u.resize(nodes);
  frame.v.resize(nodes);
  for (std::size_t k = 0; k < nodes; ++k) {
    frame.u[k] = values[k * c];
    frame.v[k] = values[k * c + 1];
  }
  return frame;
}

}  // namespace drift::detail
