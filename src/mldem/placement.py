"""Initial particle placement: centroidal Voronoi positions and overlap removal.

Experiment 3 of the paper places 500 ellipses at the generators of a
centroidal Voronoi tessellation (CVT) of the 1 m x 3 m box. ``cvt_positions``
computes it with Lloyd iterations on :class:`scipy.spatial.Voronoi`; the box
boundary is handled by mirroring the generators across the four box edges, so
that the Voronoi cell of each original generator is exactly its cell clipped
to the box. ``resolve_initial_overlaps`` then redraws the rotation of
particles that overlap (our reading, PAPER_NOTES.md) until none remain.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import Voronoi, cKDTree

from .engine.walls import line_parameters
from .errors import InputError
from .shapes import Shape


@dataclass(frozen=True)
class CVTResult:
    """Outcome of Lloyd iterations.

    positions (n, 2) m: final generators; energy (k,) m^4: CVT energy
    sum_i int_{cell i} |x - z_i|^2 dA before each of the k iterations and after
    the last; max_shift (k-1,) m: largest generator displacement per iteration;
    converged: whether max_shift fell below the tolerance.
    """

    positions: np.ndarray
    energy: np.ndarray
    max_shift: np.ndarray
    converged: bool


def _check_box(box) -> tuple[float, float, float, float]:
    try:
        x0, y0, x1, y1 = (float(v) for v in box)
    except (TypeError, ValueError):
        raise InputError(f"box must be (x0, y0, x1, y1), got {box!r}") from None
    if not (np.isfinite([x0, y0, x1, y1]).all() and x1 > x0 and y1 > y0):
        raise InputError(f"box must be finite with x1 > x0 and y1 > y0, got {box!r}")
    return x0, y0, x1, y1


def _mirrored(points: np.ndarray, box: tuple[float, float, float, float]) -> np.ndarray:
    """Points (n, 2) followed by their mirror images across the 4 box edges (5n, 2)."""
    x0, y0, x1, y1 = box
    x, y = points[:, 0], points[:, 1]
    images = [
        points,
        np.column_stack([2 * x0 - x, y]),
        np.column_stack([2 * x1 - x, y]),
        np.column_stack([x, 2 * y0 - y]),
        np.column_stack([x, 2 * y1 - y]),
    ]
    return np.concatenate(images)


def voronoi_cells(points: np.ndarray, box) -> list[np.ndarray]:
    """Voronoi cells (each (m, 2), anticlockwise) of ``points`` (n, 2) clipped to ``box``."""
    box = _check_box(box)
    vor = Voronoi(_mirrored(points, box))
    cells = []
    for i in range(len(points)):
        region = vor.regions[vor.point_region[i]]
        if -1 in region or len(region) < 3:  # cannot happen for points inside the box
            raise InputError(f"point {i} at {points[i]} has an unbounded cell; is it inside box?")
        verts = vor.vertices[region]
        centre = verts.mean(axis=0)  # cells are convex: order by polar angle
        order = np.argsort(np.arctan2(verts[:, 1] - centre[1], verts[:, 0] - centre[0]))
        cells.append(verts[order])
    return cells


def _lloyd_step(points: np.ndarray, box) -> tuple[np.ndarray, float]:
    """Centroids of the clipped cells (n, 2) and the CVT energy of ``points`` (vectorised)."""
    vor = Voronoi(_mirrored(points, box))
    regions = [vor.regions[r] for r in vor.point_region[: len(points)]]
    if any(-1 in r or len(r) < 3 for r in regions):
        raise InputError("a generator has an unbounded Voronoi cell; are all inside the box?")
    counts = np.array([len(r) for r in regions])
    cell = np.repeat(np.arange(len(points)), counts)
    verts = vor.vertices[np.concatenate(regions)]
    mean = np.column_stack([np.bincount(cell, verts[:, k]) for k in (0, 1)]) / counts[:, None]
    # order each convex cell's vertices by polar angle about the mean, cell by cell
    rel = verts - mean[cell]
    order = np.lexsort((np.arctan2(rel[:, 1], rel[:, 0]), cell))
    v = verts[order] - points[cell]  # coordinates relative to the generator
    start = np.concatenate([[0], np.cumsum(counts)[:-1]])
    nxt = np.arange(len(v)) + 1
    nxt[start + counts - 1] = start  # wrap around within each cell
    x, y, xn, yn = v[:, 0], v[:, 1], v[nxt, 0], v[nxt, 1]
    cross = x * yn - xn * y
    area = 0.5 * np.bincount(cell, cross)
    cx = np.bincount(cell, (x + xn) * cross) / (6.0 * area)
    cy = np.bincount(cell, (y + yn) * cross) / (6.0 * area)
    # int |x - z|^2 dA about the generator z (polar moment of the polygon, shoelace)
    polar = np.bincount(cell, (x * x + x * xn + xn * xn + y * y + y * yn + yn * yn) * cross) / 12
    return points + np.column_stack([cx, cy]), float(polar.sum())


def lloyd_cvt(
    n: int,
    box=(0.0, 0.0, 1.0, 3.0),
    rng: np.random.Generator | None = None,
    iterations: int = 100,
    tol: float = 1e-4,
    initial: np.ndarray | None = None,
) -> CVTResult:
    """Lloyd iterations towards a CVT of ``n`` generators in ``box`` = (x0, y0, x1, y1) m.

    Starts from ``initial`` (n, 2) or uniform random points drawn from ``rng``.
    Stops after ``iterations`` steps or when the largest displacement is below
    ``tol`` times the mean spacing sqrt(box area / n).
    """
    box = _check_box(box)
    if int(n) != n or n < 1:
        raise InputError(f"n (number of generators) must be a positive integer, got {n!r}")
    if int(iterations) != iterations or iterations < 0:
        raise InputError(f"iterations must be a non-negative integer, got {iterations!r}")
    n = int(n)
    x0, y0, x1, y1 = box
    if initial is None:
        if rng is None:
            raise InputError("rng (numpy.random.Generator) is required when initial is None")
        pts = np.column_stack([rng.uniform(x0, x1, n), rng.uniform(y0, y1, n)])
    else:
        pts = np.array(initial, dtype=float)
        inside = (pts[:, 0] > x0) & (pts[:, 0] < x1) & (pts[:, 1] > y0) & (pts[:, 1] < y1)
        if pts.shape != (n, 2) or not inside.all():
            raise InputError(f"initial must be ({n}, 2) points strictly inside box {box}")
    spacing = np.sqrt((x1 - x0) * (y1 - y0) / n)
    energies, shifts = [], []
    converged = False
    for _ in range(int(iterations)):
        centroids, energy = _lloyd_step(pts, box)
        energies.append(energy)
        shift = float(np.max(np.hypot(*(centroids - pts).T)))
        shifts.append(shift)
        pts = centroids
        if shift < tol * spacing:
            converged = True
            break
    energies.append(_lloyd_step(pts, box)[1])
    return CVTResult(pts, np.array(energies), np.array(shifts), converged)


def cvt_positions(
    n: int,
    box=(0.0, 0.0, 1.0, 3.0),
    rng: np.random.Generator | None = None,
    iterations: int = 100,
    tol: float = 1e-4,
) -> np.ndarray:
    """Generators (n, 2) m of a centroidal Voronoi tessellation of ``box`` (Lloyd iterations)."""
    return lloyd_cvt(n, box, rng, iterations, tol).positions


def box_walls(box) -> list[tuple[float, float]]:
    """(alpha, d_o) of the four walls bottom, right, top, left of ``box`` = (x0, y0, x1, y1)."""
    x0, y0, x1, y1 = _check_box(box)
    corners = [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]
    return [line_parameters(corners[i], corners[(i + 1) % 4]) for i in range(4)]


def _validate_particles(sizes, positions, angles) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    s = np.asarray(sizes, dtype=float).ravel()
    p = np.asarray(positions, dtype=float)
    a = np.asarray(angles, dtype=float).ravel()
    n = len(s)
    if p.shape != (n, 2) or a.shape != (n,):
        raise InputError(
            f"positions must be ({n}, 2) and angles ({n},) to match sizes, "
            f"got {p.shape} and {a.shape}"
        )
    if not (np.isfinite(s).all() and np.isfinite(p).all() and np.isfinite(a).all()):
        raise InputError("sizes, positions and angles must be finite")
    if n and s.min() <= 0:
        raise InputError(f"sizes must be positive, got min {s.min()!r}")
    return s, p, a


def bounding_circle_pairs(bounding_radius: np.ndarray, positions: np.ndarray) -> np.ndarray:
    """Pairs (k, 2), i < j, whose bounding circles (radii (n,) m) intersect; cKDTree search."""
    if len(positions) < 2:
        return np.zeros((0, 2), dtype=np.int64)
    tree = cKDTree(positions)
    pairs = tree.query_pairs(2.0 * float(bounding_radius.max()), output_type="ndarray")
    if len(pairs) == 0:
        return np.zeros((0, 2), dtype=np.int64)
    i, j = pairs[:, 0], pairs[:, 1]
    d = np.hypot(*(positions[i] - positions[j]).T)
    keep = d < bounding_radius[i] + bounding_radius[j]
    out = np.sort(pairs[keep], axis=1)
    return out[np.lexsort((out[:, 1], out[:, 0]))].astype(np.int64)


def find_overlaps(
    shape: Shape,
    sizes,
    positions,
    angles,
    resolver,
    walls=(),
) -> np.ndarray:
    """Overlapping pairs (k, 2) of particles of one ``shape``.

    sizes (n,) m, positions (n, 2) m, angles (n,) rad. ``resolver`` is any
    object with the batch ``particle_particle`` / ``particle_wall`` methods
    (GeometricResolver, NetworkResolver). ``walls`` is a sequence of
    (alpha, d_o) lines; a particle crossing wall w gives the row (i, -1 - w),
    as in the engine's ContactSnapshot. Candidate pairs come from bounding
    circles (cKDTree), then the resolver decides.
    """
    s, p, a = _validate_particles(sizes, positions, angles)
    radius = shape.bounding_radius * s
    cand = bounding_circle_pairs(radius, p)
    rows = []
    if len(cand):
        i, j = cand[:, 0], cand[:, 1]
        pose = np.column_stack([p, a])
        batch = resolver.particle_particle(s[i], pose[i], s[j], pose[j])
        rows.append(cand[np.asarray(batch.touching, dtype=bool)])
    for w, (alpha, d_o) in enumerate(walls):
        dist = np.abs(p[:, 0] * np.sin(alpha) - p[:, 1] * np.cos(alpha) - d_o)
        near = np.flatnonzero(dist < radius)
        if len(near):
            pose = np.column_stack([p[near], a[near]])
            batch = resolver.particle_wall(s[near], pose, float(alpha), float(d_o))
            hit = near[np.asarray(batch.touching, dtype=bool)]
            rows.append(np.column_stack([hit, np.full(len(hit), -1 - w)]))
    if not rows:
        return np.zeros((0, 2), dtype=np.int64)
    return np.concatenate(rows).astype(np.int64)


@dataclass(frozen=True)
class OverlapReport:
    """What ``resolve_initial_overlaps`` did.

    found: overlapping pairs (particle-particle and particle-wall) at the start;
    removed: found - remaining; remaining: overlapping pairs left at the end;
    redrawn: rotations redrawn in all; rounds: detection rounds run;
    history: overlapping pairs found in each round.
    """

    found: int
    removed: int
    remaining: int
    redrawn: int
    rounds: int
    history: list[int] = field(default_factory=list)


def _particles_to_redraw(overlaps: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """One particle per overlapping pair: a random vertex cover of the overlap graph.

    Pairs are visited in random order; a pair already covered is skipped; a
    wall overlap picks its particle, a particle pair a random member.
    """
    chosen: set[int] = set()
    for k in rng.permutation(len(overlaps)):
        i, j = (int(v) for v in overlaps[k])
        if i in chosen or j in chosen:
            continue
        chosen.add(i if j < 0 or rng.random() < 0.5 else j)
    return np.array(sorted(chosen), dtype=np.int64)


def _best_rotations(
    shape: Shape, s, p, a, idx, resolver, walls, rng, angle_range, tries
) -> np.ndarray:
    """For particles ``idx``, the best of ``tries`` random rotations (fewest overlaps).

    Each trial rotation of particle i is tested against i's bounding-circle
    neighbours (at their current rotations) and the walls, in one resolver batch.
    """
    radius = shape.bounding_radius * s
    trial = rng.uniform(angle_range[0], angle_range[1], (len(idx), tries))
    count = np.zeros((len(idx), tries))
    tree = cKDTree(p)
    rows, cols = [], []
    for k, i in enumerate(idx):
        near = np.array(tree.query_ball_point(p[i], 2.0 * radius.max()), dtype=np.int64)
        near = near[(near != i) & (np.hypot(*(p[near] - p[i]).T) < radius[near] + radius[i])]
        rows.append(np.full(len(near), k))
        cols.append(near)
    k_of, j_of = np.concatenate(rows).astype(np.int64), np.concatenate(cols).astype(np.int64)
    if len(k_of):
        i_of = idx[k_of]
        ii, tt = np.repeat(i_of, tries), np.tile(np.arange(tries), len(i_of))
        jj = np.repeat(j_of, tries)
        pose1 = np.column_stack([p[ii], trial[np.repeat(k_of, tries), tt]])
        pose2 = np.column_stack([p[jj], a[jj]])
        hit = np.asarray(resolver.particle_particle(s[ii], pose1, s[jj], pose2).touching)
        np.add.at(count, (np.repeat(k_of, tries), tt), hit)
    for alpha, d_o in walls:
        dist = np.abs(p[idx, 0] * np.sin(alpha) - p[idx, 1] * np.cos(alpha) - d_o)
        k_near = np.flatnonzero(dist < radius[idx])
        if len(k_near):
            kk = np.repeat(k_near, tries)
            tt = np.tile(np.arange(tries), len(k_near))
            pose = np.column_stack([p[idx[kk]], trial[kk, tt]])
            batch = resolver.particle_wall(s[idx[kk]], pose, float(alpha), float(d_o))
            np.add.at(count, (kk, tt), np.asarray(batch.touching))
    return trial[np.arange(len(idx)), np.argmin(count, axis=1)]


def resolve_initial_overlaps(
    shape: Shape,
    sizes,
    positions,
    angles,
    resolver,
    rng: np.random.Generator,
    walls=(),
    max_rounds: int = 200,
    angle_range: tuple[float, float] = (0.0, np.pi),
    tries: int = 8,
) -> tuple[np.ndarray, OverlapReport]:
    """Remove initial overlaps by redrawing rotations; return new angles (n,) rad and a report.

    Each round detects overlaps with :func:`find_overlaps` and redraws the
    rotation of one particle of each overlapping pair (a random one of the two;
    the particle for a wall overlap): ``tries`` rotations are drawn uniformly in
    ``angle_range`` (rad) and the one with fewest overlaps against the current
    neighbours and walls is kept (``tries=1``: a plain random redraw; note that
    choosing the best of several biases redrawn rotations towards those that
    fit, e.g. parallel to a nearby wall). Positions and sizes never change.
    Stops when no overlap is left or after ``max_rounds`` rounds;
    ``report.remaining`` says whether it succeeded (rotation cannot help a
    particle too close to a corner or to a neighbour).
    """
    s, p, a = _validate_particles(sizes, positions, angles)
    if int(max_rounds) != max_rounds or max_rounds < 1:
        raise InputError(f"max_rounds must be a positive integer, got {max_rounds!r}")
    lo, hi = (float(v) for v in angle_range)
    if int(tries) != tries or tries < 1:
        raise InputError(f"tries must be a positive integer, got {tries!r}")
    if not hi > lo:
        raise InputError(f"angle_range must be (low, high) with high > low, got {angle_range!r}")
    a = a.copy()
    history, redrawn = [], 0
    overlaps = find_overlaps(shape, s, p, a, resolver, walls)
    history.append(len(overlaps))
    rounds = 1
    while len(overlaps) and rounds <= max_rounds:
        idx = _particles_to_redraw(overlaps, rng)
        a[idx] = _best_rotations(shape, s, p, a, idx, resolver, walls, rng, (lo, hi), int(tries))
        redrawn += len(idx)
        overlaps = find_overlaps(shape, s, p, a, resolver, walls)
        history.append(len(overlaps))
        rounds += 1
    found, remaining = history[0], history[-1]
    report = OverlapReport(found, found - remaining, remaining, redrawn, rounds, history)
    return a, report
