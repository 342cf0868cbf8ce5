"""Area-law features of ellipse pairs and ellipse-wall contacts in closed form.

The rows are those of ``_area_kernels`` ([touching, S, px, py, gx, gy], see there for the
law and its derivation), from the crossings of ``_ellipse_kernels._crossings_trig`` (the
quartic of the depth kernels) instead of the outline trees: 10-20x cheaper than the
generic kernels on ellipses (benchmarks/area_features.py). Each arc of an ellipse
between consecutive crossings (ordered by the pseudo-angle of its circle parameter) is
inside the other ellipse when its parameter midpoint is; its segment area is
(a b / 2)(dt - sin dt) with dt = atan2 of the end parameters' cross and dot products
(accurate for small arcs). Walls: the line cuts the ellipse's circle parameter at
t0 -+ g, g = 2 asin(sqrt(delta / 2 R)) with delta the depth past the line along the
wall normal and R the ellipse's support half-width along it (no cancellation).
"""

from __future__ import annotations

import numba
import numpy as np

from ._area_kernels import _add_chord, _resultant_point, _sort_by
from ._ellipse_kernels import _APART, _CHUNK, _CONTAINED, _crossings_trig
from ._shape_layout import _pseudo_angle

_TWO_PI = 2.0 * np.pi


@numba.njit(cache=True, fastmath=False, inline="always")
def _dt_minus_sin(dt):
    """dt - sin(dt) without cancellation for small dt."""
    if dt < 1e-2:
        d2 = dt * dt
        return dt * d2 * (1.0 / 6.0 - d2 * (1.0 / 120.0 - d2 / 5040.0))
    return dt - np.sin(dt)


@numba.njit(cache=True, fastmath=False)
def _ellipse_arcs(n, par, cs, sn, order, a, b, cx, cy, c, s, oa, ob, ocx, ocy, oc, os,
                  qx, qy, is2):  # fmt: skip
    """The arcs of one ellipse (semi-axes a, b, centre (cx, cy), rotation (c, s); O1 the
    origin) inside the other (oa, ob, ...): their sums (S, gx, gy, sum m.u, sum |u|,
    sum |u| mx, sum |u| my) (the chord terms only for particle 2, is2). Crossing k:
    world-local point (qx[k], qy[k]), circle parameter (cs[k], sn[k]) on this ellipse with
    pseudo-angle par[k]; order: scratch. The inside test comes first (dt > pi iff
    sin dt < 0, for the midpoint's side), so only inside arcs pay for atan2."""
    _sort_by(par, n, order)
    area = gx = gy = mu = total = wx_ = wy_ = 0.0
    for k in range(n):
        i, j = order[k], order[(k + 1) % n]
        sin_dt = cs[i] * sn[j] - sn[i] * cs[j]
        cos_dt = cs[i] * cs[j] + sn[i] * sn[j]
        # parameter midpoint: the bisector of the two circle points (flipped past pi)
        mx, my = cs[i] + cs[j], sn[i] + sn[j]
        norm = np.sqrt(mx * mx + my * my)
        if norm < 1e-6:
            mx, my = -sn[i], cs[i]
        else:
            mx, my = mx / norm, my / norm
            if sin_dt < 0.0:
                mx, my = -mx, -my
        ex, ey = a * mx, b * my
        wx, wy = cx + c * ex - s * ey - ocx, cy + s * ex + c * ey - ocy
        u, v = (oc * wx + os * wy) / oa, (-os * wx + oc * wy) / ob
        if u * u + v * v >= 1.0:
            continue
        dt = np.arctan2(sin_dt, cos_dt)
        if dt <= 0.0:
            dt += _TWO_PI
        if dt < 1e-2:
            d2 = dt * dt
            diff = dt * d2 * (1.0 / 6.0 - d2 * (1.0 / 120.0 - d2 / 5040.0))
        else:
            diff = dt - sin_dt
        ax, ay, bx, by = qx[i], qy[i], qx[j], qy[j]
        area += 0.5 * a * b * diff + 0.5 * (ax * by - ay * bx)
        if is2:
            gx, gy, mu, total, wx_, wy_ = _add_chord((gx, gy, mu, total, wx_, wy_), ax, ay, bx, by)
    return area, gx, gy, mu, total, wx_, wy_


@numba.njit(cache=True, fastmath=False)
def _pair_area(a1, b1, x1, y1, c1, s1, a2, b2, x2, y2, c2, s2, scratch, order, row):
    """Area row of one ellipse pair (world semi-axes, centres, cos and sin of the angles)
    into row (6,); scratch (8, 4), order (4,) int64."""
    for k in range(6):
        row[k] = 0.0
    dx, dy = x2 - x1, y2 - y1
    reach = max(a1, b1) + max(a2, b2)
    if dx * dx + dy * dy >= reach * reach:
        return
    status, n, xs, ys, cts, sts = _crossings_trig(a1, b1, x1, y1, c1, s1, a2, b2, x2, y2, c2, s2)
    if status == _APART:
        return
    if status == _CONTAINED:  # S = the smaller area, G = 0: no force
        row[1] = np.pi * min(a1 * b1, a2 * b2)
        return
    qx, qy = scratch[0], scratch[1]
    par1, cos1, sin1 = scratch[2], scratch[3], scratch[4]
    par2, cos2, sin2 = scratch[5], scratch[6], scratch[7]
    for k in range(n):
        qx[k], qy[k] = xs[k] - x1, ys[k] - y1
        cos1[k], sin1[k] = cts[k], sts[k]
        par1[k] = _pseudo_angle(cts[k], sts[k])
        rx, ry = qx[k] - dx, qy[k] - dy
        u, v = (c2 * rx + s2 * ry) / a2, (-s2 * rx + c2 * ry) / b2
        r = np.sqrt(u * u + v * v)
        cos2[k], sin2[k] = u / r, v / r
        par2[k] = _pseudo_angle(u, v)
    area1 = _ellipse_arcs(n, par1, cos1, sin1, order, a1, b1, 0.0, 0.0, c1, s1, a2, b2, dx, dy,
                          c2, s2, qx, qy, False)[0]  # fmt: skip
    area2, gx, gy, mu, total, wx, wy = _ellipse_arcs(
        n, par2, cos2, sin2, order, a2, b2, dx, dy, c2, s2, a1, b1, 0.0, 0.0, c1, s1, qx, qy, True
    )
    area = area1 + area2
    glen = np.sqrt(gx * gx + gy * gy)
    if not (area > 0.0 and glen > 0.0):
        return
    px, py = _resultant_point(mu, total, wx, wy, gx, gy, glen)
    row[0] = 1.0
    row[1] = area
    row[2] = x1 + px
    row[3] = y1 + py
    row[4], row[5] = gx, gy


@numba.njit(cache=True, fastmath=False)
def _pair_area_rows(semi1, semi2, size1, pose1, size2, pose2, out, start, stop):
    scratch = np.empty((8, 4))
    order = np.empty(4, dtype=np.int64)
    for i in range(start, stop):
        reach = max(semi1[0], semi1[1]) * size1[i] + max(semi2[0], semi2[1]) * size2[i]
        dx, dy = pose2[i, 0] - pose1[i, 0], pose2[i, 1] - pose1[i, 1]
        if dx * dx + dy * dy >= reach * reach:  # apart: no trigonometry
            for k in range(6):
                out[i, k] = 0.0
            continue
        t1, t2 = pose1[i, 2], pose2[i, 2]
        _pair_area(
            semi1[0] * size1[i], semi1[1] * size1[i], pose1[i, 0], pose1[i, 1],
            np.cos(t1), np.sin(t1),
            semi2[0] * size2[i], semi2[1] * size2[i], pose2[i, 0], pose2[i, 1],
            np.cos(t2), np.sin(t2), scratch, order, out[i],
        )  # fmt: skip


@numba.njit(parallel=True, cache=True, fastmath=False)
def _pair_area_parallel(semi1, semi2, size1, pose1, size2, pose2, out):
    n = out.shape[0]
    for ch in numba.prange((n + _CHUNK - 1) // _CHUNK):
        stop = min(n, (ch + 1) * _CHUNK)
        _pair_area_rows(semi1, semi2, size1, pose1, size2, pose2, out, ch * _CHUNK, stop)


@numba.njit(cache=True, fastmath=False)
def _wall_area(a, b, x, y, c, s, wx, wy, d_o, row):
    """Area row of one ellipse (world semi-axes, centre, cos and sin of its angle) and the
    wall line p.(wx, wy) = d_o on the side away from its centre, into row (6,)."""
    for k in range(6):
        row[k] = 0.0
    fc = x * wx + y * wy - d_o
    if abs(fc) >= max(a, b):
        return
    side = 1.0 if fc >= 0.0 else -1.0
    nx, ny = side * wx, side * wy  # wall normal toward the particle
    # the deepest point is at circle parameter t0 along -n: e(t) . u, u = S R^T (-n)
    ux, uy = a * -(c * nx + s * ny), b * -(-s * nx + c * ny)
    half = np.sqrt(ux * ux + uy * uy)  # support half-width along n
    depth = half - abs(fc)
    if depth <= 0.0:
        return
    ct0, st0 = ux / half, uy / half
    g = 2.0 * np.arcsin(min(np.sqrt(depth / (2.0 * half)), 1.0))
    cg, sg = np.cos(g), np.sin(g)
    # chord: p(t0 +- g); midpoint O + R S (cos t0 cos g, sin t0 cos g), length 2 sin g |R S e'|
    ex, ey = a * ct0 * cg, b * st0 * cg
    tx, ty = -a * st0, b * ct0
    length = 2.0 * sg * np.sqrt(tx * tx + ty * ty)
    row[0] = 1.0
    row[1] = 0.5 * a * b * _dt_minus_sin(2.0 * g)
    row[2] = x + c * ex - s * ey
    row[3] = y + s * ex + c * ey
    row[4], row[5] = length * nx, length * ny


@numba.njit(cache=True, fastmath=False)
def _wall_area_rows(semi, size, pose, wall, out, start, stop):
    for i in range(start, stop):
        th = pose[i, 2]
        _wall_area(semi[0] * size[i], semi[1] * size[i], pose[i, 0], pose[i, 1],
                   np.cos(th), np.sin(th), np.sin(wall[i, 0]), -np.cos(wall[i, 0]),
                   wall[i, 1], out[i])  # fmt: skip


@numba.njit(parallel=True, cache=True, fastmath=False)
def _wall_area_parallel(semi, size, pose, wall, out):
    n = out.shape[0]
    for ch in numba.prange((n + _CHUNK - 1) // _CHUNK):
        _wall_area_rows(semi, size, pose, wall, out, ch * _CHUNK, min(n, (ch + 1) * _CHUNK))


def ellipse_pair_area(semi1, semi2, size1, pose1, size2, pose2, out, threads: bool) -> None:
    """Area rows of n ellipse pairs into out (n, 6); semi (2,) template semi-axes."""
    if threads:
        _pair_area_parallel(semi1, semi2, size1, pose1, size2, pose2, out)
    else:
        _pair_area_rows(semi1, semi2, size1, pose1, size2, pose2, out, 0, len(size1))


def ellipse_wall_area(semi, size, pose, wall, out, threads: bool) -> None:
    """Area rows of n ellipse-wall cases into out (n, 6); wall (n, 2) = [alpha, d_o]."""
    if threads:
        _wall_area_parallel(semi, size, pose, wall, out)
    else:
        _wall_area_rows(semi, size, pose, wall, out, 0, len(size))
