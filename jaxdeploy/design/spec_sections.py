"""Sections shared by every design spec (:mod:`jaxdeploy.design.spec` for planar scenes,
:mod:`jaxdeploy.design.gridshell_design` for gridshells): ``parameters``, ``tube``,
``checkpoint`` and ``optimizer``, each validated into its object (``ValueError`` naming the
field, its value and what is allowed)."""

from __future__ import annotations

import fnmatch
import math
import os

from jaxdeploy.design.spec_fields import boolean, check_keys, number, string
from jaxdeploy.design.spec_model import CheckpointSettings, OptimizerSettings

__all__ = ["SPEC_FORMAT", "FAMILIES", "parse_parameters", "parse_tube", "parse_checkpoint", "parse_optimizer",
           "range_fields", "margin_fields", "objective_head"]

SPEC_FORMAT = "jaxdeploy.design.spec/1"
FAMILIES = ("length", "pressure", "shell_ratio")
_OPT_FIELDS = ("method", "steps", "learning_rate", "memory_size", "target_loss", "gtol", "ftol", "max_failures")
_CKPT_FIELDS = ("path", "every", "resume")
_TUBE_FIELDS = ("radius", "thickness", "length", "mu", "jm")
_PARAM_FIELDS = ("key", "initial", "lower", "upper", "frozen")


def parse_parameters(items, names, base):
    """The ``parameters`` section as a :class:`~jaxdeploy.design.params.DesignSpace`.
    ``names[family]``: tiers of names a key's glob expands over (the first tier with a match
    is used: a gridshell's ``length/*`` reads its elements, ``length/rod*`` its rods);
    ``base``: the initial value of a key the entry leaves out (none: ``initial`` required)."""
    from jaxdeploy.design.params import DesignSpace, Param

    if not isinstance(items, list) or not items:
        raise ValueError(f"spec.parameters must be a non-empty list, got {items!r}")
    fields: dict = {}
    for i, it in enumerate(items):
        where = f"spec.parameters[{i}]"
        check_keys(where, it, _PARAM_FIELDS, ("key",))
        key = string(f"{where}.key", it["key"])
        fam, sep, pat = key.partition("/")
        if not sep or fam not in FAMILIES or not pat:
            raise ValueError(f"{where}.key must read '<family>/<name or glob>' with family in {list(FAMILIES)}, got {key!r}")
        matched = []
        for tier in names[fam]:
            matched = [n for n in tier if fnmatch.fnmatchcase(n, pat)]
            if matched:
                break
        if not matched:
            what = "supplies" if fam == "pressure" else "elements"
            listed = [n for tier in names[fam] for n in tier]
            shown = listed if len(listed) <= 12 else listed[:6] + ["..."] + listed[-3:]
            raise ValueError(f"{where}.key {key!r} matches no {what[:-1] if what == 'elements' else 'supply'}; "
                             f"{what} are {shown}")
        vals = {}
        for f in ("initial", "lower", "upper"):
            if f in it and it[f] is not None:
                vals[f] = number(f"{where}.{f}", it[f], family=fam)
        if "frozen" in it:
            vals["frozen"] = boolean(f"{where}.frozen", it["frozen"])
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


def parse_tube(t):
    if t == "paper":
        return t
    check_keys("spec.tube", t, _TUBE_FIELDS, ("radius", "thickness", "length", "mu"))
    t = {k: number(f"spec.tube.{k}", v, lo=0.0, lo_open=True) for k, v in t.items()}
    if t["thickness"] >= 0.5 * t["radius"]:
        raise ValueError(f"spec.tube.thickness must be < radius / 2 (thin wall), got {t['thickness']} "
                         f"for radius {t['radius']}")
    return t


def parse_checkpoint(c, base_dir):
    c = {"path": c} if isinstance(c, str) else c
    check_keys("spec.checkpoint", c, _CKPT_FIELDS, ("path",))
    p = string("spec.checkpoint.path", c["path"])
    if not p.endswith(".npz"):
        raise ValueError(f"spec.checkpoint.path must end in '.npz', got {p!r}")
    full = p if os.path.isabs(p) else os.path.normpath(os.path.join(base_dir, p))
    if os.path.isdir(full):
        raise ValueError(f"spec.checkpoint.path: {p!r} is a directory, expected a .npz file")
    return CheckpointSettings(full, number("spec.checkpoint.every", c.get("every", 10), lo=1, hi=10**9, integer=True),
                              boolean("spec.checkpoint.resume", c.get("resume", True)))


def parse_optimizer(o):
    from jaxdeploy.design.optimize import METHODS

    check_keys("spec.optimizer", o, _OPT_FIELDS)
    out = {}
    if "method" in o:
        out["method"] = string("spec.optimizer.method", o["method"], METHODS)
    if "steps" in o:
        out["steps"] = number("spec.optimizer.steps", o["steps"], lo=0, hi=10**7, integer=True)
    if "learning_rate" in o:
        out["learning_rate"] = number("spec.optimizer.learning_rate", o["learning_rate"], lo=0.0, lo_open=True)
    if "memory_size" in o:
        out["memory_size"] = number("spec.optimizer.memory_size", o["memory_size"], lo=1, hi=1000, integer=True)
    for k in ("target_loss", "gtol", "ftol"):
        if k in o:
            out[k] = number(f"spec.optimizer.{k}", o[k], lo=0.0)
    if "max_failures" in o:
        out["max_failures"] = number("spec.optimizer.max_failures", o["max_failures"], lo=1, hi=1000, integer=True)
    return OptimizerSettings(**out)


def range_fields(where, it) -> dict:
    """``family``, ``lower``, ``upper`` of a ``range`` objective (``lower <= upper``)."""
    fam = string(f"{where}.family", it["family"], FAMILIES)
    o = {"family": fam, "lower": number(f"{where}.lower", it["lower"], family=fam),
         "upper": number(f"{where}.upper", it["upper"], family=fam)}
    if o["lower"] > o["upper"]:
        raise ValueError(f"{where} must have lower <= upper, got lower={o['lower']} > upper={o['upper']}")
    return o


def margin_fields(where, it, kind, has_shells: bool) -> dict:
    """``fluctuation`` (synchrony), ``margin`` and ``width`` of a ``deploy`` or ``synchrony``
    objective; both need shell-ratio parameters (``has_shells``)."""
    if not has_shells:
        raise ValueError(f"{where}.kind {kind!r} needs shell_ratio/<element> parameters, and the spec has none")
    o = {}
    if kind == "synchrony":
        o["fluctuation"] = number(f"{where}.fluctuation", it["fluctuation"], lo=0.0, lo_open=True, hi=10.0)
    o["margin"] = number(f"{where}.margin", it.get("margin", 0.0), lo=0.0, hi=10.0)
    if kind == "synchrony" and not o["margin"] < o["fluctuation"]:
        raise ValueError(f"{where}.margin must be < fluctuation ({o['fluctuation']}), got {o['margin']}")
    if "width" in it:
        o["width"] = number(f"{where}.width", it["width"], lo=0.0, lo_open=True, hi=1.0)
    return o


def objective_head(i, it, kinds, fields, required, used) -> tuple:
    """``(kind, {"weight", "name"})`` of objective entry ``i``, ``it`` (``spec.objectives[i]``): its ``kind`` among ``kinds``,
    its keys among ``fields[kind]`` (``required[kind]`` present), ``weight >= 0`` and a ``name``
    unique in the spec (``used``: ``{name: index}``, updated; a repeated default name becomes
    ``<kind>_<index>``)."""
    where = f"spec.objectives[{i}]"
    if not isinstance(it, dict) or "kind" not in it:
        raise ValueError(f"{where} must be an object with a 'kind' in {list(kinds)}, got {it!r}")
    kind = string(f"{where}.kind", it["kind"], kinds)
    check_keys(where, it, ("kind", "weight", "name") + tuple(fields[kind]), required.get(kind, ()))
    o = {"weight": number(f"{where}.weight", it.get("weight", 1.0), lo=0.0)}
    name = string(f"{where}.name", it.get("name", kind))
    if name in used:
        if "name" in it:
            raise ValueError(f"{where}.name {name!r} is already used by objectives[{used[name]}]; names must be unique")
        name = f"{kind}_{i}"
    used[name] = i
    o["name"] = name
    return kind, o
