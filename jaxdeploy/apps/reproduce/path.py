"""Fig. 1b (frames): the wing network along its deployment path (:mod:`jaxdeploy.rods.path`).

The wing of ``jaxdeploy wing`` (under its weight, clamped at the root) inflated from one
supply: each element the paper's core in a shell as long as the element
(:func:`jaxdeploy.rods.path.network_for_scene`, the paper's plateau fluctuation 0.15), frames
from 0 to 1.02 times the fully deployed volume (``docs/theory/path.md``). Checks: every frame
converged with its stability verdict; the frames carry the inflation layer's numbers; the last
frame is the deployed solve; the wing expands as it inflates; and the Euler load of an element
that grows under a dead load, located on a path by bisection.
"""

from __future__ import annotations

import math

import numpy as np

from jaxdeploy.apps.reproduce._common import Context, SectionOutput, check, save_with, write_csv

__all__ = ["fig1_path"]

_FIG1 = "Jones et al. 2023, Fig. 1b"


def _euler_check(n_segments):
    from jaxdeploy.rods.path import bare_tube_stiffness, deployment_path, network_for_scene
    from jaxdeploy.rods.planar.scene import Element, PointLoad, Scene, Supply, Support
    from jaxdeploy.rods.scenes.three_point import DEFAULT_LAW

    L = 0.175

    def column(force):
        return Scene([Element("c", L, "P", DEFAULT_LAW)], [Supply("P", 0.0)],
                     supports=[Support("A", "pinned", "c", 0.0, (0.0, 0.0)),
                               Support("B", "roller", "c", 1.0, (L, 0.0), 0.0)],
                     loads=[PointLoad("F", "c", 1.0, (-force, 0.0))])

    net = network_for_scene(column(1.0), fluctuation=0.0)
    Bt, Lt = bare_tube_stiffness(net.elements[0].tube), float(net.elements[0].tube.length)
    F = math.pi**2 * Bt / (1.03 * Lt) ** 2
    pr = deployment_path(column(F), net, frames=12, n_segments=n_segments, inflation_steps=110)
    if len(pr.bifurcations) != 1:
        return None, pr
    Lc = float(np.interp(pr.bifurcations[0]["volume"], pr.states.volume, pr.states.lengths[:, 0]))
    return F * Lc**2 / Bt / math.pi**2, pr


def fig1_path(ctx: Context) -> SectionOutput:
    from jaxdeploy.apps.plot.path import path_animation, path_figure
    from jaxdeploy.rods.planar import discrete as R
    from jaxdeploy.rods.path import deployment_path
    from jaxdeploy.rods.scenes.wing import WING_ELEMENTS, wing_scene
    from jaxdeploy.rods.planar.solve import solve

    out = SectionOutput()
    n = ctx.pick(8, 16)
    frames = ctx.pick(8, 24)
    scene = wing_scene(weight=0.002)
    pr = deployment_path(scene, frames=frames, n_segments=n, inflation_steps=ctx.pick(700, 2400))
    save_with(path_figure, ctx, "fig1_path_frames", out,
              f"Fig. 1b analogue (frames): the wing network along its inflation ({frames} frames from 0 to "
              f"{pr.volume[-1] * 1e6:.0f} mL injected; every element the paper's core in a shell as long as the "
              "element, one supply with the paper's plateau fluctuation). Right: supply pressure and each element's "
              "stiff share s/s_cap against injected volume; crosses: reported snaps.", pr, title="wing")
    ctx.out.mkdir(parents=True, exist_ok=True)
    anim = path_animation(pr, ctx.out / "fig1_path.gif", title="wing")
    out.files += [p.name for p in anim]
    cols = {"volume_m3": pr.volume, "pressure_pa": pr.pressure[:, 0], "converged": pr.converged,
            "stable": pr.stable, "min_eigenvalue": pr.min_eigenvalue}
    cols.update({f"length_{e}_m": pr.lengths[:, i] for i, e in enumerate(WING_ELEMENTS)})
    cols.update({f"tip_{c}_m": pr.nodes[:, 2, -1, m] for m, c in enumerate("xy")})
    write_csv(ctx, "fig1_path_frames", cols, out)

    out.rows.append(check("every frame of the path converged, with a stability verdict at each", "solver (warm-started "
                          "Newton, reduced Hessian)", f"converged {int(pr.converged.sum())}/{frames}, stable "
                          f"{int(pr.stable.sum())}/{frames}", pr.ok and pr.stable.all(), "all"))
    seq = pr.sequence
    per = pr.info["inflation_steps"] // (frames - 1)
    same = (np.array_equal(pr.lengths, np.asarray(seq.lengths)[::per]) and
            np.array_equal(pr.pressure, np.asarray(seq.pressure)[::per]))
    arc = np.sum(np.linalg.norm(np.diff(pr.nodes, axis=2), axis=-1), axis=-1)
    arc_err = float(np.max(np.abs(arc / pr.lengths - 1)))
    out.rows.append(check("frames carry the inflation layer's volumes, pressures and lengths; the rods' arclength is "
                          "the deployed length", "bookkeeping (jaxdeploy.physics.inflation)",
                          f"identical: {same}; max |arclength/length - 1| = {arc_err:.1e}; max volume error "
                          f"{pr.info['max_volume_error']:.1e}", same and arc_err < 1e-10, "identical, < 1e-10"))
    eq = solve(R.assemble(wing_scene(pressures=float(pr.pressure[-1, 0]), weight=0.002), n))
    d = float(np.max(np.abs(np.asarray(eq.nodes) - pr.nodes[-1])))
    out.rows.append(check("the last frame (every element capped at L_s) is the deployed network of `jaxdeploy wing`",
                          "Fig. 1b (final state), rods:fig1", f"max node distance {d:.1e} m", d < 1e-8 and
                          bool(eq.converged), "< 1e-8 m"))
    tip = pr.nodes[:, 2, -1, 0]
    grows = bool(np.all(np.diff(tip) >= -1e-9))
    out.rows.append(check("the wing expands as it inflates (spar tip moves outward at every frame)", _FIG1,
                          f"spar tip x from {tip[0] * 1e3:.0f} to {tip[-1] * 1e3:.0f} mm (L_s/L = 1.75)", grows,
                          "non-decreasing"))
    def at(s):
        return min(s["nucleation_volumes"].values()) if s.get("nucleation_volumes") else s["volume_interval"][1]

    snaps = "; ".join(f"{at(s) * 1e6:.1f} mL: {s['cause']}" for s in pr.snaps) or "none"
    out.rows.append(check("snaps of the path are reported with their cause (never hidden by a jump)",
                          "docs/theory/path.md", snaps, all("cause" in s for s in pr.snaps),
                          "each jump above snap_tol reported",
                          explanation="With one supply the first bulge nucleates at P_m and the pressure falls to "
                          "the plateau at fixed volume: the tubes' own snap, which the rods follow."))
    ratio, _ = _euler_check(16)
    out.rows.append(check("Euler load located on a path: an element growing under a dead load F buckles where "
                          "F L^2 / B = pi^2 (bisection on the injected volume)", "Euler (1744); docs/theory/path.md",
                          "no single bifurcation found" if ratio is None else f"F L_c^2 / (pi^2 B) = {ratio:.5f}",
                          ratio is not None and abs(ratio - 1) < 5e-3, "within 5e-3 (n = 16: O(n^-2))"))
    out.text = (f"Path: {pr.info['solves']} Newton solves for {frames} frames in {pr.info['seconds']:.1f} s "
                f"(compilation included); bifurcations: {len(pr.bifurcations)}, snaps: {len(pr.snaps)}.")
    return out
