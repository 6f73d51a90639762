// Python bindings of landmark files: load_landmarks, save_landmarks, complete_key_points,
// check_landmark_layout.
#include <string>

#include "bindings.h"
#include "head_recon/landmarks.h"

HEAD_RECON_BINDINGS(landmarks, 1) {
  namespace py = pybind11;
  using namespace head_recon;
  using python::Release;

  m.def("load_landmarks", &load_landmarks, py::arg("path"), py::arg("template"), Release(),
        "Read landmarks: the project's JSON, an iBUG-68 or iBUG-51 file as a JSON list of\n"
        "[x, y, z], menpo .ljson, .npy (68 or 51 by 3, float32/float64) or .csv/.txt (x, y, z\n"
        "in iBUG order, or label, x, y, z). iBUG indices map to names through the template.\n"
        "Raises InvalidInput (one line naming the file) for every problem.");
  m.def("save_landmarks", &save_landmarks, py::arg("path"), py::arg("landmarks"), Release(),
        "Write landmarks as the project's JSON (format head_recon.landmarks, version 1).");
  m.def("complete_key_points", &complete_key_points, py::arg("landmarks"), py::arg("template"),
        Release(),
        "Add the missing key points that have estimate_from in the template, by the 3D\n"
        "similarity (Umeyama, with scale) from the template to the given positions of those\n"
        "points. Raises InvalidInput naming key points that are missing and cannot be estimated.");
  python::Struct<LandmarkChecks>(m, "LandmarkChecks", "What check_landmark_layout accepts.")
      .field("max_rms_fraction", &LandmarkChecks::max_rms_fraction,
             "Largest RMS residual of the best similarity onto the template's positions, as a "
             "fraction of the face size.")
      .field("mirror_ratio", &LandmarkChecks::mirror_ratio,
             "Mirrored when the best reflection's RMS is below this times the best rotation's...")
      .field("noise_fraction", &LandmarkChecks::noise_fraction,
             "...and the rotation's RMS is above this fraction of the face size.")
      .field("min_separation_fraction", &LandmarkChecks::min_separation_fraction,
             "Two landmarks (other than the pairs that meet on a closed mouth or shut eyes) "
             "closer than this fraction of their template distance are refused.");
  m.def("check_landmark_layout", &check_landmark_layout, py::arg("landmarks"), py::arg("template"),
        py::arg("checks") = LandmarkChecks{}, Release(),
      "Check that the landmarks can be a face in the template's layout (fit_head does this\n"
      "first): not mirrored, no two near-coincident (the inner-lip and lid pairs that meet on a\n"
      "closed mouth or shut eye excepted), and close to the template's layout after a\n"
      "similarity. Raises InvalidInput naming the landmark file and what to fix.");
}
