// Python bindings of the template (HeadTemplate and its records, load_template) and of the
// Landmarks struct shared by the landmark and feature-point stages.
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "bindings.h"
#include "head_recon/head_template.h"
#include "head_recon/landmarks.h"

HEAD_RECON_BINDINGS(head_template, 0) {
  namespace py = pybind11;
  using namespace head_recon;

  py::class_<FeaturePoint>(m, "FeaturePoint",
                           "One named feature point of a template, bound to a vertex.")
      .def_readonly("name", &FeaturePoint::name)
      .def_readonly("index", &FeaturePoint::index)
      .def_readonly("vertex", &FeaturePoint::vertex)
      .def_readonly("key", &FeaturePoint::key, "placed by the user (True) or derived (False)")
      .def_readonly("side", &FeaturePoint::side, "'left' (x > 0), 'right' (x < 0) or 'mid'")
      .def_readonly("region", &FeaturePoint::region)
      .def_readonly("mirror", &FeaturePoint::mirror, "name of the mirror point")
      .def_readonly("ibug68", &FeaturePoint::ibug68, "iBUG-68 index or -1")
      .def_readonly("ibug51", &FeaturePoint::ibug51)
      .def_readonly("front_drivers", &FeaturePoint::front_drivers,
                    "two key point names ('' for key points)")
      .def_readonly("side_drivers", &FeaturePoint::side_drivers,
                    "two key point names ('' for key points)")
      .def_readonly("estimate_from", &FeaturePoint::estimate_from)
      .def_readonly("position", &FeaturePoint::position, "the vertex's position (3,)")
      .def("__repr__", [](const FeaturePoint& p) {
        return "<head_recon.FeaturePoint " + std::to_string(p.index) + " " + p.name +
               (p.key ? " (key)>" : ">");
      });

  py::class_<BackPoint>(m, "BackPoint", "A virtual back-of-head point of a template (thesis 3.5).")
      .def_readonly("name", &BackPoint::name)
      .def_readonly("index", &BackPoint::index)
      .def_readonly("vertex", &BackPoint::vertex)
      .def_readonly("reference", &BackPoint::reference,
                    "the feature point it is placed relative to")
      .def_readonly("position", &BackPoint::position);

  py::class_<LipData>(m, "LipData",
                      "A template's lip contours, search window, mask frames and regions.")
      .def_readonly("contour_upper", &LipData::contour_upper)
      .def_readonly("contour_lower", &LipData::contour_lower)
      .def_readonly("has_window", &LipData::has_window)
      .def_readonly("u_min", &LipData::u_min)
      .def_readonly("u_max", &LipData::u_max)
      .def_readonly("v_min", &LipData::v_min)
      .def_readonly("v_max", &LipData::v_max)
      .def_readonly("window_from", &LipData::window_from)
      .def_readonly("frame_upper", &LipData::frame_upper)
      .def_readonly("frame_lower", &LipData::frame_lower)
      .def_readonly("region_upper", &LipData::region_upper)
      .def_readonly("region_lower", &LipData::region_lower);

  py::class_<EyeLids>(m, "EyeLids",
                      "One eye's lid margins (its slit) and lid regions in a template.")
      .def_readonly("margin_upper", &EyeLids::margin_upper)
      .def_readonly("margin_lower", &EyeLids::margin_lower)
      .def_readonly("region_upper", &EyeLids::region_upper)
      .def_readonly("region_lower", &EyeLids::region_lower);

  py::class_<LidData>(m, "LidData", "A template's eyelid data: the left (x > 0) and the right eye.")
      .def_readonly("left", &LidData::left)
      .def_readonly("right", &LidData::right)
      .def("margins", &LidData::margins, "Every margin vertex of both eyes, upper and lower.");

  py::class_<HeadTemplate>(
      m, "HeadTemplate",
      "A generic head: mesh, feature points, registration landmarks, back points,\n"
      "vertex groups, vertex mirror map, iBUG-68 names, lip and lid data.")
      .def_readonly("json_path", &HeadTemplate::json_path)
      .def_readonly("units", &HeadTemplate::units)
      .def_readonly("mesh", &HeadTemplate::mesh)
      .def_readonly("vertex_groups", &HeadTemplate::vertex_groups)
      .def_readonly("points", &HeadTemplate::points, "FeaturePoint list in index order")
      .def_readonly("point_index", &HeadTemplate::point_index)
      .def_readonly("registration_landmarks", &HeadTemplate::registration_landmarks)
      .def_readonly("back_points", &HeadTemplate::back_points)
      .def_readonly("ibug68", &HeadTemplate::ibug68, "iBUG-68 index -> feature point name")
      .def_readonly("vertex_mirror", &HeadTemplate::vertex_mirror, "#V mirror vertex ids, or empty")
      .def_readonly("lips", &HeadTemplate::lips)
      .def_readonly("lids", &HeadTemplate::lids)
      .def_property_readonly(
          "names",
          [](const HeadTemplate& t) {
            std::vector<std::string> names;
            for (const FeaturePoint& p : t.points) names.push_back(p.name);
            return names;
          },
          "feature point names in index order")
      .def("index_of", &HeadTemplate::index_of, py::arg("name"),
           "Index of a feature point; raises InvalidInput for an unknown name.")
      .def("positions", &HeadTemplate::positions, "#points by 3 template positions.")
      .def("key_indices", &HeadTemplate::key_indices, "Indices of the key points, ascending.")
      .def("__repr__", [](const HeadTemplate& t) {
        return "<head_recon.HeadTemplate " + t.json_path + ": " + std::to_string(t.mesh.V.rows()) +
               " vertices, " + std::to_string(t.points.size()) + " feature points>";
      });

  m.def("load_template", &load_template, py::arg("dir_or_json"),
        python::Release(),
        "Read a template JSON (or <dir>/generic_head.json) and the mesh it names. Raises\n"
        "InvalidInput naming the file and the field for every problem.");

  python::Struct<Landmarks> landmarks(
      m, "Landmarks",
      "Named 3D landmark positions (template feature point names). `points` reads as a new dict\n"
      "name -> (3,) array each time: assign a whole dict to change it.");
  landmarks.field("points", &Landmarks::points, "name -> (3,) position")
      .field("units", &Landmarks::units, "as stated by the file; empty when it does not say")
      .field("source", &Landmarks::source,
             "the file it was read from and its layout, e.g. \"a.npy (iBUG-51)\"")
      .field("estimated", &Landmarks::estimated,
             "Names whose positions were estimated by complete_key_points, not read.");
  landmarks.cls().def("__len__", [](const Landmarks& l) { return l.points.size(); });
}
