"""Greenhill's torsional buckling of a rod with ball-jointed ends under compression and end
torque, located by the stability verdict of the spatial solve, for the torque the energy
represents.

Which torque. The end torque of :class:`jaxdeploy.rods.spatial.Torque3` has the potential
``V = -M . phi``, ``phi`` the Cayley vector of the end edge's rotation from its layout frame.
Its virtual work ``M . dphi`` is that of the moment ``m = M + (theta / 2) x M + O(theta^2)``
for a small rotation ``theta`` of the end (checked below): the moment vector turns by half the
end's rotation, a *semi-tangential* torque (Ziegler, Principles of Structural Stability, 1968;
Argyris, Comput. Methods Appl. Mech. Eng. 32, 85, 1982), conservative. The classical
``(M / 2B)^2 + T / B = (pi / L)^2`` is for an *axial* torque, whose vector stays along the
original axis, which is not conservative and which no energy represents.

Critical value for the semi-tangential torque (our derivation; ``docs/theory/gridshells.md``).
A rod of length ``L`` along ``z``, bending stiffness ``B``, compressed by a dead end load ``T``,
twisted by ``+M`` at the top and ``-M`` at the bottom (both semi-tangential), ends held on the
axis and free to tilt. With ``w = x + i y`` the small transverse displacement, the internal
moment's transverse part is ``i B w'' + M w'`` (bending plus the tilted twisting moment). Moment
balance of the part above ``s``: ``i B w'' + M w' = (M / 2) w'(L) - i T w + (L - s) q`` (``q``:
the top support's transverse reaction), so ``B w'''' - i M w''' + T w'' = 0``, and at both ends
``w = 0`` and ``i B w'' + M w' = (M / 2) w'`` (the end moment's half turn), i.e.
``B w'' - i (M / 2) w' = 0``. With ``w = a + b s + c e^{i k1 s} + d e^{i k2 s}``,
``B k^2 - M k - T = 0``, ``k = kappa +- delta``, ``kappa = M / 2B``,
``delta = sqrt(kappa^2 + T / B)``, the four conditions have a non-trivial solution iff

    (T / B) L delta sin(delta L) = 2 kappa^2 (cos(kappa L) - cos(delta L)).

At ``M = 0`` this is Euler's ``delta L = pi``. (With the axial torque's end condition
``B w'' - i M w' = 0`` the same steps give ``delta L = pi``: the classical formula.) For
``T = pi^2 B / (2 L^2)`` the semi-tangential critical torque is ``M L / B = 3.3907``, the
axial one 4.4429.

Discretisation: the straight state is pre-twisted in the layout (edge frames turned by the
discrete twist that balances ``M`` exactly), so ``phi = 0`` is the equilibrium and the torques
act about it. The discrete critical torque converges to the closed form as ``a h + b h^2``
(measured: 3.5931, 3.4633, 3.4205 at 20, 40, 80 edges; ``b h^2`` dominates there, and the
``a h`` term comes from the torque acting on the end *edge*, whose rotation is the tangent's
half an edge from the end); the extrapolation that removes both terms gives 3.3924 against
3.3907.
"""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxdeploy.rods.spatial import TWIST_RATIO, solve
from jaxdeploy.rods.spatial import greenhill
from jaxdeploy.rods.spatial._frames import cayley, qmul

B, L = 1.0, 1.0
C = TWIST_RATIO * B
T = 0.5 * math.pi**2 * B / L**2


def critical_torque(T, B=B, L=L):
    return greenhill.critical_torque(T, B, L)


def column(M, n):
    """``n`` edges; pinned bottom, roller top (free along z), load ``T``, torques ``-M``, ``+M``."""
    return greenhill.twisted_column(M, T, n, B, L, C)


def stable(M, n):
    """The solve's stability verdict (the reduced-Hessian eigenvalue up to ``DENSE_STABILITY_MAX``
    = 64 reduced unknowns, ``n <= 20``; the inertia of the sparse KKT factorisation above)."""
    eq = solve(column(M, n), linear_solver="sparse", stability=True)
    assert bool(eq.converged) and float(jnp.max(jnp.abs(eq.x))) < 1e-4  # the straight, twisted state
    return bool(eq.stable)


def located(n, lo, hi, iters):
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if stable(mid, n) else (lo, mid)
    return 0.5 * (lo + hi)


def test_the_torque_is_semi_tangential():
    """``V = -M . phi``: the moment ``m`` with ``dV = -m . dw`` for a small extra spatial
    rotation ``dw`` of the frame ``cayley(phi)`` is ``M + phi x M / 2`` to second order."""
    phi = jnp.array([0.01, -0.02, 0.015])
    M = jnp.array([0.3, -0.1, 1.0])

    def gibbs_after(w):
        q = qmul(cayley(w), cayley(phi))
        return 2 * q[1:] / q[0]

    m = jax.jacfwd(gibbs_after)(jnp.zeros(3)).T @ M
    second = 0.2 * float(jnp.sum(phi**2)) * float(jnp.linalg.norm(M))  # O(theta^2) remainder
    np.testing.assert_allclose(np.asarray(m - M), np.asarray(0.5 * jnp.cross(phi, M)), rtol=0, atol=second)
    # and not the axial (m = M) or the follower (m = M + phi x M) torque
    assert float(jnp.linalg.norm(m - M)) > 0.4 * float(jnp.linalg.norm(jnp.cross(phi, M)))


def test_closed_form_limits():
    assert critical_torque(T) == pytest.approx(3.39070338829812, rel=1e-10)
    # M -> 0 as T -> Euler's load; the semi-tangential torque buckles below the axial one
    assert critical_torque(0.999 * math.pi**2) < 0.2
    assert critical_torque(T) < 2 * B * math.sqrt((math.pi / L) ** 2 - T / B)


@pytest.mark.slow
def test_stability_verdict_brackets_the_critical_torque():
    """At 40 edges the discrete critical torque is 2.1 % above the closed form (module docstring):
    the verdict is stable 1 % below it and unstable 3 % above (the axial torque's value is 31 %
    above)."""
    Mc = critical_torque(T)
    assert stable(0.99 * Mc, 40)
    assert not stable(1.03 * Mc, 40)


@pytest.mark.slow
def test_critical_torque_converges_to_the_closed_form():
    Mc = critical_torque(T)
    # (bisection points as measured; within ~1e-4 of the critical torque at 20 edges the residual can
    # stall above the tolerance, two near-zero modes: the spin gauge and the buckling mode)
    est = [located(n, 3.0, 4.5, 14) for n in (20, 40, 80)]
    err = np.asarray(est) - Mc
    assert np.all(err > 0) and np.all(err[1:] < 0.45 * err[:-1]), est  # from above; ratios 0.36, 0.41 (h and h^2 terms)
    rich = (8 * est[2] - 6 * est[1] + est[0]) / 3  # removes the a h and b h^2 terms
    assert abs(rich - Mc) < 2e-3 * Mc, (est, rich, Mc)
