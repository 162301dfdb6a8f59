r"""The deployment path: the rod network's quasi-static shape along the inflation sequence.

Theory and choices: ``docs/theory/path.md``. In short:

* **Element states** (:func:`element_states`): the inflation layer
  (:func:`jaxdeploy.physics.inflation.simulate`) gives, at each injected volume ``V``, each
  tube's supply pressure ``P``, bulged fraction ``s`` (of its reference length) and deployed
  length ``L_e(V)`` (m). Between the sequence's volume steps the states are interpolated
  linearly in ``V`` (the inflation layer's own resolution: one volume step).
* **Partially deployed element** (:func:`segment_profile`): a rod of rest length ``L_e(V)``
  whose part behind the front(s) has the deployed stiffness ``B_eq(P)`` (the element's law)
  and whose unbulged part has the bare tube's ``B_tube = E I``, ``E = 3 mu`` (incompressible,
  small strain), ``I = pi R^3 H`` (thin wall; :func:`bare_tube_stiffness`; pressure independent,
  a documented simplification). The stiff share of the current arclength is
  ``phi = s / s_cap`` (it reaches 1 exactly when the element caps at ``L_s``, where the
  paper's measured ``B_eq(P)`` describes the whole deployed element). Where the bulge
  nucleates is the option ``nucleation``: ``"start"`` (default: at the element's arc-length
  origin, one front travelling to its end), ``"end"`` (the reverse) or ``"centre"`` (two fronts
  travelling outward). A segment straddling a front has the series (compliance-weighted)
  stiffness of its two parts, so the profile is continuous in ``V``.
* **Path** (:func:`deployment_path`): Newton solves frame by frame, each warm-started from
  the last accepted state, with the reduced-Hessian stability verdict at each; one compiled
  topology for every frame (the model's lengths, pressures and profile are array leaves).
  A step that does not converge, or whose nodes move by more than ``snap_tol`` mean element
  lengths, is halved (up to ``max_refine`` times); a sub-step that still jumps at the finest
  level is a **snap** (a fold of the path) and is reported, not hidden. A jump across a
  nucleation of the inflation sequence is the tubes' own snap (located by the inflation layer
  to one volume step): it is accepted without refinement and reported with that cause. Where the smallest
  eigenvalue changes sign the path parameter is **bisected** to the bifurcation, which is
  reported with its critical mode; the structure then follows the branch reached from the
  unstable state perturbed along that mode (:func:`jaxdeploy.rods.planar.solve.perturb`, sign
  ``+`` first, then ``-``, amplitudes growing from ``branch_amplitude``). Models solved on the
  sparse path with more than :data:`jaxdeploy.rods.planar.solve.DENSE_STABILITY_MAX` primal unknowns
  get the verdict from the factorisation's inertia without an eigenpair: the bifurcation is
  still located, but without a mode its branch cannot be followed (reported ``branch: None``).
"""

from __future__ import annotations

import dataclasses
import math
import time

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from jaxdeploy import _validate as V
from jaxdeploy.jsonio import schema_id
from jaxdeploy.physics.inflation import (
    DeploymentModel,
    Fluctuations,
    Inflatable,
    Network,
    Sequence,
    deployment_model,
    full_deployment_volume,
    linear_injection,
    simulate,
)
from jaxdeploy.physics.inflation import paper as _paper
from jaxdeploy.physics.tube import Tube
from jaxdeploy.results import name as result_name
from jaxdeploy.rods.planar import discrete as R
from jaxdeploy.rods.planar.scene import Scene
from jaxdeploy.rods.planar.solve import DENSE_STABILITY_MAX, check_options, perturb, solve, stability

__all__ = ["NUCLEATION", "SCHEMA", "bare_tube_stiffness", "network_for_scene", "ElementStates", "element_states",
           "segment_profile", "PathModel", "DeploymentPath", "deployment_path"]

#: Where a bulge nucleates along its element (see the module doc).
NUCLEATION = ("start", "end", "centre")
#: ``schema`` key of the frames JSON (:meth:`DeploymentPath.to_dict`).
SCHEMA = schema_id("deploy-path")


def _count(name: str, value, lowest: int, highest: int | None = None) -> int:
    """``value`` as an int in ``[lowest, highest]``; booleans, floats and strings are refused."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < lowest \
            or (highest is not None and value > highest):
        allowed = f"an integer >= {lowest}" if highest is None else f"an integer in [{lowest}, {highest}]"
        raise ValueError(f"{name} must be {allowed}, got {value!r}")
    return int(value)


def bare_tube_stiffness(tube) -> float:
    """Bending stiffness (N m^2) of the bare (unbulged) rubber tube: ``B_tube = E I``.

    ``E = 3 mu`` (incompressible, small strain; ``mu`` the material's shear modulus) and the
    thin-wall second moment ``I = pi R^3 H`` (``R`` mid-surface radius, ``H`` wall); for the
    paper's tube (``R = 3.7 mm``, ``H = 1 mm``) the exact annulus ``pi/4 (R_o^4 - R_i^4)`` is 1.8 %
    larger. The reference geometry is used at every pressure (the unbulged part's
    inflation before the peak, ``l1 <= l1_m``, is not modelled in ``I``).
    """
    if not isinstance(tube, Tube):
        raise ValueError(f"tube must be a jaxdeploy.physics.Tube, got {type(tube).__name__}")
    mu = float(np.asarray(tube.material.mu))
    R_, H = float(np.asarray(tube.radius)), float(np.asarray(tube.thickness))
    return 3.0 * mu * math.pi * R_**3 * H


def network_for_scene(scene: Scene, *, fluctuation: float = _paper.FLUCTUATION, seed: int = 0,
                      radius: float = _paper.RADIUS, shell_radius: float = _paper.SHELL_RADIUS,
                      length_ratio: float = _paper.LENGTH / _paper.SHELL_LENGTH) -> Network:
    """One inflatable per scene element, all on one supply ``"main"`` (the wing's syringe).

    Each is the paper's latex core (:func:`jaxdeploy.physics.inflation.paper_tube`, radius
    ``radius``) in a shell of radius ``shell_radius`` whose length is the element's length
    ``L_e`` (so the fully deployed network is the scene), with core length
    ``length_ratio L_e`` (default the paper's ``10 / 17.5``: the undeployed network is the
    scene scaled by it). ``fluctuation``: plateau fluctuation ``F`` (default the paper's
    inferred 0.15, :data:`jaxdeploy.physics.inflation.paper.FLUCTUATION`; 0: none declared).
    """
    if not isinstance(scene, Scene):
        raise ValueError(f"scene must be a Scene, got {type(scene).__name__}")
    V.in_range("length_ratio", length_ratio, 1e-3, 1.0 - 1e-9)
    V.nonnegative("fluctuation", fluctuation)
    seed = _count("seed", seed, 0)
    els = []
    for e in scene.elements:
        Le = float(np.asarray(e.length))
        els.append(Inflatable(_paper.paper_tube(radius=radius, length=length_ratio * Le),
                              shell_radius=shell_radius, shell_length=Le))
    fl = Fluctuations(float(fluctuation), _paper.CORRELATION, int(seed)) if fluctuation > 0 else None
    return Network(tuple(els), fluctuations=fl)


class ElementStates(eqx.Module):
    """States of the network's elements at the inflation sequence's volume steps (SI).

    ``volume`` (steps,): injected volume of the first supply, m^3 (the path parameter);
    ``pressure`` (steps, E): each element's supply pressure, Pa; ``lengths`` (steps, E): deployed
    lengths, m; ``fraction`` (steps, E): bulged fraction ``s`` of the reference length;
    ``stiff_share`` (steps, E): ``phi = s / s_cap`` (share of the arclength at ``B_eq``).
    """

    volume: np.ndarray
    supply_pressure: np.ndarray
    pressure: np.ndarray
    lengths: np.ndarray
    fraction: np.ndarray
    stiff_share: np.ndarray

    def at(self, v):
        """``(pressure, lengths, stiff_share, supply_pressure)`` at volume ``v`` (linear between steps)."""
        x = self.volume
        f = lambda a: np.array([np.interp(v, x, a[:, j]) for j in range(a.shape[1])])  # noqa: E731
        return f(self.pressure), f(self.lengths), f(self.stiff_share), f(self.supply_pressure)


def element_states(seq, model) -> ElementStates:
    """:class:`ElementStates` from a recorded :class:`~jaxdeploy.physics.inflation.Sequence` and
    its :class:`~jaxdeploy.physics.inflation.DeploymentModel` (no recomputation: the same numbers)."""
    if not isinstance(seq, Sequence):
        raise ValueError(f"seq must be an inflation Sequence (jaxdeploy.physics.inflation.simulate), "
                         f"got {type(seq).__name__}")
    if not isinstance(model, DeploymentModel):
        raise ValueError(f"model must be a DeploymentModel (jaxdeploy.physics.inflation.deployment_model), "
                         f"got {type(model).__name__}")
    if seq.lengths is None:
        raise ValueError("seq must be recorded (simulate(..., record=True)) to give element states")
    P = np.asarray(seq.pressure)
    sup = np.asarray(model.supply_index)
    s = np.asarray(seq.fraction)
    return ElementStates(volume=np.asarray(seq.injected)[:, 0], supply_pressure=P, pressure=P[:, sup],
                         lengths=np.asarray(seq.lengths), fraction=s,
                         stiff_share=np.clip(s / np.asarray(model.s_cap)[None, :], 0.0, 1.0))


def segment_profile(phi, ratio, n: int, nucleation: str = "start"):
    """Per-segment factor ``w_ek`` on ``B_eq`` (shape (E, n)) of partially deployed elements.

    ``phi`` (E,): stiff share of each element's arclength; ``ratio`` (E,): ``B_tube / B_eq``.
    Segment ``k`` covers ``[k/n, (k+1)/n]`` of the arclength; ``beta_k`` is its share behind the
    front(s) (``nucleation`` picks where they start, see the module doc) and
    ``1 / w_k = beta_k + (1 - beta_k) / ratio`` (compliances in series).
    """
    V.one_of("nucleation", nucleation, NUCLEATION)
    n = _count("n", n, 1)
    V.finite("phi", phi)
    V.positive("ratio", ratio)
    if np.ndim(phi) != 1 or np.shape(ratio) != np.shape(phi):
        raise ValueError(f"phi and ratio must be 1-d arrays of one length (one entry per element), got shapes "
                         f"{np.shape(phi)} and {np.shape(ratio)}")
    phi = np.clip(np.asarray(phi, float), 0.0, 1.0)[:, None]
    lo = np.arange(n)[None, :] / n
    hi = lo + 1.0 / n
    if nucleation == "start":
        a, b = 0.0 * phi, phi
    elif nucleation == "end":
        a, b = 1.0 - phi, 1.0 + 0.0 * phi
    else:
        a, b = 0.5 - phi / 2, 0.5 + phi / 2
    beta = np.clip((np.minimum(hi, b) - np.maximum(lo, a)) * n, 0.0, 1.0)
    ratio = np.asarray(ratio, float)[:, None]
    return 1.0 / (beta + (1.0 - beta) / ratio)


class PathModel:
    """The planar model of ``scene`` driven by element states (one topology for every state).

    ``supply_of`` maps each scene supply to the element whose pressure it carries. Calling
    :meth:`at` gives the :class:`~jaxdeploy.rods.planar.discrete.Model` at volume ``v`` (lengths,
    supply pressures and the stiffness profile replaced; nothing re-assembled)."""

    def __init__(self, scene: Scene, states: ElementStates, b_tube, n_segments: int, nucleation: str):
        V.one_of("nucleation", nucleation, NUCLEATION)
        self.scene, self.states, self.nucleation = scene, states, nucleation
        self.b_tube = np.asarray(b_tube, float)
        self.base = R.assemble(scene, n_segments, stiffness_profile=True)
        self.n = int(n_segments)
        names = [s.name for s in scene.supplies]
        self.supply_of = []
        for sname in names:
            idx = [i for i, e in enumerate(scene.elements) if e.supply == sname]
            self.supply_of.append(idx[0] if idx else None)
        self.laws = [e.law for e in scene.elements]
        # Where the driven parameters sit among the model's flattened leaves, found once: a frame's
        # model is then one device transfer and one unflatten (equinox tree_at on the whole model
        # and a conversion per leaf cost ~0.3 s a frame at 16 elements; profile in
        # benchmarks/RESULTS_path.md)
        base = self.base.with_scene(self.base.scene)  # no stale packed arrays
        marks = [object() for _ in range(len(scene.elements) + len(scene.supplies) + 1)]
        E, S = len(scene.elements), len(scene.supplies)
        marked = eqx.tree_at(lambda m: [e.length for e in m.scene.elements], base, marks[:E])
        marked = eqx.tree_at(lambda m: [p.pressure for p in m.scene.supplies], marked, marks[E:E + S])
        marked = eqx.tree_at(lambda m: m.profile, marked, marks[-1])
        leaves, self._treedef = jax.tree_util.tree_flatten(marked)
        where = {id(x): i for i, x in enumerate(leaves)}
        self._slots = [where[id(x)] for x in marks]
        self._leaves = jax.tree_util.tree_leaves(base)
        assert len(self._leaves) == len(leaves)

    def parameters(self, v):
        """``(lengths m, scene-supply pressures Pa, profile, B_eq N m^2)`` at volume ``v``."""
        P, L, phi, _ = self.states.at(v)
        p_sup = np.array([P[i] if i is not None else float(np.asarray(s.pressure))
                          for i, s in zip(self.supply_of, self.scene.supplies)])
        B = np.asarray(_stiffnesses(self.laws, np.asarray(P, float)))
        if not np.all(B > 0):
            i = int(np.argmin(B))
            raise ValueError(f"element {self.scene.elements[i].name!r} bending stiffness B_eq(P={P[i]!r} Pa) must be "
                             f"> 0 along the path, got {B[i]!r} N m^2")
        prof = segment_profile(phi, self.b_tube / B, self.n, self.nucleation)
        return L, p_sup, prof, B

    def at(self, v) -> R.Model:
        L, p_sup, prof, _ = self.parameters(v)
        new = jax.device_put([np.asarray(x, float) for x in L] + [np.asarray(x, float) for x in p_sup]
                             + [np.asarray(prof, float)])
        leaves = list(self._leaves)
        for i, x in zip(self._slots, new):
            leaves[i] = x
        return jax.tree_util.tree_unflatten(self._treedef, leaves)


@eqx.filter_jit
def _stiffnesses(laws, P):
    """``B_e = law_e(P_e)`` (N m^2) of every element in one compiled call (not one eager call per law)."""
    return jnp.stack([jnp.asarray(law(P[i]), P.dtype) for i, law in enumerate(laws)])


@dataclasses.dataclass
class DeploymentPath:
    """Frames of a deployment path (SI). Arrays have the frame axis first.

    ``volume`` (F,) m^3; ``pressure`` (F, supplies) Pa (inflation supplies); ``lengths`` and
    ``fraction`` (F, E); ``nodes`` (F, E, n+1, 2) m; ``converged``, ``stable`` (F,);
    ``min_eigenvalue`` (F,) (dimensionless, see :mod:`jaxdeploy.rods.planar.solve`); ``result`` (F,)
    result names; ``bifurcations``: dicts with ``volume`` (m^3), ``pressure`` (Pa),
    ``frames`` (the two frames around it), ``mode`` (``dominant_element`` and per-element
    ``amplitude``), ``branch`` (``"+"``, ``"-"`` or None when no stable branch was reached);
    ``snaps``: dicts with ``volume_interval`` (m^3), ``pressure`` (Pa), ``jump_m``.
    """

    element_names: tuple
    supply_names: tuple
    volume: np.ndarray
    pressure: np.ndarray
    lengths: np.ndarray
    fraction: np.ndarray
    nodes: np.ndarray
    converged: np.ndarray
    stable: np.ndarray
    min_eigenvalue: np.ndarray
    result: list
    bifurcations: list
    snaps: list
    info: dict
    sequence: object = None
    states: object = None

    @property
    def ok(self) -> bool:
        return bool(np.all(self.converged))

    def to_dict(self, with_nodes: bool = True) -> dict:
        """The frames JSON (``schema`` :data:`SCHEMA`)."""
        frames = []
        for i in range(len(self.volume)):
            fr = {"index": i, "volume": float(self.volume[i]),
                  "pressure": float(self.pressure[i, 0]),
                  "pressures": {s: float(self.pressure[i, k]) for k, s in enumerate(self.supply_names)},
                  "lengths": {e: float(self.lengths[i, k]) for k, e in enumerate(self.element_names)},
                  "bulged_fraction": {e: float(self.fraction[i, k]) for k, e in enumerate(self.element_names)},
                  "converged": bool(self.converged[i]), "stable": bool(self.stable[i]),
                  "min_eigenvalue": float(self.min_eigenvalue[i]), "result": self.result[i]}
            if with_nodes:
                fr["nodes_m"] = {e: self.nodes[i, k].tolist() for k, e in enumerate(self.element_names)}
            frames.append(fr)
        return {"schema": SCHEMA, "units": "volume m^3, pressure Pa, lengths m, nodes m",
                "path_parameter": "volume", **self.info, "frames": frames,
                "bifurcations": self.bifurcations, "snaps": self.snaps}


def _lref(m) -> float:
    """``L_ref`` of ``m`` (m): the mean element length, as :func:`jaxdeploy.rods.planar.discrete.scales`."""
    return float(np.mean(jax.device_get([e.length for e in m.scene.elements])))


def _rescale(y, m_old, m_new):
    """Warm start across a change of ``L_ref``: keep the element origins' physical positions."""
    E = m_new.n_elements
    i0 = E * m_new.n
    y = np.array(y)  # a host copy: no device program per step
    y[i0: i0 + 2 * E] *= _lref(m_old) / _lref(m_new)
    return y


def _first_guess(pm: PathModel, m):
    """Layout guess at the first frame: the better (smaller constraint residual) of the scene
    layout and the layout scaled about the first support by the mean length ratio."""
    y = R.initial_guess(m)
    sc = pm.scene
    ratio = float(np.mean([float(np.asarray(a.length)) / float(np.asarray(b.length))
                           for a, b in zip(m.scene.elements, sc.elements)]))
    p0 = np.asarray(sc.supports[0].position, float) if sc.supports else np.zeros(2)
    starts = np.stack([np.asarray(e.start, float) for e in sc.elements])
    theta = np.stack([np.full(m.n, float(np.asarray(e.angle))) for e in sc.elements])
    if any(e.curvature is not None for e in sc.elements):
        return y
    y2 = R.state_from_shape(m, theta, p0 + ratio * (starts - p0))
    res = lambda z: float(jnp.max(jnp.abs(R.constraints(m, R.split_state(m, z)[0])))) if m.n_eq else 0.0  # noqa: E731
    return y2 if res(y2) < res(y) else y


@eqx.filter_jit
def _verdict(model, y, tol):
    lmin, mode = stability(model, y)
    return lmin, jnp.where(jnp.isfinite(mode), mode, 0.0), lmin > -tol


def _with_verdict(model, eq, tol):
    """``eq`` with the reduced-Hessian verdict of :func:`jaxdeploy.rods.planar.solve.stability` (as
    ``solve(..., stability=True)`` computes it), compiled once per topology."""
    lmin, mode, ok = _verdict(model, eq.y, float(tol))
    stable = jnp.logical_and(eq.converged, ok)
    return eqx.tree_at(lambda e: (e.stable, e.min_eigenvalue, e.mode), eq, (stable, lmin, mode),
                       is_leaf=lambda x: x is None)


def _snap_cause(nucleated) -> str:
    if nucleated:
        return (f"nucleation of {', '.join(nucleated)}: the tubes' own snap (the pressure falls from P_m to the "
                "plateau at fixed volume and the bulged fractions jump)")
    return "fold of the rod network"


def _mode_summary(model, eq, names):
    th = np.asarray(eq.mode)[: model.n_elements * model.n].reshape(model.n_elements, model.n)
    amp = np.max(np.abs(th), axis=1)
    amp = amp / amp.max() if amp.max() > 0 else amp
    return {"dominant_element": names[int(np.argmax(amp))],
            "amplitude": {n: float(a) for n, a in zip(names, amp)}}


def deployment_path(scene: Scene, network: Network | None = None, *, frames: int = 24, v_end=None,
                    inflation_steps: int = 2400, n_segments: int = 16, nucleation: str = "start",
                    snap_tol: float = 0.25, max_refine: int = 5, bisect_rtol: float = 1e-6,
                    branch_amplitude: float = 0.02, stability_tol: float = 1e-9, linear_solver: str = "auto",
                    max_steps: int = 100, throw: bool = False) -> DeploymentPath:
    """The deployment path of ``scene`` inflated as ``network`` (element ``i`` of the network is
    element ``i`` of the scene; default :func:`network_for_scene`).

    ``frames`` (>= 2) frames at equally spaced injected volumes from 0 to ``v_end`` (m^3; default
    1.02 times the volume at which every element is fully deployed, taken at the nominal plateau:
    with plateau fluctuations the last frame can be short of full deployment by a few tenths of
    a percent in stiff share or length, see ``docs/reliability.md``), on the inflation
    sequence's grid of ``inflation_steps`` steps (rounded up to a multiple of ``frames - 1``; the
    accuracy of the pressure path and of the events). ``n_segments`` per element (errors
    ``O(n^-2)``). ``nucleation``: see the module doc. ``snap_tol``: largest node displacement,
    in mean element lengths, of an accepted (sub-)step; ``max_refine``: halvings of a step
    (cost: each halving one more solve). ``bisect_rtol``: bifurcation located to this
    fraction of ``v_end``. ``branch_amplitude`` (rad): initial mode amplitude when following a
    branch. The frames at the grid volumes carry the inflation layer's numbers unchanged.
    ``throw``: raise a ``RuntimeError`` naming the failed frames (and the inflation sequence's
    failure) instead of returning them with ``converged = False`` and their ``result`` names.
    """
    t0 = time.perf_counter()
    if not isinstance(scene, Scene):
        raise ValueError(f"scene must be a Scene, got {type(scene).__name__}")
    if not isinstance(throw, bool):
        raise ValueError(f"throw must be a bool, got {throw!r}")
    frames = _count("frames", frames, 2)
    inflation_steps = _count("inflation_steps", inflation_steps, 1)
    max_refine = _count("max_refine", max_refine, 0, 12)
    # the rod options too, before the inflation sequence is traced (assemble and solve would
    # refuse them only after it)
    if isinstance(n_segments, bool) or not isinstance(n_segments, (int, np.integer)) or n_segments < 2:
        raise ValueError(f"n_segments must be an integer >= 2, got {n_segments!r}")
    check_options(max_steps, None, None, stability_tol, linear_solver)
    V.positive("snap_tol", snap_tol)
    V.in_range("bisect_rtol", bisect_rtol, 0.0, 1.0, lower_open=True, upper_open=True)
    V.positive("branch_amplitude", branch_amplitude)
    V.one_of("nucleation", nucleation, NUCLEATION)
    if v_end is not None:
        V.positive("v_end", v_end)
    network = network_for_scene(scene) if network is None else network
    if not isinstance(network, Network):
        raise ValueError(f"network must be a jaxdeploy.physics.inflation.Network, got {type(network).__name__}")
    if len(network.elements) != len(scene.elements):
        raise ValueError(f"network must have one inflatable per scene element ({len(scene.elements)}), "
                         f"got {len(network.elements)}")
    dmodel = deployment_model(network)
    # scene supplies must be fed by one inflation supply each
    sup = np.asarray(dmodel.supply_index)
    for s in scene.supplies:
        feeders = {int(sup[i]) for i, e in enumerate(scene.elements) if e.supply == s.name}
        if len(feeders) > 1:
            raise ValueError(f"scene supply {s.name!r} must be fed by one network supply, got "
                             f"{sorted(network.supply_names[k] for k in feeders)}")
    if v_end is None:
        v_end = 1.02 * float(full_deployment_volume(dmodel)[0])
    V.positive("v_end", v_end)
    per = -(-inflation_steps // (frames - 1))
    injected = linear_injection(float(v_end), per * (frames - 1))
    seq = simulate(dmodel, injected, throw=throw)
    states = element_states(seq, dmodel)
    pm = PathModel(scene, states, [bare_tube_stiffness(e.tube) for e in network.elements], n_segments, nucleation)
    names = scene.element_names
    frame_idx = np.arange(frames) * per
    v_frames = states.volume[frame_idx]
    kw = dict(stability_tol=stability_tol, linear_solver=linear_solver, max_steps=max_steps)

    def run(m, y, verdict=True):
        """Solve; the stability verdict only when asked (a rejected probe does not need it)."""
        if m.n_q > DENSE_STABILITY_MAX:  # the sparse inertia verdict lives inside the solve
            return solve(m, y, stability=verdict, **kw)
        eq = solve(m, y, stability=False, **kw)
        return _with_verdict(m, eq, stability_tol) if verdict else eq

    def disp(a, b):
        return float(np.max(np.linalg.norm(np.asarray(a.nodes) - np.asarray(b.nodes), axis=-1)))

    bifurcations, snaps = [], []
    v_nucleation = np.asarray(seq.nucleation_volume)
    counters = {"solves": 0}

    def locate(va, ea, ma, vb, eb, mb, frame):
        """Bisect ``[va, vb]`` (stable at ``va``, unstable at ``vb``); then follow the branch."""
        y = ea.y
        m_lo = ma
        tol = bisect_rtol * float(v_end)
        e_hi, m_hi = eb, mb
        while vb - va > tol:
            vm = 0.5 * (va + vb)
            mm = pm.at(vm)
            em = run(mm, _rescale(y, m_lo, mm))
            counters["solves"] += 1
            if not bool(em.converged):
                break
            if bool(em.stable):
                va, y, m_lo = vm, em.y, mm
            else:
                vb, e_hi, m_hi = vm, em, mm
        vstar = 0.5 * (va + vb)
        P, _, _, _ = pm.states.at(vstar)
        rec = {"volume": vstar, "pressure": float(np.interp(vstar, states.volume, states.supply_pressure[:, 0])),
               "volume_bracket": [va, vb], "frames": [frame - 1, frame],
               "min_eigenvalue_past": float(e_hi.min_eigenvalue), "mode": _mode_summary(m_hi, e_hi, names),
               "branch": None}
        # follow: perturb the unstable state along its critical mode, solve at the step's end
        best = None
        for amp in (branch_amplitude, 4 * branch_amplitude, 16 * branch_amplitude):
            for sign, label in ((1.0, "+"), (-1.0, "-")):
                g = perturb(m_hi, e_hi, sign * amp)
                e2 = run(mb, _rescale(g, m_hi, mb))
                counters["solves"] += 1
                if bool(e2.converged) and bool(e2.stable):
                    best = (e2, label)
                    break
            if best is not None:
                break
        if best is not None:
            rec["branch"] = best[1]
            rec["branch_amplitude_rad"] = amp
            eb = best[0]
        bifurcations.append(rec)
        return eb

    def advance(va, ea, ma, vb, depth, frame):
        """Solve at ``vb`` from the accepted state ``ea`` at ``va``, halving on trouble."""
        mb = pm.at(vb)
        eb = run(mb, _rescale(ea.y, ma, mb), verdict=False)
        counters["solves"] += 1
        ok = bool(eb.converged)
        jump = disp(ea, eb) if ok else np.inf
        dv = float(states.volume[1] - states.volume[0])
        nuc = [names[i] for i, x in enumerate(v_nucleation) if va - dv <= x <= vb + dv]
        # a jump across a nucleation is the inflation layer's own (located by it to one volume
        # step): accept it; any other jump is refined until it shrinks or proves to be a snap
        if (not ok or (jump > snap_tol * _lref(mb) and not nuc)) and depth < max_refine:
            vm = 0.5 * (va + vb)
            em, mm = advance(va, ea, ma, vm, depth + 1, frame)
            if not bool(em.converged):
                return em, mm
            return advance(vm, em, mm, vb, depth + 1, frame)
        if mb.n_q <= DENSE_STABILITY_MAX:
            eb = _with_verdict(mb, eb, stability_tol)
        else:
            eb = run(mb, eb.y)
        if ok and jump > snap_tol * _lref(mb):
            last = snaps[-1] if snaps else None
            if last is not None and last["frames"] == [frame - 1, frame] and last["volume_interval"][1] >= va:
                # adjacent sub-steps of one event: one report
                last["volume_interval"][1] = vb
                last["jump_m"] = max(last["jump_m"], jump)
                last["nucleated"] = [n for n in names if n in set(last["nucleated"]) | set(nuc)]
                last["cause"] = _snap_cause(last["nucleated"])
                last["nucleation_volumes"] = {n: float(v_nucleation[names.index(n)]) for n in last["nucleated"]}
                return eb, mb
            cause = _snap_cause(nuc)
            snaps.append({"volume_interval": [va, vb], "cause": cause, "nucleated": nuc,
                          "nucleation_volumes": {n: float(v_nucleation[names.index(n)]) for n in nuc},
                          "pressure": float(np.interp(vb, states.volume, states.supply_pressure[:, 0])),
                          "jump_m": jump, "frames": [frame - 1, frame],
                          "min_eigenvalue_before": float(ea.min_eigenvalue)})
        elif ok and bool(ea.stable) and not bool(eb.stable):
            eb = locate(va, ea, ma, vb, eb, mb, frame)
        return eb, mb

    m0 = pm.at(v_frames[0])
    e = run(m0, _first_guess(pm, m0))
    counters["solves"] += 1
    eqs = [e]
    good = (v_frames[0], e, m0)  # last accepted state (the guess of the next step)
    for k in range(1, frames):
        e, m = advance(*good, v_frames[k], 0, k)
        eqs.append(e)
        if bool(e.converged):
            good = (v_frames[k], e, m)
    out = DeploymentPath(
        element_names=names, supply_names=network.supply_names, volume=v_frames,
        pressure=states.supply_pressure[frame_idx], lengths=states.lengths[frame_idx],
        fraction=states.fraction[frame_idx], nodes=np.stack([np.asarray(q.nodes) for q in eqs]),
        converged=np.array([bool(q.converged) for q in eqs]), stable=np.array([bool(q.stable) for q in eqs]),
        min_eigenvalue=np.array([float(q.min_eigenvalue) for q in eqs]),
        result=[result_name(q.result) for q in eqs], bifurcations=bifurcations, snaps=snaps,
        info={"n_frames": frames, "v_end": float(v_end), "inflation_steps": int(per * (frames - 1)),
              "n_segments": int(n_segments), "nucleation": nucleation, "elements": list(names),
              "effects": {"network": list(network.effects), "rods": list(pm.base.effects)},
              "bare_tube_stiffness_Nm2": {n: float(b) for n, b in zip(names, pm.b_tube)},
              "solves": counters["solves"], "seconds": time.perf_counter() - t0,
              "max_volume_error": float(np.max(np.asarray(seq.volume_error)))},
        sequence=seq, states=states)
    if throw and not out.ok:
        bad = [i for i in range(frames) if not out.converged[i]]
        raise RuntimeError(f"jaxdeploy.rods.path.deployment_path: frames {bad} failed "
                           f"({sorted({out.result[i] for i in bad})}; see DeploymentPath.result)")
    return out
