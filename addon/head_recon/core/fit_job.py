"""One fit of the template to a scan, run on a worker thread or synchronously (no bpy).

A FitJob holds everything the native fit needs, copied out of Blender beforehand, so
its thread never touches bpy. The main thread polls `progress`, may `cancel()`, and
reads `output` or `error` once `done`. The native fit releases the GIL while it runs,
so Blender's UI stays live; its progress callback (called with the GIL held between
stages) records the stage and returns False once cancel() was called, which stops the
fit with the native Cancelled.
"""

import dataclasses
import threading
import time

import numpy as np

from . import native
from .errors import HeadReconError, InputError


class FitCancelled(HeadReconError):
    """The fit was stopped before it finished (Cancel, ESC, or a failing progress callback)."""


@dataclasses.dataclass
class FitSettings:
    """The options of `_native.fit_head` the add-on sets; None keeps the native default.

    Each field is a field of the native FitOptions (FIT_OPTION_PATHS says which); the
    defaults are FitOptions()'s, i.e. the C++ header's, and the native fit checks the
    values. mode is a ProjectionMode name ("normal" or "cylindrical").
    """

    subdivision_levels: int = None
    mode: str = None
    max_fit_distance: float = None  # template units (metres for the generic head)
    back_of_head_proportion: float = None  # side-view proportion of the 10 back-of-head points
    pin_key_points: bool = None  # the given facial key points end at their closest scan point
    keep_generic: tuple = None  # template vertex groups kept as the generic (hair, cap, collar over them)

    def options(self):
        """The native FitOptions: FitOptions() with the fields given here set.

        Raises InputError for an unknown projection mode, NativeModuleMissing without the core.
        """
        core = native.module()
        options = core.FitOptions()
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if value is None:
                continue
            if field.name == "mode":
                value = projection_mode(core, value)
            elif field.name == "keep_generic":
                value = list(value)
            owner, name = _option_owner(options, FIT_OPTION_PATHS[field.name])
            setattr(owner, name, value)
        return options


# FitSettings field -> its FitOptions field (dotted through nested options).
FIT_OPTION_PATHS = {
    "subdivision_levels": "subdivide.levels",
    "mode": "fine_fit.mode",
    "max_fit_distance": "fine_fit.max_distance",
    "back_of_head_proportion": "back_of_head_proportion",
    "pin_key_points": "pin_key_points",
    "keep_generic": "inherit_groups",
}


def _option_owner(options, path):
    """(the options struct holding the field at the dotted path, the field's name)."""
    *parents, name = path.split(".")
    for parent in parents:
        options = getattr(options, parent)
    return options, name


def projection_mode(core, name):
    """The native ProjectionMode called `name`; raises InputError naming the modes for another name."""
    modes = core.ProjectionMode.__members__
    if name not in modes:
        raise InputError(f"Projection mode must be one of {', '.join(modes)}, got '{name}'.")
    return modes[name]


def native_defaults():
    """FitSettings holding FitOptions()' values (the C++ header's defaults), mode by name; None without the native core."""
    if not native.available():
        return None
    options = native.module().FitOptions()
    values = {}
    for field, path in FIT_OPTION_PATHS.items():
        owner, name = _option_owner(options, path)
        value = getattr(owner, name)
        values[field] = value.name if field == "mode" else value
    return FitSettings(**values)


@dataclasses.dataclass
class FitOutput:
    """A finished fit, in the scan's frame and units.

    V #V by 3; F #F by 4 (-1 padding triangles) with the template's subdivided topology;
    UV #T by 2 and FUV shaped like F (empty if the template has none); fitted #V (1 where
    the fine fit moved the vertex onto the scan); groups name -> #V weights in [0, 1] (the
    template's vertex groups carried through subdivision); face_parent #F (the template
    face each face lies in); distances #V (each vertex's distance to the scan); report as
    `_native.fit_head` returns it.
    """

    V: np.ndarray
    F: np.ndarray
    UV: np.ndarray
    FUV: np.ndarray
    fitted: np.ndarray
    groups: dict
    face_parent: np.ndarray
    distances: np.ndarray
    report: dict


def subdivided_groups(template, subdivide):
    """(groups, face_parent): the template's vertex groups and face ids carried through the subdivision
    `subdivide` (native SubdivideOptions) makes.

    groups maps each group name to #V' weights: 1 on the group's vertices, the mean of
    the parents' weights on new vertices (as the subdivision interpolates attributes).
    face_parent (#F') is the template face each subdivided face lies in; the subdivision
    writes one child per corner of each parent face, in face order.
    """
    mesh = template.mesh
    names = sorted(template.vertex_groups)
    weights = np.zeros((len(mesh.V), max(1, len(names))), dtype=np.float64)
    for column, name in enumerate(names):
        weights[np.asarray(template.vertex_groups[name], dtype=np.int64), column] = 1.0
    F = np.asarray(mesh.F)
    face_parent = np.arange(len(F), dtype=np.int64)
    levels = subdivide.levels
    if levels > 0:
        result = native.call("subdivide", mesh, subdivide, vertex_attributes=weights)
        weights = np.asarray(result.vertex_attributes)
        corners = (F >= 0).sum(axis=1) if F.shape[1] == 4 else np.full(len(F), 3)
        face_parent = np.repeat(face_parent, corners)
        for _ in range(levels - 1):
            face_parent = np.repeat(face_parent, 4)  # every child is a quad
    return {name: weights[:, column] for column, name in enumerate(names)}, face_parent


class FitJob:
    """One fit of `template` (a native HeadTemplate) to `scan` (a native Mesh) from `landmarks` (native Landmarks).

    Call run() to fit on the calling thread, or start() to fit on a worker thread and
    poll `done`. `progress` is (stage, fraction), `output` a FitOutput once it succeeded,
    `error` the HeadReconError (InputError, SolverFailed, FitCancelled, NativeModuleMissing)
    it failed with.
    """

    def __init__(self, scan, landmarks, template, settings=None, measure_surface=None, options=None,
                 scan_name="", left_out=0):
        """options: settings.options() when the caller has it already; scan_name (a file or an
        object, e.g. "scan 'Face'") replaces "scan" in the core's messages about the scan;
        left_out: the scan vertices the caller left out of `scan` (a part the user marked),
        for the report."""
        self.left_out = left_out
        self.settings = settings or FitSettings()
        self._options = options if options is not None else self.settings.options()
        self._options.output_in_scan_frame = True  # FitOutput is in the scan's frame
        self._scan = scan
        self._landmarks = landmarks
        self._template = template
        self._surface = measure_surface
        self._scan_name = scan_name
        self._cancel = threading.Event()
        self._thread = None
        self._done = threading.Event()
        self.progress = ("starting", 0.0)
        self.output = None
        self.error = None
        self.started_at = None
        self.seconds = 0.0

    # --- Control ---------------------------------------------------------------------

    def start(self):
        """Fits on a daemon worker thread; returns at once."""
        if self._thread is not None:
            raise RuntimeError("FitJob.start: already started")
        self._thread = threading.Thread(target=self.run, name="head_recon fit", daemon=True)
        self._thread.start()

    def cancel(self):
        """Asks the fit to stop after the stage it is in; `error` becomes FitCancelled."""
        self._cancel.set()

    @property
    def cancelled(self):
        return self._cancel.is_set()

    @property
    def done(self):
        return self._done.is_set()

    def wait(self, timeout=None):
        """Waits for a started job; True once it is done."""
        return self._done.wait(timeout)

    # --- The work ----------------------------------------------------------------------

    def _on_progress(self, stage, fraction):
        self.progress = (stage, float(fraction))
        return not self._cancel.is_set()

    def run(self):
        """Fits on this thread; sets `output` or `error`, never raises (except KeyboardInterrupt)."""
        self.started_at = time.monotonic()
        try:
            if self._cancel.is_set():
                raise FitCancelled("Fit cancelled before it started.")
            self.output = self._fit()
        except InputError as exc:
            self.error = _naming_scan(exc, self._scan_name)
        except HeadReconError as exc:
            self.error = exc
        except Exception as exc:  # a native failure that is not one of ours: kept, shown, not raised on a thread
            self.error = HeadReconError(f"Fit failed: {type(exc).__name__}: {exc}")
            self.error.__cause__ = exc
        finally:
            self.seconds = time.monotonic() - self.started_at
            self._done.set()

    def _fit(self):
        core = native.module()
        try:
            with native.translated_errors():
                mesh, fitted, report = core.fit_head(self._scan, self._landmarks, self._template, self._options,
                                                     progress=self._on_progress)
        except core.Cancelled as exc:
            raise FitCancelled(_cancel_message(str(exc), self._cancel.is_set())) from exc
        self.progress = ("carrying vertex groups", 1.0)
        with native.translated_errors():
            groups, face_parent = subdivided_groups(self._template, self._options.subdivide)
            surface = self._surface
            if surface is None:
                from .feature_layout import surface_of  # the scan's surface (a point cloud's reconstruction)
                surface = surface_of(self._scan.V, self._scan.F)
            distances = np.asarray(core.point_distances(np.asarray(mesh.V), surface))
        V = np.asarray(mesh.V, dtype=np.float64)
        F = np.asarray(mesh.F, dtype=np.int32)
        if F.shape[1] == 3:
            F = np.column_stack([F, np.full(len(F), -1, dtype=np.int32)])
        return FitOutput(V=V, F=F, UV=np.asarray(mesh.UV), FUV=np.asarray(mesh.FUV),
                         fitted=np.asarray(fitted), groups=groups, face_parent=face_parent,
                         distances=distances, report=report)


def _naming_scan(error, scan_name):
    """`error` (an InputError) with "scan" or "scan surface" at the head of its message replaced by scan_name."""
    message = str(error)
    for prefix in ("scan surface: ", "scan: "):
        if scan_name and message.startswith(prefix):
            named = InputError(f"{scan_name}: {message[len(prefix):]}")
            named.__cause__ = error.__cause__ or error
            return named
    return error


def _cancel_message(native_message, by_user):
    if by_user:
        return "Fit cancelled."
    return f"Fit stopped: {native_message}"


def landmarks_from_dict(points, source=""):
    """Native Landmarks from name -> (x, y, z); raises InputError for non-finite or badly shaped points."""
    clean = {}
    for name, p in points.items():
        p = np.asarray(p, dtype=np.float64).reshape(-1)
        if p.shape != (3,) or not np.isfinite(p).all():
            raise InputError(f"Landmark '{name}' is not three finite coordinates.")
        clean[str(name)] = p
    if not clean:
        raise InputError("No landmarks: place the feature points or choose a landmark file.")
    return native.module().Landmarks(points=clean, source=source)


def load_landmarks(path, template):
    """Native Landmarks read from a landmark file (project JSON, iBUG-68/51, ljson, npy, csv).

    The fit estimates missing key points itself. Raises InputError naming the file for a
    missing or unreadable file.
    """
    return native.call("load_landmarks", str(path), template)
