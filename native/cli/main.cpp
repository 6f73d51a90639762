// head-recon: the command-line tool. Exit codes: 0 success, 2 bad input (one line naming
// the file and the problem), 1 internal error. Never a stack trace or an abort.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include "head_recon/decimate.h"
#include "head_recon/distance.h"
#include "head_recon/exceptions.h"
#include "head_recon/io.h"
#include "head_recon/json_file.h"
#include "head_recon/mesh_info.h"
#include "head_recon/number_parse.h"
#include "head_recon/pipeline.h"
#include "head_recon/registration.h"
#include "head_recon/subdivision.h"
#include "head_recon/version.h"

namespace {

using head_recon::InvalidInput;
using Json = nlohmann::json;

const char* kUsage =
    "usage: head-recon <command> [options]\n"
    "\n"
    "commands:\n"
    "  version                       print the version and the library versions\n"
    "  info FILE [--json]            vertex/face counts, bounds, boundary loops and\n"
    "                                non-manifold edges of a mesh or point cloud\n"
    "  register --source A --target B --pairs P.json --out OUT [--no-scale] [--json]\n"
    "                                similarity transform (scale, rotation, translation)\n"
    "                                from point pairs; writes A transformed onto B\n"
    "  distance A B [--samples N] [--seed S] [--json]\n"
    "                                A->B and B->A surface distances: mean, RMS, P95, max\n"
    "  fit --scan S [--landmarks L|auto] --out OUT [--report R.json] [--subdiv N] [--template DIR]\n"
    "      [--mode normal|cylindrical] [--generic-frame] [--keep-generic G1,G2,...]\n"
    "                                the whole pipeline: a head with the template's topology\n"
    "                                fitted to all of the scan (L: head_recon landmark JSON, or\n"
    "                                iBUG-68 / 51 points as JSON list, .ljson, .npy or .csv);\n"
    "                                --keep-generic: template vertex groups left as the generic\n"
    "                                where the scan has surface (scalp under hair, neck under a\n"
    "                                collar); without --landmarks (or with auto) they are\n"
    "                                detected on the scan (head-recon-detect, MediaPipe) and\n"
    "                                written to OUT's name + _landmarks.json (and\n"
    "                                _ibug68.json, the 68 points as a JSON list)\n"
    "  subdivide IN OUT [--levels N] Catmull-Clark (quad meshes) or Loop (triangles), N levels\n"
    "  decimate IN OUT --triangles N vertex clustering to about N triangles (what fit does to\n"
    "                                a scan of more than 1.5M triangles)\n"
    "\n"
    "--json prints the result as JSON instead of text; --report R.json also writes it.\n"
    "\n"
    "Files: .obj, .ply (ASCII or binary), .stl, .off, .xyz (points).\n"
    "P.json: {\"source\": [[x,y,z], ...], \"target\": [[x,y,z], ...]}, or both as\n"
    "        {\"name\": [x,y,z], ...} objects matched by name (head_recon landmark names).\n"
    "Exit status: 0 success, 2 bad input (the message says what to fix), 1 internal error.\n";

/// Command-line options of one sub-command: --key value pairs, flags and positionals.
struct Args {
  std::vector<std::string> positional;
  std::map<std::string, std::string> values;
  std::map<std::string, bool> flags;

  static Args parse(const std::vector<std::string>& argv, const std::vector<std::string>& value_keys,
                    const std::vector<std::string>& flag_keys) {
    Args args;
    for (size_t i = 0; i < argv.size(); ++i) {
      const std::string& a = argv[i];
      if (a.rfind("--", 0) == 0) {
        bool known = false;
        for (const auto& k : value_keys) {
          if (a == "--" + k) {
            if (i + 1 >= argv.size()) throw InvalidInput("option " + a + " needs a value");
            args.values[k] = argv[++i];
            known = true;
          }
        }
        for (const auto& k : flag_keys) {
          if (a == "--" + k) {
            args.flags[k] = true;
            known = true;
          }
        }
        if (!known) throw InvalidInput("unknown option " + a + " (see head-recon --help)");
      } else {
        args.positional.push_back(a);
      }
    }
    return args;
  }
  const std::string& require(const std::string& key) const {
    auto it = values.find(key);
    if (it == values.end()) throw InvalidInput("missing option --" + key + " (see head-recon --help)");
    return it->second;
  }
  bool flag(const std::string& key) const { return flags.count(key) > 0; }
};

/// Fails before any work when an output (the --report file and the named paths) cannot be
/// written: a folder, a missing folder, a folder that refuses new files.
void check_outputs(const Args& args, const std::vector<std::string>& paths = {}) {
  auto it = args.values.find("report");
  if (it != args.values.end()) head_recon::check_writable(it->second);
  for (const std::string& path : paths) head_recon::check_writable(path);
}

void write_report(const Args& args, const Json& j) {
  auto it = args.values.find("report");
  if (it == args.values.end()) return;
  head_recon::write_file_atomically(it->second, j.dump(2) + '\n');
}

Json vec_json(const Eigen::Vector3d& v) { return Json::array({v.x(), v.y(), v.z()}); }

Json stats_json(const head_recon::DistanceStats& s) {
  return {{"count", s.count}, {"mean", s.mean}, {"rms", s.rms}, {"p95", s.p95}, {"max", s.max}};
}

void print_json(const Json& j) { std::cout << j.dump(2) << '\n'; }

int cmd_info(const std::vector<std::string>& argv) {
  const Args args = Args::parse(argv, {"report"}, {"json"});
  if (args.positional.size() != 1) throw InvalidInput("info takes one file (head-recon info FILE)");
  const std::string& path = args.positional[0];
  check_outputs(args);
  const auto start = std::chrono::steady_clock::now();
  const head_recon::Mesh mesh = head_recon::load_mesh(path);
  const head_recon::MeshInfo info = head_recon::mesh_info(mesh);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  // MeshInfo's fields as mesh_info_json names them, plus what the file holds besides.
  Json j = Json::parse(head_recon::mesh_info_json(info));
  j["file"] = path;
  j["normals"] = mesh.has_normals();
  j["colors"] = mesh.has_colors();
  j["uvs"] = mesh.has_uvs();
  j["seconds"] = seconds;
  write_report(args, j);
  if (args.flag("json")) {
    print_json(j);
    return 0;
  }
  const Eigen::Vector3d size = info.bbox_max - info.bbox_min;
  std::cout << path << ": " << (info.is_point_cloud ? "point cloud" : "mesh") << '\n'
            << "  vertices            " << info.n_vertices << '\n'
            << "  faces               " << info.n_faces << " (" << info.n_triangles << " triangles, "
            << info.n_quads << " quads)\n"
            << "  edges               " << info.n_edges << '\n'
            << std::setprecision(6) << "  bounds              [" << info.bbox_min.transpose() << "] .. ["
            << info.bbox_max.transpose() << "]\n"
            << "  size                " << size.transpose() << '\n'
            << "  boundary loops      " << info.boundary_loops << " (" << info.boundary_edges
            << " boundary edges)\n"
            << "  non-manifold edges  " << info.non_manifold_edges << '\n'
            << "  isolated vertices   " << info.isolated_vertices << '\n'
            << "  attributes          " << (mesh.has_normals() ? "normals " : "")
            << (mesh.has_colors() ? "colours " : "") << (mesh.has_uvs() ? "uvs" : "") << '\n'
            << std::setprecision(3) << "  read in             " << seconds << " s\n";
  return 0;
}

Eigen::RowVector3d point_from_json(const Json& p, const std::string& path, const std::string& where) {
  if (!p.is_array() || p.size() != 3 || !p[0].is_number() || !p[1].is_number() || !p[2].is_number())
    throw InvalidInput(path + ": " + where + " must be a list of three numbers [x, y, z]");
  return {p[0].get<double>(), p[1].get<double>(), p[2].get<double>()};
}

/// Point pairs from a pairs file: lists matched by position, or named points matched by name.
std::pair<Eigen::MatrixXd, Eigen::MatrixXd> read_pairs(const std::string& path) {
  const Json j = head_recon::read_json_file(path, "pairs file");
  if (!j.is_object() || !j.contains("source") || !j.contains("target"))
    throw InvalidInput(path + ": expected an object with \"source\" and \"target\" point sets");
  const Json& s = j["source"];
  const Json& t = j["target"];
  std::vector<Eigen::RowVector3d> src, dst;
  if (s.is_array() && t.is_array()) {
    if (s.size() != t.size())
      throw InvalidInput(path + ": \"source\" has " + std::to_string(s.size()) + " points but \"target\" has " +
                         std::to_string(t.size()));
    for (size_t i = 0; i < s.size(); ++i) {
      src.push_back(point_from_json(s[i], path, "source[" + std::to_string(i) + "]"));
      dst.push_back(point_from_json(t[i], path, "target[" + std::to_string(i) + "]"));
    }
  } else if (s.is_object() && t.is_object()) {
    for (const auto& [name, p] : s.items()) {
      if (!t.contains(name)) continue;
      src.push_back(point_from_json(p, path, "source." + name));
      dst.push_back(point_from_json(t[name], path, "target." + name));
    }
  } else {
    throw InvalidInput(path + ": \"source\" and \"target\" must both be lists or both be name->point objects");
  }
  Eigen::MatrixXd A(static_cast<Eigen::Index>(src.size()), 3), B(static_cast<Eigen::Index>(dst.size()), 3);
  for (size_t i = 0; i < src.size(); ++i) {
    A.row(static_cast<Eigen::Index>(i)) = src[i];
    B.row(static_cast<Eigen::Index>(i)) = dst[i];
  }
  if (A.rows() < 3)
    throw InvalidInput(path + ": " + std::to_string(A.rows()) +
                       " matching point pairs; registration needs at least 3 that are not collinear");
  return {A, B};
}

int cmd_register(const std::vector<std::string>& argv) {
  const Args args = Args::parse(argv, {"source", "target", "pairs", "out", "report"}, {"no-scale", "json"});
  if (!args.positional.empty()) throw InvalidInput("register takes no positional arguments: " + args.positional[0]);
  const std::string& source_path = args.require("source");
  const std::string& target_path = args.require("target");
  const std::string& pairs_path = args.require("pairs");
  const std::string& out_path = args.require("out");
  check_outputs(args, {out_path});
  head_recon::Mesh source = head_recon::load_mesh(source_path);
  const head_recon::Mesh target = head_recon::load_mesh(target_path);
  const auto [A, B] = read_pairs(pairs_path);
  head_recon::RegisterOptions options;
  options.allow_scale = !args.flag("no-scale");
  head_recon::RegisterResult result;
  try {
    result = head_recon::register_similarity(A, B, options);
  } catch (const InvalidInput& e) {
    throw InvalidInput(pairs_path + ": " + e.what());
  }
  source.V = result.transform.apply(source.V);
  if (source.has_normals()) source.N = (source.N * result.transform.rotation.transpose()).eval();
  head_recon::save_mesh(out_path, source);

  Json j = {{"source", source_path},
            {"target", target_path},
            {"pairs", A.rows()},
            {"scale", result.transform.scale},
            {"rotation", Json::array()},
            {"translation", vec_json(result.transform.translation)},
            {"rms_residual", result.rms_residual},
            {"out", out_path}};
  for (int r = 0; r < 3; ++r) j["rotation"].push_back(vec_json(result.transform.rotation.row(r).transpose()));
  if (!target.is_point_cloud()) {
    head_recon::DistanceOptions d;
    const head_recon::TwoWayDistance dist = head_recon::two_way_distance(source, target, d);
    j["distance_source_to_target"] = stats_json(dist.a_to_b);
  }
  write_report(args, j);
  if (args.flag("json")) {
    print_json(j);
    return 0;
  }
  std::cout << std::setprecision(9) << "registered " << source_path << " onto " << target_path << " from "
            << A.rows() << " point pairs\n"
            << "  scale        " << result.transform.scale << '\n'
            << "  rotation     " << result.transform.rotation.row(0) << "\n               "
            << result.transform.rotation.row(1) << "\n               " << result.transform.rotation.row(2) << '\n'
            << "  translation  " << result.transform.translation.transpose() << '\n'
            << "  RMS residual " << result.rms_residual << '\n';
  if (j.contains("distance_source_to_target"))
    std::cout << "  mean distance to target after registration " << j["distance_source_to_target"]["mean"].get<double>()
              << '\n';
  std::cout << "wrote " << out_path << '\n';
  return 0;
}

int cmd_distance(const std::vector<std::string>& argv) {
  const Args args = Args::parse(argv, {"samples", "seed", "report"}, {"json"});
  if (args.positional.size() != 2) throw InvalidInput("distance takes two files (head-recon distance A B)");
  head_recon::DistanceOptions options;
  if (args.values.count("samples")) {
    long long samples = 0;
    if (!head_recon::parse_integer(args.values.at("samples"), samples))
      throw InvalidInput("--samples must be a whole number, got '" + args.values.at("samples") + "'");
    options.samples = static_cast<Eigen::Index>(samples);
    if (options.samples < 0) throw InvalidInput("--samples must be 0 (use vertices) or positive");
  }
  if (args.values.count("seed")) {
    long long seed = -1;
    if (!head_recon::parse_integer(args.values.at("seed"), seed) || seed < 0 ||
        seed > static_cast<long long>(std::numeric_limits<unsigned>::max()))
      throw InvalidInput("--seed must be a whole number from 0 to " +
                         std::to_string(std::numeric_limits<unsigned>::max()) + ", got '" +
                         args.values.at("seed") + "'");
    options.seed = static_cast<unsigned>(seed);
  }
  const std::string& a_path = args.positional[0];
  const std::string& b_path = args.positional[1];
  check_outputs(args);
  const head_recon::Mesh a = head_recon::load_mesh(a_path);
  const head_recon::Mesh b = head_recon::load_mesh(b_path);
  head_recon::check_extent(a, a_path);
  head_recon::check_extent(b, b_path);
  if (a.is_point_cloud() && b.is_point_cloud())
    throw InvalidInput(a_path + " and " + b_path + ": both are point clouds; at least one must be a mesh");
  Json j = {{"a", a_path}, {"b", b_path}};
  head_recon::TwoWayDistance dist{};
  if (!a.is_point_cloud() && !b.is_point_cloud()) {
    dist = head_recon::two_way_distance(a, b, options);
    j["a_to_b"] = stats_json(dist.a_to_b);
    j["b_to_a"] = stats_json(dist.b_to_a);
  } else {
    // A point cloud has no surface to measure against: only cloud -> mesh is defined.
    const head_recon::Mesh& cloud = a.is_point_cloud() ? a : b;
    const head_recon::Mesh& mesh = a.is_point_cloud() ? b : a;
    head_recon::ScanSurface surface(mesh.V, mesh.F);
    head_recon::DistanceOptions vertices = options;
    vertices.samples = 0;
    j[a.is_point_cloud() ? "a_to_b" : "b_to_a"] = stats_json(head_recon::one_way_distance(cloud, surface, vertices));
  }
  write_report(args, j);
  if (args.flag("json")) {
    print_json(j);
    return 0;
  }
  auto line = [](const std::string& label, const Json& s) {
    std::cout << std::setprecision(6) << "  " << label << "  mean " << s["mean"].get<double>() << "  rms "
              << s["rms"].get<double>() << "  p95 " << s["p95"].get<double>() << "  max " << s["max"].get<double>()
              << "  (" << s["count"].get<long long>() << " points)\n";
  };
  std::cout << "distances between " << a_path << " (A) and " << b_path << " (B), in the files' units\n";
  if (j.contains("a_to_b")) line("A->B", j["a_to_b"]);
  if (j.contains("b_to_a")) line("B->A", j["b_to_a"]);
  return 0;
}

int cmd_subdivide(const std::vector<std::string>& argv) {
  const Args args = Args::parse(argv, {"levels", "report"}, {"json"});
  if (args.positional.size() != 2) throw InvalidInput("subdivide takes two files (head-recon subdivide IN OUT)");
  head_recon::SubdivideOptions options;
  if (args.values.count("levels")) {
    if (!head_recon::parse_integer(args.values.at("levels"), options.levels))
      throw InvalidInput("--levels must be a whole number, got '" + args.values.at("levels") + "'");
  }
  const std::string& in_path = args.positional[0];
  const std::string& out_path = args.positional[1];
  check_outputs(args, {out_path});
  const head_recon::Mesh mesh = head_recon::load_mesh(in_path);
  head_recon::SubdivisionResult result;
  try {
    result = head_recon::subdivide(mesh, options);
  } catch (const InvalidInput& e) {
    throw InvalidInput(in_path + ": " + e.what());
  }
  head_recon::save_mesh(out_path, result.mesh);
  Json j = {{"in", in_path},     {"out", out_path},
            {"levels", options.levels},
            {"vertices_in", mesh.V.rows()}, {"faces_in", mesh.F.rows()},
            {"vertices_out", result.mesh.V.rows()}, {"faces_out", result.mesh.F.rows()}};
  write_report(args, j);
  if (args.flag("json")) {
    print_json(j);
    return 0;
  }
  std::cout << "subdivided " << in_path << " (" << mesh.V.rows() << " vertices, " << mesh.F.rows() << " faces) "
            << options.levels << (options.levels == 1 ? " level" : " levels") << " -> " << result.mesh.V.rows()
            << " vertices, " << result.mesh.F.rows() << " faces\nwrote " << out_path << '\n';
  return 0;
}

#ifndef HEAD_RECON_DETECT_COMMAND
#define HEAD_RECON_DETECT_COMMAND "head-recon-detect"
#endif

// Runs the landmark detector (HEAD_RECON_DETECT, else the build's scripts/head-recon-detect)
// on the scan, writing the project's landmark JSON to landmarks_path and the iBUG-68 list to
// ibug_path; returns its summary line. Its error line becomes this tool's: exit 2 from the
// detector is bad input (no face, unreadable scan).
std::string detect_landmarks(const std::string& scan_path, const std::string& landmarks_path,
                             const std::string& ibug_path) {
  const char* env = std::getenv("HEAD_RECON_DETECT");
  const std::string command = (env && *env) ? env : HEAD_RECON_DETECT_COMMAND;
  char err_name[] = "/tmp/head-recon-detect-XXXXXX";
  const int err_fd = mkstemp(err_name);
  if (err_fd < 0) throw std::runtime_error("cannot create a temporary file for the detector's messages");
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error("cannot start the landmark detector");
  if (pid == 0) {
    dup2(err_fd, 1);
    dup2(err_fd, 2);
    std::vector<std::string> a = {command, scan_path, "--out", landmarks_path, "--ibug68", ibug_path};
    std::vector<char*> cargs;
    for (auto& x : a) cargs.push_back(x.data());
    cargs.push_back(nullptr);
    execvp(cargs[0], cargs.data());
    std::fprintf(stderr, "head-recon-detect: error: cannot run %s: set HEAD_RECON_DETECT or run bash scripts/setup.sh\n",
                 command.c_str());
    _exit(2);
  }
  int status = 0;
  waitpid(pid, &status, 0);
  std::ifstream err_file(err_name);
  std::string line, last;
  while (std::getline(err_file, line))
    if (!line.empty()) last = line;
  close(err_fd);
  std::remove(err_name);
  const int code = WIFEXITED(status) ? WEXITSTATUS(status) : 1;
  if (code == 0) return last;
  const std::string prefix = "head-recon-detect: error: ";
  if (code == 2) {
    throw InvalidInput("landmark detection: " + (last.rfind(prefix, 0) == 0 ? last.substr(prefix.size()) : last) +
                       " (or give --landmarks FILE)");
  }
  throw std::runtime_error("landmark detection failed: " + last);
}

// OUT's name without its extension + suffix: where the detected landmarks are written.
std::string beside_output(const std::string& out_path, const std::string& suffix) {
  const std::size_t slash = out_path.find_last_of('/');
  const std::size_t dot = out_path.find_last_of('.');
  const std::string stem = (dot != std::string::npos && (slash == std::string::npos || dot > slash))
                               ? out_path.substr(0, dot) : out_path;
  return stem + suffix;
}

int cmd_decimate(const std::vector<std::string>& argv) {
  const Args args = Args::parse(argv, {"triangles", "report"}, {"json"});
  if (args.positional.size() != 2) throw InvalidInput("decimate takes two files (head-recon decimate IN OUT --triangles N)");
  long long target = 0;
  if (!head_recon::parse_integer(args.require("triangles"), target))
    throw InvalidInput("--triangles must be a whole number, got '" + args.values.at("triangles") + "'");
  const std::string& in_path = args.positional[0];
  const std::string& out_path = args.positional[1];
  check_outputs(args, {out_path});
  const head_recon::Mesh mesh = head_recon::load_mesh(in_path);
  head_recon::DecimateResult result;
  try {
    result = head_recon::decimate(mesh, target);
  } catch (const InvalidInput& e) {
    throw InvalidInput(in_path + ": " + e.what());
  }
  head_recon::save_mesh(out_path, result.mesh);
  Json j = {{"in", in_path}, {"out", out_path}, {"triangles_in", result.triangles_before},
            {"vertices_out", result.mesh.V.rows()}, {"triangles_out", result.mesh.F.rows()}, {"cell", result.cell}};
  write_report(args, j);
  if (args.flag("json")) {
    print_json(j);
    return 0;
  }
  std::cout << "decimated " << in_path << ": " << result.triangles_before << " -> " << result.mesh.F.rows()
            << " triangles (cells of " << result.cell << ")\nwrote " << out_path << '\n';
  return 0;
}

#ifndef HEAD_RECON_TEMPLATE_DIR
#define HEAD_RECON_TEMPLATE_DIR "blend_templates"
#endif

int cmd_fit(const std::vector<std::string>& argv) {
  const Args args = Args::parse(argv, {"scan", "landmarks", "out", "report", "subdiv", "template", "mode", "keep-generic"},
                                {"generic-frame", "json"});
  if (!args.positional.empty()) throw InvalidInput("fit takes no positional arguments: " + args.positional[0]);
  const std::string& scan_path = args.require("scan");
  const std::string& out_path = args.require("out");
  const bool detect = !args.values.count("landmarks") || args.values.at("landmarks") == "auto";
  const std::string landmarks_path = detect ? beside_output(out_path, "_landmarks.json") : args.values.at("landmarks");
  const std::string ibug_path = beside_output(out_path, "_ibug68.json");
  const std::string template_dir = args.values.count("template") ? args.values.at("template") : HEAD_RECON_TEMPLATE_DIR;
  head_recon::FitOptions options;
  if (args.values.count("subdiv")) {
    if (!head_recon::parse_integer(args.values.at("subdiv"), options.subdivide.levels))
      throw InvalidInput("--subdiv must be a whole number, got '" + args.values.at("subdiv") + "'");
  }
  if (args.values.count("mode")) {
    const std::string& mode = args.values.at("mode");
    if (mode == "normal") options.fine_fit.mode = head_recon::ProjectionMode::normal;
    else if (mode == "cylindrical") options.fine_fit.mode = head_recon::ProjectionMode::cylindrical;
    else throw InvalidInput("--mode must be normal or cylindrical, got '" + mode + "'");
  }
  options.output_in_scan_frame = !args.flag("generic-frame");
  if (args.values.count("keep-generic")) {
    std::stringstream groups(args.values.at("keep-generic"));
    for (std::string group; std::getline(groups, group, ',');)
      if (!group.empty()) options.inherit_groups.push_back(group);
    if (options.inherit_groups.empty()) throw InvalidInput("--keep-generic needs vertex group names, e.g. scalp,neck");
  }
  check_outputs(args, detect ? std::vector<std::string>{out_path, landmarks_path, ibug_path}
                             : std::vector<std::string>{out_path});
  const head_recon::HeadTemplate t = head_recon::load_template(template_dir);
  const head_recon::Mesh scan = head_recon::load_mesh(scan_path);
  const std::string detected = detect ? detect_landmarks(scan_path, landmarks_path, ibug_path) : "";
  const head_recon::Landmarks landmarks = head_recon::load_landmarks(landmarks_path, t);
  head_recon::FitResult fit;
  try {
    fit = head_recon::fit_head(scan, landmarks, t, options);
  } catch (const InvalidInput& e) {
    // A message that names the landmark file is about that file, not the scan.
    const std::string message = e.what();
    if (message.find(landmarks_path) != std::string::npos) throw;
    // A wrong landmark order is the landmark file's problem, whichever check finds it.
    const bool about_landmarks = message.find("landmark order") != std::string::npos;
    throw InvalidInput((about_landmarks ? landmarks_path : scan_path) + ": " + message);
  }
  head_recon::save_mesh(out_path, fit.mesh);
  const head_recon::FitReport& r = fit.report;
  double worst = 0;
  for (const auto& [name, d] : r.landmark_residuals) worst = std::max(worst, d);
  Json j = {{"scan", scan_path}, {"landmarks", landmarks_path}, {"template", t.json_path}, {"out", out_path}};
  if (detect) j["landmarks_detected"] = true;
  j.update(Json::parse(head_recon::report_json(r)));
  write_report(args, j);
  if (args.flag("json")) {
    print_json(j);
    return 0;
  }
  if (detect) std::cout << detected << '\n';
  std::cout << std::setprecision(4) << "fitted " << t.json_path << " to " << scan_path << " in " << r.total_seconds
            << " s\n";
  for (const auto& s : r.seconds) std::cout << "  " << std::left << std::setw(16) << s.stage << s.seconds << " s\n";
  std::cout << "  result          " << fit.mesh.V.rows() << " vertices, " << fit.mesh.F.rows() << " faces, topology "
            << (r.topology_identical ? "identical to the template's" : "DIFFERENT from the template's") << '\n'
            << "  scan->result    mean " << r.scan_to_result_mean << "  p95 " << r.scan_to_result_p95 << "  max "
            << r.scan_to_result_max << " (scan units)\n"
            << "  result->scan    mean " << r.result_to_scan_mean << "  p95 " << r.result_to_scan_p95 << "  max "
            << r.result_to_scan_max << '\n'
            << "  landmarks       worst residual " << worst << '\n'
            << "  self-intersections " << r.intersections << ", flipped " << r.flipped << '\n'
            << "  not followed    " << r.scan_unfollowed << " of " << r.scan_points_measured
            << " scan points more than " << r.unfollowed_distance << " scan units from the result"
            << (r.scan_unfollowed * 100 > r.scan_points_measured
                    ? " (over 1%: shoulders, hair or props? crop them, or keep those groups generic)"
                    : "")
            << '\n';
  if (r.scan_decimated_from > 0)
    std::cout << "  scan decimated from " << r.scan_decimated_from << " to " << r.scan_faces
              << " triangles for the fit (grid cells of " << r.decimation_cell << " scan units)\n";
  std::cout << "wrote " << out_path << '\n';
  return 0;
}

int run(const std::vector<std::string>& args) {
  if (args.empty()) {
    std::cerr << kUsage;
    return 2;
  }
  const std::string& command = args[0];
  const std::vector<std::string> rest(args.begin() + 1, args.end());
  if (command == "--help" || command == "-h" || command == "help") {
    std::cout << kUsage;
    return 0;
  }
  if (command == "version" || command == "--version") {
    std::cout << "head-recon " << head_recon::version() << " (" << head_recon::library_versions() << ")\n";
    return 0;
  }
  if (command == "info") return cmd_info(rest);
  if (command == "register") return cmd_register(rest);
  if (command == "distance") return cmd_distance(rest);
  if (command == "subdivide") return cmd_subdivide(rest);
  if (command == "fit") return cmd_fit(rest);
  if (command == "decimate") return cmd_decimate(rest);
  throw InvalidInput("unknown command '" + command + "' (see head-recon --help)");
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(std::vector<std::string>(argv + 1, argv + argc));
  } catch (const head_recon::InvalidInput& e) {
    std::cerr << "head-recon: error: " << e.what() << '\n';
    return 2;
  } catch (const std::bad_alloc&) {
    std::cerr << "head-recon: error: out of memory (the input is too large for this machine)\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "head-recon: internal error: " << e.what() << '\n';
    return 1;
  }
}
