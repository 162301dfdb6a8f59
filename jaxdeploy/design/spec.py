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
import fnmatch
import json
import math
import os
import re

from jaxdeploy.jsonio import load_json_file, loads_strict, write_atomic

__all__ = ["DesignSpec", "load_spec", "parse_spec", "SPEC_FORMAT", "OBJECTIVE_KINDS", "FAMILIES"]

SPEC_FORMAT = "jaxdeploy.design.spec/1"
FAMILIES = ("length", "pressure", "shell_ratio")
OBJECTIVE_KINDS = ("outline", "point", "amplitude", "range", "smoothness", "deploy", "synchrony")
_TOP = ("format", "name", "scene", "n_segments", "tube", "shell_model", "parameters", "objectives", "optimizer",
        "checkpoint", "tolerances", "outputs")
_PARAM_FIELDS = ("key", "initial", "lower", "upper", "frozen")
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
_OPT_FIELDS = ("method", "steps", "learning_rate", "memory_size", "target_loss", "gtol", "ftol", "max_failures")
_CKPT_FIELDS = ("path", "every", "resume")
_TUBE_FIELDS = ("radius", "thickness", "length", "mu", "jm")
_UNITS = {
    "length": {"m": 1.0, "cm": 1e-2, "mm": 1e-3},
    "pressure": {"Pa": 1.0, "kPa": 1e3, "MPa": 1e6, "bar": 1e5},
    "shell_ratio": {"": 1.0},
}


# -- small validators ----------------------------------------------------------------------
def _check_keys(where, d, allowed, required=()):
    if not isinstance(d, dict):
        raise ValueError(f"{where} must be an object, got {d!r}")
    unknown = sorted(set(d) - set(allowed))
    if unknown:
        raise ValueError(f"{where} has unknown fields {unknown}; allowed {list(allowed)}")
    missing = [k for k in required if k not in d]
    if missing:
        raise ValueError(f"{where} is missing fields {missing}")


def _number(where, x, *, lo=-math.inf, hi=math.inf, lo_open=False, family=None, integer=False):
    """A finite number (optionally ``"<value> <unit>"`` of ``family``) in the given range."""
    if isinstance(x, str) and family is not None:
        m = re.fullmatch(r"\s*([-+0-9.eE]+)\s*([A-Za-z]*)\s*", x)
        units = _UNITS[family]
        if m is None or m.group(2) not in units:
            raise ValueError(f"{where} must be a number (SI) or a string '<number> <unit>' with unit in "
                             f"{[u for u in units if u]}, got {x!r}")
        try:
            x = float(m.group(1)) * units[m.group(2)]
        except ValueError:
            raise ValueError(f"{where} must be a number, got {x!r}") from None
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        raise ValueError(f"{where} must be a number, got {x!r}")
    if integer and not isinstance(x, int):
        raise ValueError(f"{where} must be an integer, got {x!r}")
    try:
        x = int(x) if integer else float(x)
    except OverflowError:  # an integer literal beyond the float range (JSON allows 10**400)
        raise ValueError(f"{where} must be finite, got an integer of {len(str(x))} digits") from None
    if not math.isfinite(x):
        raise ValueError(f"{where} must be finite, got {x!r}")
    if (x <= lo if lo_open else x < lo) or x > hi:
        left = "(" if lo_open else "["
        raise ValueError(f"{where} must lie in {left}{lo}, {hi}], got {x!r}")
    return x


def _bool(where, x):
    if not isinstance(x, bool):
        raise ValueError(f"{where} must be true or false, got {x!r}")
    return x


def _str(where, x, choices=None):
    if not isinstance(x, str) or not x:
        raise ValueError(f"{where} must be a non-empty string, got {x!r}")
    if choices is not None and x not in choices:
        raise ValueError(f"{where} must be one of {list(choices)}, got {x!r}")
    return x


def _pair(where, x):
    if not (isinstance(x, list) and len(x) == 2):
        raise ValueError(f"{where} must be a pair [x, y] in m, got {x!r}")
    return [_number(f"{where}[{i}]", v) for i, v in enumerate(x)]


def _path(where, x, base):
    p = _str(where, x)
    full = p if os.path.isabs(p) else os.path.normpath(os.path.join(base, p))
    if not os.path.exists(full):
        raise ValueError(f"{where} names the file {p!r}, which does not exist (looked for {full!r})")
    return full


# -- the spec ------------------------------------------------------------------------------
@dataclasses.dataclass
class DesignSpec:
    """A validated, normalised spec: ``data`` (JSON-ready, absolute paths, globs expanded) and
    the objects built from it: ``scene``, ``space`` (a DesignSpace), ``targets`` (outline
    target arrays by objective index). Build the problem with :meth:`problem`."""

    data: dict
    base_dir: str
    scene: object
    space: object
    targets: dict

    @property
    def name(self) -> str:
        return self.data.get("name", "design")

    @property
    def optimizer(self) -> dict:
        return dict(self.data.get("optimizer", {}))

    @property
    def checkpoint(self) -> dict | None:
        return self.data.get("checkpoint")

    def outline_term_index(self):
        for i, o in enumerate(self.data["objectives"]):
            if o["kind"] == "outline":
                return i
        return None

    def problem(self, *, space=None):
        """The :class:`~jaxdeploy.design.problem.Problem` (``space`` overrides the spec's, e.g. a
        new start with the same bounds)."""
        from jaxdeploy.design.objectives import Margin, Objective, OutlineTerm, PointTargets, RangePenalty, Smoothness, TargetValue
        from jaxdeploy.design.problem import Problem
        from jaxdeploy.design.scene_eval import SceneEvaluator
        from jaxdeploy.rods.planar.discrete import assemble

        d = self.data
        points, outline, amps, terms = [], (), [], {}
        for i, o in enumerate(d["objectives"]):
            kind, w, name = o["kind"], o.get("weight", 1.0), o["name"]
            if kind == "outline":
                outline = tuple(o["elements"])
                t = OutlineTerm(self.targets[i], mode=o.get("mode", "distance"), smoothing=o.get("smoothing", 0.0))
            elif kind == "point":
                points.append((o["label"], o["element"], o.get("fraction", 1.0)))
                t = PointTargets({o["label"]: o["target"]}, o.get("scale", 1.0))
            elif kind == "amplitude":
                amps.append(o["element"])
                t = TargetValue(f"amplitude/{o['element']}", o["target"], o.get("scale", 1.0))
            elif kind == "range":
                t = RangePenalty(o["family"], o["lower"], o["upper"], o.get("scale", 1.0))
            elif kind == "smoothness":
                t = Smoothness(tuple(o["keys"]), o.get("scale", 1.0))
            elif kind == "deploy":
                t = Margin("deploy_ratio", 1.0, o.get("margin", 0.0), "above", width=o.get("width", 1e-3))
            else:  # synchrony
                t = Margin("required_fluctuation", o["fluctuation"], o.get("margin", 0.0), "below",
                           width=o.get("width", 1e-4), scale=0.01)
            terms[name] = (w, t)
        model = assemble(self.scene, d.get("n_segments", 8))
        ev = SceneEvaluator(model, points=tuple(points), outline=outline, amplitudes=tuple(dict.fromkeys(amps)))
        space = self.space if space is None else space
        shells = space.family("shell_ratio")
        if shells:
            from jaxdeploy.design.chain import ChainEvaluator

            ev = ChainEvaluator(ev, _tube(d["tube"]), shells, d.get("shell_model", "sliding"))
        return Problem(space, ev, Objective(terms))

    def to_dict(self, path=None) -> dict:
        """The normalised spec; file paths relative to ``path``'s folder (absolute if None)."""
        out = copy.deepcopy(self.data)
        base = None if path is None else os.path.dirname(os.path.abspath(path))

        def rel(p):
            return p if base is None else os.path.relpath(p, base)

        if isinstance(out["scene"], str):
            out["scene"] = rel(out["scene"])
        for o in out["objectives"]:
            if o["kind"] == "outline" and "file" in o["target"]:
                o["target"]["file"] = rel(o["target"]["file"])
        if out.get("checkpoint"):
            out["checkpoint"]["path"] = rel(out["checkpoint"]["path"])
        return out

    def save(self, path) -> None:
        """Write the normalised spec as strict JSON to ``path``."""
        write_atomic(path, json.dumps(self.to_dict(path), indent=2, allow_nan=False))


def _tube(t):
    from jaxdeploy.physics.inflation.paper import paper_tube
    from jaxdeploy.physics.materials import Gent
    from jaxdeploy.physics.tube import Tube

    if t == "paper":
        return paper_tube()
    import warnings

    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=r"H/R = .* thin-wall")
        return Tube(t["radius"], t["thickness"], t["length"], Gent(shear_modulus=t["mu"], jm=t.get("jm", 97.2)))


def load_spec(path) -> DesignSpec:
    """Read and validate a spec file (module docstring); relative paths are read from its folder."""
    d = load_json_file(path, "design spec")
    return parse_spec(d, os.path.dirname(os.path.abspath(path)))


def parse_spec(d, base_dir=".") -> DesignSpec:
    """Validate a spec dict (paths relative to ``base_dir``) into a :class:`DesignSpec`."""
    from jaxdeploy.rods.planar.scene import Scene

    _check_keys("spec", d, _TOP, ("scene", "parameters", "objectives"))
    out = {}
    if "format" in d and d["format"] != SPEC_FORMAT:
        raise ValueError(f"spec.format must be {SPEC_FORMAT!r}, got {d['format']!r}")
    out["format"] = SPEC_FORMAT
    if "name" in d:
        name = _str("spec.name", d["name"])
        if not re.fullmatch(r"[A-Za-z0-9_.-]+", name):
            raise ValueError(f"spec.name must use letters, digits, '_', '.', '-' only (it names files), got {name!r}")
        out["name"] = name
    # scene
    if isinstance(d["scene"], dict):
        raw, where = d["scene"], "spec.scene"
        out["scene"] = None
    else:
        full = _path("spec.scene", d["scene"], base_dir)
        where = f"spec.scene {d['scene']!r}"
        with open(full, encoding="utf-8") as fh:
            raw = loads_strict(fh.read(), where)
        out["scene"] = full
    try:
        scene = Scene.from_dict(raw)
    except ValueError as err:
        raise ValueError(f"{where}: {err}") from None
    if out["scene"] is None:
        out["scene"] = scene.to_dict()
    out["n_segments"] = _number("spec.n_segments", d.get("n_segments", 8), lo=2, hi=4096, integer=True)
    if "shell_model" in d:
        out["shell_model"] = _str("spec.shell_model", d["shell_model"], ("sliding", "wall"))
    if "tube" in d:
        t = d["tube"]
        if t != "paper":
            _check_keys("spec.tube", t, _TUBE_FIELDS, ("radius", "thickness", "length", "mu"))
            t = {k: _number(f"spec.tube.{k}", v, lo=0.0, lo_open=True) for k, v in t.items()}
            if t["thickness"] >= 0.5 * t["radius"]:
                raise ValueError(f"spec.tube.thickness must be < radius / 2 (thin wall), got {t['thickness']} "
                                 f"for radius {t['radius']}")
        out["tube"] = t
    space = _parameters(d["parameters"], scene)
    out["parameters"] = [_param_dict(p) for p in space.params]
    if space.family("shell_ratio") and "tube" not in out:
        raise ValueError("spec.tube is required when there are shell_ratio parameters (the core of every shell): "
                         "an object {radius, thickness, length, mu, jm} or \"paper\"")
    objectives, targets = _objectives(d["objectives"], scene, space, base_dir)
    out["objectives"] = objectives
    if "optimizer" in d:
        out["optimizer"] = _optimizer(d["optimizer"])
    if d.get("checkpoint") is not None:
        c = d["checkpoint"]
        c = {"path": c} if isinstance(c, str) else c
        _check_keys("spec.checkpoint", c, _CKPT_FIELDS, ("path",))
        p = _str("spec.checkpoint.path", c["path"])
        if not p.endswith(".npz"):
            raise ValueError(f"spec.checkpoint.path must end in '.npz', got {p!r}")
        full = p if os.path.isabs(p) else os.path.normpath(os.path.join(base_dir, p))
        out["checkpoint"] = {"path": full,
                             "every": _number("spec.checkpoint.every", c.get("every", 10), lo=1, hi=10**9, integer=True),
                             "resume": _bool("spec.checkpoint.resume", c.get("resume", True))}
    for k in ("tolerances", "outputs"):  # kept as given; the tolerance analysis validates them
        if k in d:
            out[k] = copy.deepcopy(d[k])
    return DesignSpec(out, os.path.abspath(base_dir), scene, space, targets)


def _param_dict(p):
    d = {"key": p.key, "initial": p.value, "frozen": p.frozen}
    if math.isfinite(p.lower):
        d["lower"] = p.lower
    if math.isfinite(p.upper):
        d["upper"] = p.upper
    return d


def _parameters(items, scene):
    from jaxdeploy.design.params import DesignSpace, Param

    if not isinstance(items, list) or not items:
        raise ValueError(f"spec.parameters must be a non-empty list, got {items!r}")
    names = {"length": list(scene.element_names), "pressure": [s.name for s in scene.supplies],
             "shell_ratio": list(scene.element_names)}
    base = {**{f"length/{e.name}": float(e.length) for e in scene.elements},
            **{f"pressure/{s.name}": float(s.pressure) for s in scene.supplies}}
    fields: dict = {}
    for i, it in enumerate(items):
        where = f"spec.parameters[{i}]"
        _check_keys(where, it, _PARAM_FIELDS, ("key",))
        key = _str(f"{where}.key", it["key"])
        fam, sep, pat = key.partition("/")
        if not sep or fam not in FAMILIES or not pat:
            raise ValueError(f"{where}.key must read '<family>/<name or glob>' with family in {list(FAMILIES)}, got {key!r}")
        matched = [n for n in names[fam] if fnmatch.fnmatchcase(n, pat)]
        if not matched:
            what = "supplies" if fam == "pressure" else "elements"
            raise ValueError(f"{where}.key {key!r} matches no {what[:-1] if what == 'elements' else 'supply'}; "
                             f"{what} are {names[fam]}")
        vals = {}
        for f in ("initial", "lower", "upper"):
            if f in it and it[f] is not None:
                vals[f] = _number(f"{where}.{f}", it[f], family=fam)
        if "frozen" in it:
            vals["frozen"] = _bool(f"{where}.frozen", it["frozen"])
        for n in matched:
            fields.setdefault(f"{fam}/{n}", {}).update(vals)
    params = []
    for key, f in fields.items():
        fam = key.split("/")[0]
        where = f"spec.parameters {key!r}"
        lo_default = 1.0 if fam == "shell_ratio" else 0.0
        lo, hi = f.get("lower", lo_default), f.get("upper", math.inf)
        if fam in ("length", "shell_ratio") and lo < lo_default:
            raise ValueError(f"{where} lower must be >= {lo_default} for {fam}, got {lo}")
        if fam == "pressure" and lo < 0:
            raise ValueError(f"{where} lower must be >= 0 Pa, got {lo}")
        if "initial" in f:
            x0 = f["initial"]
        elif key in base:
            x0 = base[key]
        else:
            raise ValueError(f"{where} initial is required (a shell ratio R_s/R has no scene value)")
        if fam == "shell_ratio" and not x0 > 1.0:
            raise ValueError(f"{where} initial must be > 1 (a shell wider than its core), got {x0}")
        try:
            params.append(Param(key, x0, lo, hi, frozen=f.get("frozen", False)))
        except ValueError as err:
            raise ValueError(f"spec.parameters: {err}") from None
    return DesignSpace(tuple(params))


def _target(where, t, base_dir):
    from jaxdeploy.design.objectives import check_target
    from jaxdeploy.design.targets import load_target

    _check_keys(where, t, _TARGET_FIELDS)
    if ("file" in t) == ("points" in t):
        raise ValueError(f"{where} must give exactly one of 'file' or 'points', got {sorted(t)}")
    norm = {}
    opts = {}
    if "scale" in t:
        opts["scale"] = norm["scale"] = _number(f"{where}.scale", t["scale"], lo=0.0, lo_open=True)
    if "offset" in t:
        opts["offset"] = norm["offset"] = _pair(f"{where}.offset", t["offset"])
    if "closed" in t:
        opts["closed"] = norm["closed"] = _bool(f"{where}.closed", t["closed"])
    if "points" in t:
        for k in ("id", "flip_y", "curve_samples"):
            if k in t:
                raise ValueError(f"{where}.{k} applies to SVG files only, got it with inline points")
        try:
            arr = check_target(t["points"], f"{where}.points")
        except ValueError as err:
            raise ValueError(str(err)) from None
        norm["points"] = arr.tolist()
        from jaxdeploy.design.targets import _finish

        arr = _finish(arr, f"{where}.points", opts.get("scale", 1.0), opts.get("offset", (0.0, 0.0)),
                      opts.get("closed", False))
        return arr, norm
    full = _path(f"{where}.file", t["file"], base_dir)
    norm["file"] = full
    svg = full.lower().endswith(".svg")
    for k in ("id", "flip_y", "curve_samples"):
        if k in t:
            if not svg:
                raise ValueError(f"{where}.{k} applies to SVG files only, got it for {t['file']!r}")
            v = t[k]
            v = (_str(f"{where}.id", v) if k == "id" else _bool(f"{where}.flip_y", v) if k == "flip_y"
                 else _number(f"{where}.curve_samples", v, lo=1, hi=10**5, integer=True))
            norm[k] = v
            opts["element_id" if k == "id" else k] = v
    return load_target(full, **opts), norm


def _objectives(items, scene, space, base_dir):
    if not isinstance(items, list) or not items:
        raise ValueError(f"spec.objectives must be a non-empty list, got {items!r}")
    out, targets, used = [], {}, {}
    elements = list(scene.element_names)
    for i, it in enumerate(items):
        where = f"spec.objectives[{i}]"
        if not isinstance(it, dict) or "kind" not in it:
            raise ValueError(f"{where} must be an object with a 'kind' in {list(OBJECTIVE_KINDS)}, got {it!r}")
        kind = _str(f"{where}.kind", it["kind"], OBJECTIVE_KINDS)
        _check_keys(where, it, ("kind", "weight", "name") + _OBJ_FIELDS[kind], _OBJ_REQUIRED[kind])
        o = {"kind": kind, "weight": _number(f"{where}.weight", it.get("weight", 1.0), lo=0.0)}
        name = _str(f"{where}.name", it.get("name", kind))
        if name in used:
            if "name" in it:
                raise ValueError(f"{where}.name {name!r} is already used by objectives[{used[name]}]; names must be unique")
            name = f"{kind}_{i}"
        used[name] = i
        o["name"] = name

        def element(field):
            e = _str(f"{where}.{field}", it[field])
            if e not in elements:
                raise ValueError(f"{where}.{field} names element {e!r}, which does not exist; elements are {elements}")
            return e

        def scale():
            if "scale" in it:
                o["scale"] = _number(f"{where}.scale", it["scale"], lo=0.0, lo_open=True)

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
                o["mode"] = _str(f"{where}.mode", it["mode"], ("distance", "curve", "chamfer"))
            if "smoothing" in it:
                o["smoothing"] = _number(f"{where}.smoothing", it["smoothing"], lo=0.0, hi=0.5)
            targets[i], o["target"] = _target(f"{where}.target", it["target"], base_dir)
        elif kind == "point":
            o["label"] = _str(f"{where}.label", it.get("label", f"point_{i}"))
            if any(x["kind"] == "point" and x["label"] == o["label"] for x in out):
                raise ValueError(f"{where}.label {o['label']!r} is already used by another point objective; "
                                 "labels must be unique")
            o["element"] = element("element")
            o["fraction"] = _number(f"{where}.fraction", it.get("fraction", 1.0), lo=0.0, hi=1.0)
            o["target"] = _pair(f"{where}.target", it["target"])
            scale()
        elif kind == "amplitude":
            o["element"] = element("element")
            o["target"] = _number(f"{where}.target", it["target"], lo=0.0, family="length")
            scale()
        elif kind == "range":
            o["family"] = _str(f"{where}.family", it["family"], FAMILIES)
            o["lower"] = _number(f"{where}.lower", it["lower"], family=o["family"])
            o["upper"] = _number(f"{where}.upper", it["upper"], family=o["family"])
            if o["lower"] > o["upper"]:
                raise ValueError(f"{where} must have lower <= upper, got lower={o['lower']} > upper={o['upper']}")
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
            if not space.family("shell_ratio"):
                raise ValueError(f"{where}.kind {kind!r} needs shell_ratio/<element> parameters, and the spec has none")
            if kind == "synchrony":
                o["fluctuation"] = _number(f"{where}.fluctuation", it["fluctuation"], lo=0.0, lo_open=True, hi=10.0)
            o["margin"] = _number(f"{where}.margin", it.get("margin", 0.0), lo=0.0, hi=10.0)
            if kind == "synchrony" and not o["margin"] < o["fluctuation"]:
                raise ValueError(f"{where}.margin must be < fluctuation ({o['fluctuation']}), got {o['margin']}")
            if "width" in it:
                o["width"] = _number(f"{where}.width", it["width"], lo=0.0, lo_open=True, hi=1.0)
        out.append(o)
    return out, targets


def _optimizer(o):
    from jaxdeploy.design.optimize import METHODS

    _check_keys("spec.optimizer", o, _OPT_FIELDS)
    out = {}
    if "method" in o:
        out["method"] = _str("spec.optimizer.method", o["method"], METHODS)
    if "steps" in o:
        out["steps"] = _number("spec.optimizer.steps", o["steps"], lo=0, hi=10**7, integer=True)
    if "learning_rate" in o:
        out["learning_rate"] = _number("spec.optimizer.learning_rate", o["learning_rate"], lo=0.0, lo_open=True)
    if "memory_size" in o:
        out["memory_size"] = _number("spec.optimizer.memory_size", o["memory_size"], lo=1, hi=1000, integer=True)
    for k in ("target_loss", "gtol", "ftol"):
        if k in o:
            out[k] = _number(f"spec.optimizer.{k}", o[k], lo=0.0)
    if "max_failures" in o:
        out["max_failures"] = _number("spec.optimizer.max_failures", o["max_failures"], lo=1, hi=1000, integer=True)
    return out
