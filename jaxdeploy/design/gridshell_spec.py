"""The physical sections of a gridshell spec: a JSON document that names a target surface (a file
or a built-in), the net, the supplies and the shells. :func:`parse_gridshell_spec` checks them;
``jaxdeploy design SPEC.json`` reads the whole document, these sections and the design's
(parameters, objectives, optimiser, checkpoint), through :func:`jaxdeploy.design.spec.parse_spec`
(:mod:`jaxdeploy.design.gridshell_design`). :func:`jaxdeploy.apps.examples.gridshell_spec.run_gridshell_spec`
still runs the sections alone (the released gridshell, the optional length correction of
:func:`jaxdeploy.design.gridshell.correct_lengths`, the fabrication files and the 3D viewer,
``docs/theory/gridshells.md#fabrication-files``).

Document (SI units; ``?`` optional)::

    {"kind": "gridshell",
     "target": {"file": "dome.obj", "units?": "m", "scale?": 1.0, "offset?": [0, 0, 0], "up?": "z",
                "knots?": 32, "smoothing?": 1e-6}
            or {"builtin": "hemisphere" | "cap" | "paraboloid", "radius": 0.25, "height?": ...},
     "net": {"cells": 8} or {"step": 0.05}, "apex?": [x, y], "generators?": [[dx, dy], [dx, dy]],
     "supplies?": "one" | "family" | {"<supply>": [rod ids], ...},
     "pressure?": 5e4 (Pa, > 0) or {"<supply>": Pa, ...},
     "shell?": {"radius?": 9.1e-3, "ratio?": 1.75}, "segments?": 2,
     "correction?": {"iterations": 10}}

A relative ``target.file`` is read from the spec's folder. Every problem raises ``ValueError``
naming the field (``spec.target.file``, ``spec.net``, ...), its value and what is allowed.
"""

from __future__ import annotations

import math
import os

__all__ = ["GRIDSHELL_KIND", "parse_gridshell_spec"]

GRIDSHELL_KIND = "gridshell"
_TOP = {"kind", "target", "net", "apex", "generators", "supplies", "pressure", "shell", "segments", "correction"}
_FILE_KEYS = {"file", "units", "scale", "offset", "up", "knots", "smoothing"}
_BUILTIN_KEYS = {"builtin", "radius", "height"}


def _number(field, v, lo=None, integer=False):
    ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
    if integer:
        ok = ok and isinstance(v, int)
    if not ok or (lo is not None and not v > lo):
        kind = "an integer" if integer else "a finite number"
        raise ValueError(f"{field} must be {kind}{'' if lo is None else f' > {lo}'}, got {v!r}")
    return v


def _unknown(field, d, allowed):
    extra = sorted(set(d) - allowed)
    if extra:
        raise ValueError(f"{field} has unknown keys {extra}; allowed: {sorted(allowed)}")


def parse_gridshell_spec(doc: dict, base_dir: str = ".", *, extra_keys=()) -> dict:
    """The checked spec (module docstring) as a dict of plain values, with ``target.file`` made
    absolute. ``extra_keys``: further top-level keys the caller parses (the design sections of
    :mod:`jaxdeploy.design.gridshell_design`). Raises ``ValueError`` naming the field."""
    if not isinstance(doc, dict):
        raise ValueError(f"spec must be a JSON object, got {type(doc).__name__}")
    if doc.get("kind") != GRIDSHELL_KIND:
        raise ValueError(f"spec.kind must be {GRIDSHELL_KIND!r}, got {doc.get('kind')!r}")
    _unknown("spec", doc, _TOP | set(extra_keys))
    t = doc.get("target")
    if not isinstance(t, dict) or (("file" in t) == ("builtin" in t)):
        raise ValueError(f"spec.target must be an object with exactly one of 'file' or 'builtin', got {t!r}")
    if "file" in t:
        _unknown("spec.target", t, _FILE_KEYS)
        if not isinstance(t["file"], str):
            raise ValueError(f"spec.target.file must be a path string, got {t['file']!r}")
        path = t["file"] if os.path.isabs(t["file"]) else os.path.join(base_dir, t["file"])
        if not os.path.exists(path):
            raise ValueError(f"spec.target.file {t['file']!r} does not exist (read from {base_dir!r})")
        target = {"file": path, "options": {k: t[k] for k in t if k != "file"}}
    else:
        _unknown("spec.target", t, _BUILTIN_KEYS)
        if t["builtin"] not in ("hemisphere", "cap", "paraboloid"):
            raise ValueError(f"spec.target.builtin must be one of ['cap', 'hemisphere', 'paraboloid'], got "
                             f"{t['builtin']!r}")
        target = {"builtin": t["builtin"], "radius": _number("spec.target.radius", t.get("radius", 0.25), 0),
                  "height": None if t.get("height") is None else _number("spec.target.height", t["height"], 0)}
    net = doc.get("net")
    if not isinstance(net, dict) or len(net) != 1 or not ({"cells", "step"} >= set(net)):
        raise ValueError(f"spec.net must be {{'cells': N}} or {{'step': m}}, got {net!r}")
    if "cells" in net:
        cells = _number("spec.net.cells", net["cells"], 1, integer=True)
        step = None
    else:
        step, cells = _number("spec.net.step", net["step"], 0), None
    apex = doc.get("apex")
    if apex is not None and not (isinstance(apex, list) and len(apex) == 2):
        raise ValueError(f"spec.apex must be [x, y] in m, got {apex!r}")
    gens = doc.get("generators")
    if gens is not None and not (isinstance(gens, list) and len(gens) == 2 and all(
            isinstance(g, list) and len(g) == 2 for g in gens)):
        raise ValueError(f"spec.generators must be [[dx, dy], [dx, dy]], got {gens!r}")
    supplies = doc.get("supplies", "one")
    if isinstance(supplies, dict):
        names = sorted(supplies)
        if not names or not all(isinstance(v, list) and v and all(
                isinstance(r, int) and not isinstance(r, bool) and r >= 0 for r in v) for v in supplies.values()):
            raise ValueError(f"spec.supplies as a mapping must give every supply a non-empty list of rod ids (integers "
                             f">= 0), got {supplies!r}")
        supplies = {k: list(v) for k, v in supplies.items()}
    elif supplies not in ("one", "family"):
        raise ValueError(f"spec.supplies must be 'one', 'family' or a mapping {{supply: [rod ids]}}, got {supplies!r}")
    else:
        names = ["s0"] if supplies == "one" else ["s0", "s1"]
    pressure = doc.get("pressure", 5e4)
    if isinstance(pressure, dict):
        if set(pressure) != set(names):
            raise ValueError(f"spec.pressure must name the supplies {names}, got {sorted(pressure)}")
        pressure = {k: _number(f"spec.pressure.{k}", v, 0) for k, v in pressure.items()}
    else:
        pressure = _number("spec.pressure", pressure, 0)
    shell = doc.get("shell", {})
    if not isinstance(shell, dict):
        raise ValueError(f"spec.shell must be an object {{radius, ratio}}, got {shell!r}")
    _unknown("spec.shell", shell, {"radius", "ratio"})
    corr = doc.get("correction")
    if corr is not None:
        if not isinstance(corr, dict):
            raise ValueError(f"spec.correction must be an object {{iterations}}, got {corr!r}")
        _unknown("spec.correction", corr, {"iterations"})
        corr = {"iterations": _number("spec.correction.iterations", corr.get("iterations", 10), 0, integer=True)}
    return {"target": target, "cells": cells, "step": step, "apex": apex, "generators": gens, "supplies": supplies,
            "pressure": pressure, "shell_radius": _number("spec.shell.radius", shell.get("radius", 9.1e-3), 0),
            "shell_ratio": _number("spec.shell.ratio", shell.get("ratio", 1.75), 0),
            "segments": _number("spec.segments", doc.get("segments", 2), 0, integer=True), "correction": corr}
