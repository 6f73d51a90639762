#include <utility>

#include "bindings.h"
#include "head_recon/lip_contours.h"

HEAD_RECON_BINDINGS(lip_contours) {
  namespace py = pybind11;
  using namespace head_recon;
  m.def(
      "find_lip_contours",
      [](const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, double u_min, double u_max, double v_min,
         double v_max, double probe_fraction, bool require_visible) {
        LipContourOptions o;
        o.u_min = u_min;
        o.u_max = u_max;
        o.v_min = v_min;
        o.v_max = v_max;
        o.probe_fraction = probe_fraction;
        o.require_visible = require_visible;
        const LipContours c = find_lip_contours(V, F, o);
        return std::make_pair(c.upper, c.lower);  // converted after the GIL is taken back
      },
      py::arg("V"), py::arg("F"), py::arg("u_min") = -0.5, py::arg("u_max") = 0.5, py::arg("v_min") = -1e300,
      py::arg("v_max") = 1e300, py::arg("probe_fraction") = 0.05, py::arg("require_visible") = true,
      py::call_guard<py::gil_scoped_release>(),
      "Lip contours of a base mesh with a parted mouth (thesis 3.6.1): returns (upper, lower), the\n"
      "vertex ids on the upper lip's lower edge and the lower lip's upper edge, sorted by x. The\n"
      "window is in cylindrical coordinates u = atan2(x, z), v = y. Raises InvalidInput when a\n"
      "contour has fewer than 2 vertices.");
}
