#pragma once
// Synthetic scans for the fitting tests: the template deformed into another person and
// scanned from the front as a range image, so the scan has its own tessellation.

#include <Eigen/Core>

#include "head_recon/head_template.h"
#include "head_recon/mesh.h"
#include "head_recon/scan_surface.h"

namespace head_recon::test {

/// The project's generic head template (blend_templates/), loaded once.
const HeadTemplate& generic();

/// The template's vertices deformed smoothly into another person (metres): wider, shorter,
/// a fuller nose.
Eigen::MatrixXd another_person(const HeadTemplate& t);

/// A range scan of a surface by parallel rays on a grid with `step` spacing over
/// x in [-0.085, 0.085], y in [y0, 0.11], looking along -z (front) or +z (from behind);
/// neighbouring hits closer than 4 mm in depth are joined by two triangles a cell.
Mesh range_scan(const ScanSurface& surface, double step, bool from_front, double y0 = -0.13);

}  // namespace head_recon::test
