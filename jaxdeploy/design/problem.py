"""A design problem: a design space, an evaluator (the physics) and a weighted objective.

``Problem.loss(u, carry) -> (J, aux)`` is a pure function of the unconstrained variables
``u`` and of a *carry* (the evaluator's warm start, e.g. the previous equilibrium), which is
always read under ``lax.stop_gradient``: the gradient of ``J`` is that of the converged
physics (implicit function theorem), never of the starting guess.

Evaluators (``equinox.Module`` s; arrays are traced, configuration is static, so one compiled
step serves every iterate):

* :class:`FunctionEvaluator` wraps a module-level function ``fn(values) -> outputs``;
* :class:`BulgeEvaluator` runs the bulging layer (:func:`jaxdeploy.physics.bulging.bulge`) for the
  ``shell_ratio/*`` parameters: outputs ``drop``, ``p_peak``, ``p_prop`` (dimensionless);
* :class:`jaxdeploy.design.scene_eval.SceneEvaluator` solves rod-network equilibria.

Each evaluator returns ``(outputs, new_carry, diagnostics)`` with diagnostics
``converged`` (bool), ``solver_iterations`` and ``residual`` (scalars).
"""

from __future__ import annotations

import hashlib
import json

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from jaxdeploy.design.objectives import Objective
from jaxdeploy.design.params import DesignSpace

__all__ = ["AbstractEvaluator", "FunctionEvaluator", "BulgeEvaluator", "Problem", "evaluator_record"]


def evaluator_record(converged=True, iterations=0, residual=0.0) -> dict:
    """The diagnostics every evaluator returns: ``converged`` (bool), ``solver_iterations``
    (int32) and ``residual`` (the solve's residual norm, in its own units; 0 without a solve)."""
    return {"converged": jnp.asarray(converged), "solver_iterations": jnp.asarray(iterations, jnp.int32),
            "residual": jnp.asarray(residual, float)}


class AbstractEvaluator(eqx.Module):
    """``evaluator(values, carry) -> (outputs, new_carry, diagnostics)``."""

    def __call__(self, values, carry):  # pragma: no cover - abstract
        raise NotImplementedError

    def init_carry(self, values):
        """Initial warm start (a PyTree of arrays; ``()`` when there is none)."""
        return ()

    def describe(self) -> dict:
        """JSON description (identifies the scene in checkpoints and results)."""
        return {"kind": type(self).__name__}

    def check(self, space: DesignSpace) -> None:
        """Raise ``ValueError`` when the space names things this evaluator lacks."""

    def summary(self) -> dict:
        """``{"evaluates": what (a sentence), "sizes": {name: int}, "effects": [declared effects]}``."""
        return {"evaluates": "", "sizes": {}, "effects": []}

    def diagnostics(self, values=None, carry=None) -> dict:
        """What this evaluator computes and, given design ``values`` (``{key: value}``), its
        solve there: ``kind``, ``evaluates``, ``sizes``, ``effects`` (:meth:`summary`) and
        ``last_solve`` (None without ``values``): ``converged``, ``solver_iterations``,
        ``residual`` and ``result`` (the :class:`jaxdeploy.results.RESULTS` member's name,
        ``successful`` or ``not_converged``) of one evaluation from ``carry`` (default
        :meth:`init_carry`). JSON-ready."""
        out = {"kind": self.describe()["kind"], **self.summary(), "last_solve": None}
        if values is not None:
            from jaxdeploy.results import RESULTS, name, where

            vals = {k: jnp.asarray(v, float) for k, v in values.items()}
            _, _, rec = self(vals, self.init_carry(vals) if carry is None else carry)
            rec = jax.device_get(rec)
            ok = bool(rec["converged"])
            out["last_solve"] = {"converged": ok, "solver_iterations": int(rec["solver_iterations"]),
                                 "residual": float(rec["residual"]),
                                 "result": name(where(jnp.asarray(ok), RESULTS.successful, RESULTS.not_converged))}
        return out


class FunctionEvaluator(AbstractEvaluator):
    """Outputs ``fn(values)`` of a stable (module-level) function; no carry, always converged."""

    fn: object = eqx.field(static=True)
    name: str = eqx.field(static=True, default="")

    def __call__(self, values, carry):
        return self.fn(values), carry, evaluator_record()

    def describe(self):
        return {"kind": "function", "name": self.name or getattr(self.fn, "__qualname__", repr(self.fn))}

    def summary(self):
        return {"evaluates": f"the function {self.describe()['name']} of the design values", "sizes": {},
                "effects": []}


class BulgeEvaluator(AbstractEvaluator):
    """Bulging layer for shelled tubes: ``outputs["drop"]`` etc., one entry per shell parameter.

    ``tube``: the core (:class:`jaxdeploy.physics.tube.Tube`); the ``shell_ratio/<name>`` parameters
    give ``R_s / R`` for each named tube (all of the same core). Outputs (arrays over the shell
    keys, in order): ``drop = (p_peak - p_prop) / p_peak``, ``p_peak``, ``p_prop`` (units of
    ``mu H / R``), ``shell_ratio``, and ``required_fluctuation = P_m / P_p - 1 = drop / (1 - drop)``:
    the plateau overshoot (fraction of ``P_p``) a fluctuating supply needs to nucleate a further
    bulge, the same quantity as :func:`jaxdeploy.physics.inflation.analysis.required_fluctuation`.
    """

    tube: eqx.Module
    keys: tuple = eqx.field(static=True)
    shell_model: str = eqx.field(static=True, default="sliding")

    def __call__(self, values, carry):
        from jaxdeploy.physics.bulging import bulge

        ratios = jnp.stack([values[k] for k in self.keys])
        res = bulge(self.tube, ratios, shell_model=self.shell_model)
        drop = res.drop
        out = {"drop": drop, "p_peak": res.p_peak, "p_prop": res.p_prop, "shell_ratio": ratios,
               "required_fluctuation": drop / jnp.maximum(1.0 - drop, 1e-12)}
        ok = jnp.all(res.converged) & jnp.all(jnp.isfinite(res.drop))
        return out, carry, evaluator_record(ok, 0, 0.0)

    def check(self, space):
        missing = [k for k in self.keys if k not in space.keys]
        if missing:
            raise ValueError(f"bulge evaluator reads {missing}, which the design space lacks")

    def summary(self):
        return {"evaluates": f"the bulging of shelled tubes ({self.shell_model} shell model)",
                "sizes": {"shells": len(self.keys)}, "effects": ["bulging"]}

    def describe(self):
        t = self.tube
        return {"kind": "bulge", "keys": list(self.keys), "shell_model": self.shell_model,
                "tube": {"radius": float(t.radius), "thickness": float(t.thickness), "length": float(t.length),
                         "material": type(t.material).__name__,
                         "material_params": [float(x) for x in jax.tree_util.tree_leaves(t.material)]}}


class _SpaceKey:
    """Static wrapper of a :class:`DesignSpace` whose equality ignores the *initial values of
    free parameters* (they never enter a trace: ``values(u)`` reads only ``u`` for them), so a
    run from another start reuses the compiled step."""

    def __init__(self, space: DesignSpace):
        self.space = space
        self.key = tuple((p.key, p.lower, p.upper, p.frozen, p.scale, p.value if p.frozen else None)
                         for p in space.params)

    def __eq__(self, other):
        return isinstance(other, _SpaceKey) and self.key == other.key

    def __hash__(self):
        return hash(self.key)


class Problem(eqx.Module):
    """``space`` x ``evaluator`` x ``objective``; see the module docstring."""

    _space: _SpaceKey = eqx.field(static=True)
    evaluator: AbstractEvaluator
    objective: Objective

    @property
    def space(self) -> DesignSpace:
        return self._space.space

    def __init__(self, space, evaluator, objective):
        if not isinstance(space, DesignSpace):
            raise ValueError(f"space must be a DesignSpace, got {type(space).__name__}")
        if not isinstance(evaluator, AbstractEvaluator):
            raise ValueError(f"evaluator must be an evaluator, got {type(evaluator).__name__}")
        if not isinstance(objective, Objective):
            raise ValueError(f"objective must be an Objective, got {type(objective).__name__}")
        if not space.free_keys:
            raise ValueError("every design parameter is frozen: nothing to optimise")
        evaluator.check(space)
        self._space, self.evaluator, self.objective = _SpaceKey(space), evaluator, objective

    def with_space(self, space: DesignSpace) -> "Problem":
        """Same evaluator and objective, another design space (e.g. a new start)."""
        return Problem(space, self.evaluator, self.objective)

    def init_carry(self):
        return self.evaluator.init_carry(self.space.initial_values())

    def evaluate(self, u, carry):
        """``(values, outputs, new_carry, diagnostics)`` at ``u``."""
        values = self.space.values(u)
        outputs, new_carry, diag = self.evaluator(values, jax.lax.stop_gradient(carry))
        return values, outputs, new_carry, diag

    def loss(self, u, carry):
        """``(J, (terms, outputs, new_carry, diagnostics))``; differentiable in ``u``."""
        values, outputs, new_carry, diag = self.evaluate(u, carry)
        total, terms = self.objective(values, outputs)
        return total, (terms, outputs, new_carry, diag)

    def describe(self) -> dict:
        return {"space": {"params": [{k: v for k, v in p.to_dict().items() if k != "value"} for p in self.space.params]},
                "evaluator": self.evaluator.describe(),
                "objective": {"names": list(self.objective.names), "weights": list(self.objective.weights),
                              "terms": [type(t).__name__ for t in self.objective.terms],
                              "arrays": _array_digest(self.objective)}}

    def fingerprint(self) -> str:
        """SHA-256 of :meth:`describe` (scene, parameter keys and bounds, objective)."""
        text = json.dumps(self.describe(), sort_keys=True, default=str)
        return hashlib.sha256(text.encode()).hexdigest()


def _array_digest(tree) -> str:
    h = hashlib.sha256()
    for leaf in jax.tree_util.tree_leaves(eqx.filter(tree, eqx.is_array)):
        h.update(np.ascontiguousarray(np.asarray(leaf, float)).tobytes())
    return h.hexdigest()[:16]
