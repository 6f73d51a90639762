#!/usr/bin/env python3
"""Packs the add-on into a zip: a Blender 4.2+ extension, or a legacy add-on for Blender 3.4's Install button.

    /usr/bin/python3 scripts/package_extension.py [--out DIR] [--legacy]

Default: DIR/head_recon-<version>.zip (default DIR dist/), the extension package: the
files of addon/head_recon at the zip's root, blender_manifest.toml among them. Install
it with Edit > Preferences > Get Extensions > Install from Disk, or
`blender --command extension install-file -r user_default dist/head_recon-<version>.zip`.

--legacy: DIR/head_recon-<version>-addon.zip, the same files under head_recon/, for
Blender 3.4's Edit > Preferences > Add-ons > Install (bpy.ops.preferences.addon_install).

Either zip holds everything the add-on needs: its Python packages, the compiled core
(_native*.so) and the generic head (data/generic_head.json, .obj). The build puts both
into addon/head_recon (scripts/setup.sh); the script exits with a message when one is missing.
"""

import argparse
import glob
import os
import re
import sys
import zipfile

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ADDON = os.path.join(REPO, "addon", "head_recon")
DATA_FILES = ("generic_head.json", "generic_head.obj")
SKIPPED_SUFFIXES = (".pyc", ".blend1")


def version():
    with open(os.path.join(ADDON, "blender_manifest.toml")) as f:
        match = re.search(r'^version\s*=\s*"([^"]+)"', f.read(), re.MULTILINE)
    if match is None:
        raise SystemExit("package_extension: blender_manifest.toml has no version")
    return match.group(1)


def check_built():
    """Exits with what to run when the compiled core or the generic head is not in addon/head_recon."""
    if not glob.glob(os.path.join(ADDON, "_native*.so")):
        raise SystemExit("package_extension: no compiled _native module in addon/head_recon: run scripts/setup.sh")
    missing = [n for n in DATA_FILES if not os.path.isfile(os.path.join(ADDON, "data", n))]
    if missing:
        raise SystemExit(f"package_extension: addon/head_recon/data/ lacks {', '.join(missing)}: "
                         f"run scripts/setup.sh (the build copies them from blend_templates/)")


def addon_files():
    """(full path, path inside the add-on) of every file to pack, in a stable order."""
    for root, dirs, files in os.walk(ADDON):
        dirs[:] = sorted(d for d in dirs if d != "__pycache__")
        for name in sorted(files):
            if not name.endswith(SKIPPED_SUFFIXES):
                full = os.path.join(root, name)
                yield full, os.path.relpath(full, ADDON)


def build(out_dir, legacy=False):
    """Writes the zip and returns its path; exits with a message if the core or the generic head is not built."""
    check_built()
    os.makedirs(out_dir, exist_ok=True)
    suffix = "-addon" if legacy else ""
    path = os.path.join(out_dir, f"head_recon-{version()}{suffix}.zip")
    prefix = "head_recon/" if legacy else ""
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive:
        for full, name in addon_files():
            archive.write(full, prefix + name)
    return path


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=os.path.join(REPO, "dist"), help="output folder (default dist/)")
    parser.add_argument("--legacy", action="store_true",
                        help="a zip for Blender 3.4's Preferences > Add-ons > Install (files under head_recon/)")
    args = parser.parse_args(argv)
    print(build(os.path.abspath(args.out), legacy=args.legacy))


if __name__ == "__main__":
    main(sys.argv[1:])
