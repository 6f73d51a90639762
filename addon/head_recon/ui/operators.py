"""Operators. Each one subclasses HeadReconOperator and implements run(context)."""

import logging

import bpy

from .. import core
from ..blender import mesh_to_arrays, properties
from ..core.errors import HeadReconError, InputError

_log = logging.getLogger(__name__)


class HeadReconOperator(bpy.types.Operator):
    """Base of head_recon's operators: run() errors become a report and CANCELLED, never a traceback.

    Subclasses implement run(context) and return a set such as {'FINISHED'}. Project
    errors, bad values and native failures are reported to the artist; Blender
    keeps running and the scene is left as it was.
    """

    def run(self, context):
        raise NotImplementedError

    # False: a successful run leaves the panel's last error shown (the fit writes its own messages).
    clears_error = True

    def execute(self, context):
        try:
            result = self.run(context)
        except (HeadReconError, ValueError, RuntimeError) as exc:
            _log.debug("%s failed", self.bl_idname, exc_info=True)
            self.report({'ERROR'}, str(exc))
            return {'CANCELLED'}
        if self.clears_error and 'FINISHED' in result:
            clear_error(context)
        return result


def set_message(context, text, is_error=False):
    """Shows `text` in the panel's message box (under Fit Head), as an error or as information."""
    options = getattr(context.scene, "head_recon_fit", None)
    if options is not None:
        options.message, options.message_is_error = text, is_error


def clear_error(context):
    """Removes the panel's error message once something succeeded after it (it would be stale)."""
    options = getattr(context.scene, "head_recon_fit", None)
    if options is not None and options.message_is_error:
        options.message, options.message_is_error = "", False


def active_mesh_object(context):
    """The active object if it is a mesh; raises InputError with what to do otherwise."""
    obj = context.active_object
    if obj is None:
        raise InputError("No active object: click a mesh in the 3D Viewport first.")
    if obj.type != 'MESH':
        raise InputError(f"'{obj.name}' is not a mesh ({obj.type.lower()}): select a mesh object.")
    return obj


class HEADRECON_OT_mesh_info(HeadReconOperator):
    """Count the active mesh's vertices and faces, measure its size and look for holes in its surface"""

    bl_idname = "head_recon.mesh_info"
    bl_label = "Mesh Info"
    bl_options = {'REGISTER'}

    def run(self, context):
        obj = active_mesh_object(context)
        V, F = mesh_to_arrays(obj, world_space=True)
        info = core.describe_mesh(V, F)
        self.report({'INFO'}, core.mesh_info.summary(info, obj.name))
        return {'FINISHED'}


class HEADRECON_OT_check_native(HeadReconOperator):
    """Look for the native core again, for example after building it"""

    bl_idname = "head_recon.check_native"
    bl_label = "Check Again"
    bl_options = {'REGISTER'}

    def run(self, context):
        core.native.reset()
        ok, lines = core.native.status()
        self.report({'INFO'} if ok else {'WARNING'}, lines[0])
        if ok and not properties.has_fit_defaults():
            self.report({'WARNING'}, "Restart Blender to give the Fit's settings the native core's defaults")
        for area in context.screen.areas if context.screen else ():
            area.tag_redraw()
        return {'FINISHED'}
