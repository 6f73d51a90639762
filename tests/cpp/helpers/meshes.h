#pragma once
// Meshes generated in code for the C++ tests (never the generic head's tessellation).

#include <string>

#include "head_recon/mesh.h"

namespace head_recon::test {

/// Regular tetrahedron: 4 vertices, 6 edges, 4 triangles, closed.
Mesh make_tetrahedron();

/// Unit cube as 8 vertices and 6 quads, closed.
Mesh make_cube_quads();

/// Icosahedron subdivided `levels` times (midpoints pushed to the sphere): closed triangle
/// mesh with 10*4^levels+2 vertices and 20*4^levels faces.
Mesh make_icosphere(int levels, double radius = 1.0);

/// Planar grid in z = 0 over [0, 1]^2 with nx by ny cells: quads, or two triangles a cell.
/// (nx+1)*(ny+1) vertices, one boundary loop. Per-vertex UVs equal (x, y).
Mesh make_grid(int nx, int ny, bool quads);

/// Latitude-longitude ellipsoid with semi-axes (a, b, c), nu segments around and nv rings:
/// closed triangle mesh with poles.
Mesh make_ellipsoid(int nu, int nv, double a, double b, double c);

/// A unique temporary file path ending in `suffix` (the file is not created).
std::string temp_path(const std::string& suffix);

/// Writes text to a file and returns its path.
std::string write_text(const std::string& suffix, const std::string& text);

}  // namespace head_recon::test
