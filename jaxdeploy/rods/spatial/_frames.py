"""Unit quaternions for rod frames: product, rotation, the Cayley map and the discrete
Darboux vector between two frames. Every function is smooth (no ``arccos``, no norm of a
possibly-zero vector), so gradients never see a NaN.

A frame is the unit quaternion ``q = (w, x, y, z)`` whose rotation ``R(q)`` maps the
laboratory basis to the material frame: ``d_i = R(q) e_i``; ``d3`` is the rod's tangent.
"""

from __future__ import annotations

import jax.numpy as jnp

__all__ = ["qmul", "qconj", "qrotate", "cayley", "darboux", "directors", "frame_from_tangent"]


def qmul(p, q):
    """Hamilton product ``p q`` (..., 4)."""
    pw, pv = p[..., :1], p[..., 1:]
    qw, qv = q[..., :1], q[..., 1:]
    w = pw * qw - jnp.sum(pv * qv, axis=-1, keepdims=True)
    v = pw * qv + qw * pv + jnp.cross(pv, qv)
    return jnp.concatenate([w, v], axis=-1)


def qconj(q):
    return q * jnp.array([1.0, -1.0, -1.0, -1.0], q.dtype)


def qrotate(q, v):
    """``R(q) v`` for unit ``q`` (..., 4) and ``v`` (..., 3)."""
    w, u = q[..., :1], q[..., 1:]
    t = 2.0 * jnp.cross(u, v)
    return v + w * t + jnp.cross(u, t)


def cayley(phi):
    """Unit quaternion of the Cayley (Gibbs) vector ``phi`` (..., 3): rotation by
    ``theta = 2 atan(|phi| / 2)`` about ``phi``; ``phi = 0`` is the identity. Smooth everywhere;
    covers rotations below pi."""
    q = jnp.concatenate([jnp.ones_like(phi[..., :1]), 0.5 * phi], axis=-1)
    return q / jnp.sqrt(1.0 + 0.25 * jnp.sum(phi * phi, axis=-1, keepdims=True))


def darboux(qa, qb):
    """Discrete Darboux vector (rad) from frame ``qa`` to ``qb``, in material components:
    ``2 v / w`` of ``q = conj(qa) qb = (w, v)``, i.e. ``2 tan(theta / 2)`` along the relative
    rotation axis (the discrete curvature binormal of discrete elastic rods, Bergou et al.,
    ACM TOG 27, 63, 2008). ``= theta (1 + theta^2 / 12 + ...)``: the quadrature of
    ``|kappa| ds`` it replaces is second-order accurate. Its components are the same in the
    frames of ``qa`` and ``qb`` (the axis of a rotation is fixed by it)."""
    q = qmul(qconj(qa), qb)
    q = q * jnp.sign(q[..., :1] + (q[..., :1] == 0).astype(q.dtype))  # q and -q are the same rotation: take w >= 0
    return 2.0 * q[..., 1:] / q[..., :1]


def directors(q):
    """``(d1, d2, d3)`` (..., 3) each, of the frames ``q`` (..., 4)."""
    e = jnp.eye(3, dtype=q.dtype)
    return tuple(qrotate(q, jnp.broadcast_to(e[i], q.shape[:-1] + (3,))) for i in range(3))


def frame_from_tangent(t, normal):
    """Unit quaternion whose ``d3`` is ``t`` (3,) and ``d1`` the unit part of ``normal``
    (3,) normal to ``t`` (NumPy, eager, for layouts)."""
    import numpy as np

    t = np.asarray(t, float) / np.linalg.norm(t)
    n = np.asarray(normal, float)
    n = n - (n @ t) * t
    if np.linalg.norm(n) < 1e-12:
        n = np.cross(t, [1.0, 0.0, 0.0]) if abs(t[0]) < 0.9 else np.cross(t, [0.0, 1.0, 0.0])
    d1 = n / np.linalg.norm(n)
    d2 = np.cross(t, d1)
    Rm = np.stack([d1, d2, t], axis=1)
    # rotation matrix -> quaternion (Shepperd)
    tr = np.trace(Rm)
    if tr > 0:
        s = 2.0 * np.sqrt(tr + 1.0)
        q = [0.25 * s, (Rm[2, 1] - Rm[1, 2]) / s, (Rm[0, 2] - Rm[2, 0]) / s, (Rm[1, 0] - Rm[0, 1]) / s]
    else:
        i = int(np.argmax(np.diag(Rm)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + Rm[i, i] - Rm[j, j] - Rm[k, k])
        q = [0.0, 0.0, 0.0, 0.0]
        q[0] = (Rm[k, j] - Rm[j, k]) / s
        q[1 + i] = 0.25 * s
        q[1 + j] = (Rm[j, i] + Rm[i, j]) / s
        q[1 + k] = (Rm[k, i] + Rm[i, k]) / s
    q = np.asarray(q)
    return q / np.linalg.norm(q)
