#pragma once
#include <string>

namespace head_recon {

/// The project's version, e.g. "0.1.0".
std::string version();

/// The versions of the libraries the core was built with (Eigen, OpenMesh, Embree, Open3D).
std::string library_versions();

}  // namespace head_recon
