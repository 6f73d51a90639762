"""Fits the generic head (or another template) to a scan with no UI and saves a .blend.

    blender -b -P scripts/fit_blend.py -- --scan S [--landmarks L|auto] --out OUT.blend
        [--add-shape-key-to BASE.blend [--target NAME]] [--subdiv N] [--mode normal|cylindrical]
        [--template DIR_OR_JSON] [--max-fit-distance D] [--no-pin] [--no-heat-map] [--heat-map-max-mm MM] [--z-up]
        [--unit auto|m|cm|mm]

The scan (.obj, .ply, .stl; mesh or point cloud) is imported as an object and the result
object "<scan> head" is added in the collection "<scan> result", with the template's
(subdivided) topology, UVs, vertex groups, a "fit_error" colour attribute and the report
as its custom property "head_recon_fit_report". With --add-shape-key-to, BASE.blend is
opened instead of an empty scene and the fit becomes a shape key named after the scan on
its result object (the one named by --target, else the only object with a fit report),
after checking that the topology is identical. Landmarks are in the scan file's frame.

The .blend opens as the add-on leaves a fit in a window: the result selected and framed in
the 3D Viewport (front view), the scan hidden, the heat map shown (Solid shading by
attribute colour), and the Head Recon panel filled in (scan, landmark file, last result,
shape-key target, message). The scan is imported at real size (--unit: its length unit,
told from its size by default).

The output is checked before anything is read or fitted: --out must not be a folder, nor
the same file as --scan, --landmarks or --add-shape-key-to, and its folder (created if
missing) must take a file. Blender writes OUT.blend@ and renames it over OUT.blend, so a
failed save leaves the previous file unchanged.

Exit code 0 on success; on failure one line "fit_blend: error: ..." on stderr and exit
code 2 (bad arguments, files, landmarks, topology mismatch, a .blend Blender cannot read,
an output that cannot be written: a full disk says ENOSPC) or 1 (anything else).
"""

import argparse
import errno
import os
import shutil
import sys
import tempfile

import bpy

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise SystemExit(_fail(f"{message} (usage: blender -b -P scripts/fit_blend.py -- "
                               f"--scan S --landmarks L --out OUT.blend)", 2))


def _fail(message, code):
    print("fit_blend: error: " + " ".join(str(message).split()), file=sys.stderr)
    sys.stderr.flush()
    return code


def parse(argv):
    parser = _Parser(prog="fit_blend.py", description="Fit a head to a scan and save a .blend")
    parser.add_argument("--scan", required=True, help="scan file (.obj, .ply, .stl)")
    parser.add_argument("--landmarks", default="auto",
                        help="landmark file in the scan's frame; auto (the default) detects them on the scan "
                             "(head-recon-detect, MediaPipe) and writes OUT's name + _landmarks.json")
    parser.add_argument("--out", required=True, help="the .blend to write")
    parser.add_argument("--add-shape-key-to", default="", metavar="BASE.blend",
                        help="add the fit as a shape key of the result in this .blend")
    parser.add_argument("--target", default="", help="the result object in BASE.blend (default: the only one)")
    parser.add_argument("--subdiv", type=int, help="subdivision levels (0-3; default: the fit's)")
    parser.add_argument("--mode", choices=("normal", "cylindrical"), help="fine-fit projection (default: the fit's)")
    parser.add_argument("--template", default="", help="template directory or JSON (default: the generic head)")
    parser.add_argument("--max-fit-distance", type=float, help="template units (default: the fit's)")
    parser.add_argument("--no-pin", action="store_true",
                        help="leave the key points' vertices where the fine fit puts them (default: at the "
                             "landmark's closest scan point)")
    parser.add_argument("--keep-generic", default="", metavar="G1,G2",
                        help="template vertex groups kept as the generic (e.g. scalp,neck under hair or a collar)")
    parser.add_argument("--no-heat-map", action="store_true", help="no fit_error colour attribute")
    parser.add_argument("--heat-map-max-mm", type=float, default=2.0, help="distance shown red (default 2 mm)")
    parser.add_argument("--z-up", action="store_true", help="the scan file is z up (default: y up)")
    parser.add_argument("--unit", choices=("auto", "m", "cm", "mm"), default="auto",
                        help="the scan file's length unit (default: told from its size)")
    return parser.parse_args(argv)


class WriteFailed(OSError):
    """The output cannot be written (a folder, an input, read-only, a full disk); the message says which."""

    def __str__(self):
        return self.args[0]


def _errno_text(exc):
    """'No space left on device (ENOSPC)' for an OSError with an errno, else its text."""
    if getattr(exc, "errno", None) in errno.errorcode:
        return f"{os.strerror(exc.errno)} ({errno.errorcode[exc.errno]})"
    return str(exc)


def _same_file(a, b):
    try:
        return os.path.samefile(a, b)
    except OSError:
        return os.path.realpath(a) == os.path.realpath(b)


def _probe(folder, name, size):
    """Writes `size` bytes to a hidden file in `folder`, fsyncs and removes it; raises OSError when the folder
    cannot take them (read-only, no permission, no space)."""
    fd, probe = tempfile.mkstemp(dir=folder, prefix=f".{name}.check-")
    try:
        block = b"\0" * 65536
        left = size
        while left > 0:
            left -= os.write(fd, block[:min(left, len(block))])
        os.fsync(fd)
    finally:
        os.close(fd)
        os.unlink(probe)


def check_output(out, inputs):
    """Refuses an output path before the fit: a folder, the same file as one of `inputs` ((option, path) pairs),
    or a folder that cannot take a file. Creates the output's folder if it is missing."""
    if os.path.isdir(out):
        raise WriteFailed(f"cannot write {out}: the path is a folder; give --out a .blend file name")
    for option, path in inputs:
        if path and os.path.exists(out) and _same_file(out, path):
            raise WriteFailed(f"cannot write {out}: it is the {option} input; give --out another file")
    folder = os.path.dirname(out)
    try:
        os.makedirs(folder, exist_ok=True)
        _probe(folder, os.path.basename(out), 4096)
    except OSError as exc:
        raise WriteFailed(f"cannot write {out}: {_errno_text(exc)}") from exc


def _why_not_saved(out, blender_error):
    """The reason Blender could not save `out` (its own message loses errno): the same .blend is saved to a
    temporary folder for its size, and that many bytes are written beside `out`."""
    reason = " ".join(str(blender_error).replace("Error:", "").split())
    scratch = tempfile.mkdtemp(prefix="fit_blend-")
    try:
        copy = os.path.join(scratch, "size.blend")
        try:
            bpy.ops.wm.save_as_mainfile(filepath=copy, check_existing=False, copy=True, relative_remap=False)
            size = os.path.getsize(copy)
        except (RuntimeError, OSError):
            size = 1 << 20
        _probe(os.path.dirname(out), os.path.basename(out), size)
    except OSError as exc:
        reason = _errno_text(exc)
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    kept = "; the previous file is unchanged" if os.path.exists(out) else ""
    return f"cannot write {out}: {reason}{kept}"


def _save(out):
    try:
        bpy.ops.wm.save_as_mainfile(filepath=out, check_existing=False)
    except RuntimeError as exc:
        if os.path.exists(out + "@"):
            os.unlink(out + "@")
        raise WriteFailed(_why_not_saved(out, exc)) from exc


def _open_base(head_recon, path):
    """Opens --add-shape-key-to's .blend; a file Blender cannot read is bad input naming it."""
    if os.path.isdir(path):
        raise head_recon.core.InputError(f"--add-shape-key-to {path}: the path is a folder, not a .blend file")
    if not os.path.isfile(path):
        raise FileNotFoundError(f"Base .blend not found: {path}")
    try:
        bpy.ops.wm.open_mainfile(filepath=os.path.abspath(path))
    except RuntimeError as exc:
        reason = " ".join(str(exc).replace("Error:", "").split())
        raise head_recon.core.InputError(
            f"--add-shape-key-to {path}: not a .blend file Blender can read ({reason})") from exc


def _import_addon():
    try:
        import head_recon  # installed (add-on or extension on sys.path)
    except ImportError:
        sys.path.insert(0, os.path.join(REPO, "addon"))
        import head_recon
    return head_recon


def _target(head_recon, name):
    report_prop = head_recon.blender.fit.REPORT_PROP
    if name:
        obj = bpy.data.objects.get(name)
        if obj is None:
            raise head_recon.core.InputError(f"No object '{name}' in {bpy.data.filepath}.")
        return obj
    results = [o for o in bpy.data.objects if o.type == 'MESH' and report_prop in o]
    if len(results) != 1:
        found = ", ".join(o.name for o in results) or "none"
        raise head_recon.core.InputError(
            f"{bpy.data.filepath} must hold exactly one fitted result (found: {found}); name it with --target.")
    return results[0]


def _fill_panel(obj, target, scan_path, landmarks_path, args):
    """The scene as the panel leaves it after a fit: inputs set, the result shown and framed."""
    from head_recon.blender import fit
    scene, view_layer = bpy.context.scene, bpy.context.view_layer
    scans = [o for o in scene.objects if o.get("head_recon_source") == scan_path]
    scan = scans[-1]
    settings, options = scene.head_recon, scene.head_recon_fit
    settings.scan_object = scan
    if args.template:
        settings.template_json = os.path.abspath(args.template)
    options.landmark_source = 'FILE'
    options.landmarks_file = landmarks_path
    options.heat_map = not args.no_heat_map
    options.heat_map_max_mm = args.heat_map_max_mm
    from head_recon.blender.fit_properties import keep_generic_items
    offered = {item[0] for item in keep_generic_items(options, bpy.context)}
    options.keep_generic = {g for g in _groups(args.keep_generic) or () if g in offered}
    request = fit.FitRequest(scan=scan, add_to=target)
    fit.present(scene, view_layer, obj, request)
    if target is not None:
        key = obj.data.shape_keys.key_blocks[-1]
        options.message = f"Added shape key '{key.name}' to '{obj.name}' (scripts/fit_blend.py)"
    else:
        options.message = f"Fitted '{scan.name}': '{obj.name}' with {len(obj.data.vertices)} vertices (scripts/fit_blend.py)"
    options.message_is_error = False


def _groups(text):
    """The group names of a comma-separated list ("scalp, neck"), or None for none."""
    return [g.strip() for g in text.split(",") if g.strip()] or None


def _detect(args):
    """Detects the landmarks on the scan file (the detector runs in its own Python, the one with
    mediapipe) and returns the landmark JSON it wrote beside --out."""
    from head_recon.core import detect_cli
    path = os.path.splitext(os.path.abspath(args.out))[0] + "_landmarks.json"
    doc = detect_cli.run_detector(os.path.abspath(args.scan), path)
    review = [n for n in doc.get("review", []) if n in doc.get("points", {})]
    print(f"fit_blend: landmarks detected by {doc['detection']['method']} ({len(doc['points'])} points, "
          f"{len(review)} to review); wrote {path}")
    return path


def run(args, head_recon, register=False):
    if not os.path.isfile(args.scan):
        raise FileNotFoundError(f"Scan file not found: {args.scan}")
    detect = args.landmarks == "auto"
    if not detect and not os.path.isfile(args.landmarks):
        raise FileNotFoundError(f"Landmark file not found: {args.landmarks}")
    out = os.path.abspath(args.out)
    check_output(out, (("--scan", args.scan), ("--landmarks", None if detect else args.landmarks),
                       ("--add-shape-key-to", args.add_shape_key_to)))
    if detect:
        args.landmarks = _detect(args)
    if args.add_shape_key_to:
        _open_base(head_recon, args.add_shape_key_to)
    else:
        bpy.ops.wm.read_factory_settings(use_empty=True)
    if register:
        head_recon.register()  # after the file is read: the panel's settings live in it
    from head_recon.blender import fit
    target = _target(head_recon, args.target) if args.add_shape_key_to else None
    scan_path, landmarks_path = os.path.abspath(args.scan), os.path.abspath(args.landmarks)
    obj = fit.fit_scan_file(
        scan_path, landmarks_path, y_up=not args.z_up, unit=args.unit,
        template_json=os.path.abspath(args.template) if args.template else "",
        subdivision_levels=args.subdiv, mode=args.mode, max_fit_distance=args.max_fit_distance,
        pin_key_points=False if args.no_pin else None, heat_map=not args.no_heat_map, heat_map_max_mm=args.heat_map_max_mm, add_to=target,
        keep_generic=_groups(args.keep_generic))
    _fill_panel(obj, target, scan_path, landmarks_path, args)
    _save(out)
    if target is not None:
        key = obj.data.shape_keys.key_blocks[-1]
        print(f"fit_blend: added shape key '{key.name}' to '{obj.name}'; wrote {out}")
    else:
        print(f"fit_blend: '{obj.name}' ({len(obj.data.vertices)} vertices, {len(obj.data.polygons)} faces); wrote {out}")


def main():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    args = parse(argv)
    try:
        head_recon = _import_addon()
    except ImportError as exc:
        return _fail(exc, 2)
    # The panel's settings are filled in, so the add-on must be registered; it is unregistered again at the end
    # (PyPI's bpy does not exit with an add-on's classes still registered).
    registered_here = not hasattr(bpy.types, "HEADRECON_PT_main")
    try:
        run(args, head_recon, register=registered_here)
    except (head_recon.core.HeadReconError, ValueError, OSError) as exc:
        return _fail(exc, 2)
    except Exception as exc:
        return _fail(f"{type(exc).__name__}: {exc}", 1)
    finally:
        if registered_here and hasattr(bpy.types, "HEADRECON_PT_main"):
            head_recon.unregister()
    return 0


if __name__ == "__main__":
    code = main()
    sys.stdout.flush()
    sys.exit(code)
