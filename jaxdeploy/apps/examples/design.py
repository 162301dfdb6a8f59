"""The design examples' runners: figures and JSON files of the runs that the design layer
computes (reused by ``design_examples/*.py``, the CLI and the tests).

* :func:`run_wing`: the main job (:func:`jaxdeploy.design.wing.wing_job`, the wing spec run
  like any spec); :func:`run_spec_file`: any spec file;
* :func:`run_loop`, :func:`run_shell`: :func:`jaxdeploy.design.examples.loop_design` and
  :func:`~jaxdeploy.design.examples.shell_design`;
* :func:`run_sensitivity`: the wing sensitivity study (:func:`jaxdeploy.design.wing.wing_sensitivity`).

The problems themselves (``demo_problem``, ``loop_problem``, ``shell_problem``, ...) live in
:mod:`jaxdeploy.design.examples` and are re-exported here.
"""

from __future__ import annotations

import os

import numpy as np

from jaxdeploy.apps.design_files import write_outputs  # noqa: F401  (re-exported: its former home)
from jaxdeploy.design.examples import *  # noqa: F401,F403  (re-exported: their former home)
from jaxdeploy.design.examples import __all__ as _problems
from jaxdeploy.design.examples import loop_design, paper_tube_and_fluctuation, shell_design
from jaxdeploy.design.wing import EXAMPLES_DIR, WING_SPEC  # noqa: F401  (re-exported: their former home)

__all__ = [*_problems, "run_spec_file", "run_wing", "run_loop", "run_shell", "run_sensitivity", "write_outputs",
           "EXAMPLES_DIR", "WING_SPEC"]


# -- runners: figure + JSON (the CLI and design_examples/ call these) ------------------------
def run_spec_file(path, out_dir=None, *, steps=None, progress=None, starts=None, seed=0, screen=False,
                  annotate=None, checkpoint=True, checkpoint_every=None, tolerances=True):
    """Run a design spec file by :func:`jaxdeploy.design.spec_run.run_spec` and write
    ``<name>.json`` (the result with its report) and ``<name>.png`` (outline figure with an
    outline objective, else the history) into ``out_dir`` (if given,
    :func:`jaxdeploy.apps.design_files.write_spec_run`). ``starts``, ``seed``, ``screen``,
    ``checkpoint``, ``checkpoint_every``: those of ``run_spec``. ``annotate(report)``: adds
    fields to the report before it is written. ``tolerances``: when the spec has a
    ``tolerances`` section, its sections are checked before the run (``ValueError`` naming the
    field) and the report gains ``tolerance``, the first-order table at the final design
    (:func:`jaxdeploy.design.tolerance.tolerance_table`; ``{"error": message}`` when its
    nominal equilibrium does not converge). Returns ``(report, paths)``."""
    from jaxdeploy.design.spec import load_spec
    from jaxdeploy.design.spec_run import run_spec

    spec = load_spec(path)
    table = bool(tolerances) and spec.tolerances is not None
    if table:
        from jaxdeploy.design.tolerance import check_sections, tolerance_table

        check_sections(spec)  # a bad section is refused before the optimisation, not after it
    res = run_spec(spec, steps=steps, progress=progress, starts=starts, seed=seed, screen=screen,
                   checkpoint=checkpoint, checkpoint_every=checkpoint_every)
    if table:
        try:
            res.report["tolerance"] = tolerance_table(spec, res.values)
        except ValueError as e:  # e.g. the final design's equilibrium does not converge: said, not hidden
            res.report["tolerance"] = {"error": str(e)}
    if annotate is not None:
        annotate(res.report)
    return _write(spec, res, out_dir, f"{spec.name}: design from {os.path.basename(str(path))}")


def _write(spec, res, out_dir, title):
    paths = {}
    if out_dir is not None:
        from jaxdeploy.apps.design_files import write_spec_run

        paths = write_spec_run(spec, res, out_dir, title=title)
        if spec.kind == "gridshell" and res.outputs is not None:
            from jaxdeploy.apps.examples.gridshell_spec import write_gridshell_design_files

            paths["gridshell"] = write_gridshell_design_files(spec, res, out_dir)
    res.report["files"] = paths
    return res.report, paths


def run_wing(out_dir=None, *, steps=200, progress=None, checkpoint=True, checkpoint_every=None):
    """The main job (:func:`jaxdeploy.design.wing.wing_job`: the wing spec run like any spec);
    writes ``wing.png`` and ``wing.json`` into ``out_dir`` (if given). ``checkpoint``: a
    ``.npz`` path (resumed when it exists). Returns ``(report, paths)``."""
    from jaxdeploy.design.wing import wing_job

    spec, res = wing_job(steps=steps, progress=progress, checkpoint=checkpoint, checkpoint_every=checkpoint_every)
    source = res.report["spec"] or "the inline wing spec"
    return _write(spec, res, out_dir, f"{spec.name}: design from {os.path.basename(source)}")


def run_loop(out_dir=None, *, steps=60, progress=None):
    """Loop reconfiguration; writes ``loop.png`` and ``loop.json``."""
    res, rep = loop_design(steps=steps, progress=progress)
    paths = {}
    if out_dir is not None:
        from jaxdeploy.apps.plot.design import loop_figure

        fig = loop_figure(res.start_outputs["nodes"], res.outputs["nodes"], res.outputs["nodes@reference"],
                          title=f"inner amplitude {rep['amplitude_over_lo']:.4f} l_o "
                                f"(target {rep['target_amplitude_over_lo']:.4f})")
        paths = write_outputs(out_dir, "loop", res, rep, fig)
    return rep, paths


def run_shell(out_dir=None, *, steps=40, progress=None):
    """Shell for synchronised deployment; writes ``shell.png`` and ``shell.json``."""
    res, rep = shell_design(steps=steps, progress=progress)
    paths = {}
    if out_dir is not None:
        from jaxdeploy.physics.bulging import master_curve
        from jaxdeploy.apps.plot.design import shell_figure

        tube, F, _ = paper_tube_and_fluctuation()
        ratios = np.linspace(1.6, 5.5, 80)
        drop = np.asarray(master_curve(tube, ratios))
        fig = shell_figure(ratios, drop / (1 - drop), F, rep["margin_asked"], rep["shell_ratio"])
        paths = write_outputs(out_dir, "shell", res, rep, fig)
    return rep, paths


def run_sensitivity(out_dir=None, *, sweep_points=9):
    """Wing sensitivity: ranked Jacobian of the tip position, plus a vmap sweep of the tip over
    the most influential length; writes ``sensitivity.png`` and ``sensitivity.json``."""
    from jaxdeploy.design.wing import TRUE_DESIGN, tip_sweep, wing_sensitivity

    sens, ranking = wing_sensitivity()
    top_length = next(k for k, _, _ in ranking if k.startswith("length"))
    x0 = TRUE_DESIGN[top_length]
    grid = np.linspace(0.8 * x0, 1.2 * x0, sweep_points)
    tip = tip_sweep(top_length, grid)
    rep = {
        "example": "wing_sensitivity", "output": "tip position (m)", "normalisation": "d tip / d ln x (m)",
        "ranking": [{"key": k, "magnitude_m": m, "d_tip_d_lnx_m": v} for k, m, v in ranking],
        "lengths_by_tip_motion": [k for k, _, _ in ranking if k.startswith("length")],
        "sweep": {"key": top_length, "values": grid.tolist(), "tip": np.asarray(tip).tolist()},
        "jacobian": sens.to_dict(),
    }
    paths = {}
    if out_dir is not None:
        from jaxdeploy.apps.plot.design import sensitivity_figure

        os.makedirs(out_dir, exist_ok=True)
        fig = sensitivity_figure(ranking, title="wing: which parameters move the tip most")
        png = os.path.join(out_dir, "sensitivity.png")
        from jaxdeploy.apps.plot.style import save

        save(fig, png, dpi=120, bbox_inches="tight")
        jpath = os.path.join(out_dir, "sensitivity.json")
        from jaxdeploy.jsonio import dump_json, with_schema, write_atomic

        write_atomic(jpath, dump_json(with_schema("design.sensitivity", rep)))
        paths = {"json": jpath, "figure": png}
    return rep, paths
