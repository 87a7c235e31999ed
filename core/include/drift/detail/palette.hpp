// The colours of drift's pictures, shared by the frames (drift::viz) and the ParaView
// script that `drift paraview` writes, so that both look alike.
#pragma once

namespace drift::detail {

/// The field's speed: matplotlib's viridis (perceptually uniform), as control points
/// (position in [0, 1], r, g, b) for a piecewise-linear colour map.
constexpr double kViridis[9][4] = {
    {0.000, 0.267, 0.005, 0.329}, {0.125, 0.279, 0.175, 0.483}, {0.250, 0.230, 0.322, 0.546},
    {0.375, 0.173, 0.449, 0.558}, {0.500, 0.128, 0.567, 0.551}, {0.625, 0.153, 0.680, 0.504},
    {0.750, 0.362, 0.786, 0.387}, {0.875, 0.678, 0.864, 0.190}, {1.000, 0.993, 0.906, 0.144}};

/// A particle attribute (viz.color_by): matplotlib's plasma from 0.15 up (its darkest blues
/// would vanish on the frame's dark background), as control points like kViridis.
constexpr double kPlasma[9][4] = {
    {0.000, 0.294, 0.012, 0.631}, {0.125, 0.417, 0.001, 0.658}, {0.250, 0.530, 0.035, 0.654},
    {0.375, 0.636, 0.111, 0.607}, {0.500, 0.729, 0.209, 0.534}, {0.625, 0.812, 0.302, 0.451},
    {0.750, 0.885, 0.399, 0.375}, {0.875, 0.953, 0.541, 0.278}, {1.000, 0.940, 0.975, 0.131}};

/// The particles: a red that viridis does not contain, so that it stands out on all of it
/// (the fullest pixels of a frame blend it towards white).
constexpr double kParticleRgb[3] = {0.95, 0.16, 0.22};

/// The subdomain outlines.
constexpr double kOutlineRgb[3] = {1.0, 1.0, 1.0};

}  // namespace drift::detail
