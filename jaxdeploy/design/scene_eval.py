"""Evaluator of rod-network scenes: equilibria for the design's lengths and pressures.

For each *load state* (default one; e.g. the loop's two pressure states) the scene gets the
design's ``length/*`` and ``pressure/*`` values (plus the state's fixed overrides) through
:func:`~jaxdeploy.design.params.apply_to_scene`, the assembled model takes the new scene
(:meth:`jaxdeploy.rods.planar.discrete.Model.with_scene`: same topology, no recompilation), and
:func:`jaxdeploy.rods.planar.solve.solve` finds the equilibrium from the carry (the previous iterate's
equilibrium, warm start under ``lax.stop_gradient``), with implicit gradients.

Outputs (first state plain, state ``s`` of several as ``"<key>@<s>"``):

* ``nodes``: (n_elements, n_segments + 1, 2) node positions (m);
* ``outline``: the nodes of ``outline`` elements concatenated in order, (M, 2) (m); an
  entry ``"-name"`` takes that element reversed;
* ``points``: ``{label: (2,)}`` for ``points = ((label, element, fraction), ...)`` (m);
* ``amplitude/<element>``: largest distance of the element's nodes from its chord (m);
* ``tip/<label>`` is not separate: a named point is read from ``points``.

Gradients (``adjoint``): ``"implicit"`` (default) and ``"optimistix"`` are the two adjoints of
:func:`jaxdeploy.rods.planar.solve.solve` (``adjoint=``): the custom implicit VJP (one transposed
solve with the solve's own dense or sparse linear solver and one VJP: about one Newton step,
so a gradient costs about two warm-started solves) and optimistix's ``ImplicitAdjoint`` (same
values, slower reverse mode: it transposes the linearised solve). ``adjoint="unrolled"`` differentiates instead through ``unroll_steps`` plain Newton steps
(dense ``jnp.linalg.solve``) from the carry, with the gradient flowing through every step:
the reference against which the implicit gradients are tested. It is for tests: cost and
accuracy depend on how close the carry is.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp

from jaxdeploy.design.params import apply_to_scene, check_scene_keys
from jaxdeploy.rods.scenes.elastica import chord_amplitude
from jaxdeploy.design.problem import AbstractEvaluator, evaluator_record

__all__ = ["SceneEvaluator", "chord_amplitude", "unrolled_newton"]


def unrolled_newton(model, y0, steps: int):
    """``steps`` plain Newton steps on the KKT residual from ``y0`` (differentiable through every step)."""
    from jaxdeploy.rods.planar.solve import kkt_residual

    def body(y, _):
        r = kkt_residual(y, model)
        J = jax.jacfwd(kkt_residual)(y, model)
        return y - jnp.linalg.solve(J, r), None

    y, _ = jax.lax.scan(body, y0, None, length=steps)
    return y


def _solve_one(ev, model, y0):
    from jaxdeploy.rods.planar.solve import kkt_residual, solve
    from jaxdeploy.rods.planar.discrete import node_positions, split_state

    if ev.adjoint == "unrolled":
        y = unrolled_newton(model, y0, ev.unroll_steps)
        r = kkt_residual(y, model)
        res = jnp.max(jnp.abs(jax.lax.stop_gradient(r)))
        nodes = node_positions(model, split_state(model, y)[0])
        return y, nodes, res < 1e-8, jnp.asarray(ev.unroll_steps), res
    eq = solve(model, y0, rtol=ev.rtol, atol=ev.atol, max_steps=ev.max_steps, stability=False,
               adjoint=ev.adjoint)
    return eq.y, eq.nodes, eq.converged, eq.iterations, eq.residual


class SceneEvaluator(AbstractEvaluator):
    """Equilibria of ``model`` (a :class:`jaxdeploy.rods.planar.discrete.Model`) for each load state.

    ``points``: ``((label, element, fraction), ...)``; ``outline``: element names (``"-name"``
    reversed); ``amplitudes``: element names; ``states``: ``((name, {key: value}), ...)``
    overrides per state (default one state without overrides); ``guess``: a function
    ``model -> flat vector`` for the first solve (default: the scene layout); ``rtol``,
    ``atol``, ``max_steps``: Newton options (see :func:`jaxdeploy.rods.planar.solve.solve`).
    """

    model: eqx.Module
    state_values: tuple
    state_names: tuple = eqx.field(static=True)
    points: tuple = eqx.field(static=True)
    outline: tuple = eqx.field(static=True)
    amplitudes: tuple = eqx.field(static=True)
    guess: object = eqx.field(static=True)
    rtol: float | None = eqx.field(static=True)
    atol: float | None = eqx.field(static=True)
    max_steps: int = eqx.field(static=True)
    adjoint: str = eqx.field(static=True)
    unroll_steps: int = eqx.field(static=True)

    def __init__(self, model, *, points=(), outline=(), amplitudes=(), states=None, guess=None, rtol=None,
                 atol=None, max_steps=60, adjoint="implicit", unroll_steps=30):
        from jaxdeploy.rods.planar.discrete import Model

        if not isinstance(model, Model):
            raise ValueError(f"model must be a jaxdeploy.rods.planar.discrete.Model (see rods.assemble), got {type(model).__name__}")
        names = set(model.scene.element_names)
        for label, el, f in points:
            if el not in names:
                raise ValueError(f"point {label!r} names element {el!r}, which does not exist; elements are {sorted(names)}")
            if not 0.0 <= float(f) <= 1.0:
                raise ValueError(f"point {label!r} fraction must lie in [0, 1], got {f}")
        for el in tuple(outline) + tuple(amplitudes):
            if el.lstrip("-") not in names:
                raise ValueError(f"outline/amplitude names element {el.lstrip('-')!r}, which does not exist; "
                                 f"elements are {sorted(names)}")
        if adjoint not in ("implicit", "optimistix", "unrolled"):
            raise ValueError(f"adjoint must be 'implicit', 'optimistix' or 'unrolled', got {adjoint!r}")
        states = (("state", {}),) if states is None else tuple(states)
        if not states:
            raise ValueError("states must hold at least one load state, got none")
        self.model = model
        self.state_names = tuple(str(n) for n, _ in states)
        self.state_values = tuple({k: jnp.asarray(v, float) for k, v in ov.items()} for _, ov in states)
        self.points = tuple((str(a), str(b), float(c)) for a, b, c in points)
        self.outline = tuple(outline)
        self.amplitudes = tuple(amplitudes)
        self.guess = guess
        self.rtol, self.atol = rtol, atol
        self.max_steps = int(max_steps)
        self.adjoint = adjoint
        self.unroll_steps = int(unroll_steps)
        for ov in self.state_values:
            apply_to_scene(model.scene, {}, ov)  # raises for overrides naming missing elements/supplies

    def check(self, space):
        check_scene_keys(space, self.model.scene)

    def summary(self):
        m = self.model
        return {"evaluates": f"planar rod-network equilibria in {len(self.state_names)} load state(s)",
                "sizes": {"elements": m.n_elements, "segments_per_element": m.n, "unknowns": m.n_y,
                          "load_states": len(self.state_names), "points": len(self.points),
                          "outline_elements": len(self.outline), "amplitudes": len(self.amplitudes)},
                "effects": list(m.effects)}

    def _model(self, values, i):
        return self.model.with_scene(apply_to_scene(self.model.scene, values, self.state_values[i]))

    def init_carry(self, values):
        from jaxdeploy.rods.planar.discrete import initial_guess

        out = []
        for i in range(len(self.state_names)):
            m = self._model(values, i)
            out.append(jnp.asarray(initial_guess(m) if self.guess is None else self.guess(m), float))
        return tuple(out)

    def _outputs(self, model, y, nodes):
        from jaxdeploy.rods.planar.discrete import point_positions, split_state

        out = {"nodes": nodes}
        idx = {n: i for i, n in enumerate(model.scene.element_names)}
        if self.outline:
            parts = [nodes[idx[e.lstrip("-")]][::-1] if e.startswith("-") else nodes[idx[e]] for e in self.outline]
            out["outline"] = jnp.concatenate(parts, axis=0)
        if self.points:
            q = split_state(model, y)[0]
            pos = point_positions(model, q, [(e, f) for _, e, f in self.points])
            out["points"] = {label: pos[k] for k, (label, _, _) in enumerate(self.points)}
        for e in self.amplitudes:
            out[f"amplitude/{e}"] = chord_amplitude(nodes[idx[e]])
        return out

    def __call__(self, values, carry):
        outputs, new_carry = {}, []
        conv, iters, res = jnp.asarray(True), jnp.asarray(0, jnp.int32), jnp.zeros(())
        for i, name in enumerate(self.state_names):
            m = self._model(values, i)
            y, nodes, ok, n_it, r = _solve_one(self, m, carry[i])
            o = self._outputs(m, y, nodes)
            suffix = "" if i == 0 else f"@{name}"
            outputs.update({f"{k}{suffix}": v for k, v in o.items()})
            new_carry.append(y)
            conv = conv & ok
            iters = iters + jnp.asarray(n_it, jnp.int32)
            res = jnp.maximum(res, r)
        return outputs, tuple(new_carry), evaluator_record(conv, iters, res)

    def describe(self):
        sc = self.model.scene
        return {"kind": "scene", "scene": sc.to_dict(), "n_segments": self.model.n,
                "states": [{"name": n, "overrides": {k: float(v) for k, v in ov.items()}}
                           for n, ov in zip(self.state_names, self.state_values)],
                "points": [list(p) for p in self.points], "outline": list(self.outline),
                "amplitudes": list(self.amplitudes), "adjoint": self.adjoint}
