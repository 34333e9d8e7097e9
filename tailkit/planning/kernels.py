"""Compiled loops of the particle RRT's growth (`tailkit.planning.rrt`): one pass over a batch, no temporaries.

numpy evaluates the growth's formulas as a chain of whole-array operations, each allocating and reading a
(batch x P) or (batch x samples) temporary; these loops compute the same formulas element by element. They are
serial on purpose (numba's parallel layers abort processes forked after them, as the experiments' process
pools do) and release the GIL, so the growth's worker threads run them side by side. The world's geometry is
not repeated here: positions go out, `tailkit.world.World.clearance` comes back in.

Shapes: m candidates, P particles, S path segments, k path samples. Angles in rad, lengths in m.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from tailkit.world import wall_clearance

_SQRT1_2 = math.sqrt(0.5)
_TWO_PI = 2.0 * math.pi


@numba.njit(cache=True, nogil=True)
def _ndtr(x):  # pragma: no cover - compiled
    """The standard normal CDF, Phi(x) = erfc(-x / sqrt 2) / 2 (as scipy.special.ndtr, to rounding).

    0 below -9, where Phi < 1.2e-19: 1 - Phi rounds to 1 there, and a sum of such terms weighted by
    particle weights stays far below the resolution of the likelihoods it enters (most particles lie there,
    many bandwidths from any wall, and skipping erfc halves the cost of weighing them).
    """
    if x < -9.0:
        return 0.0
    return 0.5 * math.erfc(-x * _SQRT1_2)


@numba.njit(cache=True, nogil=True)
def _ndtr_ratio(a, h):  # pragma: no cover - compiled
    """_ndtr(a / h) for h > 0, without dividing where the quotient lies surely below -9 (most particles)."""
    if a < -9.000000001 * h:
        return 0.0
    return _ndtr(a / h)


@numba.njit(cache=True, nogil=True)
def path_clearances(
    poses, cum, turns, lengths, radii, half_width, half_height, spacing, floor, xy, c
):  # pragma: no cover - compiled
    """Positions at k distances evenly spaced from start to end of each path of a `PathBatch`, their clearance
    from the walls, and the path's lower bound on it (`tightest`), (m,) and (m,).

    The compiled `tailkit.paths.PathBatch.sample` (positions only): poses (m, S+1, 3) and cum (m, S+1) are the
    batch's segment start poses and cumulative distances; turns, lengths, radii (m, S) its segments; spacing
    (m,) the distance between samples. Writes the positions to xy (>= m, k, 2) and `tailkit.world.wall_clearance`
    of the arena (half extents in m) to c (>= m, k). The closed form of `tailkit.dubins.advance`, with each
    segment's start heading's sine and cosine computed once rather than at every sample. A path stops at the
    first bound below ``floor``: its bound can only fall further, and the rest of its samples is not needed
    to reject it (-inf: every sample, as the obstacles' clearance needs).
    """
    m, S = turns.shape
    k = xy.shape[1]
    low = np.empty(m)
    at = np.empty(m, np.intp)
    for i in range(m):
        low[i], at[i] = np.inf, 0
        total = cum[i, S]
        seg = -1
        for j in range(k):
            s = total if j == k - 1 else total * (j / (k - 1))
            # The segment holding s: the last whose cumulative start is <= s (zero-length padding skipped).
            nxt = max(seg, 0)
            while nxt < S - 1 and s >= cum[i, nxt + 1]:
                nxt += 1
            if nxt != seg:
                seg = nxt
                x0, y0, th0 = poses[i, seg, 0], poses[i, seg, 1], poses[i, seg, 2]
                s0, c0 = math.sin(th0), math.cos(th0)
                t, rho, back = turns[i, seg], radii[i, seg], lengths[i, seg] < 0.0
            u = s - cum[i, seg]
            u = -u if back else u
            if t != 0.0:
                th1 = th0 + t * u / rho
                x, y = x0 + t * rho * (math.sin(th1) - s0), y0 - t * rho * (math.cos(th1) - c0)
            else:
                x, y = x0 + u * c0, y0 + u * s0
            xy[i, j, 0], xy[i, j, 1] = x, y
            c[i, j] = wall_clearance(x, y, half_width, half_height)
            if j > 0:
                b = 0.5 * (c[i, j - 1] + c[i, j] - spacing[i])
                if b < low[i]:
                    low[i], at[i] = b, j - 1
                    if b < floor:
                        break
    return low, at


@numba.njit(cache=True, nogil=True)
def tightest(c, spacing):  # pragma: no cover - compiled
    """The path's lower bound on clearance between samples and where it is smallest, (m,) and (m,).

    Clearance is 1-Lipschitz along a path: between samples j and j+1, spacing[i] apart, it is at least
    (c_j + c_j+1 - spacing) / 2. c (>= m, k) holds the samples' clearances; m = len(spacing).
    """
    m, k = spacing.shape[0], c.shape[1]
    low = np.empty(m)
    at = np.empty(m, np.intp)
    for i in range(m):
        low[i], at[i] = np.inf, 0
        for j in range(k - 1):
            b = 0.5 * (c[i, j] + c[i, j + 1] - spacing[i])
            if b < low[i]:
                low[i], at[i] = b, j
    return low, at


@numba.njit(cache=True, nogil=True)
def move_particles(particles, near, rows, local, sqrt, prim, phi, sign, target, adjustable, z, out):  # pragma: no cover
    """PROPAGATE (Alg. 3): every particle of a candidate's parent moved by a draw of its primitive's model.

    Args:
        particles: the tree's particles (n, P, 3) float32; near: (m,) each candidate's parent vertex.
        rows: the candidates to move, (r,).
        local: (m, 3) model-frame mean displacement of each candidate's edge; sqrt: (3, 3, 3) a factor S of
            each primitive's model covariance (S S^T = cov), indexed by prim (m,).
        phi, sign: (m,) the edge's drag direction and rotation direction.
        target: (m, 3) the predicted state; with ``adjustable`` each particle's phi is re-aimed at it
            (`tailkit.motion_models.aim`), else every particle uses the edge's phi.
        z: (r, P, 3) standard normal draws, one row a moved candidate.
        out: (>= m, P, 3) float32: row rows[k] receives candidate rows[k]'s particles, heading in [-pi, pi).
    """
    P = z.shape[1]
    for k in range(rows.shape[0]):
        i = rows[k]
        S = sqrt[prim[i]]
        s = sign[i]
        dx0, dy0, dth0 = local[i, 0], local[i, 1], local[i, 2]
        # aim(): phi = bearing to the target - drift; its cosine and sine by the angle difference identities.
        drift = math.atan2(s * dy0, dx0)
        cd, sd = math.cos(drift), math.sin(drift)
        c, sn = math.cos(phi[i]), math.sin(phi[i])
        for j in range(P):
            x = np.float64(particles[near[i], j, 0])
            y = np.float64(particles[near[i], j, 1])
            th = np.float64(particles[near[i], j, 2])
            if adjustable:
                tx, ty = target[i, 0] - x, target[i, 1] - y
                r = math.sqrt(tx * tx + ty * ty)
                if r > 0.0:
                    c, sn = (tx * cd + ty * sd) / r, (ty * cd - tx * sd) / r
                else:  # atan2(0, 0) = 0
                    c, sn = cd, -sd
            z0, z1, z2 = np.float64(z[k, j, 0]), np.float64(z[k, j, 1]), np.float64(z[k, j, 2])
            dx = dx0 + S[0, 0] * z0 + S[0, 1] * z1 + S[0, 2] * z2
            dy = s * (dy0 + S[1, 0] * z0 + S[1, 1] * z1 + S[1, 2] * z2)
            dth = s * (dth0 + S[2, 0] * z0 + S[2, 1] * z1 + S[2, 2] * z2)
            # th in [-pi, pi) and |dth| a few rad: shifts by 2 pi wrap it (as tailkit.angles.wrap_to_pi).
            a = th + dth
            while a >= math.pi:
                a -= _TWO_PI
            while a < -math.pi:
                a += _TWO_PI
            out[i, j, 0] = x + c * dx - sn * dy
            out[i, j, 1] = y + sn * dx + c * dy
            out[i, j, 2] = a


@numba.njit(cache=True, nogil=True)
def _bandwidths(a, b, w, min_bandwidth):  # pragma: no cover - compiled
    """`tailkit.planning.rrt.kernel_bandwidth` of two particle sets a, b (P, >= 2) with the same weights w (P,).

    One loop for both: their sums are independent chains, so the two sets cost little more than one.
    """
    P = w.shape[0]
    wsum = ax = ay = bx = by = 0.0
    for j in range(P):
        wj = np.float64(w[j])
        wsum += wj
        ax += wj * a[j, 0]
        ay += wj * a[j, 1]
        bx += wj * b[j, 0]
        by += wj * b[j, 1]
    ax /= wsum
    ay /= wsum
    bx /= wsum
    by /= wsum
    va = vb = 0.0
    for j in range(P):
        wj = np.float64(w[j])
        ex, ey = a[j, 0] - ax, a[j, 1] - ay
        va += wj * (ex * ex + ey * ey)
        ex, ey = b[j, 0] - bx, b[j, 1] - by
        vb += wj * (ex * ex + ey * ey)
    scale = P ** (-1.0 / 6.0)
    ha = max(math.sqrt(0.5 * va / wsum) * scale, min_bandwidth)
    return ha, max(math.sqrt(0.5 * vb / wsum) * scale, min_bandwidth)


@numba.njit(cache=True, nogil=True)
def weigh_particles(
    particles,
    weights,
    near,
    rows,
    moved,
    radius,
    half_width,
    half_height,
    clearance,
    parent,
    away,
    clear,
    min_bandwidth,
    out_weights,
    out_collision,
    out_good,
):  # pragma: no cover - compiled
    """UPDATE_WEIGHT and UPDATE_COST's collision likelihood (Alg. 3) of the moved candidates, as in
    `tailkit.planning.rrt` (`kernel_bandwidth`, `object_hit_probability`).

    Args:
        particles, weights: the tree's (n, P, 3) and (n, P) float32; near: (m,) each candidate's parent.
        rows: the moved candidates (r,); moved: (>= m, P, 3) float32 their particles (`move_particles`).
        radius: the object's (m); half_width, half_height: the arena's half extents (m): the walls'
            clearance is computed here (`tailkit.world.wall_clearance`).
        clearance: (r, P) the moved particles' `World.clearance` when the world has obstacles, else (0, 0).
        parent: (m, 3) each parent's predicted state; away: (m, 2) unit direction away from the nearest wall
            or obstacle at the robot path's tightest point; clear: (m,) the path's clearance there.
    Writes, at row rows[k]: the new weights to out_weights (>= m, P) (normalized where their total is > 1e-9),
    the collision likelihood to out_collision (>= m,), whether the total was > 1e-9 to out_good (>= m,).
    """
    P = weights.shape[1]
    obstacles = clearance.shape[0] > 0
    for k in range(rows.shape[0]):
        i = rows[k]
        old, w, new = particles[near[i]], weights[near[i]], moved[i]
        h_new, h_old = _bandwidths(new, old, w, min_bandwidth)
        lost = total = risk = 0.0
        for j in range(P):
            x, y = np.float64(new[j, 0]), np.float64(new[j, 1])
            c = wall_clearance(x, y, half_width, half_height)
            if obstacles:
                c = min(c, clearance[k, j])
            hit = _ndtr_ratio(-(c - radius), h_new)
            wj = np.float64(w[j])
            lost += wj * hit
            out_weights[i, j] = wj * (1.0 - hit)
            total += wj * (1.0 - hit)
            # The robot's path moves with the object: an offset towards the obstacle beyond the clearance hits.
            ox, oy = np.float64(old[j, 0]) - parent[i, 0], np.float64(old[j, 1]) - parent[i, 1]
            risk += wj * _ndtr_ratio(-(ox * away[i, 0] + oy * away[i, 1]) - clear[i], h_old)
        out_good[i] = total > 1e-9
        if out_good[i]:
            for j in range(P):
                out_weights[i, j] = np.float64(out_weights[i, j]) / total
        out_collision[i] = min(max(1.0 - (1.0 - lost) * (1.0 - risk), 0.0), 1.0)  # float32 weights round


@numba.njit(cache=True, nogil=True)
def _cell(x, y, x0, y0, h, nx, ny):  # pragma: no cover - compiled
    """Index of the grid cell holding (x, y); points beyond the grid go to its border cells."""
    cx = min(max(int(math.floor((x - x0) / h)), 0), nx - 1)
    cy = min(max(int(math.floor((y - y0) / h)), 0), ny - 1)
    return cx, cy


@numba.njit(cache=True, nogil=True)
def grid_layout(points, count, x0, y0, h, nx, ny):  # pragma: no cover - compiled
    """points[:count] (4-D NEAREST embeddings, (x, y) first) sorted by their cell of a uniform (x, y) grid.

    Cells of side h (m) from the corner (x0, y0), nx by ny. Returns the first sorted point of every cell
    (nx * ny + 1,), the point each sorted row came from (count,) and the sorted points (count, 4): a cell's
    points lie side by side in memory, which is what makes a query fast (scattered points miss the cache).
    """
    cells = np.empty(count, np.intp)
    start = np.zeros(nx * ny + 1, np.intp)
    for i in range(count):
        cx, cy = _cell(points[i, 0], points[i, 1], x0, y0, h, nx, ny)
        cells[i] = cy * nx + cx
        start[cells[i] + 1] += 1
    for c in range(nx * ny):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    order = np.empty(count, np.intp)
    sorted_points = np.empty((count, 4))
    for i in range(count):
        row = fill[cells[i]]
        fill[cells[i]] += 1
        order[row] = i
        for j in range(4):  # element by element: a row view would take and drop a reference
            sorted_points[row, j] = points[i, j]
    return start, order, sorted_points


@numba.njit(cache=True, nogil=True)
def grid_insert(head, nxt, points, begin, end, x0, y0, h, nx, ny):  # pragma: no cover - compiled
    """Link points[begin:end], added since the last `grid_layout`, into per-cell lists.

    head (nx * ny,): the newest such point of each cell (-1: none); nxt: the point linked after each.
    """
    for i in range(begin, end):
        cx, cy = _cell(points[i, 0], points[i, 1], x0, y0, h, nx, ny)
        nxt[i] = head[cy * nx + cx]
        head[cy * nx + cx] = i


@numba.njit(cache=True, nogil=True)
def _rect_gap2(qx, qy, ax, ay, bx, by):  # pragma: no cover - compiled
    """Squared distance from (qx, qy) to the rectangle [ax, bx] x [ay, by] (0 inside)."""
    dx = max(ax - qx, 0.0, qx - bx)
    dy = max(ay - qy, 0.0, qy - by)
    return dx * dx + dy * dy


@numba.njit(cache=True, nogil=True)
def _dist2(p, i, q0, q1, q2, q3):  # pragma: no cover - compiled
    """Squared distance from point p[i] (4-D) to (q0, q1, q2, q3)."""
    d0, d1, d2, d3 = p[i, 0] - q0, p[i, 1] - q1, p[i, 2] - q2, p[i, 3] - q3
    return d0 * d0 + d1 * d1 + d2 * d2 + d3 * d3


@numba.njit(cache=True, nogil=True)
def grid_query(queries, grid):  # pragma: no cover - compiled
    """Index of the point nearest (Euclidean, 4-D) to each query (m, 4) in a grid (`grid_layout`, `grid_insert`).

    grid: (start, order, sorted_points, head, nxt, points, x0, y0, h, nx, ny). Rings of cells round the
    query's cell are searched outward until the cells not yet searched are farther in (x, y) alone than the
    best point found, so the answer is exact. -1 when the grid is empty. One loop with no array-valued calls
    or views inside: each would take and drop references to the arrays (measured: most of a query's time).
    """
    start, order, sorted_points, head, nxt, points, x0, y0, h, nx, ny = grid
    m = queries.shape[0]
    out = np.full(m, -1, np.intp)
    x1, y1 = x0 + nx * h, y0 + ny * h
    # Queries taken in cell order: neighbours search neighbouring cells, which are then still in the cache.
    cells = np.empty(m, np.intp)
    for k in range(m):
        cx, cy = _cell(queries[k, 0], queries[k, 1], x0, y0, h, nx, ny)
        cells[k] = cy * nx + cx
    for k in np.argsort(cells):
        q0, q1, q2, q3 = queries[k, 0], queries[k, 1], queries[k, 2], queries[k, 3]
        cx, cy = cells[k] % nx, cells[k] // nx
        best, arg = np.inf, -1
        r = 0
        while True:
            # Ring r: the cells at Chebyshev distance r from (cx, cy), within the grid, row by row.
            for iy in range(max(cy - r, 0), min(cy + r, ny - 1) + 1):
                edge = iy == cy - r or iy == cy + r
                for ix in range(max(cx - r, 0), min(cx + r, nx - 1) + 1):
                    if not edge and ix != cx - r and ix != cx + r:
                        continue
                    if _rect_gap2(q0, q1, x0 + ix * h, y0 + iy * h, x0 + (ix + 1) * h, y0 + (iy + 1) * h) >= best:
                        continue
                    c = iy * nx + ix
                    for row in range(start[c], start[c + 1]):
                        d = _dist2(sorted_points, row, q0, q1, q2, q3)
                        if d < best:
                            best, arg = d, order[row]
                    i = head[c]
                    while i >= 0:
                        d = _dist2(points, i, q0, q1, q2, q3)
                        if d < best:
                            best, arg = d, i
                        i = nxt[i]
            # Squared (x, y) distance from the query to the cells not searched yet: the grid beyond each side.
            gap = np.inf
            if cx - r > 0:
                gap = min(gap, _rect_gap2(q0, q1, x0, y0, x0 + (cx - r) * h, y1))
            if cx + r < nx - 1:
                gap = min(gap, _rect_gap2(q0, q1, x0 + (cx + r + 1) * h, y0, x1, y1))
            if cy - r > 0:
                gap = min(gap, _rect_gap2(q0, q1, x0, y0, x1, y0 + (cy - r) * h))
            if cy + r < ny - 1:
                gap = min(gap, _rect_gap2(q0, q1, x0, y0 + (cy + r + 1) * h, x1, y1))
            if gap >= best:  # also when every cell has been searched (gap = inf)
                break
            r += 1
        out[k] = arg
    return out
