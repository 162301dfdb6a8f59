"""The physics of a gridshell design spec: the deployed gridshell (3D rod equilibrium, implicit
gradients) for element lengths, supply pressures and shell ratios, and the quantities its
objectives read (``docs/theory/gridshells.md#design-specs``).

Parameters (read by :class:`GridshellDesignEvaluator`; every one optional, the net's value
where absent):

* ``length/e<k>`` (m): the shell length ``L_s`` of element ``k`` (gridshell element order);
  ``length/rod<r>`` (m): the total length of rod ``r``, its elements scaled in proportion to the
  net's; ``length/family<f>`` (m): the total length of grid-line family ``f`` (0: along i,
  1: along j), scaled the same way. An element is read by at most one length parameter.
* ``pressure/<supply>`` (Pa): the supply's pressure, which sets the stiffness ``B(P)`` (twist
  ``C = 2/3 B``) of every rod on it. Without a load (no weight) the deployed shape does not
  depend on ``B`` (:mod:`jaxdeploy.rods.gridshell.shell`): pressures act through the deploy
  and synchrony margins.
* ``shell_ratio/<group>``: ``R_s / R`` of the shells of an element, a rod or a family (every
  element of one group on one supply), chained to the plateau pressure ``P_p(R_s/R)`` as in
  :mod:`jaxdeploy.design.chain`: ``deploy_ratio = P_supply / P_p``.

Outputs: ``surface_sq_distance`` (m^2, one per point: the joints, one node each, and the
element midpoints), ``mean_sq_surface_distance`` (m^2), ``apex_height`` (m, z of net joint
(0, 0)), ``mean_sq_footprint`` (m^2: plan-view offset of the deployed joints from the net's),
``length_roughness`` (sum over consecutive elements of a rod of ``(log(L/L_net))`` differences
squared), ``nodes`` (m), ``lengths`` (m) and, with shells, those of the chain.

Carry: the previous equilibrium ``(x, multipliers)`` and the closest-point parameters of the
points, so that each solve and projection is warm-started (read under ``stop_gradient`` by
:class:`~jaxdeploy.design.problem.Problem`).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from jaxdeploy.design.problem import AbstractEvaluator, evaluator_record
from jaxdeploy.rods.gridshell.shell import Gridshell, project_to_surface, with_lengths
from jaxdeploy.rods.spatial import initial_guess, solve

__all__ = ["GridshellDesignEvaluator", "gridshell_evaluator", "surface_points", "element_groups"]


def element_groups(net) -> dict:
    """``{group: element ids}`` of a gridshell on ``net``: ``e<k>`` (one element), ``rod<r>``,
    ``family0`` (grid lines along i), ``family1`` (along j); element order of
    :func:`jaxdeploy.rods.gridshell.gridshell`."""
    groups, k = {}, 0
    fams = {0: [], 1: []}
    for r, line in enumerate(net.rods):
        n = len(line.joints) + 1
        ids = list(range(k, k + n))
        for e in ids:
            groups[f"e{e}"] = [e]
        groups[f"rod{r}"] = ids
        fams[int(line.direction)] += ids
        k += n
    groups["family0"], groups["family1"] = fams[0], fams[1]
    return groups


def surface_points(shell: Gridshell):
    """Model node ids (a, b) of the points measured against the target: the joints (``a = b``,
    one node of the two rods') then the element midpoints (``(a + b) / 2``: the middle node for
    an even number of segments, the middle edge's ends for an odd one)."""
    m, s = shell.model, shell.segments
    a = [j[0] for j in shell.joint_nodes]
    b = list(a)
    for edges in shell.element_edges:
        e = edges[s // 2 - 1] if s % 2 == 0 else edges[s // 2]
        a.append(int(m.edge_hi[e]) if s % 2 == 0 else int(m.edge_lo[e]))
        b.append(int(m.edge_hi[e]))
    return np.asarray(a), np.asarray(b)


class GridshellDesignEvaluator(AbstractEvaluator):
    """The deployed gridshell for the parameters of the module docstring. Built by
    :meth:`jaxdeploy.design.spec_model.GridshellEvaluatorSpec.build`."""

    shell: Gridshell
    surface: eqx.Module
    base_lengths: jnp.ndarray  # (E,) m, the net's
    length_factor: jnp.ndarray  # (E,) L_e = value[src] * factor (1 for an element key)
    uv0: jnp.ndarray  # (n_points, 2) closest-point guess at the net
    net_plan: jnp.ndarray  # (n_joints, 2) m, the net's joints in plan
    law: eqx.Module  # stiffness law B(P)
    tube: eqx.Module | None
    length_keys: tuple = eqx.field(static=True)
    length_src: tuple = eqx.field(static=True)  # per element: index in length_keys or -1
    point_a: tuple = eqx.field(static=True)
    point_b: tuple = eqx.field(static=True)
    apex_node: int = eqx.field(static=True)
    rough_pairs: tuple = eqx.field(static=True)  # ((k, k+1), ...) consecutive elements of a rod
    supplies: tuple = eqx.field(static=True)  # supply names
    base_pressure: tuple = eqx.field(static=True)  # Pa, per supply
    pressure_keys: tuple = eqx.field(static=True)  # pressure/<supply> keys in the space
    pair_supply: tuple = eqx.field(static=True)  # supply index of every bending pair
    shell_keys: tuple = eqx.field(static=True)
    shell_supply: tuple = eqx.field(static=True)  # supply index of every shell key
    shell_model: str = eqx.field(static=True, default="sliding")

    def lengths(self, values):
        """Element lengths (m) for ``values`` (traceable)."""
        L = self.base_lengths
        if not self.length_keys:
            return L
        v = jnp.stack([jnp.asarray(values[k], float) for k in self.length_keys])
        src = np.asarray(self.length_src)
        picked = v[np.maximum(src, 0)] * self.length_factor
        return jnp.where(jnp.asarray(src >= 0), picked, L)

    def pressures(self, values):
        """Supply pressures (Pa), in :attr:`supplies` order."""
        return jnp.stack([jnp.asarray(values.get(f"pressure/{s}", p), float)
                          for s, p in zip(self.supplies, self.base_pressure)])

    def init_carry(self, values):
        m = self.shell.model
        return (initial_guess(m), jnp.zeros(m.n_constraints, m.h.dtype), self.uv0)

    def __call__(self, values, carry):
        x0, lam0, uv = carry
        L = self.lengths(values)
        shell = with_lengths(self.shell, L)
        P = self.pressures(values)
        if self.pressure_keys:
            B = jax.vmap(self.law)(P)[np.asarray(self.pair_supply)]
            m = eqx.tree_at(lambda m: (m.pair_B, m.pair_C), shell.model, (B, (2.0 / 3.0) * B))
            shell = eqx.tree_at(lambda s: s.model, shell, m)
        eq = solve(shell.model, (x0, lam0))
        X = eq.nodes
        pts = 0.5 * (X[np.asarray(self.point_a)] + X[np.asarray(self.point_b)])
        d2, uv_new, ok = project_to_surface(self.surface, pts, uv)
        plan = X[np.asarray(self.point_a[:self.net_plan.shape[0]]), :2]
        logr = jnp.log(L / self.base_lengths)
        rp = np.asarray(self.rough_pairs).reshape(-1, 2)
        out = {"surface_sq_distance": d2, "mean_sq_surface_distance": jnp.mean(d2),
               "apex_height": X[self.apex_node, 2],
               "mean_sq_footprint": jnp.mean(jnp.sum((plan - self.net_plan) ** 2, axis=1)),
               "length_roughness": jnp.sum((logr[rp[:, 1]] - logr[rp[:, 0]]) ** 2) if rp.size else jnp.zeros(()),
               "nodes": X, "lengths": L, "supply_pressure": P}
        conv = eq.converged & jnp.all(ok)
        if self.shell_keys:
            conv = conv & self._chain(values, P, out)
        new = (eq.x, eq.multipliers, uv_new)
        return out, new, evaluator_record(conv, eq.iterations, eq.residual)

    def _chain(self, values, P, out):
        from jaxdeploy.physics.bulging import bulge
        from jaxdeploy.physics.tube import pressure_scale

        ratios = jnp.stack([jnp.asarray(values[k], float) for k in self.shell_keys])
        res = bulge(self.tube, ratios, shell_model=self.shell_model)
        scale = pressure_scale(self.tube)
        p_prop = res.p_prop * scale
        p = P[np.asarray(self.shell_supply)]
        drop = res.drop
        out.update({"shell_ratio": ratios, "p_prop_pa": p_prop, "p_peak_pa": res.p_peak * scale, "drop": drop,
                    "required_fluctuation": drop / jnp.maximum(1.0 - drop, 1e-12), "deploy_ratio": p / p_prop,
                    "deployed": (p / p_prop >= 1.0).astype(float)})
        return jnp.all(res.converged) & jnp.all(jnp.isfinite(p_prop))

    def check(self, space):
        missing = [k for k in (*self.length_keys, *self.pressure_keys, *self.shell_keys) if k not in space.keys]
        if missing:
            raise ValueError(f"the gridshell evaluator reads {missing[:3]}{'...' if len(missing) > 3 else ''}, "
                             "which the design space lacks")

    def describe(self):
        import hashlib

        digest = hashlib.sha256(np.ascontiguousarray(np.asarray(self.base_lengths, float)).tobytes())
        return {"kind": "gridshell", "n_elements": int(self.base_lengths.shape[0]), "segments": int(self.shell.segments),
                "n_points": len(self.point_a), "surface": type(self.surface).__name__,
                "length_keys": list(self.length_keys), "pressure_keys": list(self.pressure_keys),
                "shell_keys": list(self.shell_keys), "supplies": list(self.supplies),
                "effects": list(self.shell.model.effects), "element_lengths": digest.hexdigest()[:16]}

    def summary(self) -> dict:
        sizes = {"elements": int(self.base_lengths.shape[0]), "points": len(self.point_a),
                 "segments_per_element": int(self.shell.segments), "unknowns": int(self.shell.model.n_x)}
        effects = list(self.shell.model.effects)
        what = "the deployed gridshell (3D rods) and its distance to the target surface"
        if self.shell_keys:
            sizes["shells"] = len(self.shell_keys)
            effects.append("bulging")
            what += f", with the bulging of {len(self.shell_keys)} shell group(s) setting which elements deploy"
        return {"evaluates": what, "sizes": sizes, "effects": effects}



def gridshell_evaluator(shell: Gridshell, net, surface, space, *, supplies, rod_supply, pressures, law, tube=None,
                        shell_model="sliding") -> GridshellDesignEvaluator:
    """The evaluator of ``shell`` (built on ``net`` over ``surface``) for the keys of ``space``
    (a :class:`~jaxdeploy.design.params.DesignSpace`; module docstring). ``supplies``: supply
    names; ``rod_supply``: the supply index of every rod; ``pressures``: the supplies' pressures
    (Pa) where no ``pressure/<supply>`` parameter sets them; ``law``: the stiffness law ``B(P)``;
    ``tube``: the shells' core (:class:`~jaxdeploy.physics.tube.Tube`, with shell ratios).
    Raises ``ValueError`` naming a key that names no element, rod, family or supply, an element
    read by two length parameters, or a shell group over two supplies."""
    groups = element_groups(net)
    L0 = np.asarray(shell.element_lengths, float)
    n_el = len(L0)
    el_rod = np.concatenate([[r] * (len(line.joints) + 1) for r, line in enumerate(net.rods)]).astype(int)
    length_keys, src, factor = [], -np.ones(n_el, int), np.ones(n_el)
    for k in space.family("length"):
        g = k.split("/", 1)[1]
        if g not in groups:
            raise ValueError(f"parameter {k!r} names no element, rod or family: use length/e<k> (0..{n_el - 1}), "
                             f"length/rod<r> (0..{net.n_rods - 1}) or length/family0, length/family1")
        ids = groups[g]
        taken = [e for e in ids if src[e] >= 0]
        if taken:
            raise ValueError(f"parameter {k!r} sets element e{taken[0]}, which {length_keys[src[taken[0]]]!r} "
                             "already sets; an element is read by one length parameter")
        src[ids] = len(length_keys)
        factor[ids] = L0[ids] / L0[ids].sum()
        length_keys.append(k)
    supplies = tuple(supplies)
    pressure_keys = []
    for k in space.family("pressure"):
        if k.split("/", 1)[1] not in supplies:
            raise ValueError(f"parameter {k!r} names no supply; supplies are {list(supplies)}")
        pressure_keys.append(k)
    shell_keys, shell_supply = [], []
    for k in space.family("shell_ratio"):
        g = k.split("/", 1)[1]
        if g not in groups:
            raise ValueError(f"parameter {k!r} names no element, rod or family: use shell_ratio/e<k>, "
                             "shell_ratio/rod<r> or shell_ratio/family0, shell_ratio/family1")
        sup = sorted({int(rod_supply[el_rod[e]]) for e in groups[g]})
        if len(sup) != 1:
            raise ValueError(f"parameter {k!r} spans the supplies {[supplies[i] for i in sup]}; a shell group must lie "
                             "on one supply (one plateau pressure to compare with)")
        shell_keys.append(k)
        shell_supply.append(sup[0])
    if shell_keys and tube is None:
        raise ValueError("shell_ratio parameters need the shells' core tube (spec.tube)")
    other = [k for k in space.keys if k.split("/", 1)[0] not in ("length", "pressure", "shell_ratio")]
    if other:
        raise ValueError(f"parameter {other[0]!r}: a gridshell design reads length/, pressure/ and shell_ratio/ keys only")
    m = shell.model
    E = m.n_edges
    edge_rod = np.asarray(m.node_rod)[np.asarray(m.edge_lo)]
    pa, pb = np.asarray(m.pair_a), np.asarray(m.pair_b)
    pair_supply = tuple(int(rod_supply[edge_rod[a if a < E else b]]) for a, b in zip(pa, pb))
    a, b = surface_points(shell)
    X0 = np.asarray(_layout(shell))
    pts = 0.5 * (X0[a] + X0[b])
    ref = np.concatenate([net.points, net.attach_point])
    refuv = np.concatenate([net.uv, net.attach_uv])
    uv0 = refuv[np.argmin(((pts[:, None] - ref[None]) ** 2).sum(-1), axis=1)]
    apex = [k for k, ij in enumerate(net.index) if ij[0] == 0 and ij[1] == 0]
    if not apex:
        raise ValueError("the net has no joint (0, 0): no apex to read")
    rough = []
    for r in range(net.n_rods):
        ids = groups[f"rod{r}"]
        rough += [(i, i + 1) for i in ids[:-1]]
    return GridshellDesignEvaluator(
        shell=shell, surface=surface, base_lengths=jnp.asarray(L0), length_factor=jnp.asarray(factor),
        uv0=jnp.asarray(uv0), net_plan=jnp.asarray(np.asarray(net.points)[:, :2]), law=law, tube=tube,
        length_keys=tuple(length_keys), length_src=tuple(int(x) for x in src), point_a=tuple(int(x) for x in a),
        point_b=tuple(int(x) for x in b), apex_node=int(shell.joint_nodes[apex[0]][0]), rough_pairs=tuple(rough),
        supplies=supplies, base_pressure=tuple(float(pressures[i]) for i in range(len(supplies))),
        pressure_keys=tuple(pressure_keys), pair_supply=pair_supply, shell_keys=tuple(shell_keys),
        shell_supply=tuple(shell_supply), shell_model=shell_model)


def _layout(shell):
    from jaxdeploy.rods.gridshell.cutlist import layout_nodes

    return layout_nodes(shell)
