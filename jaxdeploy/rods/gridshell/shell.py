"""Gridshells from Chebyshev nets (``docs/theory/gridshells.md#chebyshev-nets``; paper Fig. 4; Baek et al., PNAS 115,
75, 2018): one spatial rod per grid line, scissor joints at the crossings, ends attached to the
boundary contour, each element at its net length ``L_s`` with the stiffness ``B_eq(P)`` of its
supply; the deployed equilibrium and its deviation from the target surface.

Branch selector: the solve starts from the target's Chebyshev net itself (dome up: every
joint on the target, every element a straight chord of its length, ``d1`` along the surface
normal), so Newton converges to the deployed branch next to the net; the inverted dome (a
reflection through the boundary plane) is a different branch, selected by reflecting the guess.

Element lengths are leaves of the model: :func:`with_lengths` changes them without
recompiling the solve.

Pressure matters only through a load. Under pure geometric constraints (rod ends on the
contour, scissor joints) the energy is ``B(P)`` times a function of the shape, so the deployed
shape does not depend on ``P`` (only the reactions and multipliers scale with ``B``). The
gridshell's own weight is the declared effect that makes it matter: ``weight=w`` (N/m, along
-z; gravity compiled only when given) competes with ``B(P)``, and the sag scales with
``w / B(P)``.
"""

from __future__ import annotations

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx

from jaxdeploy import _validate as V
from jaxdeploy.rods.gridshell.nets import ChebyshevNet
from jaxdeploy.rods.gridshell.nets import AbstractSurface, points, tangents
from jaxdeploy._deprecate import alias
from jaxdeploy.rods.spatial import Equilibrium, Joint3, Rod3, SpatialModel, Support3, assemble, directors, solve

__all__ = ["Gridshell", "gridshell", "with_lengths", "solve_gridshell", "compare_with_target", "distance_to_surface",
           "check_shell", "check_net_on", "deploy", "project_to_surface"]


class Gridshell(eqx.Module):
    """A gridshell: its spatial rod ``model`` and the bookkeeping to read it back
    (``element_edges[k]``: the edges of element ``k``; ``joint_nodes[j]``: the model nodes of net
    joint ``j`` on its two rods; ``element_lengths`` (m)); ``end_nodes``: model nodes of the
    rod ends and ``attach_point`` (n, 3) their targets."""

    model: SpatialModel
    segments: int = eqx.field(static=True)
    element_edges: tuple = eqx.field(static=True)
    element_lengths: np.ndarray
    joint_nodes: tuple = eqx.field(static=True)
    end_nodes: tuple = eqx.field(static=True)
    attach_point: np.ndarray


def check_shell(shell) -> None:
    """``shell`` must be a :class:`Gridshell` (``ValueError`` naming its type otherwise)."""
    if not isinstance(shell, Gridshell):
        raise ValueError(f"shell must be a Gridshell (see jaxdeploy.rods.gridshell.gridshell), got "
                         f"{type(shell).__name__}")


def check_net_on(net, surface) -> None:
    """``net`` must be a :class:`ChebyshevNet` built on ``surface``: its joints at the surface's
    points of their parameters (to 1e-9 of the net's extent), else the normals and the target
    would belong to another surface."""
    if not isinstance(net, ChebyshevNet):
        raise ValueError(f"net must be a ChebyshevNet, got {type(net).__name__}")
    if not isinstance(surface, AbstractSurface):
        raise ValueError(f"surface must be a surface of jaxdeploy.rods.gridshell.nets (hemisphere, paraboloid, ...), got "
                         f"{type(surface).__name__}")
    P = np.asarray(net.points)
    off = float(np.max(np.linalg.norm(np.asarray(points(surface, jnp.asarray(net.uv))) - P, axis=1)))
    scale = float(np.max(np.abs(P))) or 1.0
    if not off <= 1e-9 * scale:
        raise ValueError(f"surface must be the net's surface: the net's joints lie up to {off:.3g} m off it")


def _scalar(name, value) -> None:
    if V.is_concrete(value) and np.ndim(value) != 0:
        raise ValueError(f"{name} must be a number, got {value!r}")


def _normals(surface, uv):
    _, J = tangents(surface, jnp.asarray(uv))
    n = np.cross(np.asarray(J[:, :, 0]), np.asarray(J[:, :, 1]))
    return n / np.linalg.norm(n, axis=1, keepdims=True)


def gridshell(net: ChebyshevNet, surface: AbstractSurface, stiffness, *, pressure=0.0, segments: int = 2,
              ends: str = "pinned", weight=None) -> Gridshell:
    """Build the gridshell of ``net`` on ``surface``.

    ``stiffness``: bending stiffness ``B`` (N m^2, > 0), or a stiffness law ``B(P)`` of
    :mod:`jaxdeploy.rods.core.stiffness` evaluated at ``pressure`` (Pa); twist ``C = (2/3) B``.
    ``segments``: edges per element (>= 1). ``ends``: ``"pinned"`` (default) or ``"clamped"``
    (frame fixed, tangent along the boundary element's chord of the net). ``weight``: weight per
    length of every element (N/m, >= 0; ``None``: no gravity term compiled; module docstring).
    """
    from jaxdeploy.rods.core.stiffness import AbstractStiffnessLaw

    check_net_on(net, surface)
    V.one_of("ends", ends, ("pinned", "clamped"))
    V.finite("pressure", pressure)
    _scalar("pressure", pressure)
    if isinstance(stiffness, AbstractStiffnessLaw):
        B = float(stiffness(pressure))
    else:
        B = stiffness
    V.positive("stiffness", B)
    _scalar("stiffness", B)
    B = float(B)
    if weight is not None:
        V.nonnegative("weight", weight)
        _scalar("weight", weight)
        weight = float(weight)
    rods, supports, lengths, el_rod = [], [], [], []
    where = {}  # joint id -> list of (rod, layout node)
    for r, line in enumerate(net.rods):
        b0, b1 = line.ends
        pts = np.concatenate([net.attach_point[b0][None], net.points[list(line.joints)], net.attach_point[b1][None]])
        L = np.concatenate([[net.attach_length[b0]], np.full(len(line.joints) - 1, net.step), [net.attach_length[b1]]])
        uvs = np.concatenate([net.attach_uv[b0][None], net.uv[list(line.joints)]])
        rods.append(Rod3(pts, B, lengths=L, normal=_normals(surface, uvs), weight=weight))
        for k, j in enumerate(line.joints):
            where.setdefault(int(j), []).append((r, k + 1))
        last = len(pts) - 1
        for node, b in ((0, b0), (last, b1)):
            if ends == "pinned":
                supports.append(Support3("pinned", r, node, net.attach_point[b]))
            else:
                t = pts[1] - pts[0] if node == 0 else pts[-1] - pts[-2]
                supports.append(Support3("clamped", r, node, net.attach_point[b], tangent=t,
                                         normal=_normals(surface, net.attach_uv[b][None])[0]))
        lengths += list(L)
        el_rod += [r] * len(L)
    joints = []
    for j in range(net.n_joints):
        mem = where.get(j, [])
        if len(mem) != 2:
            raise ValueError(f"net joint {j} lies on {len(mem)} grid lines, expected 2")
        joints.append(Joint3("scissor", tuple(mem)))
    model = assemble(rods, supports, joints, n_segments=segments)
    n = int(segments)
    element_edges = tuple(tuple(range(k * n, (k + 1) * n)) for k in range(len(lengths)))
    # model node ids: rod r's node k (layout) is rod_node0 + k n
    node0 = np.cumsum([0] + [(rod.n_elements * n + 1) for rod in rods])
    joint_nodes = tuple(tuple(int(node0[r] + k * n) for r, k in where[j]) for j in range(net.n_joints))
    end_nodes, att = [], []
    for r, line in enumerate(net.rods):
        end_nodes += [int(node0[r]), int(node0[r + 1] - 1)]
        att += [net.attach_point[line.ends[0]], net.attach_point[line.ends[1]]]
    return Gridshell(model=model, segments=n, element_edges=element_edges, element_lengths=np.asarray(lengths),
                     joint_nodes=joint_nodes, end_nodes=tuple(end_nodes), attach_point=np.asarray(att))


def with_lengths(shell: Gridshell, lengths):
    """The gridshell with new element lengths (m, one per element, in ``element_edges`` order):
    only leaves change, so a jitted solve does not recompile. Traceable (for design); concrete
    lengths are checked (one per element, finite, > 0)."""
    check_shell(shell)
    if V.is_concrete(lengths):
        V.positive("lengths", lengths)
        want = (len(shell.element_lengths),)
        if np.shape(lengths) != want:
            raise ValueError(f"lengths must have shape {want} (one per element), got {np.shape(lengths)}")
    lengths = jnp.asarray(lengths)
    h = jnp.repeat(lengths / shell.segments, shell.segments, total_repeat_length=shell.model.n_edges)
    m = shell.model
    # dual lengths of the bending pairs follow the edges
    pa, pb = np.asarray(m.pair_a), np.asarray(m.pair_b)
    E = m.n_edges
    ha = h[np.minimum(pa, E - 1)]
    hb = h[np.minimum(pb, E - 1)]
    plen = jnp.where(pa >= E, 0.5 * hb, jnp.where(pb >= E, 0.5 * ha, 0.5 * (ha + hb)))
    m = eqx.tree_at(lambda m: (m.h, m.pair_len), m, (h, plen))
    return eqx.tree_at(lambda s: s.model, shell, m)


def solve_gridshell(shell: Gridshell, *, stability=True, throw: bool = False, **kw) -> Equilibrium:
    """Deployed equilibrium of the gridshell from the net: :func:`jaxdeploy.rods.spatial.solve` of
    its model (``kw``: that function's options), with the stability verdict by default; also
    reached as :func:`jaxdeploy.rods.solve` of the :class:`Gridshell`. ``throw`` as in every
    solver (:mod:`jaxdeploy.results`). Named apart from the inflation sequence's
    :func:`jaxdeploy.physics.inflation.deploy`; ``deploy`` here is its deprecated alias."""
    check_shell(shell)
    return solve(shell.model, stability=stability, throw=throw, **kw)


#: Deprecated alias of :func:`solve_gridshell` (warns once).
deploy = alias(solve_gridshell, "jaxdeploy.rods.gridshell.deploy", "jaxdeploy.rods.gridshell.solve_gridshell")


def _offset(uv, args):
    surface, p = args
    return surface.point(uv) - p


def _check_points(surface, points, uv_guess):
    if not isinstance(surface, AbstractSurface):
        raise ValueError(f"surface must be a surface of jaxdeploy.rods.gridshell.nets, got {type(surface).__name__}")
    for name, x, d in (("points", points, 3), ("uv_guess", uv_guess, 2)):
        if len(np.shape(x)) != 2 or np.shape(x)[1] != d:
            raise ValueError(f"{name} must have shape (n, {d}), got {np.shape(x)}")
        V.finite(name, x)
    if np.shape(points)[0] != np.shape(uv_guess)[0]:
        raise ValueError(f"uv_guess must have one row per point ({np.shape(points)[0]}), got {np.shape(uv_guess)[0]}")


def distance_to_surface(surface: AbstractSurface, points, uv_guess, squared: bool = False):
    """Distance (m) of ``points`` (n, 3) to the surface: ``min_uv |X(uv) - p|`` by
    Levenberg-Marquardt (optimistix, robust from a rough guess) from ``uv_guess`` (n, 2).
    Returns ``(distance, ok)``, or the squared distance (m^2) with ``squared=True`` (the
    form to differentiate: smooth where a point lies on the surface). Differentiable in
    ``points`` (implicit adjoint). Concrete inputs are checked first (shapes, finite)."""
    _check_points(surface, points, uv_guess)
    d2, _, ok = _project(surface, points, uv_guess)
    return (d2 if squared else jnp.sqrt(d2)), ok


def project_to_surface(surface: AbstractSurface, points, uv_guess):
    """``(squared distance (m^2), closest parameters uv (n, 2), ok)`` of ``points`` (n, 3): the
    projection of :func:`distance_to_surface`, with the parameters of the closest points (the
    next warm start of a design loop). Differentiable in ``points``."""
    _check_points(surface, points, uv_guess)
    return _project(surface, points, uv_guess)


@eqx.filter_jit
def _project(surface, points, uv_guess):
    def one(p, uv0):
        sol = optx.least_squares(_offset, optx.LevenbergMarquardt(rtol=1e-10, atol=1e-12), uv0, args=(surface, p),
                                 max_steps=200, throw=False)
        d2 = jnp.sum((surface.point(sol.value) - p) ** 2)
        return d2, sol.value, sol.result == optx.RESULTS.successful

    return jax.vmap(one)(points, uv_guess)


def compare_with_target(shell: Gridshell, eq, net: ChebyshevNet, surface: AbstractSurface) -> dict:
    """Deviation of the deployed shape from the target (m, rad): ``rms_distance``,
    ``max_distance`` over every rod node, ``apex_height`` (z of net joint (0, 0)),
    ``max_crossing_angle_error`` (rad, deployed crossing angles at the joints against the
    net's), ``max_attachment_error`` (m), ``converged``, ``stable``, ``max_axial_strain``."""
    check_shell(shell)
    if not isinstance(eq, Equilibrium):
        raise ValueError(f"eq must be the Equilibrium of solve_gridshell(shell), got {type(eq).__name__}")
    check_net_on(net, surface)
    if np.shape(eq.nodes) != (shell.model.n_nodes, 3):
        raise ValueError(f"eq must be an equilibrium of this shell ({shell.model.n_nodes} nodes), got nodes of shape "
                         f"{np.shape(eq.nodes)}")
    X = np.asarray(eq.nodes)
    # nearest net point as the projection's starting guess
    ref = np.concatenate([net.points, net.attach_point])
    refuv = np.concatenate([net.uv, net.attach_uv])
    near = np.argmin(((X[:, None, :] - ref[None]) ** 2).sum(-1), axis=1)
    d, ok = distance_to_surface(surface, jnp.asarray(X), jnp.asarray(refuv[near]))
    d = np.asarray(d)
    if not bool(np.all(np.asarray(ok))):
        raise ValueError("closest-point projection onto the target failed for some nodes")
    q = np.asarray(eq.frames)
    t = np.asarray(directors(jnp.asarray(q))[2])
    m = shell.model
    # mean tangent at a node from its edges: edges with edge_lo == node or edge_hi == node
    lo, hi = np.asarray(m.edge_lo), np.asarray(m.edge_hi)
    def tangent(node):
        es = np.nonzero((lo == node) | (hi == node))[0]
        v = t[es].sum(0)
        return v / np.linalg.norm(v)
    ang = []
    for j, (na, nb) in enumerate(shell.joint_nodes):
        ta, tb = tangent(na), tangent(nb)
        ang.append(math.atan2(np.linalg.norm(np.cross(ta, tb)), abs(ta @ tb)))
    ang = np.asarray(ang)
    net_ang = np.minimum(net.crossing_angle, math.pi - net.crossing_angle)
    apex = [k for k, ij in enumerate(net.index) if ij[0] == 0 and ij[1] == 0]
    apex_z = float(X[shell.joint_nodes[apex[0]][0], 2]) if apex else float("nan")
    att = np.linalg.norm(X[list(shell.end_nodes)] - shell.attach_point, axis=1)
    return {
        "converged": bool(eq.converged),
        "stable": None if eq.stable is None else bool(eq.stable),
        "rms_distance": float(np.sqrt(np.mean(d**2))),
        "max_distance": float(np.max(d)),
        "apex_height": apex_z,
        "max_crossing_angle_error": float(np.max(np.abs(ang - net_ang))),
        "max_attachment_error": float(np.max(att)),
        "max_axial_strain": float(eq.max_axial_strain),
    }
