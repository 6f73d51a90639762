#!/usr/bin/env python3
"""Builds the generic head of head_recon: generic_head.obj and generic_head.json.

    /usr/bin/python3 blend_templates/build_generic_head.py [--out-dir DIR]

The head is generated from an implicit surface assembled from smooth primitives whose
sizes are adult anthropometric means, sampled by a quad layout that is fixed in code:

* a 96-column grid running from the neck base (the single open boundary) up the head,
  each column following its meridian curve by arc length, with the mouth and eye rows
  held at their anthropometric heights;
* a quad cap closing the crown;
* concentric edge loops around each eye and around the mouth; the eye slit is cut
  open between the lids and closed behind by an eye socket, the mouth slit between
  the lips and closed behind by an inner mouth bag;
* one quad sheet per ear, grown out of a slot in the side of the head and zipped
  along the helix rim.

The template's lip contours and lip regions (thesis 3.6.1-3.6.3) are computed by the
native core, imported from addon/head_recon (build it first: bash scripts/setup.sh).

Everything is deterministic; the left half is mirrored so the mesh is exactly
symmetric. Units are metres, +y is up, the face looks towards +z and +x is the
subject's left. See README.md in this folder for the file formats.
"""
import argparse
import json
import math
import os
import sys

import numpy as np

# ---------------------------------------------------------------------------------
# Anthropometric targets (metres). Head-and-face figures are adult means from
# L. G. Farkas, "Anthropometry of the Head and Face", 2nd ed., Raven Press, 1994
# (North American Caucasian, male and female averaged, rounded to the millimetre).
# Origin: midpoint between the two tragions; y up; z forwards.
# ---------------------------------------------------------------------------------
HEAD_LENGTH = 0.191      # glabella-opisthocranion g-op (Farkas 1994: m 197, f 185 mm)
HEAD_BREADTH = 0.148     # euryon-euryon eu-eu (Farkas 1994: m 151, f 144 mm)
HEAD_HEIGHT = 0.128      # vertex-tragion v-tr projective (Farkas 1994: ~ 128 mm)
FACE_WIDTH = 0.134       # zygion-zygion zy-zy (Farkas 1994: m 137, f 130 mm)
MANDIBLE_WIDTH = 0.104   # gonion-gonion go-go (Farkas 1994: m 107, f 101 mm)
FACE_HEIGHT = 0.117      # nasion-gnathion n-gn (Farkas 1994: m 121, f 112 mm)
NOSE_HEIGHT = 0.052      # nasion-subnasale n-sn (Farkas 1994: m 54, f 50 mm)
NOSE_WIDTH = 0.034       # alare-alare al-al (Farkas 1994: m 35, f 31 mm)
NOSE_PROTRUSION = 0.019  # subnasale-pronasale sn-prn (Farkas 1994: m 20, f 19 mm)
UPPER_LIP_HEIGHT = 0.021  # subnasale-stomion sn-sto (Farkas 1994: m 22, f 20 mm)
MOUTH_WIDTH = 0.051      # cheilion-cheilion ch-ch (Farkas 1994: m 53, f 50 mm)
INTERCANTHAL = 0.032     # endocanthion-endocanthion en-en (Farkas 1994: m 33, f 32 mm)
BIOCULAR = 0.088         # exocanthion-exocanthion ex-ex (Farkas 1994: m 91, f 87 mm)
EAR_LENGTH = 0.061       # superaurale-subaurale sa-sba (Farkas 1994: m 63, f 59 mm)
EAR_WIDTH = 0.034        # preaurale-postaurale pra-pa (Farkas 1994: m 35, f 33 mm)
FOREHEAD_HEIGHT = 0.060  # trichion-nasion tr-n (Farkas 1994: m 62, f 58 mm)
NECK_WIDTH = 0.112       # neck breadth at mid height (ANSUR II 2012 neck circumference
                         # ~ 380 mm averaged over sexes, taken as an ellipse 112 x 108 mm)

Y_EYE = 0.015            # canthal line: ~ 15 mm above the Frankfort plane through the
                         # tragion (orbitale lies ~ 5 mm below the canthi, Farkas 1994)
Y_NASION = Y_EYE + 0.012
Y_SUBNASALE = Y_NASION - NOSE_HEIGHT
Y_MOUTH = Y_SUBNASALE - UPPER_LIP_HEIGHT
Y_MENTON = Y_NASION - FACE_HEIGHT
Y_TOP = HEAD_HEIGHT
Y_NECK_BASE = -0.190     # the open neck boundary: ~ 95 mm below the menton, above the
                         # clavicles (neck height gn-suprasternale ~ 90-100 mm)
Z_NASION = 0.090         # tragion-nasion depth (Farkas 1994: t-n projective ~ 90 mm)

N_COLUMNS = 96           # columns around the head (must be a multiple of 8: cap)
CAP_K = N_COLUMNS // 8
ROW_MOUTH = 20           # grid row of the mouth slit
ROW_EYE = ROW_MOUTH + 17  # grid row of the eyelid seam
ROWS_BELOW = 6           # rows below the mouth at the face spacing
ROWS_ABOVE = 5           # rows above the eye at the face spacing
N_ROWS = ROW_EYE + ROWS_ABOVE + 13
FACE_STEP = 0.0037       # arc length between rows near the mouth and the eyes
PHI_CAP = math.radians(58.0)  # elevation (seen from CENTER) where the crown cap starts
CENTER = np.array([0.0, 0.010, 0.0])  # ray centre for the head above the throat

EYE_SEAM = (6, 14)       # columns of the inner and outer canthus (left eye): x ~ en, ex;
                         # the lid margins between them have EYE_SEAM[1] - EYE_SEAM[0] - 1
                         # vertices each
EYE_OPEN_UPPER = 0.0055  # upper lid margin's highest point above the canthal line, and the
EYE_OPEN_LOWER = 0.0045  # lower lid margin's lowest point below it: a 10 mm palpebral fissure
                         # (adult fissure height ~ 9-11 mm, width en-ex ~ 28-30 mm)
EYE_SKEW = (0.87, 1.15)  # almond shape: the upper margin peaks medially, the lower margin is
                         # lowest laterally (exponents on the corner-to-corner parameter)
EYE_MAKE_ROOM = (4.5, 3.5)  # grid rows above and below the canthal row over which the lid
                            # rings move apart to make room for the opening
SOCKET_RINGS = ((0.15, 0.0015), (0.5, 0.0040), (1.0, 0.0060))
# The eye socket behind the slit: rings of (fraction of the way from the lid margin to the
# canthal row, depth behind the closed-lid surface); the first ring is the lid margin's
# thickness, the last one is zipped on the canthal row 6 mm deep, so that when a fit closes
# the lids the socket has room behind them.
MOUTH_CORNER = 8         # column of the left mouth corner: x ~ ch; each lip edge has
                         # 2 x MOUTH_CORNER - 1 vertices between the corners
MOUTH_DENSITY = 0.55     # extra column density across the mouth (1 = the face's)
MOUTH_DENSITY_FADE = (0.05, 0.60)  # angles (rad) over which the extra density fades out
EAR_COLUMN = None        # computed: column nearest the ear attachment angle
EAR_RINGS = 9
BAG_RINGS = 4
BAG_LOOP = 4 * MOUTH_CORNER  # slit loop: 2 corners + 2 x (2 x MOUTH_CORNER - 1) lip edges


# ---------------------------------------------------------------------------------
# Implicit surface: negative inside, roughly metric near the surface.
# ---------------------------------------------------------------------------------
def smin(a, b, k):
    h = np.clip(0.5 + 0.5 * (b - a) / k, 0.0, 1.0)
    return b * (1.0 - h) + a * h - k * h * (1.0 - h)


def smax(a, b, k):
    return -smin(-a, -b, k)


def smoothstep(e0, e1, x):
    t = np.clip((x - e0) / (e1 - e0), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def ellipsoid(p, c, r):
    q = (p - np.asarray(c)) / np.asarray(r)
    k0 = np.linalg.norm(q, axis=1)
    k1 = np.linalg.norm(q / np.asarray(r), axis=1)
    return k0 * (k0 - 1.0) / np.maximum(k1, 1e-12)


def round_cone(p, a, b, ra, rb):
    """Distance to the convex hull of two spheres (a, ra) and (b, rb), approximated."""
    a = np.asarray(a)
    ba = np.asarray(b) - a
    t = np.clip(((p - a) @ ba) / (ba @ ba), 0.0, 1.0)
    closest = a + t[:, None] * ba
    return np.linalg.norm(p - closest, axis=1) - (ra + (rb - ra) * t)


def hermite(x, xs, ys):
    """C1 interpolation through (xs, ys) with Catmull-Rom tangents, clamped ends."""
    xs = np.asarray(xs, float)
    ys = np.asarray(ys, float)
    m = np.gradient(ys, xs)
    x = np.clip(x, xs[0], xs[-1])
    i = np.clip(np.searchsorted(xs, x) - 1, 0, len(xs) - 2)
    h = xs[i + 1] - xs[i]
    t = (x - xs[i]) / h
    t2, t3 = t * t, t * t * t
    return ((2 * t3 - 3 * t2 + 1) * ys[i] + (t3 - 2 * t2 + t) * h * m[i]
            + (-2 * t3 + 3 * t2) * ys[i + 1] + (t3 - t2) * h * m[i + 1])


# Lower face section, from the jaw to the temples: half width, forward extent.
FACE_Y = [-0.110, -0.095, -0.080, -0.062, -0.045, -0.025, -0.005, 0.015, 0.040, 0.060]
FACE_W = [0.012, 0.030, 0.044, 0.051, 0.056, 0.060, 0.064, 0.066, 0.062, 0.056]
FACE_F = [0.055, 0.072, 0.083, 0.083, 0.084, 0.088, 0.084, 0.079, 0.088, 0.080]
MOUTH_HALF = MOUTH_WIDTH / 2.0


def mouth_arc(x):
    """Depth of the lip front at lateral offset x (dental arch, parabola)."""
    u = np.clip(np.abs(x) / MOUTH_HALF, 0.0, 1.2)
    return 0.0935 - 0.0140 * u * u


def lips(p):
    x, y, z = np.abs(p[:, 0]), p[:, 1], p[:, 2]
    u = np.clip(x / MOUTH_HALF, 0.0, 1.0)
    taper = np.sqrt(np.clip(1.0 - u * u, 0.0, 1.0))
    za = mouth_arc(x)
    out_x = np.maximum(x - MOUTH_HALF, 0.0)
    # upper lip: thinner, with a small cupid's bow dip at the midline
    ry = 0.0010 + 0.0040 * taper
    rz = 0.0012 + 0.0046 * taper
    yc = Y_MOUTH + 0.0012 + ry - 0.0004 * np.exp(-(x / 0.004) ** 2)
    zc = za - rz + 0.0016
    d = np.sqrt(((y - yc) / ry) ** 2 + ((z - zc) / rz) ** 2) - 1.0
    upper = np.sqrt((d * np.minimum(ry, rz)) ** 2 * (d > 0) + out_x ** 2) * np.sign(d + 1e-12)
    upper = np.where(d > 0, upper, d * np.minimum(ry, rz))
    # lower lip: fuller
    ry = 0.0010 + 0.0042 * taper
    rz = 0.0012 + 0.0046 * taper
    yc = Y_MOUTH - 0.0012 - ry
    zc = za - rz - 0.0002
    d = np.sqrt(((y - yc) / ry) ** 2 + ((z - zc) / rz) ** 2) - 1.0
    lower = np.sqrt((d * np.minimum(ry, rz)) ** 2 * (d > 0) + out_x ** 2) * np.sign(d + 1e-12)
    lower = np.where(d > 0, lower, d * np.minimum(ry, rz))
    return np.minimum(upper, lower)


def mouth_slot(p):
    """Thin slab between the lips (positive outside the slab)."""
    x, y, z = np.abs(p[:, 0]), p[:, 1], p[:, 2]
    u = np.clip(x / MOUTH_HALF, 0.0, 1.0)
    half_gap = 0.0011 * (1.0 - u ** 2) + 0.0001
    return np.maximum.reduce([np.abs(y - Y_MOUTH) - half_gap, x - MOUTH_HALF * 0.98,
                              (mouth_arc(x) - 0.012) - z])


def field(p, with_slot=False):
    """Implicit head (negative inside). p: n x 3."""
    x, y, z = p[:, 0], p[:, 1], p[:, 2]
    ax = np.abs(x)
    q = np.column_stack([ax, y, z])
    # cranium: egg-shaped ellipsoid, broader at the back
    # below the brow the cranium retreats behind the face skeleton
    retreat = 1.0 + 0.45 * smoothstep(0.032, -0.012, y) * smoothstep(0.0, 0.05, z)
    cr = np.column_stack([ax / (1.0 - 0.07 * np.clip(z / 0.1, -1, 1)), y, z * retreat])
    f = ellipsoid(cr, [0.0, 0.040, -0.003], [HEAD_BREADTH / 2, Y_TOP - 0.040, HEAD_LENGTH / 2])
    # lower face: superelliptic sections lofted along y, floored by the mandible border
    w = hermite(y, FACE_Y, FACE_W)
    fr = hermite(y, FACE_Y, FACE_F)
    back = 0.045
    dz = np.where(z > 0, z / fr, -z / back)
    # the lower face is broader in front than an ellipse: superelliptic below the nose
    expo = np.where(z > 0, 2.0 + 0.7 * smoothstep(-0.010, -0.040, y), 2.0)
    face = (((ax / w) ** expo + dz ** expo) ** (1.0 / expo) - 1.0) * np.minimum(w, 0.05)
    jaw_floor = -0.097 + 0.030 * smoothstep(0.075, -0.005, z) + 0.25 * ax ** 2
    face = smax(face, jaw_floor - y, 0.010)
    face = smax(face, y - 0.075, 0.02)
    f = smin(f, face, 0.018)
    # neck: leaning elliptic cylinder, flaring towards the shoulders
    zc = -0.014 - 0.14 * (y + 0.10)
    flare = smoothstep(-0.15, -0.21, y)
    rx = NECK_WIDTH / 2 + 0.030 * flare
    rz = 0.054 + 0.006 * flare
    neck = (np.sqrt((ax / rx) ** 2 + ((z - zc) / rz) ** 2) - 1.0) * 0.055
    neck = smax(neck, y + 0.02, 0.02)
    f = smin(f, neck, 0.020 + 0.018 * smoothstep(0.0, -0.07, z))  # soft nape, firmer throat
    # chin and mental protuberance
    f = smin(f, ellipsoid(q, [0.0, -0.084, 0.074], [0.020, 0.012, 0.013]), 0.008)
    # cheekbones (zygomatic prominences) and the fat pads below the eyes
    f = smin(f, ellipsoid(q, [0.044, 0.002, 0.060], [0.016, 0.010, 0.014]), 0.016)
    f = smin(f, ellipsoid(q, [0.030, -0.012, 0.074], [0.017, 0.012, 0.010]), 0.014)
    # zygomatic arch towards the ear, buccal fat and masseter filling the cheek
    f = smin(f, round_cone(q, [0.048, 0.002, 0.050], [0.064, 0.000, 0.008], 0.008, 0.006), 0.016)
    f = smin(f, ellipsoid(q, [0.041, -0.024, 0.050], [0.019, 0.022, 0.020]), 0.022)
    f = smin(f, ellipsoid(q, [0.052, -0.040, 0.018], [0.010, 0.026, 0.024]), 0.020)
    # brow ridge and glabella
    f = smin(f, round_cone(q, [0.010, 0.036, 0.087], [0.042, 0.035, 0.072], 0.0060, 0.0055), 0.014)
    f = smin(f, ellipsoid(q, [0.0, 0.040, 0.088], [0.014, 0.010, 0.009]), 0.010)
    # eye sockets with closed lids over the eyeballs
    x_eye = (INTERCANTHAL + BIOCULAR) / 4.0
    sock = ellipsoid(q, [x_eye, Y_EYE - 0.003, 0.083], [0.018, 0.012, 0.010])
    f = smax(f, -sock, 0.008)
    f = smin(f, ellipsoid(q, [x_eye, Y_EYE + 0.0005, 0.0670], [0.0150, 0.0120, 0.0135]), 0.005)
    # nose: dorsum, tip, alae, columella
    tip = [0.0, -0.0105, 0.1005]
    nose = round_cone(q, [0.0, Y_NASION, Z_NASION - 0.004], tip, 0.0050, 0.0085)
    nose = smin(nose, ellipsoid(q, [0.0, -0.0115, 0.1025], [0.0085, 0.0085, 0.0085]), 0.004)
    nose = smin(nose, ellipsoid(q, [NOSE_WIDTH / 2 - 0.0068, -0.0190, 0.0885],
                               [0.0068, 0.0060, 0.0085]), 0.004)
    nose = smin(nose, round_cone(q, [0.0, -0.016, 0.100], [0.0, Y_SUBNASALE + 0.002, 0.091],
                                 0.0035, 0.0040), 0.003)
    # nasal pyramid: fills the nose down to the face so that it is solid
    nose = smin(nose, round_cone(q, [0.0, Y_NASION - 0.004, 0.084], [0.0, -0.016, 0.090],
                                 0.0050, 0.0105), 0.006)
    f = smin(f, nose, 0.005)
    # philtrum region and lips
    f = smin(f, ellipsoid(q, [0.0, Y_SUBNASALE - 0.009, 0.087], [0.012, 0.010, 0.0065]), 0.006)
    # orbicularis oris: the fleshy mass the lips sit on
    f = smin(f, ellipsoid(q, [0.0, Y_MOUTH - 0.001, 0.079], [0.031, 0.015, 0.0110]), 0.014)
    corner = np.clip(ax / MOUTH_HALF, 0.0, 1.3) ** 2
    f = smin(f, lips(p), 0.0022 + 0.0035 * corner)  # lips melt into the cheek at the corners
    if with_slot:
        f = smax(f, -mouth_slot(p), 0.0006)
    return f


def gradient(p, with_slot=False, h=1e-5):
    g = np.empty_like(p)
    for a in range(3):
        e = np.zeros(3)
        e[a] = h
        g[:, a] = (field(p + e, with_slot) - field(p - e, with_slot)) / (2 * h)
    return g


def project(p, iters=4, with_slot=False):
    """Newton steps onto the zero level set."""
    for _ in range(iters):
        f = field(p, with_slot)
        g = gradient(p, with_slot)
        step = (f / np.maximum((g * g).sum(1), 1e-12))[:, None] * g
        norm = np.linalg.norm(step, axis=1, keepdims=True)
        p = p - step * np.minimum(1.0, 0.001 / np.maximum(norm, 1e-15))
    return p


def first_exit(origins, dirs, t_max=0.25, with_slot=False, t0=0.015):
    """Ray parameter of the first inside-to-outside crossing of the implicit.

    Marches from inside with steps bounded by the field value (never more than 0.6 of
    the estimated distance, never less than 0.25 mm), then bisects the last step."""
    n = len(origins)
    t = np.full(n, t0)
    prev = t.copy()
    if (field(origins + t[:, None] * dirs, with_slot) >= 0).any():
        raise RuntimeError("ray origin outside the head")
    active = np.arange(n)
    for _ in range(2000):
        if len(active) == 0:
            break
        f = field(origins[active] + t[active, None] * dirs[active], with_slot)
        out = f >= 0
        done = active[out]
        active = active[~out]
        f = f[~out]
        prev[active] = t[active]
        t[active] = t[active] + np.maximum(0.6 * -f, 0.00025)
        if (t[active] > t_max).any():
            raise RuntimeError("ray did not leave the head")
    lo, hi = prev, t
    for _ in range(20):
        mid = 0.5 * (lo + hi)
        inside = field(origins + mid[:, None] * dirs, with_slot) < 0
        lo = np.where(inside, mid, lo)
        hi = np.where(inside, hi, mid)
    return 0.5 * (lo + hi)


# ---------------------------------------------------------------------------------
# Column angles and meridian curves
# ---------------------------------------------------------------------------------
def column_theta(j):
    """Angle (atan2(x, z)) of fractional column j; columns are denser on the face and
    densest across the mouth, so that the lip edges have many vertices."""
    half = N_COLUMNS // 2
    s = np.linspace(0.0, math.pi, 2001)
    dens = 0.52 + 0.48 * (1.0 - smoothstep(0.95, 2.05, s))
    dens = dens + MOUTH_DENSITY * (1.0 - smoothstep(*MOUTH_DENSITY_FADE, s))
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (dens[1:] + dens[:-1]) * np.diff(s))])
    cum = cum / cum[-1] * half
    j = np.asarray(j, float)
    jm = np.mod(j, N_COLUMNS)
    sign = np.where(jm > half, -1.0, 1.0)
    ja = np.where(jm > half, N_COLUMNS - jm, jm)
    return sign * np.interp(ja, cum, s)


N_NECK_SAMPLES = 60
N_FAN_SAMPLES = 380


def meridians(thetas):
    """Dense polyline of the surface in the half plane of each angle: M x S x 3."""
    thetas = np.asarray(thetas, float)
    m = len(thetas)
    d_h = np.column_stack([np.sin(thetas), np.zeros(m), np.cos(thetas)])
    y_j = -0.0825 - 0.0225 * np.cos(thetas)
    ys = Y_NECK_BASE + (y_j[:, None] - Y_NECK_BASE) * np.linspace(0, 1, N_NECK_SAMPLES)[None]
    org = np.zeros((m, N_NECK_SAMPLES, 3))
    org[..., 1] = ys
    org[..., 2] = 0.0  # the y axis, so that each column lies in one half plane
    dirs = np.repeat(d_h[:, None, :], N_NECK_SAMPLES, axis=1)
    t = first_exit(org.reshape(-1, 3), dirs.reshape(-1, 3)).reshape(m, N_NECK_SAMPLES)
    neck = org + t[..., None] * dirs
    junction = neck[:, -1, :] - CENTER
    phi_j = np.arctan2(junction[:, 1], np.hypot(junction[:, 0], junction[:, 2]))
    frac = np.linspace(0, 1, N_FAN_SAMPLES + 1)[1:]
    phis = phi_j[:, None] + (PHI_CAP - phi_j[:, None]) * frac[None]
    cp, sp = np.cos(phis), np.sin(phis)
    dirs = np.stack([cp * np.sin(thetas)[:, None], sp, cp * np.cos(thetas)[:, None]], axis=-1)
    org = np.broadcast_to(CENTER, dirs.shape)
    t = first_exit(org.reshape(-1, 3).copy(), dirs.reshape(-1, 3)).reshape(m, N_FAN_SAMPLES)
    fan = CENTER + t[..., None] * dirs
    curves = np.concatenate([neck, fan], axis=1)
    jump = np.linalg.norm(np.diff(curves[:, N_NECK_SAMPLES:], axis=1), axis=2).max()
    if jump > 0.010:
        raise RuntimeError("meridian is not star-shaped from the centre (jump %.1f mm)" % (jump * 1e3))
    return curves


def row_anchors(curves):
    """Arc length of every integer row on each meridian: M x N_ROWS."""
    seg = np.linalg.norm(np.diff(curves, axis=1), axis=2)
    sig = np.concatenate([np.zeros((len(curves), 1)), np.cumsum(seg, axis=1)], axis=1)
    y = curves[..., 1]
    start = N_NECK_SAMPLES  # search feature heights on the head part only

    def at_height(h):
        above = y[:, start:] >= h
        i = np.argmax(above, axis=1) + start
        y0, y1 = y[np.arange(len(y)), i - 1], y[np.arange(len(y)), i]
        s0, s1 = sig[np.arange(len(y)), i - 1], sig[np.arange(len(y)), i]
        return s0 + (s1 - s0) * (h - y0) / np.maximum(y1 - y0, 1e-12)

    s_m = at_height(Y_MOUTH)
    s_e = at_height(Y_EYE)
    s_end = sig[:, -1]
    knots_r = [0, ROW_MOUTH - ROWS_BELOW, ROW_MOUTH, ROW_EYE, ROW_EYE + ROWS_ABOVE, N_ROWS - 1]
    knots_s = np.column_stack([np.zeros(len(y)), s_m - ROWS_BELOW * FACE_STEP, s_m, s_e,
                               s_e + ROWS_ABOVE * FACE_STEP, s_end])
    return sig, np.asarray(knots_r, float), knots_s


def sample_grid(cols, rows):
    """Surface points at fractional (column, row) pairs, each on its own meridian."""
    cols = np.asarray(cols, float)
    rows = np.asarray(rows, float)
    uniq, inv = np.unique(np.round(cols, 9), return_inverse=True)
    out = np.empty((len(cols), 3))
    chunk = 64
    for c0 in range(0, len(uniq), chunk):
        curves = meridians(column_theta(uniq[c0:c0 + chunk]))
        sig, kr, ks = row_anchors(curves)
        for ci in range(len(curves)):
            sel = np.nonzero(inv == c0 + ci)[0]
            s = np.clip(np.interp(rows[sel], kr, ks[ci]), 0.0, sig[ci, -1])
            for a in range(3):
                out[sel, a] = np.interp(s, sig[ci], curves[ci, :, a])
    return out


def lid_margin_heights(t):
    """Heights (m) of the upper and lower lid margin above and below the canthal line at
    the corner-to-corner parameter t in [0, 1] (0 the inner canthus): an almond."""
    t = np.clip(np.asarray(t, float), 0.0, 1.0)
    up = EYE_OPEN_UPPER * np.sin(math.pi * t ** EYE_SKEW[0]) ** 0.8
    lo = EYE_OPEN_LOWER * np.sin(math.pi * t ** EYE_SKEW[1]) ** 0.8
    return up, lo


def lid_margin_rows():
    """Row offsets (grid rows from ROW_EYE) of the upper and lower lid margin on every
    column from the inner to the outer canthus (left eye; 0 at the corners), such that the
    sampled surface is at the heights of lid_margin_heights."""
    e0, e1 = EYE_SEAM
    cols = np.arange(e0 + 1, e1, dtype=float)
    up_h, lo_h = lid_margin_heights((cols - e0) / (e1 - e0))
    curves = meridians(column_theta(cols))
    sig, kr, ks = row_anchors(curves)
    dense = np.linspace(-3.0, 3.0, 6001)
    up = np.zeros(e1 - e0 + 1)
    lo = np.zeros(e1 - e0 + 1)
    for ci in range(len(cols)):
        y = np.interp(np.interp(ROW_EYE + dense, kr, ks[ci]), sig[ci], curves[ci, :, 1]) - Y_EYE
        above = np.nonzero((dense > 0) & (y >= up_h[ci]))[0][0]
        below = np.nonzero((dense < 0) & (y <= -lo_h[ci]))[0][-1]
        for out, i, j, h in ((up, above - 1, above, up_h[ci]), (lo, below, below + 1, -lo_h[ci])):
            out[ci + 1] = abs(dense[i] + (dense[j] - dense[i]) * (h - y[i]) / (y[j] - y[i]))
    return up, lo


def open_lids(wj, wr, up, lo):
    """Moves the warped grid coordinates of the lid rings apart so that the seam row can
    open into the lid margins (row offsets up/lo per column from lid_margin_rows): a row
    offset y above the seam becomes y + H(col) (1 - y / Y)^2 up to Y = EYE_MAKE_ROOM,
    which is monotone in y, so no ring crosses the margin or its neighbour."""
    e0, e1 = EYE_SEAM
    c = np.abs(wj)
    knots = np.arange(e0, e1 + 1, dtype=float)
    h_up = np.interp(c, knots, up, left=0.0, right=0.0)
    h_lo = np.interp(c, knots, lo, left=0.0, right=0.0)
    y = wr - ROW_EYE
    s_up = np.clip(y / EYE_MAKE_ROOM[0], 0.0, 1.0)
    s_lo = np.clip(-y / EYE_MAKE_ROOM[1], 0.0, 1.0)
    out = wr.copy()
    above = (y > 0) & (c > e0) & (c < e1)
    below = (y < 0) & (c > e0) & (c < e1)
    out[above] += h_up[above] * (1.0 - s_up[above]) ** 2
    out[below] -= h_lo[below] * (1.0 - s_lo[below]) ** 2
    return out


# ---------------------------------------------------------------------------------
# Loop warps: concentric rectangles of grid cells around a segment become ellipses.
# ---------------------------------------------------------------------------------
def ellipse_warp(j, r, j0, j1, r0, full, zero, lift=0.0, power=2.0):
    """Warp grid coordinates around the row segment [j0, j1] x {r0}.

    Rings 1..full become superellipses |x/A|^power + |y/B|^power = 1 (2: ellipses) at
    the same perimeter fraction; rings full..zero blend back to the grid. Returns new
    (j, r)."""
    jc = 0.5 * (j0 + j1)
    a = 0.5 * (j1 - j0)
    x = j - jc
    y = r - r0
    m = np.maximum(np.maximum(np.abs(x) - a, 0.0), np.abs(y))
    out_j, out_r = j.astype(float).copy(), r.astype(float).copy()
    for i in np.nonzero((m > 0) & (m < zero))[0]:
        mi = m[i]
        A, B = a + mi, mi
        # perimeter fraction on the rectangle, starting at (A, 0), counter-clockwise
        per = 4 * A + 4 * B
        xi, yi = x[i], y[i]
        if np.isclose(xi, A) and yi >= 0:
            p = yi
        elif np.isclose(yi, B):
            p = B + (A - xi)
        elif np.isclose(xi, -A):
            p = B + 2 * A + (B - yi)
        elif np.isclose(yi, -B):
            p = 3 * B + 2 * A + (xi + A)
        else:
            p = 4 * B + 4 * A + yi
        f = (p / per) % 1.0
        ang = np.linspace(0, 2 * math.pi, 721)
        ca, sa = np.cos(ang), np.sin(ang)
        ex = A * np.sign(ca) * np.abs(ca) ** (2.0 / power)
        ey = B * np.sign(sa) * np.abs(sa) ** (2.0 / power)
        arc = np.concatenate([[0], np.cumsum(np.hypot(np.diff(ex), np.diff(ey)))])
        t = np.interp(f * arc[-1], arc, ang)
        tx, ty = float(np.interp(t, ang, ex)), float(np.interp(t, ang, ey))
        if ty > 0:
            ty += lift * mi * math.sin(t)
        w = 1.0 if mi <= full else float(1.0 - smoothstep(full, zero, mi))
        out_j[i] = jc + xi + w * (tx - xi)
        out_r[i] = r0 + yi + w * (ty - yi)
    return out_j, out_r


# ---------------------------------------------------------------------------------
# Mesh assembly
# ---------------------------------------------------------------------------------
class Builder:
    def __init__(self):
        self.pos = []      # vertex positions (filled later for some)
        self.keys = []     # symmetric keys
        self.key_id = {}
        self.faces = []    # (vertex ids, uv tuples)

    def add(self, key, p=None):
        if key in self.key_id:
            return self.key_id[key]
        self.key_id[key] = len(self.keys)
        self.keys.append(key)
        self.pos.append(np.zeros(3) if p is None else np.asarray(p, float))
        return self.key_id[key]

    def face(self, ids, uvs):
        self.faces.append((list(ids), [tuple(map(float, uv)) for uv in uvs]))


def mirror_key(key):
    kind = key[0]
    n = N_COLUMNS
    if kind == "g":
        return ("g", key[1], (n - key[2]) % n)
    if kind == "sl":
        return ("sl", -key[1])
    if kind == "c":
        return ("c", -key[1], key[2])
    if kind == "e":
        return ("e", -key[1], key[2], key[3])
    if kind == "b":
        L = BAG_LOOP
        i = (L // 2 - key[2]) % L
        return ("b", key[1], min(i, L - i) if key[1] == BAG_RINGS else i)
    if kind == "el":
        return ("el", -key[1])
    if kind == "es":  # the right eye's socket loop is the mirror of the left's, index by index
        return ("es", -key[1], key[2], key[3])
    raise KeyError(key)


def build():
    n = N_COLUMNS
    half = n // 2
    R = N_ROWS
    b = Builder()

    # --- grid parameters (fractional column, fractional row) with the loop warps ---
    jj, rr = np.meshgrid(np.arange(n), np.arange(R))
    jj = jj.ravel().astype(float)
    rr = rr.ravel().astype(float)
    jsig = np.where(jj > half, jj - n, jj)  # signed column, 0 at the face midline
    wj, wr = jsig.copy(), rr.copy()
    # mouth: rings around the slit, centred on the midline
    wj, wr = ellipse_warp(wj, wr, -MOUTH_CORNER, MOUTH_CORNER, ROW_MOUTH, 2, 5, power=2.6)
    # eyes: rings around each seam; the left eye at positive columns
    e0, e1 = EYE_SEAM
    left = jsig >= 0
    lj, lr = ellipse_warp(np.abs(jsig), wr, e0, e1, ROW_EYE, 1.5, 3.5, lift=0.25)
    wj = np.where(left, np.where(np.abs(lj - np.abs(jsig)) > 0, lj, wj), wj)
    wj = np.where(~left, np.where(np.abs(lj - np.abs(jsig)) > 0, -lj, wj), wj)
    wr = np.where(np.abs(lr - rr) > 0, lr, wr)
    # the lids open: the rings move apart and the seam row between the canthi becomes the
    # upper lid margin (a copy of it, below, the lower lid margin)
    lid_up, lid_lo = lid_margin_rows()
    eye_knots = np.arange(e0, e1 + 1, dtype=float)
    wr = open_lids(wj, wr, lid_up, lid_lo)
    margin = (rr == ROW_EYE) & (np.abs(jsig) > e0) & (np.abs(jsig) < e1)
    wr[margin] = ROW_EYE + np.interp(np.abs(jsig[margin]), eye_knots, lid_up)

    pts = sample_grid(wj, wr)
    pts = project(pts, iters=3)
    # the canthi sink into a shallow crease
    canthi = (rr == ROW_EYE) & ((np.abs(jsig) == e0) | (np.abs(jsig) == e1))
    g = gradient(pts[canthi])
    g /= np.linalg.norm(g, axis=1, keepdims=True)
    pts[canthi] -= g * 0.0004

    grid_id = np.empty((R, n), int)
    for r in range(R):
        for j in range(n):
            grid_id[r, j] = -1
    # ear slot
    ear_theta = math.radians(97.0)
    cols_theta = column_theta(np.arange(half + 1))
    ear_col = int(np.argmin(np.abs(cols_theta - ear_theta)))
    ys_col = pts.reshape(R, n, 3)[:, ear_col, 1]
    ear_r0 = int(np.argmin(np.abs(ys_col - (-0.020))))
    ear_r1 = int(np.argmin(np.abs(ys_col - 0.022)))
    removed = set()
    for side in (1, -1):
        jc = ear_col if side > 0 else n - ear_col
        for r in range(ear_r0 + 1, ear_r1):
            removed.add((r, jc))

    P = pts.reshape(R, n, 3)
    UVJ = wj.reshape(R, n)
    UVR = wr.reshape(R, n)
    for r in range(R):
        for j in range(n):
            if (r, j) in removed:
                continue
            grid_id[r, j] = b.add(("g", r, j), P[r, j])

    # slit: lower copies of the row ROW_MOUTH interior vertices
    slit_cols = list(range(-MOUTH_CORNER + 1, MOUTH_CORNER))
    lower_id = {}
    for js in slit_cols:
        lower_id[js] = b.add(("sl", js), P[ROW_MOUTH, js % n])
    # lower lid margins: on the surface below the upper ones, at the lower margin rows
    lid_cols = [side * c for side in (1, -1) for c in range(e0 + 1, e1)]
    lid_lower_row = {js: ROW_EYE - float(np.interp(abs(js), eye_knots, lid_lo)) for js in lid_cols}
    lid_lower_pts = project(sample_grid(lid_cols, [lid_lower_row[js] for js in lid_cols]), iters=3)
    eye_lower_id = {}
    for js, p in zip(lid_cols, lid_lower_pts):
        eye_lower_id[js] = b.add(("el", js), p)

    def vid(r, j):
        return grid_id[r, j % n]

    def signed(j):
        j = j % n
        return j - n if j > half else j

    def uv_of(r, j, j_face):
        """Corner uv; u is unwrapped relative to the face's first column (seam at the back)."""
        col = ((j_face - half) % n) + (j - j_face)
        off = UVJ[r, j % n] - signed(j)
        return ((col + off) / n, 0.30 + 0.68 * UVR[r, j % n] / (R - 1))

    def uv_param(w, row):
        """uv of the face grid at signed fractional column w and fractional row (what uv_of
        gives a grid vertex whose warped coordinates they are)."""
        return ((half + w) / n, 0.30 + 0.68 * row / (R - 1))

    ear_cells = set()
    for side in (1, -1):
        for r in range(ear_r0, ear_r1):
            if side > 0:
                ear_cells.add((r, ear_col - 1))
                ear_cells.add((r, ear_col))
            else:
                ear_cells.add((r, n - ear_col - 1))
                ear_cells.add((r, n - ear_col))
    for r in range(R - 1):
        for j in range(n):
            if (r, j) in ear_cells:
                continue
            corners = [(r, j), (r, j + 1), (r + 1, j + 1), (r + 1, j)]
            ids = []
            for (cr, cj) in corners:
                js = cj % n
                js = js - n if js > half else js
                if cr == ROW_MOUTH and r == ROW_MOUTH - 1 and js in lower_id:
                    ids.append(lower_id[js])
                elif cr == ROW_EYE and r == ROW_EYE - 1 and js in eye_lower_id:
                    ids.append(eye_lower_id[js])
                else:
                    ids.append(vid(cr, cj))
            uvs = []
            for (cr, cj) in corners:
                js = signed(cj)
                if cr == ROW_EYE and r == ROW_EYE - 1 and js in eye_lower_id:
                    uvs.append(uv_param(js, lid_lower_row[js]))
                else:
                    uvs.append(uv_of(cr, cj, j))
            b.face(ids, uvs)

    # --- crown cap ---
    k = CAP_K
    ring_top = R - 1
    cap_pts = []
    cap_keys = []
    for a in range(-k, k + 1):
        for c in range(-k, k + 1):
            m = max(abs(a), abs(c))
            if m == k:
                continue
            cap_keys.append((a, c))
    # perimeter position on ring m, counter-clockwise in theta = atan2(x, z)
    def perim(a, c, m):
        if m == 0:
            return 0.0
        if c == m and a >= 0:
            p = a
        elif a == m:
            p = m + (m - c)
        elif c == -m:
            p = 3 * m + (m - a)
        elif a == -m:
            p = 5 * m + (c + m)
        else:
            p = 7 * m + (a + m)
        return (p % (8 * m)) / (8 * m)

    def cap_vertex(a, c):
        m = max(abs(a), abs(c))
        if m == k:
            j = int(round(perim(a, c, m) * n)) % n
            return grid_id[ring_top, j]
        return b.key_id[("c", a, c)]

    dirs = []
    for (a, c) in cap_keys:
        m = max(abs(a), abs(c))
        th = float(column_theta(perim(a, c, m) * n)) if m > 0 else 0.0
        ph = PHI_CAP + (math.pi / 2 - PHI_CAP) * (1.0 - m / k)
        dirs.append([math.cos(ph) * math.sin(th), math.sin(ph), math.cos(ph) * math.cos(th)])
    dirs = np.asarray(dirs)
    # the cap continues the last row: rays from CENTER like the fan
    t = first_exit(np.broadcast_to(CENTER, dirs.shape).copy(), dirs)
    cp = CENTER + t[:, None] * dirs
    for (key, p) in zip(cap_keys, cp):
        b.add(("c",) + key, p)
    for a in range(-k, k):
        for c in range(-k, k):
            quad = [(a, c), (a, c + 1), (a + 1, c + 1), (a + 1, c)]
            ids = [cap_vertex(qa, qc) for (qa, qc) in quad]
            uvs = [(0.16 + 0.14 * qa / k, 0.16 + 0.14 * qc / k) for (qa, qc) in quad]
            b.face(ids, uvs)

    # --- mouth slit: the groove-bottom vertex splits into the two inner lip edges ---
    head_face_count = len(b.faces)
    for js in slit_cols:
        base = P[ROW_MOUTH, js % n]
        u = abs(base[0]) / MOUTH_HALF
        half_gap = 0.0012 * (1.0 - u * u) ** 0.7 + 0.00008  # lips parted ~ 2.4 mm
        b.pos[grid_id[ROW_MOUTH, js % n]] = base + [0.0, half_gap, 0.0]
        b.pos[lower_id[js]] = base - [0.0, half_gap, 0.0]

    # --- inner mouth bag: rings behind the slit loop, zipped at the back ---
    mc = MOUTH_CORNER
    loop = [grid_id[ROW_MOUTH, mc]] + [grid_id[ROW_MOUTH, js % n] for js in range(mc - 1, -mc, -1)]
    loop += [grid_id[ROW_MOUTH, (-mc) % n]] + [lower_id[js] for js in range(-mc + 1, mc)]
    L = len(loop)
    assert L == BAG_LOOP
    base = np.asarray([b.pos[v] for v in loop])
    x_corner = abs(base[0, 0])
    heights = [0.0034, 0.0058, 0.0050, 0.0]
    rings = [loop]
    for k_ in range(1, BAG_RINGS + 1):
        shrink = 1.0 - 0.11 * k_
        ring = []
        for i in range(L):
            key = ("b", k_, min(i, L - i) if k_ == BAG_RINGS else i)
            p = base[i].copy()
            xm = x_corner * shrink
            p[0] = base[i, 0] * shrink
            env = math.sqrt(max(0.0, 1.0 - (p[0] / (xm + 1e-9)) ** 2))
            upper = 0 < i < L // 2
            lower = i > L // 2
            h = heights[k_ - 1] * env
            p[1] = Y_MOUTH + (h if upper else -1.15 * h if lower else 0.0)
            p[2] = base[i, 2] - (0.0050 if (upper or lower) else 0.0042) * k_
            ring.append(b.add(key, p))
        rings.append(ring)
    bag_start = len(b.faces)
    for k_ in range(BAG_RINGS):
        for i in range(L):
            i1 = (i + 1) % L
            ids = [rings[k_][i], rings[k_][i1], rings[k_ + 1][i1], rings[k_ + 1][i]]
            uvs = [(0.86 + 0.11 * math.cos(2 * math.pi * ii / L) * (1 - kk / (BAG_RINGS + 1)),
                    0.12 + 0.09 * math.sin(2 * math.pi * ii / L) * (1 - kk / (BAG_RINGS + 1)))
                   for (ii, kk) in ((i, k_), (i1, k_), (i1, k_ + 1), (i, k_ + 1))]
            b.face(ids, uvs)
    orient_like_neighbours(b, bag_start, loop)

    # --- eye sockets: rings behind each lid slit on the closed-lid surface pushed back,
    # zipped on the canthal row; their uvs fill the slit's hole in the face's uv grid ---
    sockets = {}
    n_margin = e1 - e0 - 1
    # the slit loop: inner canthus, upper margin, outer canthus, lower margin
    loop_cols = [e0] + list(range(e0 + 1, e1)) + [e1] + list(range(e1 - 1, e0, -1))
    loop_part = [0] + [1] * n_margin + [0] + [-1] * n_margin  # canthus, upper, lower
    EL = len(loop_cols)
    for side in (1, -1):
        eye_loop = ([grid_id[ROW_EYE, (side * c) % n] for c in loop_cols[:n_margin + 2]]
                    + [eye_lower_id[side * c] for c in loop_cols[n_margin + 2:]])

        def socket_param(i, f):
            """(signed column, row) of loop vertex i moved the fraction f of the way from
            the margin to the canthal row (0: the margin itself)."""
            c = loop_cols[i]
            if loop_part[i] == 0:  # a ring's corner moves in from the canthus
                return side * (c + 0.6 * f if c == e0 else c - 0.6 * f), float(ROW_EYE)
            off = lid_up[c - e0] if loop_part[i] > 0 else -lid_lo[c - e0]
            return side * float(c), ROW_EYE + (1.0 - f) * off

        params = [[socket_param(i, 0.0) for i in range(EL)]]
        eye_rings = [eye_loop]
        for k, (f, depth) in enumerate(SOCKET_RINGS, start=1):
            par = [socket_param(i, f) for i in range(EL)]
            p = project(sample_grid([q[0] for q in par], [q[1] for q in par]), iters=3)
            g = gradient(p)
            p -= depth * g / np.linalg.norm(g, axis=1, keepdims=True)
            last = k == len(SOCKET_RINGS)
            eye_rings.append([b.add(("es", side, k, min(i, EL - i) if last else i), p[i])
                              for i in range(EL)])
            params.append(par)
        first = len(b.faces)
        for k in range(len(SOCKET_RINGS)):
            for i in range(EL):
                i1 = (i + 1) % EL
                corners = ((i, k), (i1, k), (i1, k + 1), (i, k + 1))
                b.face([eye_rings[kk][ii] for ii, kk in corners],
                       [uv_param(*params[kk][ii]) for ii, kk in corners])
        orient_like_neighbours(b, first, eye_loop)
        sockets[side] = eye_rings

    # --- ears ---
    ears = {}
    for side in (1, -1):
        ears[side] = build_ear(b, side, grid_id, P, ear_col, ear_r0, ear_r1)

    V = np.asarray(b.pos)
    mirror = np.array([b.key_id[mirror_key(kk)] for kk in b.keys])
    flip = np.array([-1.0, 1.0, 1.0])
    V = 0.5 * (V + V[mirror] * flip)
    b.pos = list(V)
    info = dict(ear_col=ear_col, ear_r0=ear_r0, ear_r1=ear_r1, grid_id=grid_id,
                lower_id=lower_id, slit_cols=slit_cols, UVJ=UVJ, UVR=UVR, mirror=mirror,
                bag_rings=rings, ears=ears, head_face_count=head_face_count,
                eye_lower_id=eye_lower_id, sockets=sockets)
    return b, info


def orient_like_neighbours(b, first_face, loop):
    """Flips faces[first_face:] if they run the loop edge in the same direction as the head."""
    edge = (loop[0], loop[1])
    head_has = any(
        (ids[i], ids[(i + 1) % len(ids)]) == edge
        for ids, _ in b.faces[:first_face] for i in range(len(ids)))
    new_has = any(
        (ids[i], ids[(i + 1) % len(ids)]) == edge
        for ids, _ in b.faces[first_face:] for i in range(len(ids)))
    if head_has == new_has:
        for f in range(first_face, len(b.faces)):
            ids, uvs = b.faces[f]
            b.faces[f] = (ids[::-1], uvs[::-1])


def ear_rim(c, a_top, b_top, a_bot, b_bot):
    """Helix rim in the ear plane (a backwards, b upwards), c in [0, 1] top to bottom.

    It starts just above the top of the attachment line and ends just below its bottom,
    so that the straight lines from the attachment to the rim fan out without crossing."""
    # shaped after an adult auricle: length EAR_LENGTH, width EAR_WIDTH (Farkas 1994)
    ctrl_a = [a_top + 0.002, 0.006, 0.013, 0.021, 0.027, 0.029, 0.026, 0.019, 0.011,
              a_bot + 0.006]
    ctrl_b = [b_top + 0.008, 0.032, 0.036, 0.033, 0.022, 0.007, -0.007, -0.018, -0.026,
              b_bot - 0.011]
    u = np.linspace(0, 1, len(ctrl_a))
    return hermite(c, u, ctrl_a), hermite(c, u, ctrl_b)


def build_ear(b, side, grid_id, P, ear_col, r0, r1):
    n = N_COLUMNS

    def col(j):
        return j % n if side > 0 else (n - j) % n

    front, mid, back = col(ear_col - 1), col(ear_col), col(ear_col + 1)
    loop = [grid_id[r1, mid], grid_id[r1, front]]
    loop += [grid_id[r, front] for r in range(r1 - 1, r0 - 1, -1)]
    loop += [grid_id[r0, mid], grid_id[r0, back]]
    loop += [grid_id[r, back] for r in range(r0 + 1, r1 + 1)]
    L = len(loop)
    half_l = L // 2
    base = np.asarray([b.pos[v] for v in loop])
    # ear frame
    centre_line = np.asarray([P[r, mid] for r in range(r0, r1 + 1)])
    origin = centre_line.mean(axis=0)
    lat = np.array([float(side), 0.0, 0.0])
    up = np.array([0.0, 1.0, 0.0])
    backw = np.array([0.0, 0.0, -1.0])
    tilt = math.radians(14.0)  # auricle axis inclination (Farkas 1994: ~ 15-20 degrees)
    e_up = math.cos(tilt) * up + math.sin(tilt) * backw
    e_back = math.cos(tilt) * backw - math.sin(tilt) * up
    b_top = float((P[r1, mid] - origin) @ e_up)
    b_bot = float((P[r0, mid] - origin) @ e_up)

    def head_point(a, bb):
        q = origin + a[:, None] * e_back + bb[:, None] * e_up
        o = q - 0.035 * lat
        t = first_exit(o, np.repeat(lat[None], len(q), axis=0), t_max=0.07)
        return o + t[:, None] * lat

    rings = [loop]
    T = EAR_RINGS
    cs = np.array([i / half_l if i <= half_l else (L - i) / half_l for i in range(L)])
    lateral_side = np.array([0 < i < half_l for i in range(L)])
    medial_side = np.array([i > half_l for i in range(L)])
    # attachment line: the slot's centre column, top (c = 0) to bottom (c = 1)
    line = centre_line[::-1] - origin
    cl = np.linspace(0, 1, len(line))
    a_att = np.interp(cs, cl, line @ e_back)
    b_att = np.interp(cs, cl, line @ e_up)
    ra, rb = ear_rim(cs, a_att[0], b_top, a_att[half_l], b_bot)
    for k in range(0, T + 1):
        t = k / T
        a = (1 - t) * a_att + t * ra
        bb = (1 - t) * b_att + t * rb
        surf = head_point(a, bb)
        env = np.sin(math.pi * np.clip(cs, 0, 1)) ** 0.35
        # the auricle stands off the head by ~ 30 degrees about its attachment line
        prot = 0.0065 + 0.58 * np.maximum(a - a_att, 0.0) + 0.15 * np.abs(bb - b_att)
        # the concha: the whole sheet dips towards the head behind the attachment
        prot = prot - 0.0042 * math.exp(-((t - 0.32) / 0.17) ** 2) * np.exp(
            -((cs - 0.58) / 0.25) ** 2)
        h = 0.0028 * np.sqrt(max(0.0, 1.0 - t ** 4)) * env
        concha = 0.0036 * math.exp(-((t - 0.38) / 0.2) ** 2) * np.exp(-((cs - 0.6) / 0.22) ** 2) * env
        helix = 0.0034 * math.exp(-((t - 0.87) / 0.085) ** 2) * env
        antihelix = 0.0024 * math.exp(-((t - 0.62) / 0.08) ** 2) * env
        off = np.where(lateral_side, h - concha + helix + antihelix,
                       np.where(medial_side, -h, 0.0))
        pts = surf + (prot + off)[:, None] * lat
        if k == 0:
            formula0 = pts
            continue
        fade = max(0.0, 1.0 - t / 0.12) ** 2
        pts = pts + (base - formula0) * fade
        ring = []
        for i in range(L):
            ii = min(i, L - i) if k == T else i
            ring.append(b.add(("e", side, k, ii), pts[i]))
        rings.append(ring)
    first = len(b.faces)
    for k in range(T):
        for i in range(L):
            i1 = (i + 1) % L
            ids = [rings[k][i], rings[k][i1], rings[k + 1][i1], rings[k + 1][i]]
            uvs = []
            for (ii, kk) in ((i, k), (i1, k), (i1, k + 1), (i, k + 1)):
                cc = ii / half_l if ii <= half_l else (L - ii) / half_l
                u0 = (0.33 if side > 0 else 0.60) + (0.0 if ii <= half_l else 0.13)
                uvs.append((u0 + 0.12 * kk / T, 0.02 + 0.26 * (1 - cc)))
            b.face(ids, uvs)
    orient_like_neighbours(b, first, loop)
    return rings


# ---------------------------------------------------------------------------------
# Template data: vertex groups and feature points
# ---------------------------------------------------------------------------------
def vertex_normals(V, faces):
    N = np.zeros_like(V)
    for ids in faces:
        p = V[ids]
        nrm = np.zeros(3)
        for i in range(len(ids)):  # Newell's method: area weighted polygon normal
            a, c = p[i], p[(i + 1) % len(ids)]
            nrm += np.cross(a, c)
        N[ids] += nrm
    return N / np.maximum(np.linalg.norm(N, axis=1, keepdims=True), 1e-15)


LID_GROUPS = ("upper_eyelid_left", "upper_eyelid_right", "lower_eyelid_left",
              "lower_eyelid_right")


def vertex_groups(b, info, V):
    n = N_COLUMNS
    half = n // 2
    groups = {g: set() for g in ("face", "scalp", "ears", "neck", "upper_lip", "lower_lip",
                                 "eyelids", "eye_socket", "mouth_bag") + LID_GROUPS}
    e0, e1 = EYE_SEAM
    mc = MOUTH_CORNER
    for vid, key in enumerate(b.keys):
        kind = key[0]
        if kind == "e":
            groups["ears"].add(vid)
            continue
        if kind == "b":
            i = key[2]
            L = BAG_LOOP
            lower = key[1] < BAG_RINGS and i > L // 2
            groups["lower_lip" if lower else "upper_lip"].add(vid)
            groups["face"].add(vid)
            groups["mouth_bag"].add(vid)  # inside the mouth: no scanner sees it
            continue
        if kind == "sl":
            groups["lower_lip"].add(vid)
            groups["face"].add(vid)
            continue
        if kind == "el":
            groups["lower_eyelid_" + ("left" if key[1] > 0 else "right")].add(vid)
            groups["eyelids"].add(vid)
            groups["face"].add(vid)
            continue
        if kind == "es":
            groups["eye_socket"].add(vid)
            continue
        p = V[vid]
        theta = math.atan2(p[0], p[2])
        y_j = -0.0825 - 0.0225 * math.cos(theta)
        if kind == "c":
            groups["scalp"].add(vid)
            continue
        r, j = key[1], key[2]
        js = j - n if j > half else j
        if p[1] < y_j + 0.004:
            groups["neck"].add(vid)
            continue
        hairline = Y_NASION + FOREHEAD_HEIGHT - 0.035 * smoothstep(0.3, 1.3, abs(theta))
        if abs(theta) < math.radians(84) and p[1] < hairline:
            groups["face"].add(vid)
        else:
            groups["scalp"].add(vid)
        if abs(js) <= mc and ROW_MOUTH <= r <= ROW_MOUTH + 3:
            groups["upper_lip"].add(vid)
        if abs(js) < mc and ROW_MOUTH - 3 <= r < ROW_MOUTH:
            groups["lower_lip"].add(vid)
        ring = max(max(abs(abs(js) - 0.5 * (e0 + e1)) - 0.5 * (e1 - e0), 0), abs(r - ROW_EYE))
        if ring <= 3 and js != 0:
            groups["eyelids"].add(vid)
            lid = "upper" if r >= ROW_EYE else "lower"
            groups["%s_eyelid_%s" % (lid, "left" if js > 0 else "right")].add(vid)
    return {g: sorted(int(i) for i in v) for g, v in groups.items()}


# (name, key, iBUG-68 index or None, binding rule). Rules on the subject's left (x > 0)
# or on the midline; every *_left point has a *_right mirror generated from it.
#   ("grid", row, column)      a grid vertex
#   ("slit", +1|-1, column)    an upper (+1) or lower (-1) inner lip vertex
#   ("lid", +1|-1, column)     an upper (+1) or lower (-1) lid margin vertex
#   ("front", x, y)            nearest front-facing face vertex in the front view
#   ("near", x, y, z)          nearest surface vertex (grid, cap) in 3D
#   ("mid_max_z", y0, y1)      most forward midline vertex with y0 < y < y1
#   ("mid_min_z", y0, y1)      deepest midline vertex with y0 < y < y1
#   ("mid_y", y)               front midline vertex nearest to height y
#   ("ear", what)              ear vertex: "top", "bottom", "back", "root"
R_E, R_M = ROW_EYE, ROW_MOUTH
E_MID = (EYE_SEAM[0] + EYE_SEAM[1]) // 2           # lid centre column
E_IN = EYE_SEAM[0] + (EYE_SEAM[1] - EYE_SEAM[0]) // 4  # inner and outer lid quarter columns
E_OUT = EYE_SEAM[1] - (EYE_SEAM[1] - EYE_SEAM[0]) // 4
# the margin columns nearest a third of the way from either canthus, where iBUG-68 puts its
# two points on each lid
E_THIRD_IN = EYE_SEAM[0] + int(round((EYE_SEAM[1] - EYE_SEAM[0]) / 3.0))
E_THIRD_OUT = EYE_SEAM[1] - int(round((EYE_SEAM[1] - EYE_SEAM[0]) / 3.0))
POINTS = [
    # key points (20)
    ("eye_outer_corner_left", True, 45, ("grid", R_E, EYE_SEAM[1])),
    ("eye_inner_corner_left", True, 42, ("grid", R_E, EYE_SEAM[0])),
    ("nasion", True, 27, ("mid_min_z", Y_EYE, Y_NASION + 0.012)),
    ("nose_tip", True, 30, ("mid_max_z", -0.025, 0.0)),
    ("nose_wing_left", True, 35, ("front", 0.0150, -0.0215)),
    ("mouth_corner_left", True, 54, ("grid", R_M, MOUTH_CORNER)),
    ("upper_lip_center", True, 51, ("mid_max_z", Y_MOUTH, Y_MOUTH + 0.009)),
    ("lower_lip_center", True, 57, ("mid_max_z", Y_MOUTH - 0.012, Y_MOUTH)),
    ("chin", True, 8, ("near", 0.0, Y_MENTON + 0.003, 0.082)),
    ("jaw_angle_left", True, 13, ("near", 0.057, -0.052, 0.030)),
    ("brow_middle_left", True, 24, ("front", 0.032, Y_EYE + 0.021)),
    ("forehead_center", True, None, ("mid_y", Y_NASION + 0.035)),
    ("ear_top_left", True, None, ("ear", "top")),
    # non-key points with an iBUG-68 equivalent
    ("jaw_contour_1_left", False, 16, ("near", 0.067, 0.012, 0.040)),
    ("jaw_contour_2_left", False, 15, ("near", 0.066, -0.008, 0.040)),
    ("jaw_contour_3_left", False, 14, ("near", 0.063, -0.029, 0.037)),
    ("jaw_contour_5_left", False, 12, ("near", 0.051, -0.066, 0.038)),
    ("jaw_contour_6_left", False, 11, ("near", 0.041, -0.079, 0.054)),
    ("jaw_contour_7_left", False, 10, ("near", 0.029, -0.088, 0.067)),
    ("jaw_contour_8_left", False, 9, ("near", 0.015, -0.094, 0.077)),
    ("brow_inner_left", False, 22, ("front", 0.013, Y_EYE + 0.016)),
    ("brow_inner_mid_left", False, 23, ("front", 0.022, Y_EYE + 0.020)),
    ("brow_outer_mid_left", False, 25, ("front", 0.042, Y_EYE + 0.020)),
    ("brow_outer_left", False, 26, ("front", 0.051, Y_EYE + 0.015)),
    ("upper_lid_inner_left", False, 43, ("lid", 1, E_THIRD_IN)),
    ("upper_lid_outer_left", False, 44, ("lid", 1, E_THIRD_OUT)),
    ("lower_lid_outer_left", False, 46, ("lid", -1, E_THIRD_OUT)),
    ("lower_lid_inner_left", False, 47, ("lid", -1, E_THIRD_IN)),
    ("nose_bridge_upper", False, 28, ("mid_y", Y_NASION - 0.012)),
    ("nose_bridge_lower", False, 29, ("mid_y", Y_NASION - 0.025)),
    ("subnasale", False, 33, ("near", 0.0, Y_SUBNASALE, 0.092)),
    ("nostril_left", False, 34, ("near", 0.0075, -0.0215, 0.096)),
    ("upper_lip_left", False, 52, ("front", 0.0075, Y_MOUTH + 0.0045)),
    ("upper_lip_outer_left", False, 53, ("front", 0.0170, Y_MOUTH + 0.0030)),
    ("lower_lip_outer_left", False, 55, ("front", 0.0170, Y_MOUTH - 0.0045)),
    ("lower_lip_left", False, 56, ("front", 0.0075, Y_MOUTH - 0.0065)),
    ("inner_lip_upper_center", False, 62, ("slit", 1, 0)),
    ("inner_lip_lower_center", False, 66, ("slit", -1, 0)),
    ("inner_lip_upper_left", False, 63, ("slit", 1, MOUTH_CORNER // 2)),
    ("inner_lip_lower_left", False, 65, ("slit", -1, MOUTH_CORNER // 2)),
    ("inner_lip_corner_left", False, 64, ("slit", 1, MOUTH_CORNER - 1)),
    # non-key points without an iBUG-68 equivalent
    ("lower_lid_crease_inner_left", False, None, ("grid", R_E - 3, E_IN)),
    ("lower_lid_crease_left", False, None, ("grid", R_E - 3, E_MID)),
    ("lower_lid_crease_outer_left", False, None, ("grid", R_E - 3, E_OUT)),
    ("upper_lid_crease_left", False, None, ("grid", R_E + 3, E_MID)),
    ("infraorbital_left", False, None, ("front", 0.031, Y_EYE - 0.017)),
    ("lateral_orbital_rim_left", False, None, ("front", 0.053, Y_EYE + 0.002)),
    ("forehead_left", False, None, ("front", 0.030, Y_NASION + 0.035)),
    ("forehead_top", False, None, ("mid_y", Y_NASION + FOREHEAD_HEIGHT)),
    ("glabella", False, None, ("mid_y", Y_NASION + 0.011)),
    ("temple_left", False, None, ("near", 0.062, Y_EYE + 0.022, 0.055)),
    ("nose_side_upper_left", False, None, ("front", 0.0075, Y_NASION - 0.012)),
    ("nose_side_lower_left", False, None, ("front", 0.0105, -0.0035)),
    ("alar_crest_left", False, None, ("front", 0.0160, -0.0135)),
    ("nose_tip_side_left", False, None, ("front", 0.0060, -0.0100)),
    ("columella", False, None, ("near", 0.0, -0.0215, 0.099)),
    ("cheekbone_left", False, None, ("near", 0.058, 0.000, 0.058)),
    ("cheek_center_left", False, None, ("front", 0.040, -0.022)),
    ("cheek_lower_left", False, None, ("front", 0.043, -0.048)),
    ("nasolabial_upper_left", False, None, ("front", 0.020, -0.022)),
    ("nasolabial_lower_left", False, None, ("front", 0.031, -0.052)),
    ("philtrum_left", False, None, ("front", 0.0045, Y_SUBNASALE - 0.010)),
    ("philtrum_center", False, None, ("mid_y", Y_SUBNASALE - 0.011)),
    ("labiomental", False, None, ("mid_min_z", Y_MOUTH - 0.024, Y_MOUTH - 0.010)),
    ("pogonion", False, None, ("mid_max_z", Y_MENTON + 0.006, Y_MOUTH - 0.022)),
    ("chin_left", False, None, ("front", 0.018, Y_MENTON + 0.014)),
    ("submental", False, None, ("near", 0.0, -0.101, 0.058)),
    ("ear_bottom_left", False, None, ("ear", "bottom")),
    ("ear_back_left", False, None, ("ear", "back")),
    ("ear_root_left", False, None, ("ear", "root")),
    ("tragus_left", False, None, ("near", 0.074, -0.002, 0.010)),
    ("neck_front", False, None, ("near", 0.0, -0.135, 0.06)),
    ("neck_left", False, None, ("near", 0.06, -0.135, -0.01)),
    ("nape", False, None, ("near", 0.0, -0.07, -0.09)),
]
REGISTRATION = ["eye_outer_corner_left", "eye_inner_corner_left", "eye_inner_corner_right",
                "eye_outer_corner_right", "nose_tip", "nose_wing_left", "nose_wing_right",
                "mouth_corner_left", "mouth_corner_right"]
# Key points without an iBUG-51 (points 17-67) equivalent and the key points whose
# template configuration estimates them when a landmark file lacks them.
ESTIMATE_FROM = {
    "chin": ["mouth_corner_left", "mouth_corner_right", "lower_lip_center", "nose_tip",
             "eye_inner_corner_left", "eye_inner_corner_right"],
    "jaw_angle_left": ["eye_outer_corner_left", "mouth_corner_left", "nose_tip",
                       "eye_outer_corner_right"],
    "jaw_angle_right": ["eye_outer_corner_right", "mouth_corner_right", "nose_tip",
                        "eye_outer_corner_left"],
    "forehead_center": ["brow_middle_left", "brow_middle_right", "nasion", "nose_tip"],
    "ear_top_left": ["eye_outer_corner_left", "brow_middle_left", "nose_tip",
                     "eye_outer_corner_right"],
    "ear_top_right": ["eye_outer_corner_right", "brow_middle_right", "nose_tip",
                      "eye_outer_corner_left"],
}


def mirror_name(name):
    if name.endswith("_left"):
        return name[:-5] + "_right"
    if name.endswith("_right"):
        return name[:-6] + "_left"
    return name


IBUG_MIRROR = {}
for _a, _b in [(0, 16), (1, 15), (2, 14), (3, 13), (4, 12), (5, 11), (6, 10), (7, 9),
               (17, 26), (18, 25), (19, 24), (20, 23), (21, 22), (31, 35), (32, 34),
               (36, 45), (37, 44), (38, 43), (39, 42), (40, 47), (41, 46), (48, 54),
               (49, 53), (50, 52), (55, 59), (56, 58), (60, 64), (61, 63), (65, 67)]:
    IBUG_MIRROR[_a] = _b
    IBUG_MIRROR[_b] = _a


def bind_points(b, info, V, N, groups):
    n = N_COLUMNS
    grid_id, lower_id, mirror = info["grid_id"], info["lower_id"], info["mirror"]
    face = np.array(sorted(set(groups["face"]) - set(groups["upper_lip"]) -
                           set(groups["lower_lip"]) | set(
        v for v in groups["upper_lip"] + groups["lower_lip"] if b.keys[v][0] == "g"
        and b.keys[v][1] != ROW_MOUTH)))
    surface = np.array([i for i, k in enumerate(b.keys) if k[0] in ("g", "c")])
    midline = np.array([i for i in surface if V[i, 0] == 0.0 and V[i, 2] > 0.0])
    ear_l = [i for i, k in enumerate(b.keys) if k[0] == "e" and k[1] == 1]
    ear_rings = info["ears"][1]

    def rule_vertex(rule):
        kind = rule[0]
        if kind == "grid":
            return int(grid_id[rule[1], rule[2] % n])
        if kind == "slit":
            j = rule[2]
            return int(grid_id[ROW_MOUTH, j % n] if rule[1] > 0 else lower_id[j])
        if kind == "lid":
            j = rule[2]
            return int(grid_id[ROW_EYE, j % n] if rule[1] > 0 else info["eye_lower_id"][j])
        if kind == "front":
            cand = face[(N[face, 2] > 0.25) & (V[face, 0] >= 0)]
            cand = np.array([c for c in cand if c not in used])
            d = (V[cand, 0] - rule[1]) ** 2 + (V[cand, 1] - rule[2]) ** 2
            return int(cand[np.argmin(d)])
        if kind == "near":
            cand = np.array([c for c in surface if c not in used])
            d = ((V[cand] - np.array(rule[1:4])) ** 2).sum(1)
            return int(cand[np.argmin(d)])
        if kind in ("mid_max_z", "mid_min_z"):
            sel = midline[(V[midline, 1] > rule[1]) & (V[midline, 1] < rule[2])]
            sel = np.array([c for c in sel[V[sel, 2] > 0.05] if c not in used])
            zz = V[sel, 2]
            return int(sel[np.argmax(zz) if kind == "mid_max_z" else np.argmin(zz)])
        if kind == "mid_y":
            sel = np.array([c for c in midline[V[midline, 2] > 0.05] if c not in used])
            return int(sel[np.argmin(np.abs(V[sel, 1] - rule[1]))])
        if kind == "ear":
            e = np.array(ear_l)
            if rule[1] == "top":
                return int(e[np.argmax(V[e, 1])])
            if rule[1] == "bottom":
                return int(e[np.argmin(V[e, 1])])
            if rule[1] == "back":
                return int(e[np.argmin(V[e, 2])])
            if rule[1] == "root":
                return int(ear_rings[0][0])
        raise ValueError(rule)

    points = []
    used = set()  # points bound by a nearest-vertex rule never share a vertex
    for name, key, ibug, rule in POINTS:
        v = rule_vertex(rule)
        used.update((v, int(mirror[v])))
        if name.endswith("_left"):
            points.append((name, key, ibug, v))
            points.append((mirror_name(name), key, IBUG_MIRROR.get(ibug) if ibug is not None
                           else None, int(mirror[v])))
        else:
            points.append((name, key, ibug, v))
    if len({p[3] for p in points}) != len(points):
        raise RuntimeError("two feature points are bound to the same vertex")
    return points


def choose_drivers(pos, names, keys, view):
    """Two key points driving a non-key point in a view (thesis eq. 3.2)."""
    axes = (0, 1) if view == "front" else (2, 1)
    out = {}
    key_names = [nm for nm in names if keys[nm]]
    for nm in names:
        if keys[nm] or nm.endswith("_right"):
            continue
        p = pos[nm][list(axes)]
        cands = key_names
        if view == "side":
            cands = [k for k in key_names if not k.endswith("_right")]
        dist = sorted((float(np.linalg.norm(pos[k][list(axes)] - p)), k) for k in cands)
        best = None
        for i in range(len(dist)):
            for j in range(i + 1, len(dist)):
                a, c = dist[i][1], dist[j][1]
                if np.linalg.norm(pos[a][list(axes)] - pos[c][list(axes)]) < 0.015:
                    continue
                score = dist[i][0] + dist[j][0]
                if best is None or score < best[0] - 1e-12:
                    best = (score, a, c)
        out[nm] = [best[1], best[2]]
        if nm.endswith("_left"):
            out[mirror_name(nm)] = [mirror_name(best[1]), mirror_name(best[2])]
    return out


# ---------------------------------------------------------------------------------
# Lip contours, lip frames and lip regions (thesis 3.6.1-3.6.3), computed by the native core
# ---------------------------------------------------------------------------------
ADDON_DIR = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                         "addon", "head_recon")
# Four feature points on the cheeks and the jaw around the mouth; the contour search window
# is their bounding box in cylindrical coordinates (u = atan2(x, z), v = y).
LIP_WINDOW_FROM = ["cheek_center_left", "cheek_center_right", "jaw_contour_7_left",
                   "jaw_contour_7_right"]
# Frames of the lip masks, as feature-point names, each from the left mouth corner to the
# right one: the upper frame passes over the upper lip to below the nose, the lower frame
# under the lower lip through the chin groove.
LIP_FRAMES = {
    "upper": ["mouth_corner_left", "nasolabial_upper_left", "nose_wing_left", "subnasale",
              "nose_wing_right", "nasolabial_upper_right", "mouth_corner_right"],
    "lower": ["mouth_corner_left", "nasolabial_lower_left", "labiomental",
              "nasolabial_lower_right", "mouth_corner_right"],
}
LIP_MIN_AGREEMENT = 0.95  # fraction of a lip group's front vertices its mask must label
LIP_MAX_REACH = 0.015     # a labelled vertex is at most this far from its lip group (m);
                          # the upper lip's skin reaches up to the nose (sn-sto 21 mm)


def native_module():
    """The compiled head_recon core from addon/head_recon; exits with a message if absent."""
    if ADDON_DIR not in sys.path:
        sys.path.insert(0, ADDON_DIR)
    try:
        import _native
    except ImportError as exc:
        sys.exit("build_generic_head: cannot import the native module from %s (%s); "
                 "build the native core first: bash scripts/setup.sh" % (ADDON_DIR, exc))
    return _native


def cylindrical(P):
    """Thesis eq. 3.4: (u, v) = (atan2(x, z), y) of #P by 3 points."""
    P = np.asarray(P, float)
    return np.column_stack([np.arctan2(P[:, 0], P[:, 2]), P[:, 1]])


def lip_window(points):
    """Bounding box in (u, v) of the LIP_WINDOW_FROM feature points (name -> position),
    rounded to 7 decimals as stored."""
    uv = cylindrical([points[nm] for nm in LIP_WINDOW_FROM])
    box = {"u_min": uv[:, 0].min(), "u_max": uv[:, 0].max(), "v_min": uv[:, 1].min(),
           "v_max": uv[:, 1].max()}
    return {k: round(float(x), 7) for k, x in box.items()}


def lip_mask_ids(contours, frame_ids):
    """Vertex ids of the upper and lower masks, both counter-clockwise in (u, v) seen from
    the front: upper = upper contour by increasing x + upper frame; lower = the reverse of
    (lower contour by increasing x + lower frame)."""
    upper = list(contours["upper_lip"]) + list(frame_ids["upper"])
    lower = (list(contours["lower_lip"]) + list(frame_ids["lower"]))[::-1]
    return upper, lower


def simple_polygon(uv):
    """True when the closed polygon uv (#K by 2) has distinct corners and no two edges
    that are not neighbours touch or cross."""
    k = len(uv)
    if len({(round(a, 12), round(c, 12)) for a, c in uv}) != k:
        return False

    def orient(p, q, r):
        return (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])

    for i in range(k):
        a, b = uv[i], uv[(i + 1) % k]
        for j in range(i + 1, k):
            if j == i or (j + 1) % k == i or j == (i + 1) % k:
                continue
            c, d = uv[j], uv[(j + 1) % k]
            d1, d2 = orient(a, b, c), orient(a, b, d)
            d3, d4 = orient(c, d, a), orient(c, d, b)
            if d1 * d2 <= 0 and d3 * d4 <= 0:
                return False
    return True


def signed_area(uv):
    u, v = uv[:, 0], uv[:, 1]
    return 0.5 * float((u * np.roll(v, -1) - np.roll(u, -1) * v).sum())


def front_visible(native, V, F, ids):
    """The ids whose ray towards +z (the front view) leaves the mesh without a hit."""
    ids = np.asarray(ids, int)
    surface = native.ScanSurface(V, F)
    dirs = np.tile([0.0, 0.0, 1.0], (len(ids), 1))
    hits = surface.cast_rays(V[ids], dirs, t_min=1e-6)
    return ids[~np.asarray(hits.hit, bool)]


def lip_labels(raw, contours, frame_ids, elsewhere, upper, lower):
    """Region labels resolved on the masks' boundaries, where the crossing rule is
    ambiguous: frame points belong to neither lip, contour vertices to their own lip."""
    labels = np.array(raw, copy=True)
    labels[sorted({i for ids in frame_ids.values() for i in ids})] = elsewhere
    labels[contours["upper_lip"]] = upper
    labels[contours["lower_lip"]] = lower
    return labels


def lip_data(native, V, F, N, groups, vertex_of, mirror):
    """lip_contours, lip_frames and lip_regions of the template and a check report; raises
    RuntimeError when the contours are not symmetric or the masks miss the lip groups."""
    points = {nm: V[v] for nm, v in vertex_of.items()}
    window = lip_window(points)
    found = native.find_lip_contours(V, F, native.LipContourOptions(**window))
    contours = {"upper_lip": [int(i) for i in found.upper], "lower_lip": [int(i) for i in found.lower]}
    for name, ids in contours.items():
        if [int(mirror[i]) for i in ids] != ids[::-1]:
            raise RuntimeError("the %s contour is not mirror symmetric" % name)
        if not set(ids) <= set(groups[name]):
            raise RuntimeError("%s contour vertices outside the %s group" % (name, name))
    frame_ids = {k: [vertex_of[nm] for nm in names] for k, names in LIP_FRAMES.items()}
    mask_upper, mask_lower = lip_mask_ids(contours, frame_ids)
    for name, ids in (("upper", mask_upper), ("lower", mask_lower)):
        uv = cylindrical(V[ids])
        if not simple_polygon(uv) or signed_area(uv) <= 0.0:
            raise RuntimeError("the %s lip mask is not a simple counter-clockwise polygon" % name)
    UP, LO, ELSE = native.REGION_UPPER_LIP, native.REGION_LOWER_LIP, native.REGION_ELSEWHERE
    raw = np.asarray(native.regions_from_polygons(V, V[mask_lower], V[mask_upper]))
    labels = lip_labels(raw, contours, frame_ids, ELSE, UP, LO)
    if (labels[mirror] != labels).any():
        raise RuntimeError("the lip regions are not mirror symmetric")
    # what the front view shows of each lip: visible towards +z, not a frame point, and not
    # the inside of the mouth seen through the slit (the polygon between the contours)
    corners = (frame_ids["upper"][0], frame_ids["upper"][-1])
    slit = contours["upper_lip"] + [corners[0]] + contours["lower_lip"][::-1] + [corners[1]]
    in_slit = np.asarray(native.regions_from_polygons(V, V[slit], V[slit])) == LO
    in_slit[contours["upper_lip"] + contours["lower_lip"]] = False
    frame_set = {i for ids in frame_ids.values() for i in ids}
    report = {}
    for name, label, other in (("upper_lip", UP, LO), ("lower_lip", LO, UP)):
        group = np.asarray(groups[name])
        front = front_visible(native, V, F, group[N[group, 2] > 0.0])
        front = np.array([i for i in front if not in_slit[i] and i not in frame_set])
        agree = float((labels[front] == label).mean())
        crossed = int((labels[front] == other).sum())
        lab = np.nonzero(labels == label)[0]
        reach = np.sqrt(((V[lab, None, :] - V[None, group, :]) ** 2).sum(-1).min(axis=1))
        far = int((reach > LIP_MAX_REACH).sum())
        report[name] = (agree, crossed, len(front), len(lab), float(reach.max()))
        if agree < LIP_MIN_AGREEMENT or crossed or far:
            raise RuntimeError(
                "the %s mask does not match the %s group: %.1f%% of %d front vertices "
                "labelled, %d labelled as the other lip, %d labelled vertices farther than "
                "%.0f mm from the group" % (name, name, 100 * agree, len(front), crossed, far,
                                            LIP_MAX_REACH * 1e3))
    lip_contours = dict(contours, window=window, window_from=list(LIP_WINDOW_FROM))
    lip_regions = {"upper_lip": [int(i) for i in np.nonzero(labels == UP)[0]],
                   "lower_lip": [int(i) for i in np.nonzero(labels == LO)[0]]}
    return lip_contours, {k: list(v) for k, v in LIP_FRAMES.items()}, lip_regions, report


def lid_data(info, V, groups, mirror):
    """lid_margins and lid_regions of the template; raises RuntimeError when a margin is not
    mirror symmetric, leaves its lid's group, or the upper margin is not above the lower."""
    n = N_COLUMNS
    e0, e1 = EYE_SEAM
    grid_id, lower_id = info["grid_id"], info["eye_lower_id"]
    # the canthal row outside the slits (the canthi and beyond) belongs to neither lid
    canthal = {int(v) for v in grid_id[ROW_EYE] if v >= 0}
    margins, regions = {}, {}
    for side, name in ((1, "left"), (-1, "right")):
        cols = [side * c for c in range(e0 + 1, e1)]
        pairs = sorted(((int(grid_id[ROW_EYE, c % n]), int(lower_id[c])) for c in cols),
                       key=lambda ul: V[ul[0], 0])
        for up, lo in pairs:
            if V[up, 1] <= V[lo, 1] + 0.001:
                raise RuntimeError("the %s eye's lid margins are not apart" % name)
        margins[name] = {"upper_lid": [u for u, _ in pairs], "lower_lid": [l for _, l in pairs]}
        for lid in ("upper", "lower"):
            ids = margins[name][lid + "_lid"]
            if not set(ids) <= set(groups["%s_eyelid_%s" % (lid, name)]):
                raise RuntimeError("%s lid margin of the %s eye outside its group" % (lid, name))
        regions[name] = {
            "upper_lid": sorted((set(groups["upper_eyelid_" + name]) - canthal) |
                                set(margins[name]["upper_lid"])),
            "lower_lid": list(groups["lower_eyelid_" + name])}
    for key, lists in (("margins", margins), ("regions", regions)):
        for lid in ("upper_lid", "lower_lid"):
            left = sorted(int(mirror[i]) for i in lists["left"][lid])
            if left != sorted(lists["right"][lid]):
                raise RuntimeError("the lid %s are not mirror symmetric" % key)
    for lid in ("upper_lid", "lower_lid"):
        if [int(mirror[i]) for i in margins["left"][lid]] != margins["right"][lid][::-1]:
            raise RuntimeError("the %s margins are not mirror symmetric" % lid)
    return margins, regions


def template_json(b, info, V, faces, native):
    N = vertex_normals(V, faces)
    groups = vertex_groups(b, info, V)
    pts = bind_points(b, info, V, N, groups)
    names = [p[0] for p in pts]
    keys = {p[0]: p[1] for p in pts}
    pos = {p[0]: V[p[3]] for p in pts}
    drivers = {view: choose_drivers(pos, names, keys, view) for view in ("front", "side")}
    region_of = {}
    for g in ("eyelids", "upper_lip", "lower_lip", "ears", "neck", "scalp", "face"):
        for v in groups[g]:
            region_of.setdefault(v, g)
    fps = []
    for idx, (name, key, ibug, v) in enumerate(pts):
        side = "left" if name.endswith("_left") else "right" if name.endswith("_right") else "mid"
        rec = {
            "index": idx, "name": name, "key": key, "vertex": v,
            "position": [round(float(c), 7) for c in V[v]], "side": side,
            "mirror": mirror_name(name), "ibug68": ibug,
            "ibug51": ibug is not None and ibug >= 17,
            "region": region_of.get(v, "face"),
            "drivers": None if key else {"front": drivers["front"][name],
                                         "side": drivers["side"][name]},
        }
        if key:
            rec["estimate_from"] = ESTIMATE_FROM.get(name)
        fps.append(rec)
    # back-of-head points: the back midline column, same x as forehead_center
    back_col = N_COLUMNS // 2
    fc = pos["forehead_center"]
    rows = [r for r in range(N_ROWS) if info["grid_id"][r, back_col] >= 0
            and -0.045 <= V[info["grid_id"][r, back_col], 1] <= 0.120]
    pick = [rows[int(round(i * (len(rows) - 1) / 9))] for i in range(10)][::-1]
    back = []
    for i, r in enumerate(pick):
        v = int(info["grid_id"][r, back_col])
        back.append({"index": i, "name": "back_of_head_%d" % i, "vertex": v,
                     "position": [round(float(c), 7) for c in V[v]],
                     "reference": "forehead_center",
                     "height_above_reference": round(float(V[v, 1] - fc[1]), 7)})
    n_quads = sum(1 for f in faces if len(f) == 4)
    n_tris = sum(1 for f in faces if len(f) == 3)
    boundary = neck_boundary(faces)
    F = np.array([list(f) + [-1] * (4 - len(f)) for f in faces], dtype=np.int32)
    lip_contours, lip_frames, lip_regions, report = lip_data(
        native, V, F, N, groups, {p[0]: p[3] for p in pts}, info["mirror"])
    lid_margins, lid_regions = lid_data(info, V, groups, info["mirror"])
    for name, (agree, crossed, n_front, n_lab, reach) in sorted(report.items()):
        print("%s mask: labels %.1f%% of the group's %d front vertices, %d as the other lip; "
              "%d vertices labelled, farthest %.1f mm from the group"
              % (name, 100 * agree, n_front, crossed, n_lab, reach * 1e3))
    return {
        "format": "head_recon.template",
        "version": 1,
        "units": "m",
        "axes": {"up": "+y", "front": "+z", "left": "+x",
                 "left_means": "the subject's own left", "handedness": "right"},
        "mesh": "generic_head.obj",
        "counts": {"vertices": int(len(V)), "faces": len(faces), "quads": n_quads,
                   "triangles": n_tris, "triangles_equivalent": 2 * n_quads + n_tris,
                   "feature_points": len(fps), "key_points": sum(1 for f in fps if f["key"]),
                   "registration_landmarks": len(REGISTRATION),
                   "back_of_head_points": len(back)},
        "open_boundaries": {"neck": boundary},
        "vertex_groups": groups,
        "feature_points": fps,
        "registration_landmarks": REGISTRATION,
        "back_of_head_points": back,
        "mirror_pairs": sorted([f["name"], f["mirror"]] for f in fps
                               if f["side"] == "left"),
        "vertex_mirror": [int(m) for m in info["mirror"]],
        "ibug68": {str(f["ibug68"]): f["name"] for f in sorted(
            (f for f in fps if f["ibug68"] is not None), key=lambda f: f["ibug68"])},
        "lip_contours": lip_contours,
        "lip_frames": lip_frames,
        "lip_regions": lip_regions,
        "lid_margins": lid_margins,
        "lid_regions": lid_regions,
        "grid": {"columns": N_COLUMNS, "rows": N_ROWS, "mouth_row": ROW_MOUTH,
                 "eye_row": ROW_EYE},
    }


def dump_json(obj, depth=0):
    """JSON text with sorted keys; objects nested up to two levels are expanded, lists of
    records are one record a line, lists of numbers stay on one line."""
    pad = " " * (depth + 1)
    if isinstance(obj, dict) and depth < 2:
        items = [pad + json.dumps(k) + ": " + dump_json(obj[k], depth + 1) for k in sorted(obj)]
        return "{\n" + ",\n".join(items) + "\n" + " " * depth + "}"
    if isinstance(obj, list) and obj and isinstance(obj[0], (dict, list)) and depth < 2:
        items = [pad + json.dumps(v, sort_keys=True) for v in obj]
        return "[\n" + ",\n".join(items) + "\n" + " " * depth + "]"
    return json.dumps(obj, sort_keys=True)


def neck_boundary(faces):
    """Vertex ids of the single open boundary loop, in order."""
    count = {}
    for ids in faces:
        for i in range(len(ids)):
            e = (ids[i], ids[(i + 1) % len(ids)])
            count[e] = count.get(e, 0) + 1
    nxt = {}
    for (a, c) in count:
        if (c, a) not in count:
            nxt[a] = c
    if not nxt:
        return []
    start = min(nxt)
    loop = [int(start)]
    while nxt[loop[-1]] != start:
        loop.append(int(nxt[loop[-1]]))
    if len(loop) != len(nxt):
        raise RuntimeError("more than one open boundary")
    return loop


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out-dir", default=os.path.dirname(os.path.abspath(__file__)))
    args = ap.parse_args()
    native = native_module()
    b, info = build()
    # the template is computed on the coordinates exactly as the OBJ stores them
    V = np.array([[float("%.7f" % c) for c in p] for p in b.pos])
    faces = [ids for ids, _ in b.faces]
    template = template_json(b, info, V, faces, native)
    write_obj(os.path.join(args.out_dir, "generic_head.obj"), b)
    with open(os.path.join(args.out_dir, "generic_head.json"), "w", newline="\n") as fh:
        fh.write(dump_json(template) + "\n")
    c = template["counts"]
    print("generic head: %d vertices, %d faces (%d quads, %d triangles), %d feature points"
          % (c["vertices"], c["faces"], c["quads"], c["triangles"], c["feature_points"]))


def write_obj(path, b):
    V = np.asarray(b.pos)
    uv_index = {}
    uvs = []
    lines = ["# head_recon generic head (generated by build_generic_head.py; do not edit)",
             "# units: metres; +y up; face towards +z; +x is the subject's left"]
    for p in V:
        lines.append("v %.7f %.7f %.7f" % tuple(p))
    flines = []
    for ids, fuv in b.faces:
        ts = []
        for uv in fuv:
            key = (round(uv[0], 7), round(uv[1], 7))
            if key not in uv_index:
                uv_index[key] = len(uvs)
                uvs.append(key)
            ts.append(uv_index[key])
        flines.append("f " + " ".join("%d/%d" % (i + 1, t + 1) for i, t in zip(ids, ts)))
    for uv in uvs:
        lines.append("vt %.7f %.7f" % uv)
    lines.extend(flines)
    with open(path, "w", newline="\n") as fh:
        fh.write("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
