"""Gridshell design specs: ``{"kind": "gridshell", ...}`` documents parsed once into the
:class:`~jaxdeploy.design.spec.DesignSpec` of every design spec (``jaxdeploy design SPEC.json``;
``docs/theory/gridshells.md#design-specs``).

The physical sections are those of :mod:`jaxdeploy.design.gridshell_spec` (``target``, ``net``,
``apex``, ``generators``, ``supplies``, ``pressure``, ``shell``, ``segments``); the design
sections are the planar spec's (:mod:`jaxdeploy.design.spec`): ``name``, ``tube`` and
``shell_model`` (with shell ratios), ``parameters``, ``objectives``, ``optimizer``,
``checkpoint``, ``tolerances`` and ``outputs`` (read by the tolerance analysis,
:mod:`jaxdeploy.design.tolerance_spec`: length, pressure, shell ratio and modulus tolerances;
apex, surface RMS, deploy and synchrony outputs).

Parameters (:mod:`jaxdeploy.design.gridshell_eval`): ``length/e<k>``, ``length/rod<r>``,
``length/family<f>`` (m), ``pressure/<supply>`` (Pa), ``shell_ratio/<e<k>, rod<r> or
family<f>>`` (``initial`` required, > 1). A glob expands over the elements first
(``length/*``: every element), then the rods (``length/rod*``), then the families. ``initial``
defaults to the net's length (a group: the sum of its elements') or the supply's pressure.

Objectives: ``surface`` (``scale`` m, default the net's step), ``footprint`` (``scale``),
``apex`` (``target`` m, default the target's apex height; ``scale``), ``smoothness`` (``keys``
as in a planar spec, or none: along every rod; ``scale``), ``range``, ``deploy``, ``synchrony``
(as in a planar spec; the last two need shell ratios).

``"correction": {"iterations": n}`` without ``parameters`` and ``objectives`` reads as
``parameters: [{"key": "length/*"}]``, ``objectives: [{"kind": "surface"}]``,
``optimizer: {"steps": n}``.
"""

from __future__ import annotations

import copy
import dataclasses
import re

import numpy as np

from jaxdeploy.design.spec_fields import check_keys, number, string

__all__ = ["GridshellScene", "GRIDSHELL_DESIGN_KEYS", "GRIDSHELL_OBJECTIVE_KINDS", "parse_gridshell_design",
           "load_gridshell_scene", "gridshell_sections_dict", "released_space", "element_tiers", "group_values"]

#: Top-level keys of a gridshell spec beyond the physical sections of
#: :mod:`jaxdeploy.design.gridshell_spec`.
GRIDSHELL_DESIGN_KEYS = ("format", "name", "tube", "shell_model", "parameters", "objectives", "optimizer",
                         "checkpoint", "tolerances", "outputs")
GRIDSHELL_OBJECTIVE_KINDS = ("surface", "footprint", "apex", "smoothness", "range", "deploy", "synchrony")
_OBJ_FIELDS = {"surface": ("scale",), "footprint": ("scale",), "apex": ("target", "scale"),
               "smoothness": ("keys", "scale"), "range": ("family", "lower", "upper", "scale"),
               "deploy": ("margin", "width"), "synchrony": ("fluctuation", "margin", "width")}
_OBJ_REQUIRED = {"range": ("family", "lower", "upper"), "synchrony": ("fluctuation",)}


@dataclasses.dataclass(frozen=True)
class GridshellScene:
    """What a gridshell spec builds before any solve: the target ``surface``, the ``net``, the
    ``shell`` (:class:`~jaxdeploy.rods.gridshell.Gridshell`), the ``supplies`` (names),
    ``rod_supply`` (supply index of every rod), ``pressures`` (Pa, per supply), ``law`` (the
    stiffness law ``B(P)``), ``target_name``, ``sections`` (the physical sections as parsed,
    :func:`jaxdeploy.design.gridshell_spec.parse_gridshell_spec`) and ``summary`` (the released
    net's report fields: ``net``, ``fit`` for file targets)."""

    surface: object
    net: object
    shell: object
    supplies: tuple
    rod_supply: np.ndarray
    pressures: tuple
    law: object
    target_name: str
    sections: dict
    summary: dict

    @property
    def element_names(self) -> tuple:
        return tuple(f"e{k}" for k in range(len(self.shell.element_lengths)))


def load_gridshell_scene(sec: dict) -> GridshellScene:
    """Build the target, the net and the gridshell of parsed physical sections."""
    import math

    from jaxdeploy.rods.gridshell import gridshell
    from jaxdeploy.rods.gridshell.cutlist import rod_supplies
    from jaxdeploy.rods.gridshell.nets import FittedHeightSurface, degeneracy_report, target_net
    from jaxdeploy.rods.scenes.three_point import DEFAULT_LAW

    t = sec["target"]
    if "file" in t:
        from jaxdeploy.design.surface_targets import load_surface

        s, name = load_surface(t["file"], **t["options"]), t["file"]
    else:
        s, name = _builtin(t), t["builtin"]
    net, s = target_net(s, step=sec["step"], cells=None if sec["step"] is not None else sec["cells"],
                        apex=sec["apex"], generators=sec["generators"])
    names, idx = rod_supplies(net, sec["supplies"])
    p = sec["pressure"]
    pressures = tuple(float(p[n]) if isinstance(p, dict) else float(p) for n in names)
    shell = gridshell(net, s, DEFAULT_LAW, pressure=max(pressures), segments=sec["segments"])
    if len(set(pressures)) > 1:  # one stiffness per supply from the start
        import equinox as eqx
        import jax.numpy as jnp

        m = shell.model
        E = m.n_edges
        edge_rod = np.asarray(m.node_rod)[np.asarray(m.edge_lo)]
        B = np.asarray([float(DEFAULT_LAW(pressures[idx[edge_rod[a if a < E else b]]]))
                        for a, b in zip(np.asarray(m.pair_a), np.asarray(m.pair_b))])
        m = eqx.tree_at(lambda m: (m.pair_B, m.pair_C), m, (jnp.asarray(B), jnp.asarray(2.0 / 3.0 * B)))
        shell = eqx.tree_at(lambda q: q.model, shell, m)
    summary = {"net": {"surface": str(name), "cells": sec["cells"], "step": net.step, "n_rods": net.n_rods,
                       "n_joints": net.n_joints, "n_elements": net.n_elements,
                       "min_crossing_angle_deg": math.degrees(net.min_crossing_angle),
                       "degeneracy": degeneracy_report(net)}}
    if isinstance(s, FittedHeightSurface):
        summary["fit"] = {"rms": s.fit_rms, "max": s.fit_max, "sample_spacing": s.sample_spacing}
    return GridshellScene(surface=s, net=net, shell=shell, supplies=tuple(names), rod_supply=np.asarray(idx),
                          pressures=pressures, law=DEFAULT_LAW, target_name=str(name), sections=sec, summary=summary)


def _builtin(t):
    from jaxdeploy.rods.gridshell.nets import hemisphere, paraboloid, spherical_cap

    r, h = t["radius"], t["height"]
    if t["builtin"] == "hemisphere":
        if h is not None:
            raise ValueError(f"spec.target.height is set by the radius for a hemisphere, got {h!r}")
        return hemisphere(r)
    if t["builtin"] == "cap":
        return spherical_cap(r, r if h is None else h)
    return paraboloid(r, 0.5 * r if h is None else h)


def element_tiers(scene: GridshellScene) -> list:
    """The tiers of names a ``length/`` or ``shell_ratio/`` glob expands over (first tier with a
    match): the elements ``e<k>``, the rods ``rod<r>``, the families ``family0``, ``family1``."""
    return [list(scene.element_names), [f"rod{r}" for r in range(scene.net.n_rods)], ["family0", "family1"]]


def _names(scene: GridshellScene):
    groups = element_tiers(scene)
    return {"length": groups, "pressure": [list(scene.supplies)], "shell_ratio": groups}


def group_values(scene: GridshellScene, lengths=None, pressures=None) -> dict:
    """``{length/<e, rod, family>: m, pressure/<supply>: Pa}`` for element ``lengths`` (m, one
    per element; default the net's) and supply ``pressures`` (Pa, in ``scene.supplies`` order;
    default the spec's): a group's length is the sum of its elements'."""
    from jaxdeploy.design.gridshell_eval import element_groups

    L = np.asarray(scene.shell.element_lengths if lengths is None else lengths, float)
    P = scene.pressures if pressures is None else pressures
    base = {f"length/{g}": float(L[ids].sum()) for g, ids in element_groups(scene.net).items()}
    base.update({f"pressure/{n}": float(p) for n, p in zip(scene.supplies, P)})
    return base


def _base(scene: GridshellScene):
    return group_values(scene)


def parse_gridshell_design(d: dict, base_dir: str = ".") -> dict:
    """Validate a gridshell spec (module docstring) into the fields of a
    :class:`~jaxdeploy.design.spec.DesignSpec` (``scene`` a :class:`GridshellScene`), which
    :func:`jaxdeploy.design.spec.parse_spec` builds. ``ValueError`` names the field."""
    from jaxdeploy.design.gridshell_spec import parse_gridshell_spec
    from jaxdeploy.design.spec_model import GridshellEvaluatorSpec, OptimizerSettings
    from jaxdeploy.design.spec_sections import (SPEC_FORMAT, parse_checkpoint, parse_optimizer, parse_parameters,
                                                parse_tube)

    if "format" in d and d["format"] != SPEC_FORMAT:
        raise ValueError(f"spec.format must be {SPEC_FORMAT!r}, got {d['format']!r}")
    sec = parse_gridshell_spec(d, base_dir, extra_keys=GRIDSHELL_DESIGN_KEYS)
    d = dict(d)
    if sec["correction"] is not None:
        if "parameters" in d or "objectives" in d:
            raise ValueError("spec.correction is the shorthand of parameters length/* with a surface objective; give "
                             "either it or spec.parameters and spec.objectives, not both")
        d["parameters"] = [{"key": "length/*"}]
        d["objectives"] = [{"kind": "surface"}]
        d.setdefault("optimizer", {})
        d["optimizer"] = {"steps": sec["correction"]["iterations"], **d["optimizer"]}
    missing = [k for k in ("parameters", "objectives") if k not in d]
    if missing:
        raise ValueError(f"spec is missing fields {missing} (a gridshell design spec needs both, or the shorthand "
                         "spec.correction)")
    name = None
    if "name" in d:
        name = string("spec.name", d["name"])
        if not re.fullmatch(r"[A-Za-z0-9_.-]+", name):
            raise ValueError(f"spec.name must use letters, digits, '_', '.', '-' only (it names files), got {name!r}")
    shell_model = string("spec.shell_model", d["shell_model"], ("sliding", "wall")) if "shell_model" in d else None
    tube = parse_tube(d["tube"]) if "tube" in d else None
    scene = load_gridshell_scene(sec)
    space = parse_parameters(d["parameters"], _names(scene), _base(scene))
    if space.family("shell_ratio") and tube is None:
        raise ValueError("spec.tube is required when there are shell_ratio parameters (the core of every shell): "
                         "an object {radius, thickness, length, mu, jm} or \"paper\"")
    objectives = _objectives(d["objectives"], scene, space)
    optimizer = parse_optimizer(d["optimizer"]) if "optimizer" in d else OptimizerSettings()
    checkpoint = parse_checkpoint(d["checkpoint"], base_dir) if d.get("checkpoint") is not None else None
    ev = GridshellEvaluatorSpec(n_segments=sec["segments"], tube=tube, shell_model=shell_model)
    return dict(name=name or "design", named=name is not None, scene=scene, space=space, objectives=tuple(objectives),
                evaluator=ev, optimizer=optimizer, checkpoint=checkpoint, optimizer_given="optimizer" in d,
                tolerances=copy.deepcopy(d.get("tolerances")), outputs=copy.deepcopy(d.get("outputs")))


def _objectives(items, scene, space):
    from jaxdeploy.design.spec_model import GRIDSHELL_OBJECTIVE_CLASSES, SmoothnessObjective
    from jaxdeploy.design.spec_sections import margin_fields, objective_head, range_fields

    if not isinstance(items, list) or not items:
        raise ValueError(f"spec.objectives must be a non-empty list, got {items!r}")
    step = float(scene.net.step)
    out, used = [], {}
    for i, it in enumerate(items):
        where = f"spec.objectives[{i}]"
        kind, o = objective_head(i, it, GRIDSHELL_OBJECTIVE_KINDS, _OBJ_FIELDS, _OBJ_REQUIRED, used)
        if "scale" in it:
            o["scale"] = number(f"{where}.scale", it["scale"], lo=0.0, lo_open=True)
        cls = GRIDSHELL_OBJECTIVE_CLASSES[kind]
        if kind in ("surface", "footprint", "apex"):
            o.setdefault("scale", step)
        if kind == "apex":
            z = float(np.asarray(scene.net.points)[_apex(scene.net), 2])
            o["target"] = number(f"{where}.target", it["target"], family="length") if "target" in it else z
        elif kind == "smoothness" and "keys" in it:
            keys = it["keys"]
            if not isinstance(keys, list) or len(keys) < 2:
                raise ValueError(f"{where}.keys must list at least 2 parameter keys, got {keys!r}")
            for j, k in enumerate(keys):
                if k not in space.keys:
                    raise ValueError(f"{where}.keys[{j}] names parameter {k!r}, which the spec does not define")
            o["keys"] = tuple(keys)
            cls = SmoothnessObjective
        elif kind == "range":
            o.update(range_fields(where, it))
        elif kind in ("deploy", "synchrony"):
            o.update(margin_fields(where, it, kind, bool(space.family("shell_ratio"))))
        out.append(cls(**o))
    return out


def released_space(scene: GridshellScene, space):
    """``space`` with every free length and pressure parameter at the net's value (the released
    net), or None when ``space`` already starts there (or the net's value lies outside a bound).
    Shell ratios keep their values (they do not move the shape)."""
    import math

    from jaxdeploy.design.params import DesignSpace

    base = _base(scene)
    params, moved = [], False
    for p in space.params:
        v = base.get(p.key, p.value)
        if not p.frozen and not math.isclose(v, p.value, rel_tol=1e-12, abs_tol=0.0):
            if not p.lower < v < p.upper:
                return None
            p, moved = dataclasses.replace(p, value=v), True
        params.append(p)
    return DesignSpace(tuple(params)) if moved else None


def _apex(net):
    return next(k for k, ij in enumerate(net.index) if ij[0] == 0 and ij[1] == 0)


def gridshell_sections_dict(scene: GridshellScene, rel) -> dict:
    """The normalised physical sections of a gridshell spec's ``scene`` (``rel``: makes the
    target file's path relative to the saved spec)."""
    sec = scene.sections
    t = sec["target"]
    target = ({"file": rel(t["file"]), **t["options"]} if "file" in t else
              {k: v for k, v in t.items() if v is not None})
    out = {"kind": "gridshell", "target": target,
           "net": {"cells": sec["cells"]} if sec["step"] is None else {"step": sec["step"]}}
    for k in ("apex", "generators"):
        if sec[k] is not None:
            out[k] = sec[k]
    out.update(supplies=sec["supplies"], pressure=sec["pressure"],
               shell={"radius": sec["shell_radius"], "ratio": sec["shell_ratio"]}, segments=sec["segments"])
    return out
