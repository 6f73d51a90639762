"""Automatic landmark detection on a raw scan (no bpy).

A scan (triangle mesh or point cloud, any pose, any unit) is rendered headlessly from a
few orthographic cameras, MediaPipe's face landmark model (FaceMesh, 478 points; the
model ships inside the PyPI wheel mediapipe==0.10.14, Apache-2.0) finds the face in each
image, and the 2D points are taken back onto the scan:

1. Pose search: the scan's principal axes give 6 view directions (each axis, both ways)
   and 8 diagonals; each view is rendered once and shown to MediaPipe's face detector
   turned by 0, 90, 180 and 270 degrees. The (direction, roll) with the best detector
   score wins. Its eyes, nose and mouth, cast onto the scan, give the face's frame
   (front, up), which is refined once more by a frontal FaceMesh.
2. Views: the frontal view and four around it (yaw +-20 degrees, pitch +-15 degrees),
   framed on the face. FaceMesh runs on each.
3. Back-projection: every landmark pixel is a ray of its camera; on a mesh it is cast on
   the scan's Embree BVH (native ScanSurface), on a point cloud it reads the splatted
   depth buffer. A hit whose surface turns away from the camera (grazing) is dropped.
4. Combination: per landmark, the coordinate-wise median over the views; a view whose
   points lie far from the consensus (median distance over 10% of the interocular
   distance) is dropped whole, then points further than 5% of it are dropped; the rest
   are averaged. Confidence = share of views that agree x 1 / (1 + (spread / 5% IOD)^2).
5. Refinement, where a MediaPipe index marks another spot than the template's point means:
   the face-outline points (OUTLINED) are moved out from MediaPipe's face oval to where the
   face turns away in the front view (_outline); the brows, upper lids and lip centres
   (TRANSFERRED) are the template's own points carried onto the scan by a smoothed warp
   that takes the template's MediaPipe points (found once per template, template_face_mesh)
   onto the scan's (_transfer).

Rendering is ray casting (meshes) or point splatting with depth-buffer normals (clouds)
over NumPy: Lambert shading, the scan's vertex colours or texture where it has them.

The result holds iBUG-68 (MEDIAPIPE_TO_IBUG68 below maps MediaPipe's indices to it) and
the template's 20 key points (17 of them are iBUG points; forehead_center comes from
MediaPipe's midline; the ear tops are estimated from the others by the template's rule and
cast onto the scan from the side, low confidence). When MediaPipe finds no face in any
view, a purely geometric fallback places the nose tip at the most protruding point along
the principal axes and the other points by the template, all flagged for review; a
surface with no nose-like point raises NoFaceFound.
"""

import hashlib
import json
import math
import os
import time
from dataclasses import dataclass, field

import numpy as np

from . import feature_layout
from . import native as native_loader
from .errors import HeadReconError, InputError

# MediaPipe face mesh index per iBUG-68 point (subject's right = image left, as iBUG).
# Chosen by what each point is, left and right as mirror pairs of MediaPipe's mesh, and
# checked against the ICT Face Model's iBUG vertices on 6 blended subjects (mean distance
# per point; benchmarks/bench_detect.py measures on other subjects):
# - jaw 0-16: MediaPipe's face oval from the right temple (162) over the chin (152) to the
#   left temple (389); iBUG's outline is where the cheek turns away in a frontal photo, so
#   these are the nearest oval points, 5-17 mm off on the sides;
# - brows 17-26: the upper edge of each brow, outer to inner on the right, inner to outer on
#   the left (iBUG's brow points lie between MediaPipe's two brow rows: 5-8 mm);
# - nose 27-30: the dorsum from between the eyes (168) down to the tip (4, the point of the
#   tip that faces forward; MediaPipe's 1 sits lower, on the tip's underside); 31-35 the
#   alar bases (75, 305), the nostrils (97, 326) and the subnasale (2);
# - eyes 36-47: the corners (33, 133 / 362, 263) and the lid margins at a third and two
#   thirds (160, 158 / 385, 387 upper; 153, 144 / 373, 380 lower);
# - mouth 48-59: the outer lip edge from the right corner (61) over the cupid's bow (37, 0,
#   267) to the left corner (291) and back along the lower lip (17 its centre); 60-67 the
#   inner edge from the right corner (78) over 81, 13, 311 to 308 and back over 402, 14, 178.
MEDIAPIPE_TO_IBUG68 = (
    162, 127, 137, 177, 172, 136, 149, 171, 152, 396, 378, 365, 397, 401, 366, 356, 389,  # 0-16 jaw
    70, 63, 105, 66, 107,                                   # 17-21 right brow
    336, 296, 334, 293, 300,                                # 22-26 left brow
    168, 197, 195, 4,                                       # 27-30 nose bridge, tip
    75, 97, 2, 326, 305,                                    # 31-35 nose base
    33, 160, 158, 133, 153, 144,                            # 36-41 right eye
    362, 385, 387, 263, 373, 380,                           # 42-47 left eye
    61, 40, 37, 0, 267, 270, 291,                           # 48-54 upper outer lip
    321, 314, 17, 84, 91,                                   # 55-59 lower outer lip
    78, 81, 13, 311, 308, 402, 14, 178,                     # 60-67 inner lip
)
# MediaPipe's forehead midline: glabella (9), mid forehead (151), top (10).
MEDIAPIPE_FOREHEAD = (9, 151, 10)

MEDIAPIPE_VERSION = "0.10.14"
MEDIAPIPE_PREFIX = "/opt/head_recon/mediapipe"
INSTALL_HINT = ("install it with `bash scripts/setup.sh` (PyPI's mediapipe==%s into %s) and run "
                "the detector with %s/bin/python or head-recon-detect" % (MEDIAPIPE_VERSION, MEDIAPIPE_PREFIX, MEDIAPIPE_PREFIX))

REVIEW_BELOW = 0.5  # points with a confidence under this are marked for review

# Points whose MediaPipe index marks a different spot than the template's point means
# (MediaPipe's brow rows lie either side of iBUG's brow points; its face oval inside the
# outline iBUG marks). Each mirror pair takes the way (MediaPipe index, transfer, outline
# search) that placed it best on half of the ICT subjects of `benchmarks/bench_detect.py
# --compare`, which prints the other half beside it.
# Placed by the transfer (_transfer): the template's own point carried onto the scan by the
# warp that takes the template's MediaPipe points onto the scan's.
TRANSFERRED = (
    "jaw_contour_6_right", "jaw_contour_6_left",
    "brow_outer_mid_right", "brow_middle_right", "brow_inner_mid_right", "brow_inner_right",
    "brow_inner_left", "brow_inner_mid_left", "brow_middle_left", "brow_outer_mid_left",
    "upper_lid_outer_right", "upper_lid_inner_right", "upper_lid_inner_left", "upper_lid_outer_left",
    "upper_lip_center", "lower_lip_left", "lower_lip_right",
)
# Face-outline points that the outline search (_outline) moves out from MediaPipe's face oval.
OUTLINED = (
    "jaw_contour_2_right", "jaw_contour_3_right", "jaw_angle_right", "jaw_contour_5_right",
    "jaw_contour_5_left", "jaw_angle_left", "jaw_contour_3_left", "jaw_contour_2_left",
)


class NoFaceFound(HeadReconError, ValueError):
    """Neither the detector nor the geometry found a face on the scan."""


class DetectorMissing(HeadReconError, ImportError):
    """mediapipe (the 2D face landmark model) is not importable."""


@dataclass
class DetectOptions:
    search_size: int = 192          # pixels of the pose-search renders
    view_size: int = 384            # pixels of the landmark renders
    yaw_degrees: float = 20.0       # the side views' turn
    pitch_degrees: float = 15.0     # the upper and lower views' tilt
    min_score: float = 0.5          # face detector score for a face to count
    good_score: float = 0.8         # the pose search stops at the first view scoring this
    view_reject: float = 0.10       # of the IOD: a view this far from the consensus is dropped
    point_reject: float = 0.05      # of the IOD: a point this far from the consensus is dropped
    use_colours: bool = True        # render the scan's colours or texture where it has them
    fallback: bool = True           # geometric fallback when no view shows a face
    # template names placed by the transfer from the template's own MediaPipe points
    # (_transfer) instead of by their MediaPipe index; empty: none
    transfer: tuple = TRANSFERRED
    # face-outline names (iBUG 0-16) moved out from MediaPipe's face oval to where the face
    # turns away from the front view (_outline); empty: none
    outline: tuple = OUTLINED
    outline_facing: float = 0.05   # |normal . view| where the outline search stops
    outline_reach: float = 0.4     # how far out it searches, in interocular distances
    outline_jump: float = 0.08     # a depth step this large (interocular distances) ends the face
    transfer_min_confidence: float = 0.3  # MediaPipe points that carry the transfer
    transfer_smoothing: float = 0.05     # the warp's regularisation, in interocular distances


@dataclass
class Detection:
    """Detected landmarks in the scan's frame and units."""
    ibug68: np.ndarray                     # 68 by 3
    ibug68_confidence: np.ndarray          # 68 in [0, 1]
    points: dict                           # template name -> (3,) (every iBUG name and the key points)
    confidence: dict                       # template name -> [0, 1]
    method: str                            # "mediapipe" or "geometric"
    front: np.ndarray                      # unit, the face's front in scan coordinates
    up: np.ndarray                         # unit, the face's up
    views: list = field(default_factory=list)  # per view: name, used, reason
    seconds: dict = field(default_factory=dict)
    score: float = 0.0                     # best face detector score
    estimated: list = field(default_factory=list)  # names estimated from other points
    face_mesh: np.ndarray = None           # 468 by 3: every MediaPipe point on the scan (NaN where none)
    direct68: np.ndarray = None            # 68 by 3: iBUG-68 by MEDIAPIPE_TO_IBUG68 alone
    transfer68: np.ndarray = None          # 68 by 3: iBUG-68 by the template transfer (None: not run)
    outline17: np.ndarray = None           # 17 by 3: iBUG 0-16 by the outline search (None: not run)

    def review(self, below=REVIEW_BELOW):
        """Names whose confidence is under `below` (to be checked by hand)."""
        return sorted(n for n, c in self.confidence.items() if c < below)


# ---------------------------------------------------------------------------- detector

_detector_cache = {}


def _mediapipe():
    try:
        import mediapipe  # noqa: F401
        from mediapipe.python.solutions import face_detection, face_mesh
    except ImportError as e:
        raise DetectorMissing("mediapipe is not installed (%s): %s" % (e, INSTALL_HINT)) from e
    return face_detection, face_mesh


def _detectors():
    if not _detector_cache:
        face_detection, face_mesh = _mediapipe()
        os.environ.setdefault("GLOG_minloglevel", "2")
        _detector_cache["detect"] = face_detection.FaceDetection(model_selection=1, min_detection_confidence=0.3)
        _detector_cache["mesh"] = face_mesh.FaceMesh(static_image_mode=True, max_num_faces=1,
                                                     refine_landmarks=True, min_detection_confidence=0.3)
    return _detector_cache["detect"], _detector_cache["mesh"]


def detector_available():
    """(True, version) or (False, message saying how to install mediapipe)."""
    try:
        _mediapipe()
        import mediapipe
        return True, mediapipe.__version__
    except DetectorMissing as e:
        return False, str(e)


# ---------------------------------------------------------------------------- scan + camera

def _triangles(F):
    """F's triangles: a quad-dominant F (-1 padded) split along its 0-2 diagonal, the second
    halves after every face; a triangle F as it is."""
    if F.shape[1] != 4:
        return F
    quads = F[:, 3] >= 0
    return np.vstack([F[:, :3], F[quads][:, [0, 2, 3]]])


class Scan:
    """The scan to render: a mesh (Embree BVH from the native core) or a point cloud."""

    def __init__(self, V, F=None, C=None, UV=None, FUV=None, texture=None, native=None):
        V = np.asarray(V, dtype=np.float64).reshape(-1, 3)
        if len(V) < 3:
            raise InputError("The scan has %d vertices: a face needs a surface." % len(V))
        if not np.isfinite(V).all():
            raise InputError("The scan has NaN or infinite coordinates.")
        self.V = V
        self.F = None if F is None or len(F) == 0 else np.asarray(F, dtype=np.int64)
        self.C = None if C is None or len(C) != len(V) else np.clip(np.asarray(C, dtype=np.float64), 0, 1)
        self.texture = texture
        self.UV = None if UV is None or len(UV) == 0 else np.asarray(UV, dtype=np.float64)
        self.FUV = None if FUV is None or len(FUV) == 0 else np.asarray(FUV, dtype=np.int64)
        self.centre = 0.5 * (V.min(0) + V.max(0))
        self.radius = float(np.linalg.norm(V - self.centre, axis=1).max())
        if not self.radius > 0:
            raise InputError("The scan's points all coincide.")
        self.surface = None
        self.tri = None
        self.tri_uv = None
        if self.F is not None:
            if native is None:
                native = native_loader.module()
            F = _triangles(self.F)
            self.tri = F
            # The texture's corners of every triangle, split like the faces.
            self.tri_uv = None if self.FUV is None or len(self.FUV) != len(self.F) else _triangles(self.FUV)
            self.surface = native.ScanSurface(V, F.astype(np.int32), native.SurfaceBuild.few_queries)
            e1 = V[F[:, 1]] - V[F[:, 0]]
            e2 = V[F[:, 2]] - V[F[:, 0]]
            n = np.cross(e1, e2)
            ln = np.linalg.norm(n, axis=1, keepdims=True)
            self.tri_normal = n / np.maximum(ln, 1e-300)

    @property
    def is_cloud(self):
        return self.F is None


@dataclass
class Camera:
    """Orthographic camera: looks along `forward`, image up is `up`, `scale` world units per pixel."""
    centre: np.ndarray
    forward: np.ndarray
    up: np.ndarray
    scale: float
    size: int
    depth: float  # distance from centre back to the image plane

    @property
    def right(self):
        return np.cross(self.forward, self.up)

    def rays(self, px, py):
        """World origins (#P by 3) of rays through continuous pixel coordinates (x right, y down)."""
        h = 0.5 * self.size
        o = (self.centre[None] + ((px - h) * self.scale)[:, None] * self.right[None]
             - ((py - h) * self.scale)[:, None] * self.up[None] - self.depth * self.forward[None])
        return o

    def project(self, P):
        """Continuous pixel coordinates (#P by 2) and depths (#P) of world points."""
        d = P - self.centre[None]
        h = 0.5 * self.size
        x = d @ self.right / self.scale + h
        y = h - d @ self.up / self.scale
        return np.stack([x, y], 1), d @ self.forward + self.depth


def _orthonormal(forward, up):
    f = forward / np.linalg.norm(forward)
    u = up - f * (up @ f)
    if np.linalg.norm(u) < 1e-6:
        u = np.array([0.0, 1.0, 0.0]) if abs(f[1]) < 0.9 else np.array([1.0, 0.0, 0.0])
        u = u - f * (u @ f)
    return f, u / np.linalg.norm(u)


def _rotate(v, axis, degrees):
    axis = axis / np.linalg.norm(axis)
    a = math.radians(degrees)
    return v * math.cos(a) + np.cross(axis, v) * math.sin(a) + axis * (axis @ v) * (1 - math.cos(a))


# ---------------------------------------------------------------------------- rendering

@dataclass
class Render:
    image: np.ndarray     # size x size x 3 uint8 (RGB)
    depth: np.ndarray     # size x size, inf where empty
    camera: Camera


def _shade(normals, forward, up, albedo):
    light = -forward + 0.35 * up + 0.2 * np.cross(forward, up)
    light /= np.linalg.norm(light)
    lam = np.abs(normals @ light)
    return np.clip(albedo * (0.25 + 0.75 * lam)[..., None], 0, 1)


def _texture_colour(scan, tri, bary):
    """Colours of hits from the texture (UV by corner) or the vertex colours; None if neither."""
    u, v = bary[:, 0], bary[:, 1]
    w = np.stack([1 - u - v, u, v], 1)
    if scan.texture is not None and scan.UV is not None and scan.tri_uv is not None:
        corners = scan.tri_uv[tri]
        if (corners >= 0).all():
            uv = np.einsum("pk,pkj->pj", w, scan.UV[corners])
            th, tw = scan.texture.shape[:2]
            x = np.clip((uv[:, 0] % 1.0) * (tw - 1), 0, tw - 1).astype(int)
            y = np.clip((1 - uv[:, 1] % 1.0) * (th - 1), 0, th - 1).astype(int)
            return scan.texture[y, x, :3].astype(np.float64) / 255.0
    if scan.C is not None:
        return np.einsum("pk,pkj->pj", w, scan.C[scan.tri[tri]])
    return None


def render(scan, cam, use_colours=True):
    """Shaded image and depth buffer of the scan through cam."""
    n = cam.size
    py, px = np.mgrid[0:n, 0:n]
    px = px.ravel() + 0.5
    py = py.ravel() + 0.5
    image = np.zeros((n * n, 3))
    image[:] = 0.12
    depth = np.full(n * n, np.inf)
    if not scan.is_cloud:
        o = cam.rays(px, py)
        d = np.broadcast_to(cam.forward, o.shape).copy()
        hits = scan.surface.cast_rays(o, d)
        ok = np.asarray(hits.hit, dtype=bool)
        tri = np.asarray(hits.triangles)[ok]
        normals = scan.tri_normal[tri]
        albedo = np.full((len(tri), 3), 0.78)
        if use_colours:
            col = _texture_colour(scan, tri, np.asarray(hits.barycentric)[ok])
            if col is not None:
                albedo = 0.35 * albedo + 0.65 * col
        image[ok] = _shade(normals, cam.forward, cam.up, albedo)
        depth[ok] = np.asarray(hits.distances)[ok]
    else:
        depth, colour = _splat(scan, cam, use_colours)
        ok = np.isfinite(depth).ravel()
        normals = _depth_normals(depth, cam)
        albedo = np.full((n, n, 3), 0.78)
        if colour is not None:
            albedo = 0.35 * albedo + 0.65 * colour
        shaded = _shade(normals.reshape(-1, 3), cam.forward, cam.up, albedo.reshape(-1, 3))
        image[ok] = shaded[ok]
        depth = depth.ravel()
    img = (np.clip(image, 0, 1) * 255).astype(np.uint8).reshape(n, n, 3)
    return Render(img, depth.reshape(n, n), cam)


def _splat(scan, cam, use_colours):
    """Depth buffer (size x size, inf where empty, hole-filled) and colours of a point cloud."""
    n = cam.size
    xy, z = cam.project(scan.V)
    inside = (xy[:, 0] >= 0) & (xy[:, 0] < n) & (xy[:, 1] >= 0) & (xy[:, 1] < n)
    xy, z = xy[inside], z[inside]
    idx = np.nonzero(inside)[0]
    if len(z) == 0:
        return np.full((n, n), np.inf), None
    lo, hi = xy.min(0), xy.max(0)
    area = max((hi - lo).prod(), 1.0)
    spacing = math.sqrt(area / len(z))
    r = int(np.clip(math.ceil(0.8 * spacing), 1, 6))
    offsets = [(dx, dy) for dx in range(-r, r + 1) for dy in range(-r, r + 1) if dx * dx + dy * dy <= r * r + r]
    ix = np.floor(xy[:, 0]).astype(np.int64)
    iy = np.floor(xy[:, 1]).astype(np.int64)
    pix, dep, who = [], [], []
    for dx, dy in offsets:
        x, y = ix + dx, iy + dy
        ok = (x >= 0) & (x < n) & (y >= 0) & (y < n)
        pix.append((y * n + x)[ok])
        dep.append(z[ok])
        who.append(idx[ok])
    pix = np.concatenate(pix)
    dep = np.concatenate(dep)
    who = np.concatenate(who)
    order = np.lexsort((dep, pix))
    pix, dep, who = pix[order], dep[order], who[order]
    first = np.ones(len(pix), dtype=bool)
    first[1:] = pix[1:] != pix[:-1]
    depth = np.full(n * n, np.inf)
    depth[pix[first]] = dep[first]
    colour = None
    if use_colours and scan.C is not None:
        c = np.zeros((n * n, 3))
        c[:] = 0.78
        c[pix[first]] = scan.C[who[first]]
        colour = c.reshape(n, n, 3)
    return depth.reshape(n, n), colour


def _box(a, r):
    """Mean over (2r+1)^2 windows of a 2D array holding NaN (ignored); NaN where all are."""
    ok = np.isfinite(a)
    v = np.where(ok, a, 0.0)
    w = ok.astype(np.float64)
    for axis in (0, 1):
        cv = np.cumsum(np.pad(v, [(r + 1, r) if i == axis else (0, 0) for i in range(2)]), axis=axis)
        cw = np.cumsum(np.pad(w, [(r + 1, r) if i == axis else (0, 0) for i in range(2)]), axis=axis)
        n = a.shape[axis]
        sl_hi = [slice(None)] * 2
        sl_lo = [slice(None)] * 2
        sl_hi[axis] = slice(2 * r + 1, 2 * r + 1 + n)
        sl_lo[axis] = slice(0, n)
        v = cv[tuple(sl_hi)] - cv[tuple(sl_lo)]
        w = cw[tuple(sl_hi)] - cw[tuple(sl_lo)]
    with np.errstate(all="ignore"):
        return np.where(w > 0, v / np.maximum(w, 1e-12), np.nan)


def _depth_normals(depth, cam):
    """Unit normals (size x size x 3, world) from the smoothed depth buffer's gradient."""
    d = np.where(np.isfinite(depth), depth, np.nan)
    d = np.where(np.isfinite(d), _box(d, 2), np.nan)
    gy, gx = np.gradient(d)  # per pixel, in world units
    gx = np.nan_to_num(gx) / cam.scale
    gy = np.nan_to_num(gy) / cam.scale
    # depth grows along forward; image y grows downwards (against up)
    n = (-cam.forward[None, None] - gx[..., None] * cam.right[None, None]
         + gy[..., None] * cam.up[None, None])
    return n / np.linalg.norm(n, axis=2, keepdims=True)


def backproject(scan, rnd, px, py):
    """Scan points (#P by 3) under continuous pixel coordinates.

    NaN where the ray misses or meets the surface nearly edge-on (the landmark model's point
    for an outline seen from the side is not where the ray lands).
    """
    return _backproject(scan, rnd, px, py, grazing=False)[0]


def backproject_with_grazing(scan, rnd, px, py):
    """(backproject's points, the same with every ray placed): from one cast, the points as
    backproject gives them and, second, with the edge-on hits kept and each miss taking the scan
    vertex nearest to its ray (#P by 3 each)."""
    return _backproject(scan, rnd, px, py, grazing=True)


def _backproject(scan, rnd, px, py, grazing):
    """(strict, loose): strict as backproject; loose (only with `grazing`, else None) keeps the
    edge-on hits and gives a miss the nearest-depth vertex close to its ray in the image."""
    cam = rnd.camera
    strict = np.full((len(px), 3), np.nan)
    loose = np.full((len(px), 3), np.nan) if grazing else None
    if not scan.is_cloud:
        o = cam.rays(px, py)
        d = np.broadcast_to(cam.forward, o.shape).copy()
        hits = scan.surface.cast_rays(o, d)
        ok = np.asarray(hits.hit, dtype=bool)
        pts = np.asarray(hits.points)
        facing = np.zeros(len(px), dtype=bool)
        tri = np.asarray(hits.triangles)
        facing[ok] = np.abs(scan.tri_normal[tri[ok]] @ cam.forward) > 0.15
        strict[ok & facing] = pts[ok & facing]
        if grazing:
            loose[ok] = pts[ok]
    else:
        n = cam.size
        x = np.clip(np.floor(px).astype(int), 0, n - 1)
        y = np.clip(np.floor(py).astype(int), 0, n - 1)
        for k in range(len(px)):
            win = rnd.depth[max(y[k] - 1, 0):y[k] + 2, max(x[k] - 1, 0):x[k] + 2]
            good = win[np.isfinite(win)]
            if len(good) == 0:
                continue
            z = float(np.median(good))
            strict[k] = cam.rays(np.array([px[k]]), np.array([py[k]]))[0] + z * cam.forward
        if grazing:
            loose[:] = strict
    _fill_holes(scan, cam, px, py, strict)
    if grazing:
        _fill_holes(scan, cam, px, py, loose)
        miss = ~np.isfinite(loose).all(1)
        if miss.any():
            # the vertex nearest each missed ray, among the nearest-depth vertices close to it in the image
            xy, depth = cam.project(scan.V)
            for k in np.nonzero(miss)[0]:
                d2 = (xy[:, 0] - px[k]) ** 2 + (xy[:, 1] - py[k]) ** 2
                close = np.nonzero(d2 <= d2.min() + 4.0)[0]
                loose[k] = scan.V[close[np.argmin(depth[close])]]
    return strict, loose


def _fill_holes(scan, cam, px, py, out):
    """Points whose ray went through a hole (an eye slit, an open mouth with no inside)
    and landed far behind the face: moved to the surface nearest the ray point at the depth
    of their landmark neighbours. In place."""
    ok = np.isfinite(out).all(1)
    if ok.sum() < 8:
        return
    t = (out - cam.centre[None]) @ cam.forward
    xy = np.stack([px, py], 1) * cam.scale
    width = float(np.ptp(xy[ok], axis=0).max())
    md = float(np.median(t[ok]))
    deep = ok & (t > md + 0.6 * width)
    good = ok & ~deep
    if not deep.any() or good.sum() < 4:
        return
    gi = np.nonzero(good)[0]
    ks = np.nonzero(deep)[0]
    d = np.linalg.norm(xy[gi][None, :, :] - xy[ks][:, None, :], axis=2)  # deep x good
    near = gi[np.argsort(d, axis=1)[:, :6]]
    tk = t[near].mean(axis=1)
    q = cam.rays(px[ks], py[ks]) + (tk + cam.depth)[:, None] * cam.forward[None]
    if scan.is_cloud:
        for i, k in enumerate(ks):
            out[k] = scan.V[int(np.argmin(np.linalg.norm(scan.V - q[i], axis=1)))]
    else:
        out[ks] = np.asarray(scan.surface.closest_points(q).points)


# ---------------------------------------------------------------------------- pose search

def _principal_axes(V):
    c = V.mean(0)
    sample = V[:: max(1, len(V) // 20000)]
    w, vecs = np.linalg.eigh(np.cov((sample - c).T))
    return vecs[:, ::-1].T  # rows: most to least variance


def _candidate_views(V):
    axes = _principal_axes(V)
    dirs = [s * a for a in axes for s in (1.0, -1.0)]
    for sx in (1, -1):
        for sy in (1, -1):
            for sz in (1, -1):
                d = sx * axes[0] + sy * axes[1] + sz * axes[2]
                dirs.append(d / np.linalg.norm(d))
    out = []
    for d in dirs:
        # image up: the most-variance axis not along the view (heads are taller than deep)
        up = next(a for a in axes if abs(a @ d) < 0.9)
        out.append(_orthonormal(-d, up))  # camera looks along -d: the face's front is d
    return out


def _framing(scan, forward, up, size, centre=None, extent=None):
    if centre is None:
        centre = scan.centre
    if extent is None:
        extent = scan.radius
    return Camera(centre=np.asarray(centre, dtype=np.float64), forward=forward, up=up,
                  scale=2.0 * extent / size, size=size, depth=scan.radius * 3.0 + np.linalg.norm(centre - scan.centre))


def _detect_faces(image):
    det, _ = _detectors()
    res = det.process(image)
    if not res.detections:
        return None
    best = max(res.detections, key=lambda d: d.score[0])
    kp = best.location_data.relative_keypoints
    return float(best.score[0]), np.array([[k.x, k.y] for k in kp])  # right eye, left eye, nose, mouth, ears


def _face_mesh(image):
    _, mesh = _detectors()
    res = mesh.process(image)
    if not res.multi_face_landmarks:
        return None
    lm = res.multi_face_landmarks[0].landmark
    return np.array([[p.x, p.y] for p in lm])  # 478 by 2, relative to the image


def _frame_from_points(right_eye, left_eye, mouth, nose, fallback_forward):
    """(forward of the camera, up) from 3D eye, mouth and nose points of the face.

    The front is the side the nose stands out to. A shell seen from behind looks like a
    mirrored face (the hollow-mask illusion), so left and right from the image are not
    trusted: the nose decides.
    """
    across = left_eye - right_eye
    mid = 0.5 * (left_eye + right_eye)
    up = mid - mouth
    front = np.cross(across, up)
    if np.linalg.norm(front) < 1e-12:
        return fallback_forward, up
    front /= np.linalg.norm(front)
    if nose is not None and np.isfinite(nose).all():
        base = (mid + mouth) * 0.5
        if (nose - base) @ front < 0:
            front = -front
    return _orthonormal(-front, up)


# ---------------------------------------------------------------------------- main entry

def detect(scan, layout=None, options=None):
    """Detects iBUG-68 and the key points on a Scan. Returns a Detection.

    layout: the template's feature_layout.FeatureLayout (default: the generic head's).
    Raises DetectorMissing when mediapipe is not importable (with how to install it),
    NoFaceFound when no view shows a face and the geometry has no nose-like point,
    InputError when the template is missing.
    """
    opts = options or DetectOptions()
    if layout is None:
        layout = feature_layout.layout_for()
    t0 = time.perf_counter()
    seconds = {}
    views = []
    _detectors()
    seconds["model_load"] = time.perf_counter() - t0
    searched = 0
    # 1. pose search
    found_views = []  # per view direction: (score, keypoints, render, quarter turns) of its best roll
    candidates = _candidate_views(scan.V)

    def search(views, early=True):
        nonlocal searched
        for forward, up in views:
            cam = _framing(scan, forward, up, opts.search_size)
            rnd = render(scan, cam, opts.use_colours)
            searched += 1
            top = None
            for q in range(4):
                found = _detect_faces(np.ascontiguousarray(np.rot90(rnd.image, q)))
                if found and (top is None or found[0] > top[0]):
                    top = (found[0], found[1], rnd, q)
            if top is not None:
                found_views.append(top)
                if early and top[0] >= opts.good_score:
                    return

    search(candidates)
    best = max(found_views, key=lambda f: f[0]) if found_views else None
    seconds["pose_search"] = time.perf_counter() - t0 - seconds["model_load"]
    seconds["pose_views"] = searched
    if best is None or best[0] < opts.min_score:
        score = 0.0 if best is None else best[0]
        if not opts.fallback:
            raise NoFaceFound("no face found: the face detector scored %.2f at best over %d views "
                              "(needs %.2f)" % (score, 4 * searched, opts.min_score))
        det = geometric_fallback(scan, layout)
        det.score = score
        det.seconds = dict(seconds, total=time.perf_counter() - t0)
        return det
    score = best[0]

    def starts_of(found):
        _, kp, rnd, q = found
        kp = kp.copy()
        n = rnd.camera.size
        if kp[0, 0] > kp[1, 0]:  # the subject's right eye is on the upright image's left
            kp[[0, 1]] = kp[[1, 0]]
        # keypoints in the rotated image -> the unrotated image (np.rot90 by q: counter-clockwise)
        kx, ky = kp[:, 0] * n, kp[:, 1] * n
        for _ in range(q):
            kx, ky = n - ky, kx  # undo one counter-clockwise quarter turn
        P = backproject(scan, rnd, kx, ky)
        search_up = rnd.camera.up
        for _ in range(q):
            search_up = np.cross(rnd.camera.forward, search_up)
        out = []
        if not np.isnan(P[[0, 1, 3]]).any():
            iod0 = np.linalg.norm(P[1] - P[0])
            c0 = P[2] if np.isfinite(P[2]).all() else 0.5 * (P[0] + P[1])
            out.append(_frame_from_points(P[0], P[1], P[3], P[2], rnd.camera.forward) + (c0, 3.0 * iod0))
        out.append((rnd.camera.forward, search_up, scan.centre, scan.radius))
        return out

    # 2. frontal FaceMesh from each start until one converges: the frame the landmarks give
    # agrees with the camera's to 25 degrees
    t1 = time.perf_counter()
    chosen, last, tried_views = None, None, []

    def ranked():
        return [f for f in sorted(found_views, key=lambda f: -f[0])
                if f[0] >= opts.min_score and all(f is not g for g in tried_views)]
    while chosen is None:
        queue = ranked()[:3]
        if not queue:
            if searched >= len(candidates):
                break
            search(candidates[searched:], early=False)
            continue
        # every start of the best views; the converged frame whose upright face the detector
        # scores best (a view from below can agree with itself: its score is lower)
        for view in queue:
            tried_views.append(view)
            for start in starts_of(view):
                last = start
                got = _converge(scan, start, opts)
                if got is not None and (chosen is None or got[4] > chosen[4]):
                    chosen = got
                if chosen is not None and chosen[4] >= opts.good_score:
                    break
            if chosen is not None and chosen[4] >= opts.good_score:
                break
    converged = chosen is not None
    forward, up, centre, extent = chosen[:4] if converged else last
    seconds["frontal"] = time.perf_counter() - t1
    seconds["pose_views"] = searched
    # 3. views around
    t2 = time.perf_counter()
    right = np.cross(forward, up)
    view_defs = [("front", forward, up)]
    for name, axis, deg in (("yaw+", up, opts.yaw_degrees), ("yaw-", up, -opts.yaw_degrees),
                            ("pitch+", right, opts.pitch_degrees), ("pitch-", right, -opts.pitch_degrees)):
        f = _rotate(forward, axis, deg)
        u = _rotate(up, axis, deg)
        view_defs.append((name, f, u))
    slots = np.arange(468)  # the face mesh's points (468-477 are the irises)
    per_view = []
    front_any = None
    front_render = None
    for name, f, u in view_defs:
        cam = _framing(scan, f, u, opts.view_size, centre, extent)
        r = render(scan, cam, opts.use_colours)
        if name == "front":
            front_render = r
        lm = _face_mesh(r.image)
        if lm is None:
            views.append({"name": name, "used": False, "reason": "no face"})
            continue
        px, py = lm[slots, 0] * cam.size, lm[slots, 1] * cam.size
        if name == "front":
            P, front_any = backproject_with_grazing(scan, r, px, py)
        else:
            P = backproject(scan, r, px, py)
        per_view.append((name, P))
    seconds["views"] = time.perf_counter() - t2
    if not per_view:
        if not opts.fallback:
            raise NoFaceFound("no face found: the face detector saw one (score %.2f) but the landmark "
                              "model found none in the framed views" % score)
        det = geometric_fallback(scan, layout)
        det.seconds = dict(seconds, total=time.perf_counter() - t0)
        return det
    # 4. robust combination
    stack = np.stack([p for _, p in per_view])  # views x slots x 3
    med = np.nanmedian(stack, axis=0)
    iod = float(np.linalg.norm(med[263] - med[33]))  # the outer eye corners
    if not np.isfinite(iod) or iod <= 0:
        iod = float(np.linalg.norm(np.nanmedian(stack[:, 263] - stack[:, 33], axis=0)))
    tol_view = opts.view_reject * iod
    tol_point = opts.point_reject * iod
    view_ok = []
    for k, (name, P) in enumerate(per_view):
        d = np.linalg.norm(P - med, axis=1)
        md = float(np.nanmedian(d)) if np.isfinite(d).any() else np.inf
        ok = md <= tol_view
        view_ok.append(ok)
        views.append({"name": name, "used": bool(ok), "median_offset": md,
                      "reason": "" if ok else "far from the other views"})
    view_ok = np.array(view_ok)
    if view_ok.sum() == 0:
        view_ok[:] = True
    kept = stack[view_ok]
    med = np.nanmedian(kept, axis=0)
    d = np.linalg.norm(kept - med[None], axis=2)
    inlier = np.isfinite(d) & (d <= tol_point)
    pts = np.full((len(slots), 3), np.nan)
    conf = np.zeros(len(slots))
    nv = len(per_view)
    for s in range(len(slots)):
        m = inlier[:, s]
        if m.sum() == 0:
            if np.isfinite(med[s]).all():
                pts[s] = med[s]
                conf[s] = 0.1
            elif front_any is not None and np.isfinite(front_any[s]).all():
                pts[s] = front_any[s]  # only an edge-on hit or the nearest vertex: review
                conf[s] = 0.05
            continue
        pts[s] = kept[m, s].mean(0)
        spread = float(np.sqrt((d[m, s] ** 2).mean()))
        conf[s] = (m.sum() / nv) / (1.0 + (spread / tol_point) ** 2)
    if not converged:  # no frontal frame agreed with its landmarks: every point needs review
        conf *= 0.3
        views.append({"name": "frontal frame", "used": False, "reason": "the landmarks' frame never agreed with the camera's"})
    seconds["combine"] = time.perf_counter() - t2 - seconds["views"]
    ib = np.array(MEDIAPIPE_TO_IBUG68)
    fh = np.array(MEDIAPIPE_FOREHEAD)
    names = _ibug_names(layout)
    direct = pts[ib].copy()
    outline = None
    if opts.outline and front_render is not None:
        outline = _outline(front_render, pts[ib[:17]], pts[4], iod, opts)
        for i in range(17):
            if names[i] in opts.outline and np.isfinite(outline[i]).all():
                direct[i] = outline[i]
    transferred = None
    if opts.transfer:
        t3 = time.perf_counter()
        transferred = _transfer(scan, layout, pts, conf, names, opts)
        seconds["transfer"] = time.perf_counter() - t3
        if transferred is None:
            views.append({"name": "template transfer", "used": False,
                          "reason": "the template's own MediaPipe points are unavailable"})
        else:
            use = np.array([names[i] in opts.transfer for i in range(68)]) & np.isfinite(transferred).all(1)
            direct = np.where(use[:, None], transferred, direct)
    det = _assemble(scan, layout, direct, conf[ib], pts[fh], conf[fh], forward, up)
    det.face_mesh = pts
    det.direct68 = pts[ib]
    det.outline17 = outline
    det.transfer68 = transferred
    det.method = "mediapipe"
    det.score = score
    det.views = views
    det.seconds = dict(seconds, total=time.perf_counter() - t0)
    return det


# ---------------------------------------------------------------------------- face outline

def _outline(rnd, oval, nose, iod, opts):
    """iBUG 0-16 (17 by 3, NaN where not found) where the face turns away in the front view.

    MediaPipe's face oval (oval: its points on the scan for iBUG 0-16) lies inside the outline
    iBUG marks, where the cheek and the jaw turn away from the camera. From each oval point
    the search walks outwards in the front render, across the oval (perpendicular to the
    polyline through its neighbours, away from the nose), one pixel a step, and stops before
    the first pixel that is empty, lies a depth step behind the last (the neck behind the
    jaw), or whose surface faces the camera less than opts.outline_facing; the point is the
    last pixel's surface point.
    """
    cam = rnd.camera
    out = np.full((17, 3), np.nan)
    ok = np.isfinite(oval).all(1)
    if ok.sum() < 5 or not np.isfinite(nose).all():
        return out
    xy, _ = cam.project(np.where(ok[:, None], oval, 0.0))
    c, _ = cam.project(nose[None])
    c = c[0]
    depth = rnd.depth
    normals = _depth_normals(depth, cam)
    facing = np.abs(normals @ cam.forward)
    n = cam.size
    iod_px = iod / cam.scale
    reach = int(math.ceil(opts.outline_reach * iod_px))
    jump = opts.outline_jump * iod_px * cam.scale
    for i in range(17):
        if not ok[i]:
            continue
        a, b = max(i - 1, 0), min(i + 1, 16)
        while a > 0 and not ok[a]:
            a -= 1
        while b < 16 and not ok[b]:
            b += 1
        t = xy[b] - xy[a] if ok[a] and ok[b] and a != b else xy[i] - c
        o = np.array([t[1], -t[0]])
        if o @ (xy[i] - c) < 0:
            o = -o
        o /= max(np.linalg.norm(o), 1e-12)
        last = None
        prev = None
        for k in range(reach + 1):
            x, y = xy[i] + k * o
            ix, iy = int(x), int(y)
            if not (0 <= ix < n and 0 <= iy < n) or not np.isfinite(depth[iy, ix]):
                break
            z = depth[iy, ix]
            if prev is not None and z - prev > jump:
                break
            if k > 0 and facing[iy, ix] < opts.outline_facing:
                break
            last = (ix + 0.5, iy + 0.5, z)
            prev = z
        if last is not None:
            out[i] = cam.rays(np.array([last[0]]), np.array([last[1]]))[0] + last[2] * cam.forward
    return out


# ---------------------------------------------------------------------------- template transfer

_template_points = {}


def cache_dir():
    """Where computed per-template data is kept: $HEAD_RECON_CACHE, else $XDG_CACHE_HOME/head_recon,
    else ~/.cache/head_recon."""
    d = os.environ.get("HEAD_RECON_CACHE")
    if not d:
        d = os.path.join(os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache"),
                         "head_recon")
    return d


def template_face_mesh(layout, options=None):
    """MediaPipe's 468 points on the template's own head (#468 by 3 in the template's frame,
    NaN where none), or None when the detector finds no face on it.

    Found by detect() on the template mesh once per template geometry and kept in memory and
    in cache_dir() (keyed by a hash of the mesh and the MediaPipe version).
    """
    mesh = layout.template.mesh
    V = np.ascontiguousarray(mesh.V, dtype=np.float64)
    F = np.ascontiguousarray(mesh.F, dtype=np.int64)
    h = hashlib.sha1()
    h.update(("%s %s" % (MEDIAPIPE_VERSION, _TRANSFER_CACHE_VERSION)).encode())
    h.update(V.tobytes())
    h.update(F.tobytes())
    key = h.hexdigest()[:20]
    if key in _template_points:
        return _template_points[key]
    path = os.path.join(cache_dir(), "template_face_mesh_%s.npy" % key)
    P = None
    try:
        P = np.load(path)
        if P.shape != (468, 3):
            P = None
    except (OSError, ValueError):
        P = None
    if P is None:
        opts = DetectOptions(**dict(vars(options or DetectOptions()), transfer=(), fallback=False))
        try:
            P = detect(Scan(V, F), layout, opts).face_mesh
        except NoFaceFound:
            _template_points[key] = None
            return None
        try:
            os.makedirs(cache_dir(), exist_ok=True)
            tmp = "%s.%d.tmp.npy" % (path[:-4], os.getpid())
            np.save(tmp, P)
            os.replace(tmp, path)
        except OSError:
            pass  # kept in memory only
    _template_points[key] = P
    return P


_TRANSFER_CACHE_VERSION = 1


def _similarity(A, B):
    """s, R, t with s R A + t ~ B (least squares, Umeyama)."""
    ca, cb = A.mean(0), B.mean(0)
    A0, B0 = A - ca, B - cb
    U, S, Vt = np.linalg.svd(B0.T @ A0)
    D = np.eye(3)
    D[2, 2] = np.sign(np.linalg.det(U @ Vt))
    R = U @ D @ Vt
    s = float(np.trace(np.diag(S) @ D) / max((A0 ** 2).sum(), 1e-300))
    return s, R, cb - s * R @ ca


def _transfer(scan, layout, pts, conf, names, opts):
    """iBUG-68 (68 by 3, NaN where none) as the template's own points carried onto the scan.

    The template's MediaPipe points (template_face_mesh) are matched to the scan's (pts,
    those with a confidence of at least opts.transfer_min_confidence): a similarity, then a
    smoothed biharmonic warp (phi(r) = -r with an affine part) of what the similarity leaves,
    then the template's point for each iBUG index through both and onto the scan's surface
    (its closest point; a cloud's nearest point). None when the template has no MediaPipe
    points or too few are matched.
    """
    T = template_face_mesh(layout, opts)
    if T is None:
        return None
    ok = np.isfinite(pts).all(1) & np.isfinite(T).all(1) & (conf >= opts.transfer_min_confidence)
    if ok.sum() < 40:
        return None
    A, B = T[ok], pts[ok]
    s, R, t = _similarity(A, B)
    for _ in range(2):  # drop the points the similarity leaves far off, then fit again
        r = np.linalg.norm(A @ (s * R).T + t - B, axis=1)
        keep = r <= 3.0 * np.median(r) + 1e-12
        if keep.sum() < 40:
            break
        s, R, t = _similarity(A[keep], B[keep])
    C = A @ (s * R).T + t
    iod = float(np.linalg.norm(pts[263] - pts[33])) if np.isfinite(pts[[33, 263]]).all() else \
        float(np.linalg.norm(C.max(0) - C.min(0))) / 3.0
    Cn = C / iod
    K = -np.linalg.norm(Cn[:, None] - Cn[None], axis=2)  # -r: conditionally positive definite
    n = len(Cn)
    P = np.hstack([np.ones((n, 1)), Cn])
    M = np.zeros((n + 4, n + 4))
    M[:n, :n] = K + opts.transfer_smoothing * np.eye(n)
    M[:n, n:] = P
    M[n:, :n] = P.T
    rhs = np.zeros((n + 4, 3))
    rhs[:n] = (B - C) / iod
    W = np.linalg.solve(M, rhs)
    pos = np.array([_position(layout, names[i]) for i in range(68)]) @ (s * R).T + t
    Qn = pos / iod
    Kq = -np.linalg.norm(Qn[:, None] - Cn[None], axis=2)
    out = pos + iod * (Kq @ W[:n] + np.hstack([np.ones((68, 1)), Qn]) @ W[n:])
    if scan.is_cloud:
        for i in range(68):
            out[i] = scan.V[int(np.argmin(np.linalg.norm(scan.V - out[i], axis=1)))]
        return out
    return np.asarray(scan.surface.closest_points(out).points)


def _converge(scan, start, opts):
    """Frontal FaceMesh from a start frame, up to 3 rounds; the frame (forward, up, centre,
    extent) once the landmarks' own frame agrees with the camera's to 25 degrees, with the
    face detector's score of the upright face in it; None if it never agrees."""
    forward, up, centre, extent = start
    for _ in range(3):
        cam = _framing(scan, forward, up, opts.view_size, centre, extent)
        r = render(scan, cam, opts.use_colours)
        lm = _face_mesh(r.image)
        if lm is None:
            return None
        pts3 = backproject(scan, r, lm[:, 0] * cam.size, lm[:, 1] * cam.size)
        with np.errstate(all="ignore"):
            reye = np.nanmean(pts3[[33, 133]], 0)
            leye = np.nanmean(pts3[[263, 362]], 0)
            mouth = np.nanmean(pts3[[61, 291, 13, 14]], 0)
        if not (np.isfinite(reye).all() and np.isfinite(leye).all() and np.isfinite(mouth).all()):
            return None
        f2, u2 = _frame_from_points(reye, leye, mouth, pts3[1], forward)
        agree = float(f2 @ forward) > math.cos(math.radians(25))
        forward, up = f2, u2
        iod = np.linalg.norm(leye - reye)
        with np.errstate(all="ignore"):
            c = np.nanmean(pts3[[1, 168, 152]], 0)
        if np.isfinite(c).all():
            centre = c
        extent = 2.56 * iod
        if agree:
            cam = _framing(scan, forward, up, opts.search_size * 2, centre, extent * 1.3)
            found = _detect_faces(render(scan, cam, opts.use_colours).image)
            return forward, up, centre, extent, (found[0] if found else 0.0)
    return None


def _ibug_names(layout):
    """iBUG-68 index -> the template's point name."""
    return {int(k): v for k, v in layout.template.ibug68.items()}


def _position(layout, name):
    return layout.positions[layout.index[name]]


def _assemble(scan, layout, ibug, ibug_conf, forehead, forehead_conf, forward, up):
    """Named points: the iBUG names, forehead_center and the estimated ear tops."""
    names = _ibug_names(layout)
    points, confidence = {}, {}
    missing = []
    for i in range(68):
        if np.isfinite(ibug[i]).all():
            points[names[i]] = ibug[i]
            confidence[names[i]] = float(ibug_conf[i])
        else:
            missing.append(names[i])
    # forehead_center: the template's height over the nasion, along MediaPipe's midline 9-151-10
    mid = forehead[np.isfinite(forehead).all(1)]
    if "nasion" in points and len(mid) >= 2:
        nas_t = _position(layout, "nasion")
        fc_t = _position(layout, "forehead_center")
        tip_t = _position(layout, "nose_tip")
        want = (fc_t[1] - nas_t[1]) / max(nas_t[1] - tip_t[1], 1e-9)  # in nasion-to-tip heights
        chain = np.vstack([points["nasion"], mid])
        height = np.linalg.norm(points["nasion"] - points.get("nose_tip", points["nasion"]))
        target = want * height
        run = np.concatenate([[0], np.cumsum(np.linalg.norm(np.diff(chain, axis=0), axis=1))])
        if run[-1] >= target > 0:
            k = int(np.searchsorted(run, target))
            a = (target - run[k - 1]) / max(run[k] - run[k - 1], 1e-12)
            p = chain[k - 1] + a * (chain[k] - chain[k - 1])
            snapped = _snap(scan, p, forward)
            points["forehead_center"] = snapped if snapped is not None else p
            confidence["forehead_center"] = float(np.nanmin(forehead_conf)) * 0.8
    est = _estimate_missing(points, layout)
    estimated = []
    right = np.cross(forward, up)  # camera right = the subject's left
    for name, p in est.items():
        # an ear top is cast from its own side towards the head's midline
        direction = forward
        if name.startswith("ear_top"):
            direction = -right if name.endswith("left") else right
        snapped = _snap(scan, p, direction)
        points[name] = snapped if snapped is not None else p
        confidence[name] = 0.2 if snapped is not None else 0.05
        estimated.append(name)
    ibug_out = np.array([points.get(names[i], np.full(3, np.nan)) for i in range(68)])
    ibug_c = np.array([confidence.get(names[i], 0.0) for i in range(68)])
    return Detection(ibug68=ibug_out, ibug68_confidence=ibug_c, points=points, confidence=confidence,
                     method="", front=-forward, up=up, estimated=estimated)


def _snap(scan, p, direction):
    """The scan point seen at p along `direction` (feature_layout.snap: the first surface from in
    front), if within 10% of the scan's radius of p; on a cloud its nearest point within 5%; else None."""
    if scan.is_cloud:
        d = np.linalg.norm(scan.V - p, axis=1)
        k = int(np.argmin(d))
        return scan.V[k].copy() if d[k] < 0.05 * scan.radius else None
    direction = direction / np.linalg.norm(direction)
    q, hit = feature_layout.snap(scan.surface, p, direction, 0.1 * scan.radius)
    return q[0] if hit[0] else None


def _estimate_missing(points, layout):
    """Key points the template estimates from others (ear tops, ...), by complete_key_points."""
    if all(k in points for k in layout.key_names):
        return {}
    lm = native_loader.module().Landmarks()
    lm.points = {k: np.asarray(v, dtype=np.float64) for k, v in points.items()}
    try:
        full = native_loader.call("complete_key_points", lm, layout.template)
    except (InputError, ValueError):
        return {}
    return {k: np.asarray(v) for k, v in full.points.items() if k not in points}


# ---------------------------------------------------------------------------- geometric fallback

def geometric_fallback(scan, layout=None):
    """Nose tip at the most protruding point along a principal axis; the rest by the template
    (layout, default the generic head's), scaled from its face's width to the scan's.

    Raises NoFaceFound when no axis has a nose-like protrusion (a sphere, a box).
    """
    V = scan.V
    axes = _principal_axes(V)
    best = None
    diag = 2.0 * scan.radius
    r = 0.1 * diag
    for a in axes:
        for s in (1.0, -1.0):
            d = s * a
            h = V @ d
            k = int(np.argmax(h))
            tip = V[k]
            dist = np.linalg.norm(V - tip, axis=1)
            ring = (dist > 0.8 * r) & (dist < 1.2 * r)  # the surface around the tip
            if ring.sum() < 8:
                continue
            drop = float(h[k] - np.median(h[ring]))
            prominence = drop / r
            if best is None or prominence > best[0]:
                best = (prominence, tip, d)
    if best is None or best[0] < 0.45:
        raise NoFaceFound("no face found: the face detector found none in any view, and no point "
                          "of the surface stands out like a nose tip (prominence %.2f, needs 0.45)"
                          % (0.0 if best is None else best[0]))
    prominence, tip, front = best
    up = next(a for a in axes if abs(a @ front) < 0.9)
    if layout is None:
        layout = feature_layout.layout_for()
    # the template's key points by a similarity: nose tip to tip, front to front, up to up,
    # scale from the scan's extent across the face
    tpos = dict(zip(layout.key_names, layout.positions[layout.key]))
    right = np.cross(up, front)
    across = V @ right
    width = np.percentile(across, 98) - np.percentile(across, 2)
    lo, hi = layout.face_bounds()
    s = width / (hi[0] - lo[0])
    R = np.stack([right, up, front], 1)  # template x, y, z -> scan
    points = {n: tip + s * R @ (p - tpos["nose_tip"]) for n, p in tpos.items()}
    confidence = {}
    for n, p in points.items():
        q = _snap(scan, p, -front)
        if q is not None:
            points[n] = q
        confidence[n] = 0.05
    confidence["nose_tip"] = 0.3
    names = _ibug_names(layout)
    ibug = np.array([points.get(names[i], np.full(3, np.nan)) for i in range(68)])
    ibug_c = np.array([confidence.get(names[i], 0.0) for i in range(68)])
    return Detection(ibug68=ibug, ibug68_confidence=ibug_c, points=points, confidence=confidence,
                     method="geometric", front=front, up=up,
                     estimated=sorted(n for n in points if n != "nose_tip"))


# ---------------------------------------------------------------------------- files

def load_scan(path, native=None):
    """A Scan from a mesh or point file (the native reader); the texture of an OBJ with a map_Kd."""
    if native is None:
        native = native_loader.module()
    if not os.path.isfile(path):
        raise InputError("%s: no such file" % path)
    try:
        mesh = native.load_mesh(path)
    except native.InvalidInput as e:
        raise InputError(str(e)) from e
    V = np.asarray(mesh.V)
    F = np.asarray(mesh.F) if len(np.asarray(mesh.F)) else None
    C = np.asarray(mesh.C) if len(np.asarray(mesh.C)) else None
    UV = np.asarray(mesh.UV) if len(np.asarray(mesh.UV)) else None
    FUV = np.asarray(mesh.FUV) if len(np.asarray(mesh.FUV)) else None
    texture = _read_texture(path) if UV is not None else None
    return Scan(V, F, C, UV, FUV, texture, native)


def _read_texture(path):
    """The first map_Kd image of an OBJ's material library, or a same-named .jpg/.png; None if none."""
    base = os.path.dirname(path)
    candidates = []
    if path.lower().endswith(".obj"):
        try:
            with open(path, errors="replace") as f:
                for line in f:
                    if line.startswith("mtllib"):
                        mtl = os.path.join(base, line.split(None, 1)[1].strip())
                        if os.path.isfile(mtl):
                            with open(mtl, errors="replace") as m:
                                for ml in m:
                                    if ml.strip().startswith("map_Kd"):
                                        candidates.append(os.path.join(base, ml.split(None, 1)[1].strip()))
                        break
        except OSError:
            pass
    stem = os.path.splitext(path)[0]
    candidates += [stem + ".jpg", stem + ".png"]
    for c in candidates:
        if os.path.isfile(c):
            try:
                import cv2
            except ImportError:
                return None
            img = cv2.imread(c, cv2.IMREAD_COLOR)
            if img is not None:
                return img[:, :, ::-1].copy()
    return None


def detection_json(det, scan_path=None, units=None):
    """The project's landmark JSON (readable by load_landmarks) with confidences and the method."""
    doc = {
        "format": "head_recon.landmarks",
        "version": 1,
        "units": units,
        "points": {n: [float(x) for x in p] for n, p in sorted(det.points.items())},
        "confidence": {n: round(float(c), 4) for n, c in sorted(det.confidence.items())},
        "estimated": sorted(det.estimated),
        "review": det.review(),
        "detection": {
            "method": det.method,
            "detector": "mediapipe %s FaceMesh" % MEDIAPIPE_VERSION if det.method == "mediapipe" else "principal axes",
            "score": round(float(det.score), 4),
            "front": [float(x) for x in det.front],
            "up": [float(x) for x in det.up],
            "views": det.views,
            "seconds": {k: round(float(v), 4) for k, v in det.seconds.items()},
            "scan": scan_path,
        },
    }
    return doc


def write_json_atomic(path, doc):
    tmp = path + ".tmp%d" % os.getpid()
    try:
        with open(tmp, "w") as f:
            json.dump(doc, f, indent=1)
            f.write("\n")
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except OSError as e:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise InputError("%s: cannot write (%s)" % (path, e.strerror or e)) from e


def save_detection(det, path, ibug_path=None, scan_path=None, units=None):
    """Writes the project's landmark JSON to path and, if ibug_path, the 68 points as a JSON
    list in iBUG order. Returns whether the iBUG file was written: the geometric fallback
    places only the key points, so it has no complete iBUG-68 set."""
    write_json_atomic(path, detection_json(det, scan_path, units))
    if ibug_path and np.isfinite(det.ibug68).all():
        write_json_atomic(ibug_path, [[float(x) for x in p] for p in det.ibug68])
        return True
    return False


# ---------------------------------------------------------------------------- pictures

def write_png(path, image):
    """Writes an RGB uint8 image (H x W x 3) as a PNG (zlib only)."""
    import struct
    import zlib
    h, w = image.shape[:2]
    raw = b"".join(b"\x00" + image[y].astype(np.uint8).tobytes() for y in range(h))

    def chunk(kind, data):
        c = struct.pack(">I", len(data)) + kind + data
        return c + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)
    png = (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
           + chunk(b"IDAT", zlib.compress(raw, 6)) + chunk(b"IEND", b""))
    with open(path, "wb") as f:
        f.write(png)


def _dot(img, x, y, r, colour):
    h, w = img.shape[:2]
    if not (np.isfinite(x) and np.isfinite(y)) or x < -r or y < -r or x >= w + r or y >= h + r:
        return
    yy, xx = np.ogrid[max(0, int(y) - r):min(h, int(y) + r + 1), max(0, int(x) - r):min(w, int(x) + r + 1)]
    m = (xx - x) ** 2 + (yy - y) ** 2 <= r * r
    img[yy.ravel()[0]:yy.ravel()[0] + m.shape[0], xx.ravel()[0]:xx.ravel()[0] + m.shape[1]][m] = colour


def picture(scan, det, size=512, truth=None, use_colours=True, layout=None):
    """A frontal render of the scan with the detected points: green (confident) to red (review),
    the template's key points (layout, default the generic head's) larger; truth (name -> (3,))
    as blue dots with a line to the detection."""
    key = set((layout or feature_layout.layout_for()).key_names)
    forward = -det.front
    cam = _framing(scan, forward, det.up, size,
                   np.nanmean(np.array(list(det.points.values())), 0),
                   0.75 * float(np.nanmax(np.ptp(np.array([p for p in det.points.values()]) @ np.stack([np.cross(forward, det.up), det.up], 1), axis=0))))
    img = render(scan, cam, use_colours).image.copy()
    if truth:
        for n, p in truth.items():
            if n not in det.points:
                continue
            (a, _), (b, _) = cam.project(np.asarray(p, dtype=float)[None]), cam.project(det.points[n][None])
            for t in np.linspace(0, 1, 20):
                q = a[0] * (1 - t) + b[0] * t
                _dot(img, q[0], q[1], 0, (255, 255, 0))
            _dot(img, a[0, 0], a[0, 1], 3, (40, 90, 255))
    for n, p in det.points.items():
        (xy, _) = cam.project(np.asarray(p)[None])
        c = det.confidence.get(n, 0)
        colour = (int(255 * (1 - c)), int(255 * c), 0)
        _dot(img, xy[0, 0], xy[0, 1], 3 if n in key else 2, colour)
    return img

