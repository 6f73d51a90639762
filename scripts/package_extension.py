#!/usr/bin/env python3
"""Builds the Blender 4.2+ extension package: a zip with the add-on, its compiled core and the generic head.

    /usr/bin/python3 scripts/package_extension.py [--out DIR]     # writes DIR/head_recon-<version>.zip (default dist/)

Install it with Blender's Edit > Preferences > Get Extensions > Install from Disk, or
`blender --command extension install-file -r user_default dist/head_recon-<version>.zip`.
The zip holds addon/head_recon (with blender_manifest.toml at its root and the built
_native module; build it first with scripts/setup.sh) and blend_templates/generic_head.json
+ .obj as head_recon/blend_templates/, where the add-on looks for its default template.
"""

import argparse
import glob
import os
import re
import sys
import zipfile

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ADDON = os.path.join(REPO, "addon", "head_recon")
TEMPLATE_FILES = ("generic_head.json", "generic_head.obj", "README.md")


def version():
    with open(os.path.join(ADDON, "blender_manifest.toml")) as f:
        match = re.search(r'^version\s*=\s*"([^"]+)"', f.read(), re.MULTILINE)
    if match is None:
        raise SystemExit("package_extension: blender_manifest.toml has no version")
    return match.group(1)


def build(out_dir):
    """Writes the zip and returns its path; exits with a message if the native core is not built."""
    if not glob.glob(os.path.join(ADDON, "_native*.so")):
        raise SystemExit("package_extension: no compiled _native module in addon/head_recon: run scripts/setup.sh")
    os.makedirs(out_dir, exist_ok=True)
    path = os.path.join(out_dir, f"head_recon-{version()}.zip")
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive:
        for root, dirs, files in os.walk(ADDON):
            dirs[:] = sorted(d for d in dirs if d != "__pycache__")
            for name in sorted(files):
                if name.endswith((".pyc", ".blend1")):
                    continue
                full = os.path.join(root, name)
                archive.write(full, os.path.relpath(full, ADDON))
        for name in TEMPLATE_FILES:
            archive.write(os.path.join(REPO, "blend_templates", name), f"blend_templates/{name}")
    return path


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=os.path.join(REPO, "dist"), help="output folder (default dist/)")
    args = parser.parse_args(argv)
    print(build(os.path.abspath(args.out)))


if __name__ == "__main__":
    main(sys.argv[1:])
