"""The tables to build a gridshell from: every element with its rod, family, supply and lengths,
and every rod with its total shell length and its joints' positions measured from its first end
(``docs/theory/gridshells.md#fabrication-files``).

An element is a deployed segment of one rod between two consecutive marks: a joint or a boundary
anchor (the ends of every rod). Its shell length ``L_s`` (m) is its length in the model (the
net's edge length, or the designed length), its core length ``L = L_s / shell_ratio`` (the
undeployed latex core; the paper's tubes: ``L = 10 cm`` in ``L_s = 17.5 cm`` shells,
``shell_ratio = 1.75``), its shell radius ``R_s`` (m) and the pressure of its supply (Pa). A rod's
joint positions ``s`` are the running sums of its elements' shell lengths: the marks to draw on the
sleeve. The flat pattern places the same marks at the flat lattice points, so ``s`` there is the
flat distance along the rod when the lengths are the net's.
"""

from __future__ import annotations

import math

import numpy as np

from jaxdeploy.rods.gridshell.nets import ChebyshevNet

__all__ = ["SUPPLY_LAYOUTS", "CutList", "cut_list", "rod_node_ranges", "rod_supplies", "layout_nodes"]

SUPPLY_LAYOUTS = ("one", "family")


class CutList:
    """``elements``: list of dicts (id, rod, family, supply, core_length, shell_length,
    shell_radius, pressure; m, Pa), in the gridshell's element order; ``rods``: list of dicts
    (rod, family, offset, total_shell_length, joints: list of ``(joint id, s)`` with ``s`` m from
    the rod's first end, and ``anchors``: the two anchor ids)."""

    def __init__(self, elements, rods):
        self.elements = elements
        self.rods = rods


def rod_node_ranges(shell):
    """``[(first, last)]`` model node ids of every rod of a gridshell (its centreline nodes in
    order are ``range(first, last + 1)``)."""
    e = shell.end_nodes
    return [(e[2 * r], e[2 * r + 1]) for r in range(len(e) // 2)]


def cut_list(net: ChebyshevNet, lengths=None, *, supplies="one", pressure=0.0, shell_radius=9.1e-3,
             shell_ratio=1.75) -> CutList:
    """The :class:`CutList` of the gridshell on ``net`` (module docstring). ``lengths``: element
    shell lengths (m) in the gridshell's element order (:func:`jaxdeploy.rods.gridshell.gridshell`:
    rod by rod, anchor element, joint-to-joint elements, anchor element); default the net's.
    ``supplies``: ``"one"`` (every element on supply ``s0``), ``"family"`` (``s0`` for the grid
    lines along i, ``s1`` along j) or a mapping ``{supply: [rod ids]}`` naming every rod once
    (:func:`rod_supplies`); ``pressure`` (Pa): one number, or a mapping supply -> Pa."""
    if not isinstance(net, ChebyshevNet):
        raise ValueError(f"net must be a ChebyshevNet, got {type(net).__name__}")
    names, rod_sup = rod_supplies(net, supplies)
    if isinstance(pressure, dict):
        if set(pressure) != set(names):
            raise ValueError(f"pressure must give one value per supply {list(names)}, got {sorted(pressure)}")
        P = {k: float(v) for k, v in pressure.items()}
    else:
        P = {k: float(pressure) for k in names}
    for k, v in P.items():
        if not math.isfinite(v):
            raise ValueError(f"pressure of supply {k} must be finite, got {v}")
    for name, v in (("shell_radius", shell_radius), ("shell_ratio", shell_ratio)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be a number > 0, got {v!r}")
    if shell_ratio < 1:
        raise ValueError(f"shell_ratio must be >= 1 (the shell is at least as long as its core), got {shell_ratio}")
    default = []
    for line in net.rods:
        b0, b1 = line.ends
        default += [net.attach_length[b0]] + [net.step] * (len(line.joints) - 1) + [net.attach_length[b1]]
    L = np.asarray(default if lengths is None else lengths, float)
    if L.shape != (len(default),) or not np.all(np.isfinite(L) & (L > 0)):
        raise ValueError(f"lengths must be {len(default)} finite numbers > 0 (m, one per element), got shape {L.shape}")
    elements, rods, k = [], [], 0
    for r, line in enumerate(net.rods):
        fam = int(line.direction)
        sup = names[rod_sup[r]]
        n = len(line.joints) + 1
        Ls = L[k:k + n]
        for e in range(n):
            elements.append({"id": k + e, "rod": r, "family": fam, "supply": sup, "core_length": float(Ls[e]) / shell_ratio,
                             "shell_length": float(Ls[e]), "shell_radius": float(shell_radius), "pressure": P[sup]})
        s = np.cumsum(Ls)
        rods.append({"rod": r, "family": fam, "offset": int(line.offset), "total_shell_length": float(s[-1]),
                     "joints": [(int(j), float(s[m])) for m, j in enumerate(line.joints)],
                     "anchors": (int(line.ends[0]), int(line.ends[1]))})
        k += n
    return CutList(elements, rods)


def rod_supplies(net: ChebyshevNet, supplies="one"):
    """``(supply names, supply index of every rod)`` for a supply layout: ``"one"`` (``s0``),
    ``"family"`` (``s0`` along i, ``s1`` along j) or ``{supply: [rod ids]}`` naming every rod of
    ``net`` exactly once (``ValueError`` naming ``supplies`` otherwise)."""
    if isinstance(supplies, dict):
        names = tuple(sorted(supplies))
        idx = -np.ones(net.n_rods, int)
        for i, n in enumerate(names):
            for r in supplies[n]:
                if not (isinstance(r, (int, np.integer)) and 0 <= r < net.n_rods):
                    raise ValueError(f"supplies[{n!r}] names rod {r!r}; rods are 0..{net.n_rods - 1}")
                if idx[r] >= 0:
                    raise ValueError(f"supplies names rod {r} twice ({names[idx[r]]!r} and {n!r})")
                idx[r] = i
        if np.any(idx < 0):
            raise ValueError(f"supplies must name every rod once; missing rods {np.nonzero(idx < 0)[0].tolist()[:10]}")
        return names, idx
    if supplies not in SUPPLY_LAYOUTS:
        raise ValueError(f"supplies must be one of {SUPPLY_LAYOUTS} or a mapping {{supply: [rod ids]}}, got {supplies!r}")
    if supplies == "one":
        return ("s0",), np.zeros(net.n_rods, int)
    return ("s0", "s1"), np.asarray([int(line.direction) for line in net.rods])


def layout_nodes(shell):
    """The gridshell's node positions as built (m, (n_nodes, 3)): every rod along its net chords,
    the solve's starting point (the joints on the target)."""
    import jax.numpy as jnp

    from jaxdeploy.rods.spatial import nodes

    m = shell.model
    return np.asarray(nodes(m, jnp.concatenate([jnp.ravel(m.x0_ref), jnp.zeros(3 * m.n_edges, m.x0_ref.dtype)])))
