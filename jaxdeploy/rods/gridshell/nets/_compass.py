"""The compass method: a discrete Chebyshev net of step ``a`` on a surface (``docs/theory/gridshells.md#chebyshev-nets``).

Nodes are indexed ``(i, j)`` with the apex at ``(0, 0)``. The generators are the parameter
lines through the apex, sampled at equal *chord* step ``a`` (each sample the point of the line
at distance ``a`` from the previous one: a scalar Newton solve). Every other node is the
intersection on the surface of the two spheres of radius ``a`` centred at its two known
neighbours, on the side away from the cell's fourth corner: in the quadrant ``(si, sj)``,
node ``(i, j)`` from ``(i - si, j)`` and ``(i, j - sj)``, away from ``(i - si, j - sj)``. It is
a two-unknown Newton solve in the parameters ``(u, v)`` (optimistix ``Newton``, started from the
parallelogram guess ``uv_P + uv_Q - uv_D``), vectorised over each anti-diagonal of a
quadrant and over the four quadrants, and scanned (``lax.scan``) from the apex outwards.

Only the nodes inside the domain and their first ring outside it are computed (a node is
solved when both its known neighbours were solved and one of them is inside): the outer ring
locates where each grid line leaves the domain. This assumes the domain is reachable from the
apex by monotone lattice paths in each quadrant (true for the built-in caps); otherwise the
construction says so. Cost: ``4 (M + 1)^2`` two-by-two Newton solves for ``M`` steps from the
apex to the farthest boundary point, in ``2 M - 1`` sequential scan steps.

Failure is never silent: a node whose Newton does not converge (the two spheres do not meet
on the surface), that falls on the wrong side, or whose cell crossing angle drops below
``min_angle`` (the net degenerates; Hazzidakis: a Chebyshev quadrilateral cannot enclose a
total curvature of 2 pi) raises ``ValueError`` naming the node, its position and the angle.
"""

from __future__ import annotations

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx

from jaxdeploy import _validate as V
from jaxdeploy.rods.gridshell.nets._net import ChebyshevNet, assemble_net
from jaxdeploy.rods.gridshell.nets._surfaces import AbstractSurface, levels, points, tangents

__all__ = ["chebyshev_net", "step_for_cells"]

_OK, _NO_INTERSECTION, _WRONG_SIDE = 0, 1, 2


def _tolerances(dtype):
    eps = float(jnp.finfo(dtype).eps)
    return max(1e-14, 32 * eps), max(1e-14, 32 * eps)


def _generator_residual(t, args):
    surface, origin, direction, X0, a = args
    X = surface.point(origin + t * direction)
    return (jnp.sum((X - X0) ** 2) - a * a) / (a * a)


@eqx.filter_jit
def _generator_step(surface, origin, direction, t0, a):
    """Next parameter ``t`` along ``origin + t direction`` at chord distance ``a`` beyond ``t0``."""
    X0 = surface.point(origin + t0 * direction)
    speed = jnp.linalg.norm(jax.jacfwd(lambda t: surface.point(origin + t * direction))(t0))
    guess = t0 + a / jnp.where(speed > 0, speed, 1.0)
    rtol, atol = _tolerances(jnp.result_type(t0))
    sol = optx.root_find(
        _generator_residual, optx.Newton(rtol=rtol, atol=atol), guess,
        args=(surface, origin, direction, X0, a), max_steps=64, throw=False,
    )
    t = sol.value
    ok = (sol.result == optx.RESULTS.successful) & (t > t0) & jnp.isfinite(t)
    return jnp.where(ok, t, t0), ok, surface.level(origin + t * direction)


def _walk_generator(surface, direction, a, max_steps):
    """Samples ``uv`` (n, 2) of one generator from the apex (index 0) to the first sample
    outside the domain (last index)."""
    origin = np.asarray(surface.apex, float)
    d = np.asarray(direction, float)
    ts = [0.0]
    t = np.zeros(())
    for k in range(max_steps):
        t, ok, level = _generator_step(surface, origin, d, t, np.asarray(a, float))
        if not bool(ok):
            raise ValueError(
                f"generator along parameter direction {np.asarray(direction).tolist()} has no point at "
                f"distance step = {a} beyond sample {k} (uv = {(origin + ts[-1] * d).tolist()}): the "
                "surface is not smooth or not single-valued there, or the step is too large"
            )
        ts.append(float(t))
        if float(level) > 0:
            return np.asarray(origin)[None] + np.asarray(ts)[:, None] * np.asarray(d)[None]
    raise ValueError(
        f"generator along {np.asarray(direction).tolist()} stays inside the domain after max_steps = "
        f"{max_steps} steps of {a} m: the boundary level function never becomes positive"
    )


def _compass_residual(uv, args):
    surface, P, Q, a, on, uv0 = args
    X = surface.point(uv)
    r = jnp.stack([jnp.sum((X - P) ** 2), jnp.sum((X - Q) ** 2)]) / (a * a) - 1.0
    return jnp.where(on, r, uv - uv0)


def _compass_node(surface, a, uvP, uvQ, uvD, on):
    """One compass node: ``(uv, code)``; ``code`` is ``_OK`` or the failure reason."""
    P, Q, D = surface.point(uvP), surface.point(uvQ), surface.point(uvD)
    guess = jnp.where(on, uvP + uvQ - uvD, uvP)
    rtol, atol = _tolerances(uvP.dtype)
    sol = optx.root_find(
        _compass_residual, optx.Newton(rtol=rtol, atol=atol), guess,
        args=(surface, P, Q, a, on, guess), max_steps=64, throw=False,
    )
    uv = sol.value
    X = surface.point(uv)
    converged = (sol.result == optx.RESULTS.successful) & jnp.all(jnp.isfinite(uv))
    mid = 0.5 * (P + Q)
    away = jnp.dot(X - mid, mid - D) > 0
    code = jnp.where(converged, jnp.where(away, _OK, _WRONG_SIDE), _NO_INTERSECTION)
    uv = jnp.where(on & converged, uv, guess)
    return uv, jnp.where(on, code, _OK)


@eqx.filter_jit
def _fill_quadrants(surface, a, rows, row_on, cols, col_on):
    """Fill four quadrants at once. ``rows[k, p]``: uv of node ``(si p, 0)`` of quadrant ``k``;
    ``cols[k, q]``: of ``(0, sj q)``; ``*_on``: which of them exist. Returns the quadrant grids
    ``uv (4, M+1, M+1, 2)``, ``on (4, M+1, M+1)`` and failure ``code (4, M+1, M+1)``."""
    M = rows.shape[1] - 1

    def one(row, r_on, col, c_on):
        G = jnp.zeros((M + 1, M + 1, 2), row.dtype).at[:, 0].set(row).at[0, :].set(col)
        on = jnp.zeros((M + 1, M + 1), bool).at[:, 0].set(r_on).at[0, :].set(c_on)
        code = jnp.zeros((M + 1, M + 1), jnp.int32)
        p = jnp.arange(1, M + 1)

        def step(carry, k):
            G, on, code = carry
            q = k - p
            valid = (q >= 1) & (q <= M)
            qc = jnp.clip(q, 1, M)
            uvP, uvQ, uvD = G[p - 1, qc], G[p, qc - 1], G[p - 1, qc - 1]
            inP = jax.vmap(surface.level)(uvP) <= 0
            inQ = jax.vmap(surface.level)(uvQ) <= 0
            act = valid & on[p - 1, qc] & on[p, qc - 1] & (inP | inQ)
            uv, c = jax.vmap(_compass_node, in_axes=(None, None, 0, 0, 0, 0))(surface, a, uvP, uvQ, uvD, act)
            G = G.at[p, qc].set(jnp.where(act[:, None], uv, G[p, qc]))
            on = on.at[p, qc].set(act | on[p, qc])
            code = code.at[p, qc].set(jnp.where(act, c, code[p, qc]))
            return (G, on, code), None

        (G, on, code), _ = jax.lax.scan(step, (G, on, code), jnp.arange(2, 2 * M + 1))
        return G, on, code

    return jax.vmap(one)(rows, row_on, cols, col_on)


_QUADRANTS = ((1, 1), (-1, 1), (-1, -1), (1, -1))


def _check_smooth(surface, uv, where):
    """Eager checks at the parameter points ``uv`` (n, 2): finite point and derivatives, a
    regular parametrisation (``|X_u x X_v| > 0``), and autodiff derivatives that agree with
    central differences over the local spacing (a kink between samples shows up as a jump)."""
    uv = jnp.asarray(uv, float)
    X, J = tangents(surface, uv)
    bad = ~(np.all(np.isfinite(np.asarray(X)), axis=1) & np.all(np.isfinite(np.asarray(J)), axis=(1, 2)))
    if bad.any():
        k = int(np.argmax(bad))
        raise ValueError(
            f"surface is not finite or not differentiable at {where} uv = {np.asarray(uv[k]).tolist()}: "
            "it must be smooth and single-valued over the domain"
        )
    n = np.linalg.norm(np.cross(np.asarray(J[:, :, 0]), np.asarray(J[:, :, 1])), axis=1)
    scale = np.linalg.norm(np.asarray(J[:, :, 0]), axis=1) * np.linalg.norm(np.asarray(J[:, :, 1]), axis=1)
    if np.any(n <= 1e-9 * scale) or np.any(scale == 0):
        k = int(np.argmax((n <= 1e-9 * scale) | (scale == 0)))
        raise ValueError(
            f"surface parametrisation is not regular (X_u x X_v = 0) at {where} uv = {np.asarray(uv[k]).tolist()}"
        )


def _check_kinks(surface, uv_cells, h, tol=0.05):
    """Kink detector at cell centres: the central difference of half-width ``h`` (n, 2) against
    autodiff. A smooth surface's error falls like ``h^2`` (a quarter at ``h / 2``); a kink inside
    the stencil gives an error that does not fall. Flagged: error > ``tol`` (relative) at ``h``
    and still more than half of it at ``h / 2``. A heuristic: a kink that sits between the
    stencils of both widths at every sample escapes it."""
    c = jnp.asarray(uv_cells, float)
    h = jnp.asarray(h, float)
    J = np.asarray(tangents(surface, c)[1])

    def err(k, w):
        e = jnp.zeros_like(c).at[:, k].set(w[:, k])
        fd = np.asarray((points(surface, c + e) - points(surface, c - e)) / (2 * w[:, k : k + 1]))
        ad = J[:, :, k]
        return np.linalg.norm(fd - ad, axis=1) / np.maximum(np.linalg.norm(ad, axis=1), 1e-300)

    for k in range(2):
        e1, e2 = err(k, h), err(k, 0.5 * h)
        bad = ~np.isfinite(e1) | ~np.isfinite(e2) | ((e1 > tol) & (e2 > 0.5 * e1))
        if np.any(bad):
            i = int(np.argmax(bad))
            raise ValueError(
                f"surface is not smooth near uv = {np.asarray(c[i]).tolist()}: its derivative along parameter "
                f"{'uv'[k]} jumps (central difference and autodiff differ by {100 * e1[i]:.1f} %)"
            )


def chebyshev_net(surface: AbstractSurface, step, *, min_angle=math.radians(2.0), max_steps=10000) -> ChebyshevNet:
    """Chebyshev net of edge length ``step`` (m) on ``surface`` by the compass method.

    Parameters
    ----------
    surface: an :class:`~jaxdeploy.rods.gridshell.nets.AbstractSurface` (built-ins: ``hemisphere``,
        ``spherical_cap``, ``ellipsoid_cap``, ``paraboloid``, ``cylinder``).
    step: edge length ``a`` (m), the flat grid's spacing; > 0.
    min_angle: smallest admissible cell angle (rad) inside the domain (default 2 degrees);
        below it the net is declared degenerate.
    max_steps: cap on the generator samples per direction.

    Returns a :class:`ChebyshevNet` (concrete NumPy arrays). Raises ``ValueError`` for bad
    input, a non-smooth surface, or a net that degenerates inside the domain.

    Accuracy: Newton tolerances near machine precision, so edges have length ``step`` to
    about ``1e-16 step`` in float64 and ``1e-7 step`` in float32 (measured: hemisphere,
    R = 0.25 m, N = 4: 1.4e-17 m and 1.8e-8 m). Cost: one compilation per surface type and
    padded quadrant size (multiples of 8 steps), then milliseconds.
    """
    if not isinstance(surface, AbstractSurface):
        raise ValueError(f"surface must be a jaxdeploy.rods.gridshell.nets surface, got {surface!r}")
    V.positive("step", step)
    V.in_range("min_angle", min_angle, 0.0, math.pi / 2, upper_open=True)
    if not isinstance(max_steps, int) or max_steps < 2:
        raise ValueError(f"max_steps must be an int >= 2, got {max_steps!r}")
    a = float(step)
    apex = np.asarray(surface.apex, float)
    _check_smooth(surface, apex[None], "the apex")
    if not float(levels(surface, jnp.asarray(apex[None]))[0]) < 0:
        raise ValueError(f"surface apex uv = {apex.tolist()} must lie inside the domain (level < 0)")
    g1, g2 = (np.asarray(d, float) for d in surface.generators)
    gens = {(k, s): _walk_generator(surface, s * d, a, max_steps) for k, d in ((0, g1), (1, g2)) for s in (1, -1)}
    # pad the quadrant size to a multiple of 8: nets of nearby sizes share one compilation
    # (the padding nodes are inactive and cost one trivial Newton step each)
    M = -(-(max(len(g) for g in gens.values()) - 1) // 8) * 8
    rows = np.zeros((4, M + 1, 2))
    cols = np.zeros((4, M + 1, 2))
    row_on = np.zeros((4, M + 1), bool)
    col_on = np.zeros((4, M + 1), bool)
    for k, (si, sj) in enumerate(_QUADRANTS):
        r, c = gens[(0, si)], gens[(1, sj)]
        rows[k, : len(r)], row_on[k, : len(r)] = r, True
        cols[k, : len(c)], col_on[k, : len(c)] = c, True
        rows[k, len(r) :] = r[-1]
        cols[k, len(c) :] = c[-1]
    G, on, code = (np.asarray(x) for x in _fill_quadrants(surface, jnp.asarray(a), jnp.asarray(rows),
                                                          jnp.asarray(row_on), jnp.asarray(cols), jnp.asarray(col_on)))
    # whole grid, index (i + M, j + M)
    n = 2 * M + 1
    uv = np.zeros((n, n, 2))
    solved = np.zeros((n, n), bool)
    fail = np.zeros((n, n), np.int32)
    for k, (si, sj) in enumerate(_QUADRANTS):
        ii = M + si * np.arange(M + 1)
        jj = M + sj * np.arange(M + 1)
        sub = np.ix_(ii, jj)
        uv[sub] = np.where(on[k][..., None], G[k], uv[sub])
        solved[sub] |= on[k]
        fail[sub] = np.maximum(fail[sub], code[k])
    if np.any(fail):
        i, j = (int(x) - M for x in np.argwhere(fail)[0])
        why = {_NO_INTERSECTION: "the two spheres of radius step around its neighbours do not meet on the surface",
               _WRONG_SIDE: "the compass solution folds back onto the cell (the net degenerates)"}[int(fail[i + M, j + M])]
        raise ValueError(f"Chebyshev net fails at node (i, j) = ({i}, {j}), uv = {uv[i + M, j + M].tolist()}: {why}; "
                         f"reduce step = {a} or the domain")
    _check_smooth(surface, uv[solved], "net node")
    both = solved[:-1, :-1] & solved[1:, :-1] & solved[1:, 1:] & solved[:-1, 1:]
    corners = np.stack([uv[:-1, :-1], uv[1:, :-1], uv[1:, 1:], uv[:-1, 1:]])[:, both]  # (4, nc, 2)
    half = 0.5 * (corners.max(axis=0) - corners.min(axis=0))
    _check_kinks(surface, corners.mean(axis=0), np.maximum(half, 1e-6 * (np.abs(corners).max() + 1.0)))
    return assemble_net(surface, a, uv, solved, M, min_angle)


@eqx.filter_jit
def _speed(surface, origin, direction, t):
    return jax.vmap(lambda s: jnp.linalg.norm(jax.jacfwd(lambda r: surface.point(origin + r * direction))(s)))(t)


def step_for_cells(surface: AbstractSurface, cells, generator: int = 0) -> float:
    """Step ``a = arc length / cells`` (m), the arc length measured along the generator
    ``generator`` (0 or 1) in its positive direction from the apex to the boundary (bisection
    for the boundary crossing, 32-point Gauss-Legendre quadrature of ``|dX/dt|``).

    ``cells`` (int >= 2) is the number of net steps from the apex to the boundary."""
    if not isinstance(surface, AbstractSurface):
        raise ValueError(f"surface must be a jaxdeploy.rods.gridshell.nets surface, got {surface!r}")
    if isinstance(cells, bool) or not isinstance(cells, (int, np.integer)) or cells < 2:
        raise ValueError(f"cells must be an integer >= 2, got {cells!r}")
    if generator not in (0, 1):
        raise ValueError(f"generator must be 0 or 1, got {generator!r}")
    origin = np.asarray(surface.apex, float)
    d = np.asarray(surface.generators[generator], float)
    lo, hi = 0.0, 1.0
    for _ in range(200):  # bracket the boundary: grow until outside
        if float(levels(surface, jnp.asarray((origin + hi * d)[None]))[0]) > 0:
            break
        lo, hi = hi, 2 * hi
    else:
        raise ValueError("generator never leaves the domain: the boundary level never becomes positive")
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        inside = float(levels(surface, jnp.asarray((origin + mid * d)[None]))[0]) <= 0
        lo, hi = (mid, hi) if inside else (lo, mid)
    x, w = np.polynomial.legendre.leggauss(32)
    t = 0.5 * lo * (x + 1)
    arc = 0.5 * lo * float(np.sum(w * np.asarray(_speed(surface, jnp.asarray(origin), jnp.asarray(d), jnp.asarray(t)))))
    if not np.isfinite(arc) or arc <= 0:
        raise ValueError(f"generator arc length is not finite and positive ({arc}): the surface is not smooth")
    return arc / int(cells)
