r"""A gridshell inflated from flat (paper Fig. 4b; ``docs/theory/path.md#gridshell-from-flat``).

The network of a Chebyshev net's grid lines is laid flat on the footprint of its target (the net's
joints projected onto the boundary plane, the rod ends pinned at the net's attachment points on the
boundary contour), every element at its core length ``L = L_s / 1.75`` (the paper's tubes): it
cannot reach its anchors inextensibly, so stretching is declared (:func:`jaxdeploy.rods.spatial.with_stretch`:
the bare tube's ``EA`` for the unbulged core, ``DEPLOYED_RATIO EA`` for the deployed part). The
inflation layer's sequence (:func:`jaxdeploy.physics.inflation.simulate`, one inflatable per element,
the paper's latex core in a shell of the element's net length ``L_s``) gives at each injected volume
every element's length, supply pressure and stiff share; the element's edges get the deployed
stiffness ``B_eq(P)`` behind the front and the bare tube's ``B_tube`` ahead of it
(:func:`jaxdeploy.rods.path.segment_profile`, compliances in series), its axial stiffness from its
unbulged core. :func:`jaxdeploy.rods.spatial.path.spatial_path` follows the equilibrium: the flat network
is in tension, compresses as the elements grow past the anchor distances and buckles out of plane.

Branch selector (dome up): at a bifurcation the critical mode is followed with the sign that raises
the mean height of the nodes (:func:`mean_height`); no load or imperfection is compiled. At full
deployment (every element at ``L_s``) the frame is the released dome of
:func:`jaxdeploy.rods.gridshell.deploy` on the same net (compared in :func:`gridshell_path`).

Supplies: ``"single"`` (every element on one supply) or ``"rows"`` (one supply per family of grid
lines, ``"u"`` and ``"v"``); a schedule (:mod:`jaxdeploy.rods.gridshell.schedule`) injects them in turn.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from jaxdeploy import _validate as V
from jaxdeploy.physics.inflation import (Inflatable, Network, SupplyLine, deployment_model, full_deployment_volume,
                                        simulate)
from jaxdeploy.physics.inflation import paper as _paper
from jaxdeploy.rods.gridshell.nets import ChebyshevNet
from jaxdeploy.rods.gridshell.shell import Gridshell, gridshell, with_lengths
from jaxdeploy.rods.path import bare_tube_stiffness, element_states, segment_profile
from jaxdeploy.rods.spatial.path import spatial_path
from jaxdeploy.rods.spatial import (CORE_RATIO, Rod3, Support3, assemble, bare_tube_axial_stiffness,
                                    element_axial_stiffness, initial_guess, with_stretch)

__all__ = ["SUPPLIES", "SUPPLY_NAMES", "flat_gridshell", "gridshell_network", "GridshellPathModel", "mean_height",
           "mode_summary", "joint_symmetries", "gridshell_path", "BUMP_THRESHOLD", "SYMMETRY_TOL"]

SUPPLIES = ("single", "rows")
#: The supplies' names of each choice of ``supplies``.
SUPPLY_NAMES = {"single": ("main",), "rows": ("u", "v")}
#: The dome-up branch selector: a declared upward load per length ``LIFT B_tube / R^3`` on every
#: edge at the path's start, removed linearly with the path parameter (zero on the last frame;
#: ``docs/theory/path.md#gridshell-from-flat``).
LIFT = 30.0
#: A joint is a bump (a local extremum of the height over the net's neighbours) only where its
#: height exceeds this share of the frame's largest height (and 1e-9 of the footprint radius).
BUMP_THRESHOLD = 0.05
#: A net symmetry is kept where the heights it maps agree to this share of the largest height.
SYMMETRY_TOL = 1e-3
_D4 = {"rot90": lambda i, j: (-j, i), "rot180": lambda i, j: (-i, -j), "rot270": lambda i, j: (j, -i),
       "mirror_u": lambda i, j: (-i, j), "mirror_v": lambda i, j: (i, -j), "mirror_diag": lambda i, j: (j, i),
       "mirror_antidiag": lambda i, j: (-j, -i)}


def _rods_of(net: ChebyshevNet, points, normal):
    """``(rods, supports, lengths)`` of the grid lines through ``points`` (the net joints' layout)."""
    rods, supports, lengths = [], [], []
    att = np.asarray(net.attach_point, float).copy()
    att[:, 2] = 0.0 * att[:, 2] + float(np.mean(att[:, 2]))  # the footprint's plane
    for r, line in enumerate(net.rods):
        b0, b1 = line.ends
        pts = np.concatenate([att[b0][None], points[list(line.joints)], att[b1][None]])
        L = np.concatenate([[net.attach_length[b0]], np.full(len(line.joints) - 1, net.step),
                            [net.attach_length[b1]]])
        rods.append(Rod3(pts, 1.0, lengths=L, normal=normal))
        supports += [Support3("pinned", r, 0, att[b0]), Support3("pinned", r, len(pts) - 1, att[b1])]
        lengths += list(L)
    return rods, supports, np.asarray(lengths)


def flat_gridshell(net: ChebyshevNet, surface, *, segments: int = 2, axial_stiffness=None) -> Gridshell:
    """The gridshell of ``net`` (its bookkeeping from :func:`jaxdeploy.rods.gridshell.gridshell`) laid
    flat: joints at their projection onto the footprint plane, ``d1`` vertical, rod ends pinned at
    the attachment points, stretching declared with ``axial_stiffness`` (N, per element or one;
    default the paper tube's :func:`~jaxdeploy.rods.spatial.bare_tube_axial_stiffness`),
    lengths and stiffnesses set later (:class:`GridshellPathModel`)."""
    ref = gridshell(net, surface, 1.0, segments=segments)
    P = np.asarray(net.points, float).copy()
    P[:, 2] = float(np.mean(np.asarray(net.attach_point)[:, 2]))
    rods, supports, _ = _rods_of(net, P, (0.0, 0.0, 1.0))
    from jaxdeploy.rods.spatial import Joint3

    model = assemble(rods, supports, [Joint3("scissor", tuple(_members(ref, net, j))) for j in range(net.n_joints)],
                     n_segments=segments)
    EA = bare_tube_axial_stiffness(_paper.paper_tube()) if axial_stiffness is None else axial_stiffness
    model = with_stretch(model, EA)
    import equinox as eqx

    return eqx.tree_at(lambda s: s.model, ref, model)


def _members(ref: Gridshell, net, j):
    """``(rod, layout node)`` of net joint ``j`` on its two grid lines (as gridshell() builds them)."""
    out = []
    for r, line in enumerate(net.rods):
        for k, jj in enumerate(line.joints):
            if int(jj) == j:
                out.append((r, k + 1))
    return out


def _families(net):
    fam = []
    for line in net.rods:
        fam += ["u" if line.direction == 0 else "v"] * (len(line.joints) + 1)
    return fam


def gridshell_network(shell: Gridshell, net: ChebyshevNet, supplies: str = "single", *,
                      length_ratio: float = 1.0 / CORE_RATIO) -> Network:
    """One inflatable per element (the paper's latex core of length ``length_ratio L_s`` in a shell
    of radius ``R_s`` and length ``L_s`` = the element's net length); ``supplies``: ``"single"``
    (supply ``"main"``) or ``"rows"`` (``"u"`` and ``"v"``, one per family of grid lines). No
    plateau fluctuations (the path's elements deploy in the order of the sequence's own physics)."""
    V.one_of("supplies", supplies, SUPPLIES)
    V.in_range("length_ratio", length_ratio, 1e-3, 1.0 - 1e-9)
    fam = _families(net)
    els = []
    for Ls, f in zip(np.asarray(shell.element_lengths), fam):
        els.append(Inflatable(_paper.paper_tube(length=length_ratio * float(Ls)), shell_radius=_paper.SHELL_RADIUS,
                              shell_length=float(Ls), supply="main" if supplies == "single" else f))
    names = SUPPLY_NAMES[supplies]
    return Network(tuple(els), supplies=tuple(SupplyLine(n) for n in names))


def model_at_b_tube(network: Network) -> np.ndarray:
    """The bare tubes' bending stiffnesses ``B_tube`` (N m^2), one per element."""
    return np.asarray([bare_tube_stiffness(e.tube) for e in network.elements])


def lift_load(lift: float, b_tube: float, radius: float) -> float:
    """The selector's upward load per length at the path's start (N/m): ``lift B_tube / R^3``
    (:data:`LIFT`; ``B_tube`` the bare tube's bending stiffness, ``R`` the footprint radius)."""
    V.nonnegative("lift", lift)
    return float(lift) * b_tube / radius**3


def jump_substeps(s, lengths, max_step: float) -> np.ndarray:
    """Inner path parameters that spread each fast change of the sequence over steps: for every
    sequence interval ``[s_i, s_i+1]`` in which some element's length (``lengths`` (len(s), E), m)
    changes by more than ``max_step`` (m; a nucleation: the element's bulge appears and its length
    jumps), its two ends and ``ceil(change / max_step) - 1`` equally spaced points inside (the
    lengths are linear in between: a homotopy between two consecutive states of the sequence)."""
    s, L = np.asarray(s, float), np.asarray(lengths, float)
    V.positive("max_length_step", max_step)
    dL = np.max(np.abs(np.diff(L, axis=0)), axis=1) if L.shape[0] > 1 else np.zeros(0)
    out = []
    for i in np.nonzero(dL > max_step)[0]:
        n = int(np.ceil(dL[i] / max_step))
        out += list(s[i] + (s[i + 1] - s[i]) * np.arange(n + 1) / n)
    return np.unique(np.asarray(out, float))


def mean_height(X) -> float:
    """The dome-up branch selector: the mean node height (m)."""
    return float(np.mean(np.asarray(X)[:, 2]))


class GridshellPathModel:
    """``model_at(v)``: the flat gridshell's :class:`~jaxdeploy.rods.spatial.SpatialModel` at the
    sequence's state of volume ``v`` (lengths, per-edge ``B`` and ``EA`` replaced; one topology)."""

    def __init__(self, shell: Gridshell, states, network: Network, law, core_lengths, EA, lift: float = 0.0):
        self.shell, self.states, self.law = shell, states, law
        self.lift0 = float(lift)
        self.core = np.asarray(core_lengths, float)
        self.Ls = np.asarray(shell.element_lengths, float)
        self.EA = float(EA)
        self.b_tube = model_at_b_tube(network)
        m = shell.model
        self.pa, self.pb = np.asarray(m.pair_a), np.asarray(m.pair_b)

    def parameters(self, v):
        """``(lengths m, element pressures Pa, stiff share, per-edge B N m^2, per-edge EA N)``."""
        P, L, phi, _ = self.states.at(v)
        Beq = np.maximum(np.asarray([float(np.asarray(self.law(p))) for p in P]), self.b_tube)
        n = self.shell.segments
        Bedge = (segment_profile(phi, self.b_tube / Beq, n) * Beq[:, None]).ravel()
        EA = np.repeat(element_axial_stiffness(self.EA, L, self.core, self.Ls), n)
        return L, P, phi, Bedge, EA

    def lift(self, v) -> float:
        """The branch selector's declared upward load per edge length (N/m) at path parameter ``v``
        (in [0, 1]): ``lift0 (1 - v)``, removed linearly, zero on the last frame (:data:`LIFT`)."""
        return self.lift0 * max(0.0, 1.0 - float(v))

    def __call__(self, v, lift=None):
        import equinox as eqx

        L, _, _, Bedge, EA = self.parameters(v)
        m = with_lengths(self.shell, L).model
        E = m.n_edges
        Bf = np.concatenate([Bedge, Bedge[:1]])  # a fixed frame (none here: pinned ends) reads the last entry
        ia, ib = np.minimum(self.pa, E), np.minimum(self.pb, E)
        pB = 0.5 * (Bf[ia] + Bf[ib])
        f = lambda a: jnp.asarray(np.asarray(a, float))  # noqa: E731
        w = f(np.full(E, -(self.lift(v) if lift is None else float(lift))))  # a weight per length along -z: negative, the lift points up
        return eqx.tree_at(lambda m: (m.pair_B, m.pair_C, m.axial_EA, m.weight), m,
                           (f(pB), f((2.0 / 3.0) * pB), f(EA), w), is_leaf=lambda x: x is None)


def _joint_heights(shell, X):
    return np.asarray(X)[[a for a, _ in shell.joint_nodes], 2]


def joint_symmetries(net: ChebyshevNet, z, tol: float = SYMMETRY_TOL) -> list:
    """The net symmetries (of the dihedral group of the grid's indices, identity left out) that map
    the joint values ``z`` onto themselves to ``tol`` of ``max |z|`` (all of them for ``z = 0``)."""
    idx = {tuple(int(v) for v in ij): k for k, ij in enumerate(np.asarray(net.index))}
    z = np.asarray(z, float)
    scale = float(np.max(np.abs(z))) if z.size else 0.0
    out = []
    for name, g in _D4.items():
        img = [idx.get(g(i, j)) for (i, j) in idx]
        if any(k is None for k in img):
            continue
        if scale == 0.0 or np.max(np.abs(z[list(idx.values())] - z[img])) <= tol * scale:
            out.append(name)
    return out


def mode_summary(shell: Gridshell, net: ChebyshevNet, X, radius: float) -> dict:
    """``bumps`` (local extrema of the joints' height over their net neighbours, above
    :data:`BUMP_THRESHOLD` of the largest height and ``1e-9 radius``), ``maxima``/``minima``,
    ``symmetry`` (:func:`joint_symmetries`), ``apex_height`` (m, joint (0, 0)), ``max_height`` (m)."""
    z = _joint_heights(shell, X)
    top = float(np.max(np.abs(z)))
    mx, mn = _extrema(net, z, max(BUMP_THRESHOLD * top, 1e-9 * radius))
    apex = [k for k, ij in enumerate(np.asarray(net.index)) if ij[0] == 0 and ij[1] == 0]
    return {"bumps": len(mx) + len(mn), "maxima": len(mx), "minima": len(mn),
            "symmetry": joint_symmetries(net, z), "apex_height": float(z[apex[0]]) if apex else float("nan"),
            "max_height": float(np.max(np.abs(np.asarray(X)[:, 2])))}


def gridshell_path(net: ChebyshevNet, surface, *, frames: int = 24, supplies: str = "single", schedule=None,
                   segments: int = 2, law=None, inflation_steps: int = 960, v_end_factor: float = 1.05,
                   radius: float | None = None, lift: float = LIFT, max_length_step: float = 0.25, progress=None,
                   **path_options) -> dict:
    """The inflation path of the flat gridshell of ``net`` (module docstring): ``frames`` (>= 2)
    frames at equally spaced path parameters from 0 to the full-deployment volume times
    ``v_end_factor`` (default 1.05: at the nominal full-deployment volume the last element of the
    paper's network is only nucleating, at 1.02 of it); ``schedule`` (a :class:`jaxdeploy.rods.gridshell.schedule.Schedule`, or None:
    every supply injected alike) maps the path parameter to each supply's injected volume.
    ``law``: the deployed stiffness ``B_eq(P)`` (default the paper scenes' linear law).
    ``path_options`` go to :func:`~jaxdeploy.rods.spatial.path.spatial_path` (here ``bisect_tol = 1e-3`` of
    the path parameter and ``max_refine = 3`` by default: each bisection or halving is one more solve).
    Returns a dict: ``path`` (:class:`~jaxdeploy.rods.spatial.path.SpatialPath`), ``states``, ``shell``,
    ``model_at``, ``volumes`` (F, supplies) m^3, ``supply_names``, ``final`` (comparison with the
    released dome), ``frames`` (JSON-ready per-frame records), ``bifurcations``."""
    from jaxdeploy.rods.gridshell.shell import solve_gridshell
    from jaxdeploy.rods.scenes.three_point import DEFAULT_LAW

    if isinstance(frames, bool) or not isinstance(frames, (int, np.integer)) or frames < 2:
        raise ValueError(f"frames must be an integer >= 2, got {frames!r}")
    V.one_of("supplies", supplies, SUPPLIES)
    V.positive("v_end_factor", v_end_factor)
    if schedule is None:
        from jaxdeploy.rods.gridshell.schedule import simultaneous

        schedule = simultaneous(SUPPLY_NAMES[supplies])
    schedule.check(SUPPLY_NAMES[supplies])  # before anything is built or compiled
    law = DEFAULT_LAW if law is None else law
    shell = flat_gridshell(net, surface, segments=segments)
    network = gridshell_network(shell, net, supplies)
    dmodel = deployment_model(network)
    names = tuple(network.supply_names)
    v_full = np.asarray(full_deployment_volume(dmodel), float)
    per = -(-inflation_steps // (frames - 1))
    s = np.linspace(0.0, 1.0, per * (frames - 1) + 1)
    injected = v_end_factor * schedule.volumes(s, names) * v_full[None, :]
    seq = simulate(dmodel, injected)
    states = element_states(seq, dmodel)
    states = type(states)(volume=s, supply_pressure=states.supply_pressure, pressure=states.pressure,
                          lengths=states.lengths, fraction=states.fraction, stiff_share=states.stiff_share)
    core = np.asarray([float(np.asarray(e.tube.length)) for e in network.elements])
    EA = bare_tube_axial_stiffness(network.elements[0].tube)
    R = float(radius) if radius is not None else float(np.max(np.linalg.norm(np.asarray(net.attach_point), axis=1)))
    w_lift = lift_load(lift, float(np.mean(model_at_b_tube(network))), R)
    model_at = GridshellPathModel(shell, states, network, law, core, EA, lift=w_lift)
    ts = s[np.arange(frames) * per]
    m0 = model_at(ts[0])
    opts = {"bisect_tol": 1e-3, "max_refine": 3, **path_options}
    ell = float(np.mean(shell.element_lengths)) / segments
    inner = jump_substeps(s, states.lengths, max_length_step * ell)
    p = spatial_path(model_at, ts, length_scale=ell, guess=initial_guess(m0), selector=mean_height,
                     progress=progress, inner=inner, **opts)
    # the released dome of the same net, at the last frame's deployed stiffness
    P_last = model_at.parameters(ts[-1])[1]
    dome_shell = gridshell(net, surface, law, pressure=float(np.mean(P_last)), segments=segments)
    dome = solve_gridshell(dome_shell, stability=False)
    dist = float(np.max(np.linalg.norm(np.asarray(dome.nodes) - p.nodes[-1], axis=1)))
    phi_last = model_at.parameters(ts[-1])[2]
    fam = _families(net)
    recs = []
    for k, t in enumerate(ts):
        L, P, phi, _, _ = model_at.parameters(t)
        ms = mode_summary(shell, net, p.nodes[k], R)
        vol = injected[k * per]
        recs.append({"index": k, "parameter": float(t), "volume": float(np.sum(vol)),
                     "volumes": {n: float(v) for n, v in zip(names, vol)},
                     "pressures": {n: float(x) for n, x in zip(names, states.supply_pressure[k * per])},
                     "lengths": {f"e{i}": float(x) for i, x in enumerate(L)},
                     "deployed_fraction": {n: float(np.mean([phi[i] for i in range(len(fam))
                                                             if supplies == "single" or fam[i] == n]))
                                           for n in names},
                     "converged": bool(p.converged[k]), "stable": bool(p.stable[k]),
                     "min_eigenvalue": float(p.min_eigenvalue[k]), "result": p.result[k],
                     "energy_J": float(p.energy[k]), **ms})
    bifs = []
    for b in p.bifurcations:
        L, P, _, _, _ = model_at.parameters(b["t"])
        dz = np.asarray(b["mode"])[[a for a, _ in shell.joint_nodes], 2]
        bifs.append({"parameter": b["t"], "parameter_bracket": b["t_bracket"],
                     "volume": float(np.sum(np.interp(b["t"], s, injected[:, 0]) if injected.shape[1] == 1 else
                                            [np.interp(b["t"], s, injected[:, i]) for i in range(injected.shape[1])])),
                     "lengths": {f"e{i}": float(x) for i, x in enumerate(L)},
                     "eigenvalue_before": b["eigenvalue_before"], "eigenvalue_after": b["eigenvalue_after"],
                     "symmetry": joint_symmetries(net, dz), "mode_bumps": _count_extrema(net, dz),
                     "branch": b["branch"], "frames": b["frames"]})
    final = {"matches_released_dome": bool(dist < 1e-3 * R), "max_node_distance": dist,
             "max_node_distance_over_radius": dist / R, "released_dome_converged": bool(dome.converged),
             "all_deployed": bool(np.all(phi_last >= 1.0 - 1e-9)),
             "released_dome_apex": mode_summary(shell, net, np.asarray(dome.nodes), R)["apex_height"]}
    return {"path": p, "states": states, "shell": shell, "model_at": model_at, "volumes": injected[::per],
            "supply_names": names, "final": final, "frames": recs, "bifurcations": bifs, "radius": R,
            "snaps": [{"parameter_interval": sn["t_interval"], "jump_m": sn["jump_m"], "cause": sn["cause"],
                       "frames": sn["frames"]} for sn in p.snaps],
            "dome": dome, "solves": p.solves, "seconds": p.seconds, "sequence": seq}


def _extrema(net, z, thr):
    """``(maxima, minima)``: joints whose value is a strict local extremum over their net
    neighbours, above ``thr`` (below ``-thr``)."""
    nb = [set() for _ in range(net.n_joints)]
    for a, b in np.asarray(net.edges):
        nb[int(a)].add(int(b))
        nb[int(b)].add(int(a))
    mx = [k for k in range(net.n_joints) if nb[k] and z[k] > thr and all(z[k] > z[j] for j in nb[k])]
    mn = [k for k in range(net.n_joints) if nb[k] and z[k] < -thr and all(z[k] < z[j] for j in nb[k])]
    return mx, mn


def _count_extrema(net, z):
    mx, mn = _extrema(net, np.asarray(z), BUMP_THRESHOLD * float(np.max(np.abs(z))) if np.size(z) else 0.0)
    return len(mx) + len(mn)
