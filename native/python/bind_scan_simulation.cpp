// Python bindings of the scan simulation: ScanRig, scan_rig, ScanSimulationOptions,
// SimulatedScan, simulate_scan and isotropic_remesh.
#include "bindings.h"
#include "head_recon/scan_simulation.h"

HEAD_RECON_BINDINGS(scan_simulation, 0) {
  namespace py = pybind11;
  using namespace head_recon;
  using python::Release;
  using python::Struct;

  py::enum_<ScanRig>(m, "ScanRig", "Preset sensor rigs (scan_rig).")
      .value("front", ScanRig::front,
             "Five sensors: in front, 35 degrees to either side (yaw) and 25 degrees above and "
             "below (pitch). The face and the front of the cheeks; no ears, little under the "
             "chin.")
      .value("ear_to_ear", ScanRig::ear_to_ear,
             "The front rig plus sensors at 60 and 85 degrees to either side, two at 50 degrees "
             "to either side and 40 below, and one 55 degrees below the front: the cheeks up to "
             "and including the ears, under the jaw and the upper neck.");

  m.def("scan_rig", &scan_rig, py::arg("rig"),
        "Unit directions (#S by 3) from the head towards the sensors of a preset rig, in a\n"
        "frame with y up, the face towards +z and the subject's left towards +x.");

  Struct<ScanSimulationOptions>(
      m, "ScanSimulationOptions",
      "Options of simulate_scan; every length in the head's units. The rig presets assume y "
      "up, the face towards +z.")
      .field("sensor_directions", &ScanSimulationOptions::sensor_directions,
             "#S by 3: the direction from rig_centre towards each sensor (any length, "
             "normalised). At least one row. Default: scan_rig(ScanRig.front).")
      .field("rig_centre", &ScanSimulationOptions::rig_centre,
             "The point the sensors look at (head units); used when sensor_distance > 0.")
      .field("sensor_distance", &ScanSimulationOptions::sensor_distance,
             "Distance of every sensor from rig_centre (head units); 0 puts the sensors "
             "infinitely far, so every vertex looks along the sensor's direction.")
      .field("max_incidence_deg", &ScanSimulationOptions::max_incidence_deg,
             "A sensor sees a vertex when the ray from the vertex to the sensor meets no "
             "surface and the vertex normal is less than this (degrees, in (0, 90]) from that "
             "ray.")
      .field("crop_points", &ScanSimulationOptions::crop_points,
             "#C by 3 points of crop planes (with crop_normals): a vertex is kept where "
             "(vertex - point) . normal >= 0 for every plane.")
      .field("crop_normals", &ScanSimulationOptions::crop_normals,
             "#C by 3 normals of the crop planes, pointing to the side kept.")
      .field("hole_centres", &ScanSimulationOptions::hole_centres,
             "#H by 3 hole centres (head units). Each moves to the nearest vertex of the "
             "re-tessellated scan; the scan's vertices within the radius of it are removed.")
      .field("hole_radii", &ScanSimulationOptions::hole_radii, "#H hole radii (head units).")
      .field("edge_length", &ScanSimulationOptions::edge_length,
             "Target edge length of the scan's own tessellation (isotropic_remesh; head "
             "units). 0 keeps the truth's faces.")
      .field("remesh_iterations", &ScanSimulationOptions::remesh_iterations,
             "Iterations of isotropic_remesh (>= 1).")
      .field("refine_levels", &ScanSimulationOptions::refine_levels,
             "In [0, 3]. k > 0: remesh to 2^k edge_length, then k levels of Loop subdivision "
             "with every vertex moved to its closest point on the head: about the same edges, "
             "at a quarter of the remeshing time per level.")
      .field("noise", &ScanSimulationOptions::noise,
             "Standard deviation of the Gaussian noise along the normal (head units): of every "
             "vertex of a mesh, of every point of a cloud.")
      .field("cloud_points", &ScanSimulationOptions::cloud_points,
             "> 0: the scan is a point cloud of this many points drawn uniformly by area from "
             "the holed surface, each with the unit normal of its triangle.")
      .field("seed", &ScanSimulationOptions::seed,
             "Seed of the noise and the cloud's samples: the same scan for the same seed.");

  Struct<SimulatedScan>(m, "SimulatedScan", "Result of simulate_scan.")
      .field("scan", &SimulatedScan::scan,
             "The scan: a triangle mesh (the truth's faces when edge_length is 0), or a point "
             "cloud (F 0 by 3) with N, #V by 3 unit normals.")
      .field("covered", &SimulatedScan::covered,
             "Ascending ids of the truth vertices the scan covers before the holes: the "
             "vertices of the visible, cropped manifold piece.")
      .field("seen_vertices", &SimulatedScan::seen_vertices,
             "truth vertices some sensor sees (before the crop)")
      .field("holes_punched", &SimulatedScan::holes_punched,
             "holes that removed at least one vertex")
      .field("remesh_seconds", &SimulatedScan::remesh_seconds,
             "wall time of isotropic_remesh (without the refinement)")
      .field("seconds", &SimulatedScan::seconds, "wall time of the whole simulation");

  m.def("simulate_scan", &simulate_scan, py::arg("V"), py::arg("F"),
        python::options_arg<ScanSimulationOptions>(), Release(),
        "Simulates a scan of the head (V #V by 3, F #F by 3 or #F by 4 with -1 padding;\n"
        "outward normals); returns a SimulatedScan. The vertices some sensor sees, inside every\n"
        "crop plane, keep the faces all of whose corners they are; faces at non-manifold edges\n"
        "and bow-tie vertices are dropped and the largest connected piece stays (covered).\n"
        "That piece is re-tessellated, holed (then the largest manifold piece again), given\n"
        "noise and, for a cloud, sampled. Raises InvalidInput if the mesh is invalid or has\n"
        "no faces, an option is out of range or mis-shaped, or nothing is left of the head.");

  m.def("isotropic_remesh", &isotropic_remesh, py::arg("V"), py::arg("F"), py::arg("edge_length"),
        py::arg("iterations"), Release(),
        "CGAL's isotropic remeshing of a manifold triangle or quad-dominant mesh with borders\n"
        "to edges of about edge_length; border vertices stay on the border. Returns a triangle\n"
        "Mesh. Raises InvalidInput for an invalid or non-manifold mesh, edge_length <= 0 or\n"
        "iterations < 1.");
}
