"""The parsed pieces of a design spec (:mod:`jaxdeploy.design.spec`): one small frozen object per
section, validated once by :func:`jaxdeploy.design.spec.parse_spec`; the problem, the report and
the normalised JSON are built from these objects, never from the file's dict again.

* one ``*Objective`` class per objective kind (:data:`OBJECTIVE_CLASSES`), each with
  ``kind``, ``name``, ``weight`` and its own fields; ``term()`` gives the
  :class:`~jaxdeploy.design.objectives.Term`, ``to_dict()`` its normalised JSON (a field left
  out of the file stays ``None`` and out of the JSON; its default applies in ``term()``);
* :class:`EvaluatorSpec`: what the physics must compute (segments, named points, outline,
  amplitudes, the shell chain's tube and model), gathered from the objectives;
* :class:`OptimizerSettings` and :class:`CheckpointSettings`.

Lengths in m, pressures in Pa, ratios dimensionless.
"""

from __future__ import annotations

import dataclasses

import numpy as np

__all__ = ["ObjectiveSpec", "OutlineObjective", "PointObjective", "AmplitudeObjective", "RangeObjective",
           "SmoothnessObjective", "DeployObjective", "SynchronyObjective", "OBJECTIVE_CLASSES", "EvaluatorSpec",
           "SurfaceObjective", "FootprintObjective", "ApexObjective", "RodSmoothnessObjective",
           "GRIDSHELL_OBJECTIVE_CLASSES", "GridshellEvaluatorSpec",
           "OptimizerSettings", "CheckpointSettings"]


@dataclasses.dataclass(frozen=True)
class ObjectiveSpec:
    """Common fields of every objective: ``name`` (unique in the spec), ``weight`` (>= 0)."""

    name: str
    weight: float

    kind = ""

    def term(self):  # pragma: no cover - abstract
        raise NotImplementedError

    def to_dict(self) -> dict:
        """Normalised JSON: ``kind``, ``weight``, ``name`` and the fields that were given."""
        out = {"kind": self.kind, "weight": self.weight, "name": self.name}
        for f in dataclasses.fields(self):
            if f.name not in ("name", "weight") and f.metadata.get("json", True):
                v = getattr(self, f.name)
                if v is not None:
                    out[f.name] = list(v) if isinstance(v, tuple) else v
        return out


@dataclasses.dataclass(frozen=True)
class OutlineObjective(ObjectiveSpec):
    """Outline match (:class:`~jaxdeploy.design.objectives.OutlineTerm`): ``elements`` in
    order (``"-name"`` reversed), ``target`` the (M, 2) target polyline (m), ``source`` its
    normalised description (``{"file": absolute path, ...}`` or ``{"points": ...}``)."""

    elements: tuple = ()
    target: np.ndarray = dataclasses.field(default=None, metadata={"json": False}, compare=False)
    source: dict = dataclasses.field(default=None, metadata={"json": False})
    mode: str | None = None
    smoothing: float | None = None

    kind = "outline"

    def term(self):
        from jaxdeploy.design.objectives import OutlineTerm

        return OutlineTerm(self.target, mode=self.mode or "distance",
                           smoothing=0.0 if self.smoothing is None else self.smoothing)

    def to_dict(self):
        out = super().to_dict()
        out["target"] = dict(self.source)
        return out


@dataclasses.dataclass(frozen=True)
class PointObjective(ObjectiveSpec):
    """A point of ``element`` at arc-length ``fraction`` at ``target`` ``[x, y]`` (m), distance
    over ``scale`` (m, default 1)."""

    label: str = ""
    element: str = ""
    fraction: float = 1.0
    target: tuple = ()
    scale: float | None = None

    kind = "point"

    def term(self):
        from jaxdeploy.design.objectives import PointTargets

        return PointTargets({self.label: list(self.target)}, 1.0 if self.scale is None else self.scale)


@dataclasses.dataclass(frozen=True)
class AmplitudeObjective(ObjectiveSpec):
    """The largest distance of ``element`` from its chord at ``target`` (m), over ``scale``."""

    element: str = ""
    target: float = 0.0
    scale: float | None = None

    kind = "amplitude"

    def term(self):
        from jaxdeploy.design.objectives import TargetValue

        return TargetValue(f"amplitude/{self.element}", self.target, 1.0 if self.scale is None else self.scale)


@dataclasses.dataclass(frozen=True)
class RangeObjective(ObjectiveSpec):
    """Every parameter of ``family`` within ``[lower, upper]`` (a penalty over ``scale``)."""

    family: str = ""
    lower: float = 0.0
    upper: float = 0.0
    scale: float | None = None

    kind = "range"

    def term(self):
        from jaxdeploy.design.objectives import RangePenalty

        return RangePenalty(self.family, self.lower, self.upper, 1.0 if self.scale is None else self.scale)


@dataclasses.dataclass(frozen=True)
class SmoothnessObjective(ObjectiveSpec):
    """Squared differences of consecutive parameters ``keys`` over ``scale``."""

    keys: tuple = ()
    scale: float | None = None

    kind = "smoothness"

    def term(self):
        from jaxdeploy.design.objectives import Smoothness

        return Smoothness(tuple(self.keys), 1.0 if self.scale is None else self.scale)


@dataclasses.dataclass(frozen=True)
class DeployObjective(ObjectiveSpec):
    """Every shelled element's supply ``>= (1 + margin) P_p`` (one-sided, smoothed over ``width``,
    default 1e-3)."""

    margin: float = 0.0
    width: float | None = None

    kind = "deploy"

    def term(self):
        from jaxdeploy.design.objectives import Margin

        return Margin("deploy_ratio", 1.0, self.margin, "above", width=1e-3 if self.width is None else self.width)


@dataclasses.dataclass(frozen=True)
class SynchronyObjective(ObjectiveSpec):
    """``drop / (1 - drop) <= fluctuation - margin`` for every shell (``width`` default 1e-4)."""

    fluctuation: float = 0.0
    margin: float = 0.0
    width: float | None = None

    kind = "synchrony"

    def term(self):
        from jaxdeploy.design.objectives import Margin

        return Margin("required_fluctuation", self.fluctuation, self.margin, "below",
                      width=1e-4 if self.width is None else self.width, scale=0.01)


#: The objective class of each kind, in the order of :data:`jaxdeploy.design.spec.OBJECTIVE_KINDS`.
OBJECTIVE_CLASSES = {c.kind: c for c in (OutlineObjective, PointObjective, AmplitudeObjective, RangeObjective,
                                         SmoothnessObjective, DeployObjective, SynchronyObjective)}


@dataclasses.dataclass(frozen=True)
class EvaluatorSpec:
    """What the physics computes: the planar scene at ``n_segments`` per element with the named
    ``points`` (``(label, element, fraction)``), the ``outline`` elements and the
    ``amplitudes``; with shell-ratio parameters the bulging chain of ``tube`` (a normalised
    dict in SI or ``"paper"``) under ``shell_model`` (default ``"sliding"``)."""

    n_segments: int = 8
    points: tuple = ()
    outline: tuple = ()
    amplitudes: tuple = ()
    tube: object = None
    shell_model: str | None = None

    @classmethod
    def from_objectives(cls, objectives, *, n_segments, tube=None, shell_model=None) -> "EvaluatorSpec":
        points = tuple((o.label, o.element, o.fraction) for o in objectives if o.kind == "point")
        outline = next((tuple(o.elements) for o in objectives if o.kind == "outline"), ())
        amps = tuple(dict.fromkeys(o.element for o in objectives if o.kind == "amplitude"))
        return cls(n_segments, points, outline, amps, tube, shell_model)

    def build(self, scene, space):
        """The evaluator: a :class:`~jaxdeploy.design.scene_eval.SceneEvaluator`, wrapped in a
        :class:`~jaxdeploy.design.chain.ChainEvaluator` when ``space`` has shell ratios."""
        from jaxdeploy.design.scene_eval import SceneEvaluator
        from jaxdeploy.rods.planar.discrete import assemble

        ev = SceneEvaluator(assemble(scene, self.n_segments), points=self.points, outline=self.outline,
                            amplitudes=self.amplitudes)
        shells = space.family("shell_ratio")
        if shells:
            from jaxdeploy.design.chain import ChainEvaluator

            ev = ChainEvaluator(ev, self.core_tube(), shells, self.shell_model or "sliding")
        return ev

    def core_tube(self):
        """The :class:`~jaxdeploy.physics.tube.Tube` of every shell's core (None without one)."""
        from jaxdeploy.physics.inflation.paper import paper_tube
        from jaxdeploy.physics.materials import Gent
        from jaxdeploy.physics.tube import Tube

        t = self.tube
        if t is None:
            return None
        if t == "paper":
            return paper_tube()
        import warnings

        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message=r"H/R = .* thin-wall")
            return Tube(t["radius"], t["thickness"], t["length"], Gent(shear_modulus=t["mu"], jm=t.get("jm", 97.2)))


# -- gridshell objectives (jaxdeploy.design.gridshell_design; outputs of
#    jaxdeploy.design.gridshell_eval.GridshellDesignEvaluator) ---------------------------------
@dataclasses.dataclass(frozen=True)
class SurfaceObjective(ObjectiveSpec):
    """Mean squared distance (m^2) of the deployed joints and element midpoints to the target
    surface over ``scale^2`` (``scale`` m; default the net's step, filled in by the parser)."""

    scale: float | None = None

    kind = "surface"

    def term(self):
        from jaxdeploy.design.objectives import OutputValue

        return OutputValue("mean_sq_surface_distance", self.scale**2)


@dataclasses.dataclass(frozen=True)
class FootprintObjective(ObjectiveSpec):
    """Mean squared plan-view offset (m^2) of the deployed joints from the net's over ``scale^2``
    (the joints stand over the positions the net gives them)."""

    scale: float | None = None

    kind = "footprint"

    def term(self):
        from jaxdeploy.design.objectives import OutputValue

        return OutputValue("mean_sq_footprint", self.scale**2)


@dataclasses.dataclass(frozen=True)
class ApexObjective(ObjectiveSpec):
    """The deployed apex (net joint (0, 0)) at height ``target`` (m; default the target
    surface's there) over ``scale`` (m)."""

    target: float | None = None
    scale: float | None = None

    kind = "apex"

    def term(self):
        from jaxdeploy.design.objectives import TargetValue

        return TargetValue("apex_height", self.target, self.scale)


@dataclasses.dataclass(frozen=True)
class RodSmoothnessObjective(ObjectiveSpec):
    """Smooth length changes along every rod: ``sum (log(L_k+1/L_net) - log(L_k/L_net))^2`` over
    consecutive elements of a rod, over ``scale^2`` (dimensionless, default 0.01)."""

    scale: float | None = None

    kind = "smoothness"

    def term(self):
        from jaxdeploy.design.objectives import OutputValue

        return OutputValue("length_roughness", (0.01 if self.scale is None else self.scale) ** 2)


#: The objective classes of a gridshell spec, by kind (``smoothness`` with ``keys``: the planar
#: :class:`SmoothnessObjective`; without: :class:`RodSmoothnessObjective`).
GRIDSHELL_OBJECTIVE_CLASSES = {c.kind: c for c in (SurfaceObjective, FootprintObjective, ApexObjective,
                                                   RodSmoothnessObjective, RangeObjective, DeployObjective,
                                                   SynchronyObjective)}


@dataclasses.dataclass(frozen=True)
class GridshellEvaluatorSpec(EvaluatorSpec):
    """What a gridshell spec computes: its gridshell (``n_segments`` per element) on the
    target, with the shells' core ``tube`` when there are shell ratios."""

    def build(self, scene, space):
        """The :class:`~jaxdeploy.design.gridshell_eval.GridshellDesignEvaluator` of ``scene``
        (a :class:`~jaxdeploy.design.gridshell_design.GridshellScene`)."""
        from jaxdeploy.design.gridshell_eval import gridshell_evaluator

        return gridshell_evaluator(scene.shell, scene.net, scene.surface, space, supplies=scene.supplies,
                                   rod_supply=scene.rod_supply, pressures=scene.pressures, law=scene.law,
                                   tube=self.core_tube(), shell_model=self.shell_model or "sliding")


@dataclasses.dataclass(frozen=True)
class OptimizerSettings:
    """The ``optimizer`` section; ``None`` means not given (defaults: L-BFGS, 200 steps, memory
    10, Adam's learning rate 0.05, and those of :func:`jaxdeploy.design.optimize.optimize`)."""

    method: str | None = None
    steps: int | None = None
    learning_rate: float | None = None
    memory_size: int | None = None
    target_loss: float | None = None
    gtol: float | None = None
    ftol: float | None = None
    max_failures: int | None = None

    def optimizer(self):
        """The :class:`~jaxdeploy.design.optimize.Optimizer`."""
        from jaxdeploy.design.optimize import Optimizer

        return Optimizer.create(self.method or "lbfgs", self.learning_rate,
                                memory_size=10 if self.memory_size is None else self.memory_size)

    def stop_options(self) -> dict:
        """The stopping options given (keyword arguments of ``optimize``)."""
        return {k: getattr(self, k) for k in ("target_loss", "gtol", "ftol", "max_failures")
                if getattr(self, k) is not None}

    def to_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if getattr(self, f.name) is not None}


@dataclasses.dataclass(frozen=True)
class CheckpointSettings:
    """The ``checkpoint`` section: ``path`` (absolute, ``.npz``), ``every`` (iterations),
    ``resume`` (continue an existing checkpoint of the same problem)."""

    path: str
    every: int = 10
    resume: bool = True

    def to_dict(self) -> dict:
        return {"path": self.path, "every": self.every, "resume": self.resume}
