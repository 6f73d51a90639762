#include "head_recon/version.h"

#include <embree3/rtcore_config.h>
#include <open3d/Open3DConfig.h>

#include <Eigen/Core>
#include <OpenMesh/Core/System/config.h>
#include <sstream>

namespace head_recon {

std::string version() { return HEAD_RECON_VERSION; }

std::string library_versions() {
  std::ostringstream out;
  out << "Eigen " << EIGEN_WORLD_VERSION << '.' << EIGEN_MAJOR_VERSION << '.' << EIGEN_MINOR_VERSION
      << ", OpenMesh " << ((OM_VERSION >> 16) & 0xFF) << '.' << ((OM_VERSION >> 8) & 0xFF)
      << ", Embree " << RTC_VERSION_MAJOR << '.' << RTC_VERSION_MINOR << '.' << RTC_VERSION_PATCH
      << ", Open3D " << OPEN3D_VERSION;
  return out.str();
}

}  // namespace head_recon
