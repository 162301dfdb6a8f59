"""Single-rod reference scenes: the post-buckled pinned elastica and the tip-loaded cantilever.

Closed forms (``docs/theory/rods.md#elastica-closed-forms``), first mode of a rod of length ``L`` and stiffness ``B``
with torque-free (pinned) ends under an end load ``F``, modulus ``k = sin(theta0/2)``
(``theta0``: end slope): ``L sqrt(F/B) = 2 K(k)``, chord ``d = L (2 E(k)/K(k) - 1)``,
amplitude ``a = k L / K(k)`` (``K``, ``E``: complete elliptic integrals of modulus ``k``;
scipy's ``ellipk(m)`` takes ``m = k^2``). Euler load ``pi^2 B / L^2``.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from jaxdeploy import _validate as V
from jaxdeploy.rods.continuum import elastica_closed_form
from jaxdeploy.rods.planar.discrete import Model, assemble
from jaxdeploy.rods.planar.scene import Element, PointLoad, Scene, Supply, Support
from jaxdeploy.rods.planar.solve import solve
from jaxdeploy.rods.core.stiffness import ConstantStiffness

__all__ = ["pinned_elastica_scene", "pinned_elastica", "solve_pinned_elastica", 
           "cantilever_scene", "chord_amplitude"]


def pinned_elastica_scene(force, length=1.0, stiffness=1.0) -> Scene:
    """Rod on the x axis from (0, 0): pinned at s = 0, roller (sliding along x) at s = L,
    compressive end force ``force`` (N) along -x at s = L."""
    V.positive("length", length)
    V.positive("stiffness", stiffness)
    V.nonnegative("force", force)
    return Scene(
        elements=[Element("rod", length, "p", ConstantStiffness(stiffness))],
        supplies=[Supply("p", 0.0)],
        supports=[Support("pin", "pinned", "rod", 0.0, (0.0, 0.0)),
                  Support("roller", "roller", "rod", 1.0, (length, 0.0), 0.0)],
        loads=[PointLoad("end", "rod", 1.0, jnp.stack([-jnp.asarray(force, float), jnp.zeros(())]))],
    )


def pinned_elastica(n_segments=100, *, force=None, end_slope=None, length=1.0, stiffness=1.0):
    """``(model, guess)`` for the post-buckled pinned elastica with ``n_segments`` segments.

    Give either the end ``force`` (N) or the ``end_slope`` (rad; the force then follows from
    the closed form). The guess is the first buckling mode ``theta(s) = theta0 cos(pi s/L)``
    with ``theta0 = 2 asin(k)``, ``k`` from the small-amplitude asymptotics
    ``F/F_c = 1 + k^2/2`` (capped at 0.9): it selects the upward-bulging branch.
    """
    if (force is None) == (end_slope is None):
        raise ValueError("give exactly one of force or end_slope")
    if force is None:
        force = elastica_closed_form(stiffness, length, end_slope=end_slope).force
    model = assemble(pinned_elastica_scene(force, length, stiffness), n_segments)
    return model, elastica_guess(model)


@eqx.filter_jit
def elastica_guess(model: Model):
    """First-mode initial guess for a model built by :func:`pinned_elastica_scene`."""
    sc = model.scene
    L, B = sc.elements[0].length, sc.elements[0].law(0.0)
    F = -sc.loads[0].force[0]
    k = jnp.sqrt(jnp.clip(2 * (F * L**2 / (jnp.pi**2 * B) - 1), 1e-6, 0.81))
    theta0 = 2 * jnp.arcsin(k)
    n = model.n
    s = (jnp.arange(n, dtype=theta0.dtype) + 0.5) / n
    theta = theta0 * jnp.cos(jnp.pi * s)
    return jnp.concatenate([theta, jnp.zeros((model.n_y - n,), theta.dtype)])


@jax.jit  # one compiled call instead of ~10 eager ops (~1 ms of dispatch per call)
def chord_amplitude(nodes):
    """Largest distance (m) of the nodes (N+1, 2) from the chord through the end nodes.

    NaN-free for a vanishing chord (then the distance from the first node is used)."""
    d = nodes[-1] - nodes[0]
    n2 = jnp.sum(d**2)
    safe = jnp.where(n2 > 0, n2, 1.0)
    u = jnp.where(n2 > 0, d / jnp.sqrt(safe), jnp.zeros_like(d))
    rel = nodes - nodes[0]
    perp = rel[:, 0] * u[1] - rel[:, 1] * u[0]
    dist = jnp.where(n2 > 0, jnp.abs(perp), jnp.sqrt(jnp.sum(rel**2, axis=1) + jnp.finfo(rel.dtype).tiny))
    return jnp.max(dist)


def solve_pinned_elastica(model: Model, guess=None, *, stability=False):
    """Solve the pinned elastica; returns ``(amplitude (m), Equilibrium)``.

    The solve is jitted (compiled once per segment count); ``stability=False`` by default
    (the verdict's eigendecomposition is not needed to read the amplitude)."""
    if guess is None:
        guess = elastica_guess(model)
    eq = solve(model, guess, stability=stability)
    return chord_amplitude(eq.nodes[0]), eq


def cantilever_scene(force, length=1.0, stiffness=1.0, angle=0.0) -> Scene:
    """Rod clamped at (0, 0) with tangent ``angle`` and a dead tip force ``force = (Fx, Fy)`` (N)."""
    return Scene(
        elements=[Element("rod", length, "p", ConstantStiffness(stiffness), angle=angle)],
        supplies=[Supply("p", 0.0)],
        supports=[Support("clamp", "clamped", "rod", 0.0, (0.0, 0.0), angle)],
        loads=[PointLoad("tip", "rod", 1.0, force)],
    )
