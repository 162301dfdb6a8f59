"""Discrete planar Kirchhoff rods in reduced coordinates, assembled from a :class:`Scene`.

Discretisation (why reduced coordinates): each element of length ``L`` is ``N`` straight
segments of length ``h = L/N`` with one tangent angle ``theta_k`` per segment (sampled at the
segment midpoints ``s = (k + 1/2) h``); its nodes are cumulative sums from the element's
first node ``x_0``: ``x_j = x_0 + h sum_{k<j} (cos theta_k, sin theta_k)``. Inextensibility
and unshearability therefore hold exactly (to round-off) by construction, with no penalty
and no constraint. The bending energy is the midpoint-rule discretisation of
``int B/2 (theta' - kappa0)^2 ds``:

    E_b = sum_e sum_{k=0}^{N-2} B_e / (2 h_e) (theta_{k+1} - theta_k - h_e kappa0_e)^2,

second-order convergent to the elastica (ghost-node argument at torque-free ends; measured
order ~2 in the tests). An angle imposed at an element *end* (rigid joint, clamp) acts
through the half cell between the end and the first segment midpoint,
``B/h (theta_end -/+ kappa0 h/2 - phi - alpha)^2`` (exact for a linear ``theta`` over the half
cell), which keeps the order 2; a rigid joint then has its own unknown joint angle
``phi``, and an angle imposed at an *interior* point (the host of a T-joint) is a holonomic
constraint on the angle linearly interpolated between segment midpoints.

Positions at a fraction ``f`` of an element are exact points of the discrete polyline,
``x(f) = x_0 + h sum_k clip(f N - k, 0, 1) t_k``. A *slider* support (frictionless contact
through a fixed point, e.g. a three-point-bending support the beam slides over) adds the
contact fraction as an unknown: stationarity in it makes the reaction normal to the rod. Joints and supports are holonomic
constraints (Lagrange multipliers); ties are tension-only (``|x_a - x_b| <= l``,
complementarity handled by a smoothed Fischer-Burmeister function in the solver); declared
contact (``Scene.contact``) adds frictionless non-penetration gaps ``g <= 0`` of the same kind,
node against segment and node against plane, over a static candidate list
(:mod:`jaxdeploy.rods.core.contact_candidates`, ``docs/theory/contact.md``).

Everything inside is dimensionless: lengths over ``L_ref = mean(L_e)``, stiffness over
``B_ref = mean(B_e)``, energies over ``B_ref / L_ref``, forces over ``B_ref / L_ref^2``.

Effects: only the declared ones are traced. ``Model.effects`` records them; an undeclared
effect has no parameters (e.g. no weights, no gravity function call) in the compiled graph.
"""

from __future__ import annotations

from typing import NamedTuple

import dataclasses

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from jaxdeploy import _validate as V
from jaxdeploy.rods.core.contact_candidates import contact_candidates
from jaxdeploy._deprecate import warn_once
from jaxdeploy.rods.core.proximity import point_segment_distance
from jaxdeploy.rods.planar.scene import Scene

__all__ = ["Model", "assemble", "with_arrays", "energy", "constraints", "tie_gaps", "contact_gaps", "node_positions",
           "point_positions", "initial_guess", "split_state", "state_from_shape", "lagrangian", "scales",
           "with_contact_candidates", "scene_arrays"]

_END_TOL = 1e-12


# -- static topology records (hashable named tuples; the fields of Model below) -------------
class Target(NamedTuple):
    """What an imposed angle follows: ``("joint", k)`` (joint-angle unknown ``k``) or
    ``("support", i)`` (the angle of support ``i``)."""

    kind: str
    index: int


class JointRef(NamedTuple):
    """Member ``member`` of joint ``joint`` (for its angle offset), or None for a support."""

    kind: str
    joint: int
    member: int


class PositionPair(NamedTuple):
    """``x(element_a, fraction_a) - x(element_b, fraction_b) = 0``."""

    element_a: int
    fraction_a: float
    element_b: int
    fraction_b: float


class SupportRow(NamedTuple):
    """A position constraint of support ``support`` (``kind`` pinned, clamped or roller)."""

    kind: str
    element: int
    fraction: float
    support: int


class AngleSpring(NamedTuple):
    """An angle imposed at an element end through its half cell (``segment``, ``sign`` -1 at
    the start, +1 at the end)."""

    element: int
    segment: int
    sign: int
    target: Target
    ref: JointRef | None


class AngleConstraint(NamedTuple):
    """An angle imposed at an interior fraction (holonomic constraint)."""

    element: int
    fraction: float
    target: Target
    ref: JointRef | None


class Slider(NamedTuple):
    """A sliding contact with support ``support``; ``fraction`` is the contact's start value."""

    element: int
    fraction: float
    support: int


class Model(eqx.Module):
    """A scene assembled for ``n_segments`` segments per element.

    ``scene`` holds every differentiable parameter (PyTree leaves); all other fields are
    static topology (hashable), so a jitted solve compiled for one model is reused for any
    other model of the same topology with different values.
    """

    scene: Scene
    n: int = eqx.field(static=True)
    effects: tuple = eqx.field(static=True)
    supply_index: tuple = eqx.field(static=True)
    pos_pairs: tuple = eqx.field(static=True)  # PositionPair, ...
    sup_rows: tuple = eqx.field(static=True)  # SupportRow, ...
    springs: tuple = eqx.field(static=True)  # AngleSpring, ...
    hard: tuple = eqx.field(static=True)  # AngleConstraint, ...
    n_phi: int = eqx.field(static=True)  # joint-angle unknowns (one per rigid joint)
    sliders: tuple = eqx.field(static=True)  # Slider, ...: contact fraction unknowns
    phi_ref: tuple = eqx.field(static=True)  # (e, f) of each rigid joint's first member
    loads: tuple = eqx.field(static=True)  # ((e, f), ...)
    torques: tuple = eqx.field(static=True)
    ties: tuple = eqx.field(static=True)  # ((ea, fa, eb, fb), ...)
    contact_pairs: tuple = eqx.field(static=True, default=())  # PairCandidate, ...
    contact_planes: tuple = eqx.field(static=True, default=())  # PlaneCandidate, ...
    #: Effect ``"stiffness_profile"`` (None unless assembled with ``stiffness_profile=True``):
    #: per-segment factor (E, N) on the element's ``B_e``, > 0 (a partially deployed element).
    profile: jnp.ndarray | None = None
    #: ``None``, or the scene's parameters stacked into arrays once (:func:`with_arrays`): set
    #: only inside a solve's trace, so that every energy and constraint evaluation there reads
    #: the same stacked arrays instead of restacking one scalar leaf per element.
    arrays: dict | None = None

    @property
    def n_elements(self) -> int:
        return len(self.scene.elements)

    @property
    def n_q(self) -> int:
        """Number of primal unknowns: angles, element origins, joint angles."""
        return self.n_elements * (self.n + 2) + self.n_phi + len(self.sliders)

    @property
    def n_eq(self) -> int:
        """Number of equality constraints (multipliers)."""
        nsup = sum(1 if r.kind == "roller" else 2 for r in self.sup_rows)
        return 2 * len(self.pos_pairs) + nsup + len(self.hard) + 2 * len(self.sliders)

    @property
    def n_contacts(self) -> int:
        """Number of contact candidates (inequalities, after the ties' in the multipliers)."""
        return len(self.contact_pairs) + len(self.contact_planes)

    @property
    def n_y(self) -> int:
        return self.n_q + self.n_eq + len(self.ties) + self.n_contacts

    def with_scene(self, scene: Scene) -> "Model":
        """Same topology, new parameter values (no re-assembly, no recompilation); drops
        :attr:`arrays` (they would be stale)."""
        return eqx.tree_at(lambda m: (m.scene, m.arrays), self, (scene, None), is_leaf=lambda x: x is None)


def assemble(scene: Scene, n_segments: int = 32, *, stiffness_profile: bool = False, contact_shapes=None,
             contact_margin=None) -> Model:
    """Assemble ``scene`` into a :class:`Model` with ``n_segments`` segments per element.

    ``stiffness_profile``: declare the effect ``"stiffness_profile"``: ``Model.profile``, a
    per-segment factor ``w_ek > 0`` (shape ``(E, N)``, assembled as ones) on the element's
    ``B_e``; segment ``k`` of element ``e`` then has stiffness ``w_ek B_e``, a hinge between
    segments the series (harmonic) mean of its two segments, an end half cell its segment's
    (:mod:`jaxdeploy.rods.path` sets it frame by frame). Without it no profile is traced.

    Cost: unknowns ``n_elements (n_segments + 2) + n_rigid_joints`` plus one multiplier per
    constraint row; dense linear algebra, so a Newton step is ``O(n^3)`` in that count.
    Accuracy: errors ``O(n_segments^-2)``.

    Contact (only if the scene declares it): the candidate list is built from
    ``contact_shapes`` (node arrays ``(n_elements, n_segments + 1, 2)`` in m, their union;
    default: the layout) within ``contact_margin`` (m; default a tenth of the mean element
    length) of touching; see :mod:`jaxdeploy.rods.core.contact_candidates`.
    """
    if not isinstance(scene, Scene):
        raise ValueError(f"scene must be a Scene, got {type(scene).__name__}")
    if not isinstance(n_segments, (int, np.integer)) or isinstance(n_segments, bool) or n_segments < 2:
        raise ValueError(f"n_segments must be an integer >= 2, got {n_segments!r}")
    n = int(n_segments)
    idx = {e.name: i for i, e in enumerate(scene.elements)}
    sup_idx = {s.name: i for i, s in enumerate(scene.supplies)}
    supply_index = tuple(sup_idx[e.supply] for e in scene.elements)

    def end_seg(f):
        if f <= _END_TOL:
            return 0, -1
        if f >= 1 - _END_TOL:
            return n - 1, +1
        return None

    pos_pairs, springs, hard, phi_ref = [], [], [], []
    effects = ["bending"]
    n_phi = 0
    for ji, j in enumerate(scene.joints):
        m0 = j.members[0]
        for e, f in j.members[1:]:
            pos_pairs.append(PositionPair(idx[m0[0]], m0[1], idx[e], f))
        if j.kind == "rigid":
            target = Target("joint", n_phi)
            phi_ref.append((idx[m0[0]], m0[1]))
            for k, (e, f) in enumerate(j.members):
                es = end_seg(f)
                ref = JointRef("joint", ji, k)
                if es is None:
                    hard.append(AngleConstraint(idx[e], f, target, ref))
                else:
                    springs.append(AngleSpring(idx[e], es[0], es[1], target, ref))
            n_phi += 1
    sup_rows, sliders = [], []
    for si, s in enumerate(scene.supports):
        e = idx[s.element]
        if s.kind == "slider":
            sliders.append(Slider(e, s.fraction, si))
            continue
        sup_rows.append(SupportRow(s.kind, e, s.fraction, si))
        if s.kind == "clamped":
            es = end_seg(s.fraction)
            target = Target("support", si)
            if es is None:
                hard.append(AngleConstraint(e, s.fraction, target, None))
            else:
                springs.append(AngleSpring(e, es[0], es[1], target, None))
    if any(el.curvature is not None for el in scene.elements):
        effects.append("natural_curvature")
    if any(el.weight is not None for el in scene.elements):
        effects.append("gravity")
    if springs:
        effects.append("angle_springs")
    if scene.loads:
        effects.append("point_loads")
    if scene.torques:
        effects.append("torques")
    if pos_pairs:
        effects.append("joints")
    if sup_rows:
        effects.append("supports")
    if sliders:
        effects.append("sliders")
    if hard:
        effects.append("angle_constraints")
    if scene.ties:
        effects.append("ties")
    profile = None
    if stiffness_profile:
        effects.append("stiffness_profile")
        profile = jnp.ones((len(scene.elements), n), dtype=float)
    if scene.contact:
        effects.append("contact")
    model = Model(
        scene=scene, n=n, effects=tuple(effects), supply_index=supply_index, pos_pairs=tuple(pos_pairs),
        sup_rows=tuple(sup_rows), springs=tuple(springs), hard=tuple(hard), n_phi=n_phi, phi_ref=tuple(phi_ref),
        sliders=tuple(sliders),
        loads=tuple((idx[l.element], l.fraction) for l in scene.loads),
        torques=tuple((idx[t.element], t.fraction) for t in scene.torques),
        ties=tuple((idx[t.a[0]], t.a[1], idx[t.b[0]], t.b[1]) for t in scene.ties),
        profile=profile,
    )
    if scene.contact:
        model = with_contact_candidates(model, contact_shapes, contact_margin)
    elif contact_shapes is not None or contact_margin is not None:
        raise ValueError("contact_shapes/contact_margin given, but the scene declares no contact")
    return model


def with_contact_candidates(model: Model, shapes=None, margin=None, *, like: Model | None = None) -> Model:
    """``model`` with its contact candidates rebuilt from ``shapes`` (a node array
    ``(n_elements, n + 1, 2)`` in m, or a list of them; default: the layout) within
    ``margin`` (m, default ``0.1 mean(L)``), or copied from the model ``like`` (same
    topology otherwise: one compiled solve serves both). A new candidate list is a new
    topology: the next solve compiles once. The multipliers of a new list start at zero."""
    if "contact" not in model.effects:
        raise ValueError("the scene declares no contact; add a Contact item to Scene.contact")
    sc = model.scene
    if like is not None:
        if like.n != model.n or like.n_elements != model.n_elements or len(like.scene.contact) != len(sc.contact):
            raise ValueError("like must be a model of the same scene topology and segment count")
        return _with_candidates(model, like.contact_pairs, like.contact_planes)
    if margin is None:
        margin = 0.1 * float(np.mean([float(e.length) for e in sc.elements]))
    V.nonnegative("contact_margin", margin)
    if shapes is None:
        shapes = [_layout_nodes(model)]
    elif isinstance(shapes, (np.ndarray, jnp.ndarray)) and np.ndim(shapes) == 3:
        shapes = [shapes]
    shapes = [np.asarray(s, float) for s in shapes]
    for i, s in enumerate(shapes):
        if s.shape != (model.n_elements, model.n + 1, 2):
            raise ValueError(f"contact_shapes[{i}] must have shape ({model.n_elements}, {model.n + 1}, 2), "
                             f"got {s.shape}")
        V.finite(f"contact_shapes[{i}]", s)
    pairs, planes = contact_candidates(sc, model.n, shapes, float(margin))
    return _with_candidates(model, pairs, planes)


def _layout_nodes(model: Model) -> np.ndarray:
    """Node positions (m) of the scene layout, by NumPy on the host: ``x_0 + h sum_k t_k`` as
    :func:`node_positions` (eager JAX there compiled one kernel per op and shape, seconds
    per new scene size: ``benchmarks/RESULTS_contact.md``)."""
    E, n = model.n_elements, model.n
    y = np.asarray(initial_guess(model), float)
    L = np.asarray([float(np.asarray(e.length)) for e in model.scene.elements])
    theta = y[: E * n].reshape(E, n)
    start = y[E * n: E * n + 2 * E].reshape(E, 2) * np.mean(L)
    steps = (L / n)[:, None, None] * np.cumsum(np.stack([np.cos(theta), np.sin(theta)], axis=-1), axis=1)
    return np.concatenate([np.zeros_like(steps[:, :1]), steps], axis=1) + start[:, None, :]


def _with_candidates(model, pairs, planes):
    return dataclasses.replace(model, contact_pairs=pairs, contact_planes=planes)


# -- parameters, scales and geometry (all traceable) ---------------------------------------
def _stiffnesses(sc, supply_index, dtype, xp=jnp):
    """``B_e = law_e(P_supply(e))`` for every element, one ``vmap`` per law structure (a
    per-element loop of law calls made the compiled graph grow with the element count).
    ``xp``: the array module that stacks the leaves (``numpy`` for concrete scenes on the host)."""
    import jax

    P = xp.stack([xp.asarray(s.pressure, dtype) for s in sc.supplies])
    groups: dict = {}
    for i, e in enumerate(sc.elements):
        groups.setdefault(jax.tree_util.tree_structure(e.law), []).append(i)
    parts, order = [], []
    for idx in groups.values():
        laws = [sc.elements[i].law for i in idx]
        stacked = jax.tree_util.tree_map(lambda *x: xp.stack([xp.asarray(v) for v in x]), *laws)
        p = P[np.asarray([supply_index[i] for i in idx], int)]
        parts.append(jnp.asarray(jax.vmap(lambda law, pp: law(pp))(stacked, p), dtype).reshape(-1))
        order.extend(idx)
    B = jnp.concatenate(parts)
    inv = np.empty(len(order), int)
    inv[np.asarray(order, int)] = np.arange(len(order))
    return B[inv] if len(groups) > 1 else B


def scene_arrays(model: Model, xp=jnp) -> dict:
    """The scene's parameters as stacked arrays (SI units), only those of declared effects:
    ``L``, ``B`` (E,); ``kappa``, ``weight`` (E,); ``offsets`` (joint angle offsets,
    concatenated); ``support_angle`` (S,), ``support_position`` (S, 2); ``force`` (loads, 2);
    ``torque``; ``tie_length``. Why: a network's scene has a scalar leaf per element and
    parameter, and every stack is one op per element in the compiled graph. ``xp``: the
    array module that stacks (``numpy`` for a concrete scene, on the host: see
    ``jaxdeploy.rods.planar.solve._dispatch``)."""
    sc = model.scene
    L = xp.stack([xp.asarray(e.length) for e in sc.elements])
    dtype = L.dtype
    out = {"L": L, "B": _stiffnesses(sc, model.supply_index, dtype, xp)}
    if "natural_curvature" in model.effects:
        out["kappa"] = xp.stack([xp.asarray(0.0 if e.curvature is None else e.curvature, dtype) for e in sc.elements])
    if "gravity" in model.effects:
        out["weight"] = xp.stack([xp.asarray(0.0 if e.weight is None else e.weight, dtype) for e in sc.elements])
    offs = [xp.reshape(xp.asarray(j.offsets, dtype), (-1,)) for j in sc.joints if j.offsets is not None]
    if offs:
        out["offsets"] = xp.concatenate(offs)
    if sc.supports:
        out["support_angle"] = xp.stack([xp.asarray(s.angle, dtype) for s in sc.supports])
        out["support_position"] = xp.stack([xp.asarray(s.position, dtype) for s in sc.supports])
    if sc.loads:
        out["force"] = xp.stack([xp.asarray(l.force) for l in sc.loads])
    if sc.torques:
        out["torque"] = xp.stack([xp.asarray(t.torque) for t in sc.torques])
    if sc.ties:
        out["tie_length"] = xp.stack([xp.asarray(t.length) for t in sc.ties])
    if "contact" in model.effects:
        out.update(_contact_arrays(sc, dtype, xp))
    return out


def _contact_arrays(sc: Scene, dtype, xp) -> dict:
    """Contact parameters (SI): ``contact_radius`` (E, C), element ``e``'s radius under item
    ``c`` (its own, else the item's; 0 where neither is set: not a member); ``plane_point``,
    ``plane_normal`` (C, d), zeros for items of kind "elements". Part of the stacked arrays so
    that the host-packed solve (``jaxdeploy.rods.planar.solve.PACK_MIN_LEAVES``) reads them too."""
    zero = xp.asarray(0.0, dtype)

    def radius(e, it):
        v = e.radius if e.radius is not None else it.radius
        return zero if v is None else xp.asarray(v, dtype)

    d = next((int(np.shape(it.point)[-1]) for it in sc.contact if it.point is not None), 2)
    flat = lambda v: xp.zeros((d,), dtype) if v is None else xp.asarray(v, dtype)  # noqa: E731
    return {"contact_radius": xp.stack([xp.stack([radius(e, it) for it in sc.contact]) for e in sc.elements]),
            "plane_point": xp.stack([flat(it.point) for it in sc.contact]),
            "plane_normal": xp.stack([flat(it.normal) for it in sc.contact])}


def with_arrays(model: Model) -> Model:
    """``model`` with :attr:`Model.arrays` set (stack once per trace; see there)."""
    if model.arrays is not None:
        return model
    return eqx.tree_at(lambda m: m.arrays, model, scene_arrays(model), is_leaf=lambda x: x is None)


class _Ctx:
    """Per-trace bundle of dimensionless arrays (plain Python object, never a PyTree leaf)."""

    def __init__(self, model: Model, q):
        E, n = model.n_elements, model.n
        self.model = model
        self.a = a = model.arrays if model.arrays is not None else scene_arrays(model)
        L, B = a["L"], a["B"]
        self.L_ref = jnp.mean(L)
        self.B_ref = jnp.mean(B)
        self.L = L / self.L_ref
        self.B = B / self.B_ref
        self.h = self.L / n
        self.theta = q[: E * n].reshape(E, n)
        self.start = q[E * n: E * n + 2 * E].reshape(E, 2)
        self.phi = q[E * n + 2 * E: E * n + 2 * E + model.n_phi]
        self.sigma = q[E * n + 2 * E + model.n_phi:]  # slider contact fractions
        self.t = jnp.stack([jnp.cos(self.theta), jnp.sin(self.theta)], axis=-1)
        self.kappa = a["kappa"] * self.L_ref if "natural_curvature" in model.effects else None

    def points(self, ef):
        """Positions (dimensionless) of points ``((e, f), ...)``, shape (M, 2)."""
        n = self.model.n
        e = np.asarray([p[0] for p in ef], int)
        f = np.asarray([p[1] for p in ef], float)
        W = np.clip(f[:, None] * n - np.arange(n)[None, :], 0.0, 1.0)
        return self.start[e] + self.h[e][:, None] * jnp.einsum("mk,mkd->md", W, self.t[e])

    def points_at(self, e, f):
        """Positions at traced fractions ``f`` (M,) of static elements ``e`` (M,)."""
        n = self.model.n
        e = np.asarray(e, int)
        W = jnp.clip(f[:, None] * n - jnp.arange(n, dtype=f.dtype)[None, :], 0.0, 1.0)
        return self.start[e] + self.h[e][:, None] * jnp.einsum("mk,mkd->md", W, self.t[e])

    def angles(self, ef):
        """Tangent angles at points ``((e, f), ...)``, interpolated between segment midpoints."""
        n = self.model.n
        e = np.asarray([p[0] for p in ef], int)
        u = np.clip(np.asarray([p[1] for p in ef], float) * n - 0.5, 0.0, n - 1)
        W = np.maximum(0.0, 1.0 - np.abs(u[:, None] - np.arange(n)[None, :]))
        return jnp.sum(W * self.theta[e], axis=1)

    def targets(self, links):
        """Target angles ``phi_target + alpha`` of angle links (springs or hard).

        Vectorised (one gather each for joint angles, offsets and support angles): a per-link
        loop of scalar ops made the compiled graph grow with the link count (networks)."""
        sc = self.model.scene
        dtype = self.theta.dtype
        first = {}
        k = 0
        for ji, j in enumerate(sc.joints):
            if j.offsets is not None:
                first[ji] = k
                k += len(j.members)
        is_joint = np.asarray([link.target.kind == "joint" for link in links])
        out = jnp.zeros((len(links),), dtype)
        if is_joint.any():
            jl = [link for link in links if link.target.kind == "joint"]
            phi_idx = np.asarray([link.target.index for link in jl], int)
            off_idx = np.asarray([first[link.ref.joint] + link.ref.member for link in jl], int)
            val = self.phi[phi_idx] + self.a["offsets"][off_idx]
            out = out.at[np.nonzero(is_joint)[0]].set(val)
        if (~is_joint).any():
            sl = [link for link in links if link.target.kind != "joint"]
            ang = self.a["support_angle"][np.asarray([link.target.index for link in sl], int)]
            out = out.at[np.nonzero(~is_joint)[0]].set(ang)
        return out


def split_state(model: Model, y):
    """Split a flat solver vector into ``(q, lam, mu)`` (primal, equality, inequality
    multipliers: the ties' first, then the contact candidates')."""
    nq, ne = model.n_q, model.n_eq
    return y[:nq], y[nq: nq + ne], y[nq + ne:]


# -- energy terms: one function per effect, looked up by name at trace time ------------------
def _energy_bending(c: _Ctx):
    d = jnp.diff(c.theta, axis=1)
    if c.kappa is not None:
        d = d - (c.h * c.kappa)[:, None]
    if c.model.profile is not None:  # hinge k+1/2: series mean of segments k and k+1
        w = jnp.asarray(c.model.profile, c.theta.dtype)
        hinge = 2 * w[:, 1:] * w[:, :-1] / (w[:, 1:] + w[:, :-1])
        return jnp.sum((c.B / (2 * c.h))[:, None] * hinge * d**2)
    return jnp.sum(c.B / (2 * c.h) * jnp.sum(d**2, axis=1))


def _energy_angle_springs(c: _Ctx):
    sp = c.model.springs
    e = np.asarray([s.element for s in sp], int)
    seg = np.asarray([s.segment for s in sp], int)
    sign = np.asarray([s.sign for s in sp], float)
    ang = c.theta[e, seg]
    if c.kappa is not None:
        ang = ang + sign * c.kappa[e] * c.h[e] / 2
    B = c.B[e]
    if c.model.profile is not None:
        B = B * jnp.asarray(c.model.profile, c.theta.dtype)[e, seg]
    return jnp.sum(B / c.h[e] * (ang - c.targets(sp)) ** 2)


def _energy_gravity(c: _Ctx):
    w = c.a["weight"] * c.L_ref**3 / c.B_ref
    y0 = c.start[:, 1:2]
    ys = c.h[:, None] * jnp.cumsum(c.t[..., 1], axis=1)
    ymid = y0 + ys - c.h[:, None] * c.t[..., 1] / 2  # midpoint rule: second order
    return jnp.sum(w * c.h * jnp.sum(ymid, axis=1))


def _energy_point_loads(c: _Ctx):
    F = c.a["force"] * c.L_ref**2 / c.B_ref
    return -jnp.sum(F * c.points(c.model.loads))


def _energy_torques(c: _Ctx):
    T = c.a["torque"] * c.L_ref / c.B_ref
    return -jnp.sum(T * c.angles(c.model.torques))


#: The energy term of each declared effect (effects without an energy are constraints).
_ENERGY_TERMS = {"bending": _energy_bending, "angle_springs": _energy_angle_springs, "gravity": _energy_gravity,
                 "point_loads": _energy_point_loads, "torques": _energy_torques}


def _energy(c: _Ctx):
    return sum(_ENERGY_TERMS[name](c) for name in c.model.effects if name in _ENERGY_TERMS)


def energy(model: Model, q):
    """Dimensionless total potential energy (units ``B_ref / L_ref``) at primal ``q``."""
    return _energy(_Ctx(model, q))


def _constraints(c: _Ctx):
    m = c.model
    rows = []
    if m.pos_pairs:
        a = c.points([(p.element_a, p.fraction_a) for p in m.pos_pairs])
        b = c.points([(p.element_b, p.fraction_b) for p in m.pos_pairs])
        rows.append((a - b).reshape(-1))
    if m.sup_rows:  # vectorised: a per-row loop made the graph grow with the support count
        x = c.points([(r.element, r.fraction) for r in m.sup_rows])
        si = np.asarray([r.support for r in m.sup_rows], int)
        d = x - c.a["support_position"][si] / c.L_ref
        ang = c.a["support_angle"][si]
        roll = -jnp.sin(ang) * d[:, 0] + jnp.cos(ang) * d[:, 1]
        allrows = jnp.concatenate([d.reshape(-1), roll])  # (2 M + M,): x0, y0, x1, ... then rollers
        pick = []
        for i, r in enumerate(m.sup_rows):
            pick.extend([2 * len(m.sup_rows) + i] if r.kind == "roller" else [2 * i, 2 * i + 1])
        rows.append(allrows[np.asarray(pick, int)])
    if m.hard:
        rows.append(c.angles([(h.element, h.fraction) for h in m.hard]) - c.targets(m.hard))
    if m.sliders:  # frictionless sliding contact: the rod passes through the support point
        x = c.points_at([s.element for s in m.sliders], c.sigma)
        p = c.a["support_position"][np.asarray([s.support for s in m.sliders], int)] / c.L_ref
        rows.append((x - p).reshape(-1))
    if not rows:
        return jnp.zeros((0,), c.theta.dtype)
    return jnp.concatenate(rows)


def constraints(model: Model, q):
    """Equality constraints ``c(q) = 0`` (dimensionless lengths and angles)."""
    return _constraints(_Ctx(model, q))


def _tie_gaps(c: _Ctx):
    m = c.model
    if not m.ties:
        return jnp.zeros((0,), c.theta.dtype)
    a = c.points([(t[0], t[1]) for t in m.ties])
    b = c.points([(t[2], t[3]) for t in m.ties])
    ell = c.a["tie_length"] / c.L_ref
    d2 = jnp.sum((a - b) ** 2, axis=1)
    return (d2 - ell**2) / (2 * ell)  # <= 0 when slack; smooth at d = 0 (no norm)


def tie_gaps(model: Model, q):
    """Tie gaps ``g = (|x_a - x_b|^2 - l^2) / (2 l) <= 0`` (dimensionless)."""
    return _tie_gaps(_Ctx(model, q))


def _nodes(c: _Ctx):
    """Node positions (dimensionless), shape (E, N + 1, 2)."""
    steps = c.h[:, None, None] * jnp.cumsum(c.t, axis=1)
    return jnp.concatenate([jnp.zeros_like(steps[:, :1]), steps], axis=1) + c.start[:, None, :]


def _contact_gaps(c: _Ctx):
    """Contact gaps ``g <= 0`` (dimensionless): pairs (``r_a + r_b - dist``), then planes
    (``r - n_hat . (x - p)``); parameters from the stacked arrays (:func:`_contact_arrays`:
    one gather each, so the graph does not grow with the candidate count)."""
    m = c.model
    dtype = c.theta.dtype
    if not m.n_contacts:
        return jnp.zeros((0,), dtype)
    X = _nodes(c)
    rad = c.a["contact_radius"] / c.L_ref  # (E, C)
    out = []
    if m.contact_pairs:
        P = m.contact_pairs
        ea = np.asarray([p.element_a for p in P], int)
        nd = np.asarray([p.node for p in P], int)
        eb = np.asarray([p.element_b for p in P], int)
        sg = np.asarray([p.segment for p in P], int)
        ci = np.asarray([p.contact for p in P], int)
        dist = point_segment_distance(X[ea, nd], X[eb, sg], X[eb, sg + 1], xp=jnp)
        out.append(rad[ea, ci] + rad[eb, ci] - dist)
    if m.contact_planes:
        Q = m.contact_planes
        k = np.asarray([p.contact for p in Q], int)
        e = np.asarray([p.element for p in Q], int)
        nrm = c.a["plane_normal"][k]
        nrm = nrm / jnp.sqrt(jnp.sum(nrm**2, axis=1, keepdims=True))
        x = X[e, np.asarray([p.node for p in Q], int)]
        height = jnp.sum((x - c.a["plane_point"][k] / c.L_ref) * nrm, axis=1)
        out.append(rad[e, k] - height)
    return jnp.concatenate(out)


def contact_gaps(model: Model, q):
    """Contact gaps ``g <= 0`` of the candidates (dimensionless, units ``L_ref``): pairs first
    (``model.contact_pairs``), then planes (``model.contact_planes``)."""
    return _contact_gaps(_Ctx(model, q))


def lagrangian(model: Model, q, lam, mu):
    """``E(q) + lam . c(q) + mu . g(q)`` (dimensionless; ``g``: tie gaps, then contact gaps).
    The model comes first, as in :func:`energy` and :func:`constraints`; the former order
    ``lagrangian(q, lam, mu, model)`` still works (deprecated, warns once)."""
    if not isinstance(model, Model) and isinstance(mu, Model):
        warn_once("jaxdeploy.rods.planar.discrete.lagrangian(q, lam, mu, model)",
                  "lagrangian(model, q, lam, mu)")
        model, q, lam, mu = mu, model, q, lam
    c = _Ctx(model, q)
    out = _energy(c)
    if model.n_eq:
        out = out + jnp.dot(lam, _constraints(c))
    nt = len(model.ties)
    if nt:
        out = out + jnp.dot(mu[:nt], _tie_gaps(c))
    if model.n_contacts:
        out = out + jnp.dot(mu[nt:], _contact_gaps(c))
    return out


# -- geometry helpers in SI ----------------------------------------------------------------
def scales(model: Model):
    """``(L_ref, B_ref)``: mean element length (m) and mean stiffness (N m^2)."""
    c = _Ctx(model, jnp.zeros((model.n_q,)))
    return c.L_ref, c.B_ref


def node_positions(model: Model, q):
    """Node positions (m), shape (n_elements, n_segments + 1, 2)."""
    c = _Ctx(model, q)
    return _nodes(c) * c.L_ref


def point_positions(model: Model, q, points):
    """Positions (m) of ``points = ((element name, fraction), ...)``, shape (M, 2)."""
    idx = {e.name: i for i, e in enumerate(model.scene.elements)}
    for name, f in points:
        if name not in idx:
            raise ValueError(f"point names element {name!r}, which does not exist; elements are {list(idx)}")
        V.in_range("point fraction", f, 0.0, 1.0)
    c = _Ctx(model, q)
    return c.points([(idx[n], float(f)) for n, f in points]) * c.L_ref


def _layout_state(model: Model, xp):
    """:func:`initial_guess` with the array module ``xp`` (``numpy`` for a concrete model)."""
    sc = model.scene
    n = model.n
    a = model.arrays if model.arrays is not None else scene_arrays(model, xp)
    L = a["L"]
    dtype = L.dtype
    L_ref = xp.mean(L)
    Ln = L / L_ref
    h = Ln / n
    kappa = a["kappa"] * L_ref if "natural_curvature" in model.effects else None
    ang = xp.stack([xp.asarray(e.angle, dtype) for e in sc.elements])
    s_mid = (xp.arange(n, dtype=dtype) + 0.5)[None, :] * h[:, None]
    theta = ang[:, None] + (0.0 * s_mid if kappa is None else kappa[:, None] * s_mid)
    start = xp.stack([xp.asarray(e.start, dtype) for e in sc.elements]) / L_ref
    if model.phi_ref:
        e = np.asarray([p[0] for p in model.phi_ref], int)
        f = np.asarray([p[1] for p in model.phi_ref], float)
        phi = ang[e] + (0.0 if kappa is None else kappa[e] * f * Ln[e])
    else:
        phi = xp.zeros((0,), dtype)
    lam = xp.zeros((model.n_y - model.n_q,), dtype)
    sigma = xp.asarray([s.fraction for s in model.sliders], dtype)
    return xp.concatenate([theta.reshape(-1), start.reshape(-1), phi, sigma, lam])


def initial_guess(model: Model):
    """Flat solver vector from the scene layout (straight or naturally curved elements).

    A concrete model is laid out by NumPy on the host (eager JAX stacks of one scalar per
    element compiled a kernel per stack: seconds on a 2,000-element network); a traced one in JAX."""
    import jax

    leaves, treedef = jax.tree_util.tree_flatten(model)
    if any(isinstance(x, jax.core.Tracer) for x in leaves):
        return _layout_state(model, jnp)
    host = jax.tree_util.tree_unflatten(treedef, [np.asarray(x) if isinstance(x, jax.Array) else x for x in leaves])
    return jnp.asarray(_layout_state(host, np))


def state_from_shape(model: Model, theta, start, phi=None):
    """Flat solver vector from segment angles ``theta`` (rad, (E, N)) and element origins
    ``start`` (m, (E, 2)); joint angles default to the first members' tangents; zero multipliers."""
    c = _Ctx(model, jnp.zeros((model.n_q,)))
    theta = jnp.asarray(theta, c.L.dtype).reshape(model.n_elements, model.n)
    start = jnp.asarray(start, c.L.dtype).reshape(model.n_elements, 2) / c.L_ref
    if phi is None:
        c2 = _Ctx(model, jnp.concatenate([theta.reshape(-1), start.reshape(-1), jnp.zeros((model.n_q - theta.size - start.size,))]))
        phi = c2.angles(model.phi_ref) if model.phi_ref else jnp.zeros((0,), c.L.dtype)
    lam = jnp.zeros((model.n_y - model.n_q,), c.L.dtype)
    sigma = jnp.asarray([s.fraction for s in model.sliders], c.L.dtype)
    return jnp.concatenate([theta.reshape(-1), start.reshape(-1), jnp.asarray(phi, c.L.dtype), sigma, lam])
