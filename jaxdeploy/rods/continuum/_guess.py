"""Default initial guess for a network: every element straight, forces and moments from statics.

Angles: a root starts at its imposed angle (else 0); a child at its parent's end angle plus
``joint_angle`` (for a pinned joint ``joint_angle`` only seeds this guess). Positions follow from
straight elements. The start force of element ``e`` is the resultant of the known loads on its
subtree, ``n_e(0) = sum F_i`` (``n' = -q``, ``n_p(L) = sum_c n_c(0) + F_node``), and its start moment
the moment of those loads about its start point, ``m_e(0) = sum [(r_i - r_e(0)) x F_i + M_i]``
(the moment of everything beyond ``s`` about ``r(s)``). Unknown reactions at imposed components are
taken as zero. Exact for straight statically determinate trees; otherwise only a starting point.
"""

from __future__ import annotations

from collections.abc import Sequence

import jax
import jax.numpy as jnp

from jaxdeploy.rods.continuum._network import ShootingElement

__all__ = ["straight_guess"]


def straight_guess(elements: Sequence[ShootingElement]):
    """Start-state guess ``(E, 6)`` of ``(x, y, theta, n_x, n_y, m)`` per element (SI units)."""
    E = len(elements)
    angle, start, end = [None] * E, [None] * E, [None] * E
    for e, el in enumerate(elements):
        if el.parent is None:
            v, f = jnp.asarray(el.start.value, float), el.start.fixed
            angle[e] = v[2] if f[2] else jnp.zeros(())
            start[e] = jnp.stack([v[0] if f[0] else 0.0 * v[0], v[1] if f[1] else 0.0 * v[1]])
        else:
            angle[e] = angle[el.parent] + el.joint_angle
            start[e] = end[el.parent]
        end[e] = start[e] + el.L * jnp.stack([jnp.cos(angle[e]), jnp.sin(angle[e])])
    # known loads (point, force, moment) of each element: its end node and its distributed load
    own = []
    for e, el in enumerate(elements):
        fixed, load = el.end.fixed, jnp.asarray(el.end.load, float)
        f_node = jnp.stack([0.0 * load[0] if fixed[0] else load[0], 0.0 * load[1] if fixed[1] else load[1]])
        m_node = 0.0 * load[2] if fixed[2] else load[2]
        q = jnp.asarray(el.load, float) * el.L
        own.append([(end[e], f_node, m_node), (0.5 * (start[e] + end[e]), q, jnp.zeros(()))])
    subtree = [list(o) for o in own]
    for e in reversed(range(E)):
        p = elements[e].parent
        if p is not None:
            subtree[p].extend(subtree[e])
    rows = []
    for e in range(E):
        F = sum((f for _, f, _ in subtree[e]), jnp.zeros(2))
        M = sum(((r - start[e])[0] * f[1] - (r - start[e])[1] * f[0] + m for r, f, m in subtree[e]), jnp.zeros(()))
        rows.append(jnp.stack([start[e][0], start[e][1], angle[e], F[0], F[1], M]))
    return jax.lax.stop_gradient(jnp.stack(rows))
