"""One chain from shell radius to shape: the bulging layer feeding the rod layer.

An element of a core-shell network deploys only when its supply pressure exceeds the
propagation pressure ``P_p(R_s / R)`` of its shell (``docs/theory/bulging.md#maxwell``; Jones et al. 2023, Eq. 1): below
it the bulge does not travel and the element is not a deployed rod. :class:`ChainEvaluator`
runs, in one evaluation with one gradient,

* the bulging layer (:func:`jaxdeploy.physics.bulging.bulge`) for the ``shell_ratio/<element>``
  parameters of a core ``tube``: ``P_p`` and ``P_m`` in Pa (``p * mu H / R``), the drop and the
  fluctuation needed to nucleate every tube, ``required_fluctuation = drop / (1 - drop)``
  (the synchrony margin of :class:`jaxdeploy.design.problem.BulgeEvaluator`);
* the rod layer (:class:`jaxdeploy.design.scene_eval.SceneEvaluator`) for the lengths and the
  supply pressures, which set each element's stiffness ``B_eq(P)``;

and couples them by ``deploy_ratio[e] = P_supply(e) / P_p(R_s/R of e)`` for every shelled
element ``e``. The design asks ``deploy_ratio >= 1 + margin`` with a one-sided
:class:`jaxdeploy.design.objectives.Margin` (``side="above"``, ``level=1``), the synchrony
margin ``required_fluctuation <= F - margin`` with another, and the outline with an
:class:`~jaxdeploy.design.objectives.OutlineTerm`: shell ratios, pressures and lengths are
co-optimised in one problem. ``outputs["deployed"]`` (1.0 / 0.0) reports ``P >= P_p`` per
shelled element.
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp

from jaxdeploy.design.problem import AbstractEvaluator, evaluator_record

__all__ = ["ChainEvaluator", "shell_elements"]


def shell_elements(keys) -> tuple:
    """Element names of ``shell_ratio/<element>`` keys."""
    return tuple(k.split("/", 1)[1] for k in keys)


class ChainEvaluator(AbstractEvaluator):
    """``rod`` (a SceneEvaluator) x the bulging of ``tube`` for the ``shell_keys``
    (``shell_ratio/<element>``, each naming a scene element); see the module docstring.

    Outputs: the rod's, plus arrays over ``shell_keys``: ``shell_ratio``, ``p_prop_pa``,
    ``p_peak_pa`` (Pa), ``drop``, ``required_fluctuation`` (dimensionless), ``supply_pressure``
    (Pa), ``deploy_ratio = P / P_p`` and ``deployed``."""

    rod: AbstractEvaluator
    tube: eqx.Module
    shell_keys: tuple = eqx.field(static=True)
    supplies: tuple = eqx.field(static=True)
    shell_model: str = eqx.field(static=True, default="sliding")

    def __init__(self, rod, tube, shell_keys, shell_model="sliding"):
        from jaxdeploy.physics.bulging import SHELL_MODELS
        from jaxdeploy.physics.tube import Tube

        if not isinstance(tube, Tube):
            raise ValueError(f"tube must be a jaxdeploy.physics.tube.Tube, got {type(tube).__name__}")
        if shell_model not in SHELL_MODELS:
            raise ValueError(f"shell_model must be one of {SHELL_MODELS}, got {shell_model!r}")
        shell_keys = tuple(shell_keys)
        if not shell_keys:
            raise ValueError("a chain needs at least one shell_ratio/<element> parameter, got none")
        scene = rod.model.scene
        names = scene.element_names
        sup = []
        for k in shell_keys:
            fam, _, el = k.partition("/")
            if fam != "shell_ratio" or el not in names:
                raise ValueError(f"parameter {k!r} must read 'shell_ratio/<element>' with an element of the scene; "
                                 f"elements are {list(names)}")
            sup.append(scene.element(el).supply)
        self.rod, self.tube, self.shell_keys = rod, tube, shell_keys
        self.supplies = tuple(sup)
        self.shell_model = shell_model

    def init_carry(self, values):
        return self.rod.init_carry(values)

    def check(self, space):
        self.rod.check(space)
        missing = [k for k in self.shell_keys if k not in space.keys]
        if missing:
            raise ValueError(f"the chain reads {missing}, which the design space lacks")

    def summary(self):
        rod = self.rod.summary()
        return {"evaluates": f"{rod['evaluates']}, with the bulging of {len(self.shell_keys)} shell(s) "
                             f"({self.shell_model} shell model) setting which elements deploy",
                "sizes": {**rod["sizes"], "shells": len(self.shell_keys)}, "effects": [*rod["effects"], "bulging"]}

    def __call__(self, values, carry):
        from jaxdeploy.physics.bulging import bulge
        from jaxdeploy.physics.tube import pressure_scale

        outputs, new_carry, diag = self.rod(values, carry)
        ratios = jnp.stack([jnp.asarray(values[k], float) for k in self.shell_keys])
        res = bulge(self.tube, ratios, shell_model=self.shell_model)
        scale = pressure_scale(self.tube)
        base = {s.name: s.pressure for s in self.rod.model.scene.supplies}
        p = jnp.stack([jnp.asarray(values.get(f"pressure/{s}", base[s]), float) for s in self.supplies])
        p_prop = res.p_prop * scale
        ratio = p / p_prop
        drop = res.drop
        outputs = dict(outputs)
        outputs.update({
            "shell_ratio": ratios, "p_prop_pa": p_prop, "p_peak_pa": res.p_peak * scale, "drop": drop,
            "required_fluctuation": drop / jnp.maximum(1.0 - drop, 1e-12), "supply_pressure": p,
            "deploy_ratio": ratio, "deployed": (ratio >= 1.0).astype(float),
        })
        ok = diag["converged"] & jnp.all(res.converged) & jnp.all(jnp.isfinite(p_prop))
        return outputs, new_carry, evaluator_record(ok, diag["solver_iterations"], diag["residual"])

    def describe(self):
        t = self.tube
        import jax

        return {"kind": "chain", "rod": self.rod.describe(), "shell_keys": list(self.shell_keys),
                "shell_model": self.shell_model,
                "tube": {"radius": float(t.radius), "thickness": float(t.thickness), "length": float(t.length),
                         "material": type(t.material).__name__,
                         "material_params": [float(x) for x in jax.tree_util.tree_leaves(t.material)]}}
