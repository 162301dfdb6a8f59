"""Files and figures of design runs: the apps-layer half of a spec run (the design layer's
:func:`jaxdeploy.design.spec_run.run_spec` computes and returns; this module writes).

* :func:`write_outputs`: ``<name>.json`` (the result with its report) and ``<name>.png``;
* :func:`spec_figure`: the outline figure (target, start, result, loss history) with an
  outline objective, else the loss history;
* :func:`write_spec_run`: both, for a spec and its result.
"""

from __future__ import annotations

import os

__all__ = ["write_outputs", "spec_figure", "write_spec_run"]


def write_outputs(out_dir, name, res, report, fig=None):
    """Write ``<name>.json`` (the result with its report) and ``<name>.png`` into ``out_dir``;
    returns ``{"json": path, "figure": path}`` (no figure key without ``fig``)."""
    os.makedirs(out_dir, exist_ok=True)
    json_path = os.path.join(out_dir, f"{name}.json")
    res.save(json_path)
    paths = {"json": json_path}
    if fig is not None:
        png = os.path.join(out_dir, f"{name}.png")
        from jaxdeploy.apps.plot.style import save

        save(fig, png, dpi=120, bbox_inches="tight")
        paths["figure"] = png
    return paths


def spec_figure(spec, res, *, title=None):
    """Outline figure of a spec run (target, start and result outlines, history) when the spec
    has an outline objective, else the loss history."""
    from jaxdeploy.apps.plot.design import history_figure, outline_figure

    outline = spec.outline
    if outline is None:
        return history_figure(res.history, title=spec.name if title is None else title)
    start = res.start_outputs["outline"] if res.start_outputs is not None else res.outputs["outline"]
    return outline_figure(outline.target, start, res.outputs["outline"], res.history,
                          title=spec.name if title is None else title,
                          rms_over_span=res.report.get("rms_over_span"))


def write_spec_run(spec, res, out_dir, *, title=None):
    """:func:`write_outputs` of a spec run with :func:`spec_figure`; returns the paths."""
    return write_outputs(out_dir, spec.name, res, res.report, spec_figure(spec, res, title=title))
