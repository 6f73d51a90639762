"""Fit Head: the native fit on a worker thread behind a modal operator, with a progress bar and Cancel."""

import logging

import bpy

from ..blender import feature_empties, fit, viewport
from ..core.errors import HeadReconError
from ..core.fit_job import FitCancelled
from .operators import HeadReconOperator

_log = logging.getLogger(__name__)
POLL_SECONDS = 0.1


def _set_message(context, text, is_error):
    options = context.scene.head_recon_fit
    options.message = text
    options.message_is_error = is_error


def _redraw(context):
    for window in context.window_manager.windows:
        for area in window.screen.areas:
            if area.type == 'VIEW_3D':
                area.tag_redraw()


def _job_state(context):
    return context.window_manager.head_recon_fit_job


def _success_message(request, obj):
    if request.add_to is not None:
        key = obj.data.shape_keys.key_blocks[-1]
        return f"Added shape key '{key.name}' to '{obj.name}'"
    return f"Fitted '{request.scan.name}': '{obj.name}' with {len(obj.data.vertices)} vertices"


def select_named_point(context, message):
    """Selects and frames the feature point an error message names, if the panel's scan has it; returns its name."""
    scan = context.scene.head_recon.scan_object
    collection = feature_empties.points_collection(scan) if scan is not None else None
    if collection is None:
        return None
    try:
        name = feature_empties.point_named_in(message, feature_empties.layout_of(collection))
        if name is None:
            return None
        obj = feature_empties.select_point(context.view_layer, collection, name)
    except HeadReconError:
        return None
    size = feature_empties.face_size(collection)
    if context.screen is not None and size > 0:
        viewport.focus(obj.matrix_world.translation, size, screen=context.screen)
    return name


class HEADRECON_OT_fit_head(HeadReconOperator):
    """Fit the base mesh to the scan: a new head with the base mesh's topology, UVs, vertex groups and materials (or a shape key of an earlier result). ESC cancels"""

    bl_idname = "head_recon.fit_head"
    bl_label = "Fit Head"
    bl_options = {'REGISTER', 'UNDO'}
    clears_error = False

    _request = None
    _job = None
    _timer = None

    @classmethod
    def poll(cls, context):
        return hasattr(context.scene, "head_recon_fit") and not _job_state(context).running

    def _fail(self, context, exc):
        """Shows the error in the panel, selects the feature point it names, and raises it (the base reports it)."""
        _set_message(context, str(exc), True)
        if select_named_point(context, str(exc)):
            _redraw(context)
        raise exc

    def _prepare(self, context):
        _set_message(context, "", False)  # an earlier fit's message is not about this one
        try:
            self._request = fit.request_from_scene(context.scene)
            self._job = fit.prepare(self._request)
        except (HeadReconError, ValueError, RuntimeError) as exc:
            self._fail(context, exc)

    def _finish(self, context):
        try:
            obj = fit.finish(self._request, self._job)
        except FitCancelled as exc:  # the artist's own choice: information, not an error
            _set_message(context, str(exc), False)
            self.report({'INFO'}, str(exc))
            return {'CANCELLED'}
        except (HeadReconError, ValueError, RuntimeError) as exc:
            self._fail(context, exc)
        message = _success_message(self._request, obj)
        fit.present(context.scene, context.view_layer, obj, self._request, screen=context.screen)
        _set_message(context, f"{message} in {self._job.seconds:.1f} s", False)
        self.report({'INFO'}, message)
        return {'FINISHED'}

    def run(self, context):
        """Synchronous: used by execute(), scripts and background Blender."""
        self._prepare(context)
        self._job.run()
        return self._finish(context)

    def invoke(self, context, _event):
        if bpy.app.background or context.window is None:
            return self.execute(context)
        try:
            self._prepare(context)
        except (HeadReconError, ValueError, RuntimeError) as exc:
            self.report({'ERROR'}, str(exc))
            return {'CANCELLED'}
        state = _job_state(context)
        state.running, state.cancel_requested, state.progress, state.stage = True, False, 0.0, "starting"
        _set_message(context, f"Fitting '{self._request.scan.name}'...", False)
        wm = context.window_manager
        wm.progress_begin(0.0, 1.0)
        self._timer = wm.event_timer_add(POLL_SECONDS, window=context.window)
        wm.modal_handler_add(self)
        self._job.start()
        return {'RUNNING_MODAL'}

    def _stop_polling(self, context):
        wm = context.window_manager
        if self._timer is not None:
            wm.event_timer_remove(self._timer)
            self._timer = None
        wm.progress_end()
        state = _job_state(context)
        state.running = False
        state.cancel_requested = False
        _redraw(context)

    def modal(self, context, event):
        state = _job_state(context)
        if event.type == 'ESC' and event.value == 'PRESS':
            self._job.cancel()
            state.stage = "cancelling"
            return {'RUNNING_MODAL'}
        if event.type != 'TIMER':
            return {'PASS_THROUGH'}
        if state.cancel_requested:
            self._job.cancel()
        stage, fraction = self._job.progress
        state.stage = "cancelling" if self._job.cancelled and not self._job.done else stage
        state.progress = fraction
        context.window_manager.progress_update(fraction)
        _redraw(context)
        if not self._job.done:
            return {'PASS_THROUGH'}
        self._stop_polling(context)
        return self.execute_finish(context)

    def execute_finish(self, context):
        try:
            return self._finish(context)
        except (HeadReconError, ValueError, RuntimeError) as exc:
            _log.debug("fit failed", exc_info=True)
            self.report({'ERROR'}, str(exc))
            return {'CANCELLED'}

    def cancel(self, context):
        """Blender ends the operator (window closed, file loaded): stop the fit and forget it."""
        if self._job is not None:
            self._job.cancel()
        self._stop_polling(context)


class HEADRECON_OT_cancel_fit(HeadReconOperator):
    """Stop the running fit after its current stage"""

    bl_idname = "head_recon.cancel_fit"
    bl_label = "Cancel Fit"
    bl_options = {'REGISTER'}
    clears_error = False

    @classmethod
    def poll(cls, context):
        return hasattr(context.window_manager, "head_recon_fit_job") and _job_state(context).running

    def run(self, context):
        _job_state(context).cancel_requested = True
        return {'FINISHED'}


classes = (HEADRECON_OT_fit_head, HEADRECON_OT_cancel_fit)
