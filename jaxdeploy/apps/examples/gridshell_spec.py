"""Run a gridshell design spec (:mod:`jaxdeploy.design.gridshell_spec`): the released gridshell,
the optional length correction, the fabrication files and the 3D viewer."""

from __future__ import annotations

import os

__all__ = ["run_gridshell_spec", "write_gridshell_design_files"]


def run_gridshell_spec(spec: dict, out: str) -> dict:
    """Run a parsed spec: the released gridshell, the optional length correction, the fabrication
    files and ``viewer.html`` under ``out``. Returns the report: ``net``, ``deployed`` (as
    ``jaxdeploy gridshell``), ``fit`` (file targets), ``surface: {rms_before, rms_after, max_before,
    max_after}`` (m; released net and, with a correction, the corrected lengths) and ``files``."""
    import jax
    import numpy as np

    from jaxdeploy.apps.examples.gridshell import run_gridshell, target_surface
    from jaxdeploy.apps.fabrication import write_fabrication
    from jaxdeploy.apps.plot.viewer3d import write_viewer
    from jaxdeploy.rods.gridshell import compare_with_target, solve_gridshell, with_lengths

    t = spec["target"]
    if "file" in t:
        s = target_surface(t["file"], **t["options"])
        name = t["file"]
    else:
        s = target_surface(t["builtin"], t["radius"], t["height"])
        name = t["builtin"]
    p = spec["pressure"]
    p_law = max(p.values()) if isinstance(p, dict) else p
    net, shell, eq, rep = run_gridshell(s, cells=spec["cells"] or 8, pressure=p_law, segments=spec["segments"],
                                        step=spec["step"], apex=spec["apex"], generators=spec["generators"])
    rep["net"]["surface"] = name
    d = rep["deployed"]
    surf = {"rms_before": d["rms_distance"], "max_before": d["max_distance"], "rms_after": d["rms_distance"],
            "max_after": d["max_distance"]}
    frames, labels, lengths = [eq], ["released net"], None
    if spec["correction"]:
        from jaxdeploy.design.gridshell import correct_lengths

        r = correct_lengths(shell, net, s, iterations=spec["correction"]["iterations"])
        lengths = np.asarray(r.lengths)
        shell2 = with_lengths(shell, lengths)
        eq2 = jax.block_until_ready(solve_gridshell(shell2))
        c = compare_with_target(shell2, eq2, net, s)
        surf.update(rms_after=c["rms_distance"], max_after=c["max_distance"])
        rep["correction"] = {"iterations": r.iterations, "converged": r.converged,
                             "seconds_per_iteration": r.seconds_per_iteration}
        frames.append(eq2)
        labels.append("corrected lengths")
    rep["surface"] = surf
    fab = write_fabrication(out, net, shell, frames[-1], lengths=lengths, supplies=spec["supplies"], pressure=p,
                            shell_radius=spec["shell_radius"], shell_ratio=spec["shell_ratio"])
    viewer = write_viewer(os.path.join(out, "viewer.html"), s, net, shell, frames, labels,
                          title=f"gridshell on {os.path.basename(str(name))}")
    rep["files"] = fab["files"] + [str(viewer)]
    return rep


def write_gridshell_design_files(spec, res, out: str) -> list:
    """The fabrication files and ``viewer.html`` of a gridshell design run (a
    :class:`~jaxdeploy.design.spec.DesignSpec` of kind ``"gridshell"`` and its
    :class:`~jaxdeploy.design.result.DesignResult`) under ``out``: the cut list with the designed
    lengths and pressures, the deployed design, and the viewer with the released net (when the
    run started from it in this process) and the design as frames. Returns the paths."""
    import numpy as np

    from jaxdeploy.apps.fabrication import write_fabrication
    from jaxdeploy.apps.plot.viewer3d import write_viewer

    sc = spec.scene
    o = res.outputs
    P = {n: float(p) for n, p in zip(sc.supplies, np.asarray(o["supply_pressure"]))}
    sec = sc.sections
    fab = write_fabrication(out, sc.net, sc.shell, np.asarray(o["nodes"]), lengths=np.asarray(o["lengths"]),
                            supplies=sec["supplies"], pressure=P, shell_radius=sec["shell_radius"],
                            shell_ratio=sec["shell_ratio"])
    frames, labels = [np.asarray(o["nodes"])], ["design"]
    if res.start_outputs is not None:
        frames, labels = [np.asarray(res.start_outputs["nodes"])] + frames, ["start"] + labels
    viewer = write_viewer(os.path.join(out, "viewer.html"), sc.surface, sc.net, sc.shell, frames, labels,
                          title=f"gridshell design {spec.name} on {os.path.basename(sc.target_name)}")
    return fab["files"] + [str(viewer)]
