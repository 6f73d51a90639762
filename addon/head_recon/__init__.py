"""Head Recon: turn a face scan into a complete head with the generic head's topology.

Layers, dependencies pointing one way: ui/ (panels, operators) -> blender/ (bpy <-> NumPy)
-> core/ (pipeline over the native core, no bpy). Outside Blender only core/ is loaded,
so pipeline scripts can `import head_recon.core` from plain Python.
"""

bl_info = {
    "name": "Head Recon",
    "author": "head_recon contributors",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "View3D > Sidebar > Head Recon",
    "description": "Fit one generic head to a face scan: same topology, UVs and vertex groups for everyone",
    "category": "Mesh",
}

# Submodules in dependency order, for Blender's "Reload Scripts".
_SUBMODULES = (
    "core.errors", "core.native", "core.scan_units", "core.mesh_info", "core.feature_layout", "core.fit_job", "core.report_format", "core.landmark_detect", "core.detect_cli", "core",
    "blender.mesh", "blender.viewport", "blender.properties", "blender.scan_import", "blender.feature_empties",
    "blender.fit_properties", "blender.shape_keys", "blender.fit", "blender.pins", "blender.detect", "blender",
    "ui.operators", "ui.panel", "ui.ops_points", "ui.panel_points", "ui.ops_fit", "ui.panel_fit", "ui.menus", "ui",
)

if "bpy" in locals():
    import importlib
    import sys

    for _name in _SUBMODULES:
        _module = sys.modules.get(f"{__name__}.{_name}")
        if _module is not None:
            importlib.reload(_module)

try:
    import bpy
except ModuleNotFoundError:  # plain Python: only core/ is usable
    bpy = None

from . import core  # noqa: E402

if bpy is not None:
    from . import blender, ui  # noqa: E402,F401


def register():
    for cls in ui.classes:
        bpy.utils.register_class(cls)
    blender.properties.attach()
    blender.fit_properties.attach()
    blender.feature_empties.install_handlers()
    blender.pins.install()
    ui.menus.add()
    ok, lines = core.native.status()
    if not ok:
        print("Head Recon: " + " | ".join(lines))


def unregister():
    ui.menus.remove()
    blender.pins.remove()
    blender.feature_empties.remove_handlers()
    blender.properties.detach()
    blender.fit_properties.detach()
    for cls in reversed(ui.classes):
        bpy.utils.unregister_class(cls)
