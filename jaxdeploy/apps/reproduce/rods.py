"""Fig. 1 (final state) and Fig. 3: the deployed elements as rods with a pressure-dependent stiffness.

Scenes and solves from :mod:`jaxdeploy.rods.scenes` (``docs/theory/rods.md#paper-scenes``): the
three-point-bending beam with its ``B_eq(P)`` fit (:func:`jaxdeploy.rods.core.stiffness.fit_three_point_bending`,
driven as by ``jaxdeploy three-point``), the two-element loop (:func:`~jaxdeploy.rods.scenes.loop.loop_sweep`)
and the wing network (:func:`~jaxdeploy.rods.scenes.wing.wing_shapes`).
"""

from __future__ import annotations

import numpy as np

from jaxdeploy.apps.reproduce._common import Context, Row, SectionOutput, check, save_with, write_csv

__all__ = ["fig3ab", "drop_elastica_am", "fig3cd", "fig1"]

_FIG3 = "Jones et al. 2023, Fig. 3 and its text"


def fig3ab(ctx: Context) -> SectionOutput:
    from jaxdeploy.apps.examples.beams import run_three_point
    from jaxdeploy.apps.plot.rods import plot_three_point
    from jaxdeploy.rods.scenes.three_point import DEFAULT_LAW

    out = SectionOutput()
    span = 0.14
    pressures = ctx.pick([2e4, 5e4, 1e5, 1.5e5], [2e4, 4e4, 6e4, 8e4, 1e5, 1.2e5, 1.5e5])
    curves, fit = run_three_point(pressures, span=span, n_forces=ctx.pick(12, 24), n_segments=ctx.pick(16, 32))
    save_with(plot_three_point, ctx, "fig3ab_three_point", out,
              "Fig. 3a-b analogue: force against midspan deflection at several pressures (dashed: F = 48 B delta / "
              "L^3), and the fitted B_eq(P).", curves, fit, span)
    cols = {}
    for P, F, d, ok in curves:
        cols[f"P{P / 1e3:g}kPa_force_n"] = F
        cols[f"P{P / 1e3:g}kPa_deflection_m"] = np.asarray(d)
        cols[f"P{P / 1e3:g}kPa_converged"] = np.asarray(ok)
    cols.update(fit_pressure_pa=fit.pressures, fit_B_Nm2=fit.stiffness, fit_B_std_Nm2=fit.stiffness_std)
    write_csv(ctx, "fig3ab_three_point", cols, out)

    P, B = np.asarray(fit.pressures), np.asarray(fit.stiffness)
    res = B - np.asarray(fit.law(P))
    r2 = 1.0 - np.sum(res**2) / np.sum((B - B.mean()) ** 2)
    out.rows.append(check("B_eq linear in P (Fig. 3b fit)", _FIG3, f"R^2 = {r2:.8f}; B = {float(fit.law.offset):.3e}"
                          f" + {float(fit.law.slope):.3e} P", r2 > 0.999, "R^2 > 0.999"))
    rel = max(abs(float(fit.law.slope) / float(DEFAULT_LAW.slope) - 1),
              abs(float(fit.law.offset) / float(DEFAULT_LAW.offset) - 1))
    out.rows.append(check("the fit recovers the rods' stiffness law from simulated force-deflection curves",
                          "round trip (the law B = 1e-4 + 1e-8 P N m^2 is the scene's input)",
                          f"max rel. diff of offset and slope {rel:.2%}", rel < 0.03,
                          "< 3 % (softening inside the fitted range delta/L <= 0.02 and the n^-2 discretisation)",
                          explanation="Linearity is an input of the rod model (docs/theory/rods.md); the row checks "
                          "that the elastica solver and the fit give it back, as the paper fits its measurements."))
    soft = []
    for (Pk, F, d, ok), Bk in zip(curves, fit.stiffness):
        F, d, ok = np.asarray(F), np.asarray(d), np.asarray(ok, bool)
        k = np.flatnonzero(ok)[-1]
        soft.append(F[k] / (48 * Bk * d[k] / span**3))
    out.rows.append(check("force-deflection curves soften at large deflection (below F = 48 B delta / L^3)",
                          "Jones et al. 2023, Fig. 3a", f"F / F_linear at the largest deflection: "
                          f"{min(soft):.3f} to {max(soft):.3f}", max(soft) < 0.99, "< 0.99 at every pressure"))
    out.rows.append(check("every three-point solve converged", "solver", f"{sum(int(np.all(c[3])) for c in curves)} "
                          f"of {len(curves)} curves", all(bool(np.all(c[3])) for c in curves), "all"))
    return out


def drop_elastica_am():
    """``|AM| / l_o = k / K(k)`` of the torque-free drop of zero chord, ``2 E(k) = K(k)`` (closed form)."""
    from scipy.optimize import brentq
    from scipy.special import ellipe, ellipk

    k = brentq(lambda k: 2 * ellipe(k * k) - ellipk(k * k), 0.5, 0.999999, xtol=1e-15)
    return k / ellipk(k * k)


def fig3cd(ctx: Context) -> SectionOutput:
    from jaxdeploy.apps.plot.rods import plot_loop, plot_shapes
    from jaxdeploy.rods.scenes.loop import loop_sweep

    out = SectionOutput()
    n = ctx.pick(16, 32)
    ratios = np.logspace(-2, 2, ctx.pick(5, 9))
    lis = ctx.pick([0.42, 0.45, 0.5, 0.6], [0.42, 0.45, 0.5, 0.55, 0.6, 0.7])
    results, shapes = {}, None
    for li in lis:
        if li == 0.5:
            rows, nodes = loop_sweep(li, ratios, n_segments=n, return_nodes=True)
            shapes = nodes[[0, -1]]
        else:
            rows = loop_sweep(li, ratios, n_segments=n)
        results[li] = rows
    chord = {li: np.array([r["chord_over_lo"] for r in rows]) for li, rows in results.items()}
    save_with(plot_shapes, ctx, "fig3c_loop_shapes", out,
              f"Fig. 3c analogue: the loop (l_i/l_o = 0.5) at two stiffness ratios. Stiff inner element (B_o/B_i = "
              f"{ratios[0]:g}): nearly straight, it stretches the loop to |AM| = {chord[0.5][0]:.3f} l_o (at most "
              f"l_o/2). Soft inner element (B_o/B_i = {ratios[-1]:g}): it buckles and the outer closes towards the "
              f"drop elastica, |AM| = {chord[0.5][-1]:.3f} l_o.", list(shapes),
              [f"B_o/B_i = {ratios[0]:g}", f"B_o/B_i = {ratios[-1]:g}"], title="loop reconfiguration, l_i/l_o = 0.5")
    save_with(plot_loop, ctx, "fig3d_loop_amplitude", out,
              "Fig. 3d analogue: inner amplitude a/l_o against B_o/B_i for several l_i/l_o.", results)
    write_csv(ctx, "fig3c_loop_shapes", {f"{w}_{e}_{c}_m": shapes[j, i, :, m] for j, w in
                                         enumerate((f"ratio{ratios[0]:g}", f"ratio{ratios[-1]:g}"))
                                         for i, e in enumerate(("outer", "inner")) for m, c in enumerate("xy")}, out)
    cols = {"stiffness_ratio": ratios}
    for li, rows in results.items():
        cols[f"li{li:g}_amplitude_over_lo"] = [r["amplitude_over_lo"] for r in rows]
        cols[f"li{li:g}_chord_over_lo"] = [r["chord_over_lo"] for r in rows]
    write_csv(ctx, "fig3d_loop_amplitude", cols, out)

    conv = all(r["converged"] for rows in results.values() for r in rows)
    amp = {li: np.array([r["amplitude_over_lo"] for r in rows]) for li, rows in results.items()}
    grows = all(np.all(np.diff(a) >= -1e-9) for a in amp.values())
    out.rows.append(check("the inner element buckles as it softens: its amplitude grows with B_o/B_i (every l_i/l_o)",
                          _FIG3, "monotone" if grows else "not monotone", grows and conv,
                          "non-decreasing, all converged"))
    change = {li: float(c.max() - c.min()) for li, c in chord.items()}
    short = [li for li in lis if li <= 0.5]
    inc = all(change[a] < change[b] for a, b in zip(short, short[1:]))
    out.rows.append(check("longer inner element, larger shape change (loop width |AM|/l_o over the sweep)", _FIG3,
                          ", ".join(f"l_i/l_o = {li:g}: {change[li]:.3f}" for li in short), inc,
                          "increasing with l_i/l_o"))
    am = drop_elastica_am()
    bound = 0.5 - am
    long_ = [li for li in lis if li > 0.5]
    sat = all(change[li] <= bound + 1e-9 for li in long_) and max(change[li] for li in long_) <= 1.02 * change[0.5]
    out.rows.append(Row("longer inner element, larger shape change (beyond l_i/l_o = 0.5)", _FIG3,
                        ", ".join(f"l_i/l_o = {li:g}: {change[li]:.3f}" for li in long_) + f" (bound {bound:.3f})",
                        "no growth beyond l_i/l_o = 0.5 (within 2 %), below the bound 1/2 - k/K(k)",
                        "explained" if sat else "fail",
                        f"In the reference loop the outer element can open |AM| to at most l_o/2 and closes to the "
                        f"drop elastica's {am:.4f} l_o (2E(k) = K(k)) when the inner one is soft, so the width change "
                        f"is bounded by {bound:.3f} l_o: it grows with l_i/l_o up to 0.5 and saturates beyond (slightly "
                        "below the bound, as a longer inner element is not quite straightened at the stiff end of the "
                        "sweep), while the inner amplitude keeps growing (Fig. 3d). The paper's ratios are not given in its text."))
    end = np.array([c[-1] for c in chord.values()])
    err = float(np.max(np.abs(end - am)))
    out.rows.append(check(f"soft inner element (B_o/B_i = {ratios[-1]:g}): the outer closes into the torque-free drop "
                          "elastica, |AM| = k l_o / K(k)", "elastica closed form (docs/theory/rods.md#paper-scenes)",
                          f"max | |AM|/l_o - {am:.4f} | = {err:.1e}", err < 0.01, "< 0.01 (finite B_o/B_i and n)"))
    return out


def fig1(ctx: Context) -> SectionOutput:
    from jaxdeploy.apps.plot.rods import plot_shapes
    from jaxdeploy.rods.scenes.wing import WING_ELEMENTS, wing_shapes

    out = SectionOutput()
    pressures = [2e4, 1e5]
    nodes, ok, stable = wing_shapes(pressures, n_segments=ctx.pick(8, 16))
    save_with(plot_shapes, ctx, "fig1_wing", out,
              "Fig. 1b analogue (final state): the wing network deployed at 100 kPa (full deployment) and, for "
              "comparison, at 20 kPa; eight elements under their own weight, B_eq(P) = 1e-4 + 1e-8 P N m^2.",
              list(nodes), [f"P = {p / 1e3:g} kPa" for p in pressures], title="wing network (Fig. 1 analogue)")
    write_csv(ctx, "fig1_wing", {f"P{p / 1e3:g}kPa_{e}_{c}_m": nodes[j, i, :, m] for j, p in enumerate(pressures)
                                 for i, e in enumerate(WING_ELEMENTS) for m, c in enumerate("xy")}, out)
    out.rows.append(check("the wing network is in stable equilibrium at each pressure", "solver (KKT Newton, reduced "
                          "Hessian)", f"converged {ok.tolist()}, stable {stable.tolist()}", ok.all() and stable.all(),
                          "all"))
    sag = -nodes[:, 2, -1, 1]  # spar tip, downward (m)
    out.rows.append(check("a stiffer (higher-pressure) network sags less under its weight", "Jones et al. 2023, Fig. 1 "
                          "and B_eq(P) increasing", f"spar-tip sag {sag[0] * 1e3:.1f} mm at 20 kPa, {sag[1] * 1e3:.1f} "
                          "mm at 100 kPa", sag[1] < sag[0], "sag(100 kPa) < sag(20 kPa)"))
    return out
