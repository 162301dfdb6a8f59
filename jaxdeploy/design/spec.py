"""Design specs: a JSON file that states a whole design problem (scene, parameters, objectives,
optimiser, checkpoint), validated strictly and built into a :class:`~jaxdeploy.design.problem.Problem`.

Format ``jaxdeploy.design.spec/1`` (``design_examples/wing.json`` is a template; every field
not marked optional is required; lengths in m, pressures in Pa, ratios dimensionless):

.. code-block:: text

    {
      "format": "jaxdeploy.design.spec/1",               optional
      "name": "wing",                                    optional, names the output files
      "scene": "wing_scene.json" | {inline scene},      a path relative to the spec, or the scene
      "n_segments": 8,                                   optional (default 8), segments per element
      "tube": {"radius": m, "thickness": m, "length": m, "mu": Pa, "jm": 97.2},
                                                         only with shell_ratio parameters
      "shell_model": "sliding" | "wall",                 optional
      "parameters": [{"key": "length/*", "initial": .., "lower": .., "upper": .., "frozen": false}, ...],
      "objectives": [{"kind": ..., "weight": 1.0, "name": optional, ...}, ...],
      "optimizer": {"method": "lbfgs" | "adam", "steps": 200, "learning_rate": .., "memory_size": 10,
                    "target_loss": .., "gtol": 0, "ftol": 1e-12, "max_failures": 3},   optional
      "checkpoint": "run.ckpt.npz" | {"path": .., "every": 10, "resume": true}         optional
      "tolerances": [...], "outputs": [...]     optional, read by jaxdeploy.design.tolerance_spec only
    }

Parameters: ``key`` is ``length/<element>``, ``pressure/<supply>`` or ``shell_ratio/<element>``,
or a glob of them (``length/*``, ``pressure/P_s?``; ``fnmatch`` rules) expanded over the
scene's elements or supplies; a later entry overrides the fields it gives for the keys it
matches (``{"key": "length/*", ...}`` then ``{"key": "length/s1", "frozen": true}``).
``initial`` defaults to the scene's value (lengths, pressures; required for shell ratios);
``lower``/``upper`` default to ``0``/none (shell ratios: ``1``/none). A number may be given
with a unit as a string: ``"12 cm"``, ``"150 kPa"`` (units of the parameter's family only).

Objective kinds:

* ``outline``: ``elements`` (default: every element in scene order; ``"-name"`` reversed), the
  target ``target`` = ``{"file": "x.csv" | "x.svg", "scale", "offset", "closed", "id",
  "flip_y", "curve_samples"}`` (:mod:`jaxdeploy.design.targets`) or ``{"points": [[x, y], ...]}``;
  ``mode`` and ``smoothing`` of :class:`~jaxdeploy.design.objectives.OutlineTerm`. At most one.
* ``point``: ``label``, ``element``, ``fraction``, ``target`` ``[x, y]`` (m), ``scale`` (m).
* ``amplitude``: ``element``, ``target`` (m), ``scale`` (m): the largest distance of the
  element from its chord.
* ``range``: ``family``, ``lower``, ``upper``, ``scale``; ``smoothness``: ``keys``, ``scale``.
* ``deploy``: ``margin`` (>= 0), ``width``: every shelled element's supply pressure
  ``>= (1 + margin) P_p(R_s/R)`` (:mod:`jaxdeploy.design.chain`).
* ``synchrony``: ``fluctuation`` ``F``, ``margin``, ``width``: ``drop/(1 - drop) <= F - margin``
  for every shell.

Validation (``ValueError`` naming the field, its value and what is allowed, before any
tracing): unknown keys at every level, missing fields, NaN/Infinity literals, dangling
references (elements, supplies, parameters, files), bounds, units and types. :func:`save`
writes the normalised spec (globs expanded, paths relative to the new file), and
``load(save(load(f)))`` builds the same problem (same fingerprint, same initial values).
"""
from __future__ import annotations

import copy
import dataclasses
import json
import math
import os
import re

from jaxdeploy.design.spec_fields import boolean, check_keys, existing_path, number, pair, string
from jaxdeploy.design.spec_sections import (FAMILIES, SPEC_FORMAT, margin_fields, objective_head, parse_checkpoint, parse_optimizer,
                                            parse_parameters, parse_tube, range_fields)
from jaxdeploy.design.spec_model import OBJECTIVE_CLASSES, CheckpointSettings, EvaluatorSpec, OptimizerSettings
from jaxdeploy.jsonio import read_json, write_atomic

__all__ = ["DesignSpec", "load_spec", "parse_spec", "SPEC_FORMAT", "SPEC_KEYS", "REQUIRED_SPEC_KEYS",
           "OBJECTIVE_KINDS", "FAMILIES"]

OBJECTIVE_KINDS = ("outline", "point", "amplitude", "range", "smoothness", "deploy", "synchrony")

#: Every top-level key a spec may hold (one place: a new section adds its key here and its
#: parser to :func:`parse_spec`).
SPEC_KEYS = ("format", "name", "scene", "n_segments", "tube", "shell_model", "parameters", "objectives",
             "optimizer", "checkpoint", "tolerances", "outputs")
#: The top-level keys a spec must hold.
REQUIRED_SPEC_KEYS = ("scene", "parameters", "objectives")

_OBJ_FIELDS = {
    "outline": ("elements", "target", "mode", "smoothing"),
    "point": ("label", "element", "fraction", "target", "scale"),
    "amplitude": ("element", "target", "scale"),
    "range": ("family", "lower", "upper", "scale"),
    "smoothness": ("keys", "scale"),
    "deploy": ("margin", "width"),
    "synchrony": ("fluctuation", "margin", "width"),
}
_OBJ_REQUIRED = {"outline": ("target",), "point": ("element", "target"), "amplitude": ("element", "target"),
                 "range": ("family", "lower", "upper"), "smoothness": ("keys",), "deploy": (),
                 "synchrony": ("fluctuation",)}
_TARGET_FIELDS = ("file", "points", "scale", "offset", "closed", "id", "flip_y", "curve_samples")


# -- the parsed spec -----------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class DesignSpec:
    """A validated spec, parsed once into objects (:mod:`jaxdeploy.design.spec_model`):

    * ``name`` (names the output files; ``"design"`` when the file gives none, ``named``
      False), ``base_dir`` (the spec's folder);
    * ``scene`` (:class:`jaxdeploy.rods.planar.scene.Scene`) and ``scene_path`` (its absolute
      file path, None for an inline scene);
    * ``space`` (:class:`~jaxdeploy.design.params.DesignSpace`: parameter keys, initial values,
      bounds, freezing, globs expanded);
    * ``objectives`` (one ``*Objective`` per entry, in order), ``evaluator``
      (:class:`~jaxdeploy.design.spec_model.EvaluatorSpec`), ``optimizer``
      (:class:`~jaxdeploy.design.spec_model.OptimizerSettings`), ``checkpoint``
      (:class:`~jaxdeploy.design.spec_model.CheckpointSettings` or None), ``optimizer_given``
      (the file had an ``optimizer`` section).

    :meth:`problem` builds the :class:`~jaxdeploy.design.problem.Problem`; :meth:`to_dict` /
    :attr:`data` give the normalised JSON, :meth:`save` writes it."""

    name: str
    named: bool
    base_dir: str
    scene: object
    scene_path: str | None
    space: object
    objectives: tuple
    evaluator: EvaluatorSpec
    optimizer: OptimizerSettings
    checkpoint: CheckpointSettings | None
    #: Whether the file had an ``optimizer`` section (kept in the normalised JSON, even empty).
    optimizer_given: bool = False
    #: The ``tolerances`` and ``outputs`` sections as given (JSON lists, or None): they are read by
    #: the tolerance analysis (:mod:`jaxdeploy.design.tolerance_spec`), which needs the nominal
    #: design they scatter around; a design run ignores them.
    tolerances: list | None = None
    outputs: list | None = None
    #: ``"planar"`` (a :class:`jaxdeploy.rods.planar.scene.Scene`) or ``"gridshell"`` (``scene`` is
    #: a :class:`jaxdeploy.design.gridshell_design.GridshellScene`).
    kind: str = "planar"

    @property
    def parameter_keys(self) -> tuple:
        return tuple(self.space.keys)

    @property
    def outline(self):
        """The outline objective (:class:`~jaxdeploy.design.spec_model.OutlineObjective`) or None."""
        return next((o for o in self.objectives if o.kind == "outline"), None)

    def outline_term_index(self):
        """Index of the outline objective among :attr:`objectives` (None without one)."""
        return next((i for i, o in enumerate(self.objectives) if o.kind == "outline"), None)

    @property
    def targets(self) -> dict:
        """Outline target arrays (M, 2) by objective index."""
        return {i: o.target for i, o in enumerate(self.objectives) if o.kind == "outline"}

    def terms(self) -> dict:
        """``{name: (weight, Term)}`` of the objectives, in order."""
        return {o.name: (o.weight, o.term()) for o in self.objectives}

    def problem(self, *, space=None):
        """The :class:`~jaxdeploy.design.problem.Problem` (``space`` overrides the spec's, e.g. a
        new start with the same bounds)."""
        from jaxdeploy.design.objectives import Objective
        from jaxdeploy.design.problem import Problem

        space = self.space if space is None else space
        return Problem(space, self.evaluator.build(self.scene, space), Objective(self.terms()))

    def to_dict(self, path=None) -> dict:
        """The normalised spec; file paths relative to ``path``'s folder (absolute if None)."""
        base = None if path is None else os.path.dirname(os.path.abspath(path))

        def rel(p):
            return p if base is None else os.path.relpath(p, base)

        out = {"format": SPEC_FORMAT}
        if self.named:
            out["name"] = self.name
        if self.kind == "gridshell":
            from jaxdeploy.design.gridshell_design import gridshell_sections_dict

            out.update(gridshell_sections_dict(self.scene, rel))
        else:
            out["scene"] = rel(self.scene_path) if self.scene_path is not None else self.scene.to_dict()
            out["n_segments"] = self.evaluator.n_segments
        if self.evaluator.shell_model is not None:
            out["shell_model"] = self.evaluator.shell_model
        if self.evaluator.tube is not None:
            out["tube"] = copy.deepcopy(self.evaluator.tube)
        out["parameters"] = [_param_dict(p) for p in self.space.params]
        objectives = []
        for o in self.objectives:
            d = o.to_dict()
            if o.kind == "outline" and "file" in d["target"]:
                d["target"]["file"] = rel(d["target"]["file"])
            objectives.append(d)
        out["objectives"] = objectives
        opt = self.optimizer.to_dict()
        if opt or self.optimizer_given:
            out["optimizer"] = opt
        if self.checkpoint is not None:
            out["checkpoint"] = {**self.checkpoint.to_dict(), "path": rel(self.checkpoint.path)}
        for k in ("tolerances", "outputs"):
            if getattr(self, k) is not None:
                out[k] = copy.deepcopy(getattr(self, k))
        return out

    @property
    def data(self) -> dict:
        """The normalised spec as JSON (absolute paths): :meth:`to_dict` with no path."""
        return self.to_dict()

    def save(self, path) -> None:
        """Write the normalised spec as strict JSON to ``path``."""
        write_atomic(path, json.dumps(self.to_dict(path), indent=2, allow_nan=False))


def load_spec(path) -> DesignSpec:
    """Read and validate a spec file (module docstring); relative paths are read from its folder."""
    d = read_json(path, what="design spec")
    return parse_spec(d, os.path.dirname(os.path.abspath(path)))


def parse_spec(d, base_dir=".") -> DesignSpec:
    """Validate a spec dict (paths relative to ``base_dir``) into a :class:`DesignSpec`."""
    from jaxdeploy.rods.planar.scene import Scene

    if isinstance(d, dict) and d.get("kind") == "gridshell":
        return _gridshell_spec(d, base_dir)
    check_keys("spec", d, SPEC_KEYS, REQUIRED_SPEC_KEYS)
    if "format" in d and d["format"] != SPEC_FORMAT:
        raise ValueError(f"spec.format must be {SPEC_FORMAT!r}, got {d['format']!r}")
    name = None
    if "name" in d:
        name = string("spec.name", d["name"])
        if not re.fullmatch(r"[A-Za-z0-9_.-]+", name):
            raise ValueError(f"spec.name must use letters, digits, '_', '.', '-' only (it names files), got {name!r}")
    # scene
    if isinstance(d["scene"], dict):
        raw, where, scene_path = d["scene"], "spec.scene", None
    else:
        scene_path = existing_path("spec.scene", d["scene"], base_dir)
        where = f"spec.scene {d['scene']!r}"
        raw = read_json(scene_path, label=where)
    try:
        scene = Scene.from_dict(raw)
    except ValueError as err:
        raise ValueError(f"{where}: {err}") from None
    n_segments = number("spec.n_segments", d.get("n_segments", 8), lo=2, hi=4096, integer=True)
    shell_model = string("spec.shell_model", d["shell_model"], ("sliding", "wall")) if "shell_model" in d else None
    tube = parse_tube(d["tube"]) if "tube" in d else None
    space = _parameters(d["parameters"], scene)
    if space.family("shell_ratio") and tube is None:
        raise ValueError("spec.tube is required when there are shell_ratio parameters (the core of every shell): "
                         "an object {radius, thickness, length, mu, jm} or \"paper\"")
    objectives = _objectives(d["objectives"], scene, space, base_dir)
    optimizer = parse_optimizer(d["optimizer"]) if "optimizer" in d else OptimizerSettings()
    checkpoint = parse_checkpoint(d["checkpoint"], base_dir) if d.get("checkpoint") is not None else None
    return DesignSpec(name=name or "design", named=name is not None, base_dir=os.path.abspath(base_dir),
                      scene=scene, scene_path=scene_path, space=space, objectives=tuple(objectives),
                      evaluator=EvaluatorSpec.from_objectives(objectives, n_segments=n_segments, tube=tube,
                                                              shell_model=shell_model),
                      optimizer=optimizer, checkpoint=checkpoint, optimizer_given="optimizer" in d,
                      tolerances=copy.deepcopy(d.get("tolerances")), outputs=copy.deepcopy(d.get("outputs")))


def _gridshell_spec(d, base_dir):
    from jaxdeploy.design.gridshell_design import parse_gridshell_design

    parts = parse_gridshell_design(d, base_dir)
    spec = DesignSpec(base_dir=os.path.abspath(base_dir), scene_path=None, kind="gridshell", **parts)
    spec.problem()  # every key checked against the gridshell now, before any solve
    return spec


# -- the sections --------------------------------------------------------------------------
def _param_dict(p):
    d = {"key": p.key, "initial": p.value, "frozen": p.frozen}
    if math.isfinite(p.lower):
        d["lower"] = p.lower
    if math.isfinite(p.upper):
        d["upper"] = p.upper
    return d


def _parameters(items, scene):
    names = {"length": list(scene.element_names), "pressure": [s.name for s in scene.supplies],
             "shell_ratio": list(scene.element_names)}
    base = {**{f"length/{e.name}": float(e.length) for e in scene.elements},
            **{f"pressure/{s.name}": float(s.pressure) for s in scene.supplies}}
    return parse_parameters(items, {f: [v] for f, v in names.items()}, base)


def _target(where, t, base_dir):
    from jaxdeploy.design.objectives import check_target
    from jaxdeploy.design.targets import load_target

    check_keys(where, t, _TARGET_FIELDS)
    if ("file" in t) == ("points" in t):
        raise ValueError(f"{where} must give exactly one of 'file' or 'points', got {sorted(t)}")
    norm = {}
    opts = {}
    if "scale" in t:
        opts["scale"] = norm["scale"] = number(f"{where}.scale", t["scale"], lo=0.0, lo_open=True)
    if "offset" in t:
        opts["offset"] = norm["offset"] = pair(f"{where}.offset", t["offset"])
    if "closed" in t:
        opts["closed"] = norm["closed"] = boolean(f"{where}.closed", t["closed"])
    if "points" in t:
        for k in ("id", "flip_y", "curve_samples"):
            if k in t:
                raise ValueError(f"{where}.{k} applies to SVG files only, got it with inline points")
        try:
            arr = check_target(t["points"], f"{where}.points")
        except ValueError as err:
            raise ValueError(str(err)) from None
        norm["points"] = arr.tolist()
        from jaxdeploy.design.targets import place_target

        arr = place_target(arr, f"{where}.points", opts.get("scale", 1.0), opts.get("offset", (0.0, 0.0)),
                      opts.get("closed", False))
        return arr, norm
    full = existing_path(f"{where}.file", t["file"], base_dir)
    norm["file"] = full
    svg = full.lower().endswith(".svg")
    for k in ("id", "flip_y", "curve_samples"):
        if k in t:
            if not svg:
                raise ValueError(f"{where}.{k} applies to SVG files only, got it for {t['file']!r}")
            v = t[k]
            v = (string(f"{where}.id", v) if k == "id" else boolean(f"{where}.flip_y", v) if k == "flip_y"
                 else number(f"{where}.curve_samples", v, lo=1, hi=10**5, integer=True))
            norm[k] = v
            opts["element_id" if k == "id" else k] = v
    return load_target(full, **opts), norm


def _objectives(items, scene, space, base_dir):
    if not isinstance(items, list) or not items:
        raise ValueError(f"spec.objectives must be a non-empty list, got {items!r}")
    out, targets, used, parsed = [], {}, {}, []
    elements = list(scene.element_names)
    for i, it in enumerate(items):
        where = f"spec.objectives[{i}]"
        kind, o = objective_head(i, it, OBJECTIVE_KINDS, _OBJ_FIELDS, _OBJ_REQUIRED, used)
        o = {"kind": kind, **o}

        def element(field):
            e = string(f"{where}.{field}", it[field])
            if e not in elements:
                raise ValueError(f"{where}.{field} names element {e!r}, which does not exist; elements are {elements}")
            return e

        def scale():
            if "scale" in it:
                o["scale"] = number(f"{where}.scale", it["scale"], lo=0.0, lo_open=True)

        if kind == "outline":
            if any(x["kind"] == "outline" for x in out):
                raise ValueError(f"{where}.kind: at most one 'outline' objective per spec, got a second")
            els = it.get("elements", elements)
            if not isinstance(els, list) or not els:
                raise ValueError(f"{where}.elements must be a non-empty list of element names, got {els!r}")
            for j, e in enumerate(els):
                if not isinstance(e, str) or e.lstrip("-") not in elements:
                    raise ValueError(f"{where}.elements[{j}] names element {e!r}, which does not exist; "
                                     f"elements are {elements} ('-name' reverses one)")
            o["elements"] = list(els)
            if "mode" in it:
                o["mode"] = string(f"{where}.mode", it["mode"], ("distance", "curve", "chamfer"))
            if "smoothing" in it:
                o["smoothing"] = number(f"{where}.smoothing", it["smoothing"], lo=0.0, hi=0.5)
            targets[i], o["target"] = _target(f"{where}.target", it["target"], base_dir)
        elif kind == "point":
            o["label"] = string(f"{where}.label", it.get("label", f"point_{i}"))
            if any(x["kind"] == "point" and x["label"] == o["label"] for x in out):
                raise ValueError(f"{where}.label {o['label']!r} is already used by another point objective; "
                                 "labels must be unique")
            o["element"] = element("element")
            o["fraction"] = number(f"{where}.fraction", it.get("fraction", 1.0), lo=0.0, hi=1.0)
            o["target"] = pair(f"{where}.target", it["target"])
            scale()
        elif kind == "amplitude":
            o["element"] = element("element")
            o["target"] = number(f"{where}.target", it["target"], lo=0.0, family="length")
            scale()
        elif kind == "range":
            o.update(range_fields(where, it))
            scale()
        elif kind == "smoothness":
            keys = it["keys"]
            if not isinstance(keys, list) or len(keys) < 2:
                raise ValueError(f"{where}.keys must list at least 2 parameter keys, got {keys!r}")
            for j, k in enumerate(keys):
                if k not in space.keys:
                    raise ValueError(f"{where}.keys[{j}] names parameter {k!r}, which the spec does not define; "
                                     f"parameters are {list(space.keys)}")
            o["keys"] = list(keys)
            scale()
        else:
            o.update(margin_fields(where, it, kind, bool(space.family("shell_ratio"))))
        out.append(o)
        fields = {k: tuple(v) if isinstance(v, list) else v for k, v in o.items() if k != "kind"}
        if kind == "outline":
            fields["source"] = fields.pop("target")
            fields["target"] = targets[i]
        parsed.append(OBJECTIVE_CLASSES[kind](**fields))
    return parsed
