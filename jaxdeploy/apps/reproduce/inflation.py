"""Fig. 2d and the virtual experiment: the deployment of the paper's four tubes on one supply.

The sequences come from :mod:`jaxdeploy.physics.inflation` (``paper_network``, ``deployment_model``,
``simulate``; ``docs/theory/inflation.md``), the tubes of the paper (``R = 3.7 mm``, ``L = 10 cm``,
shells ``R_s = 9.1 mm``, ``L_s = 17.5 cm``; wall and modulus our choice, ``mu H / R = 146 kPa``).

**Virtual experiment** (the paper's reading of its inflation curves): inject at constant rate,
record the supply pressure of one tube, and read the plateau after the peak as its mean and
its range (min to max) over the window from the nucleation to the tube reaching its shell's
length. Reading chosen and kept: the paper's (mean and range of the recorded trace). The
fluctuating trace's mean lies below the construction's ``P_p``, for a physical reason given in
:data:`LOWER_ENVELOPE` and in the report; the construction lies inside the measured range, and
without fluctuations the same reading returns ``P_p`` exactly.
"""

from __future__ import annotations

import numpy as np

from jaxdeploy.apps.reproduce._common import Context, Row, SectionOutput, check, save_figure, save_with, write_csv

__all__ = ["LOWER_ENVELOPE", "fig2d", "read_plateau", "experiment"]

_FIG2D = "Jones et al. 2023, Fig. 2d and its text"

#: Why a volume-controlled experiment reads a plateau below the mean front resistance.
LOWER_ENVELOPE = (
    "Under volume control the recorded pressure is the lower envelope of the fluctuating front resistance "
    "P_p (1 + F xi(V)), not its mean: when the resistance drops below the current pressure a front slips at once "
    "and the pressure falls with it (the slip releases volume faster than the pump injects it), but when the "
    "resistance rises the pressure can follow it only as fast as the injection refills the compliance of the "
    "unbulged tubes (stick). The trace therefore spends most of its time at or below the resistance, and its "
    "mean falls below P_p by a fraction of F (up to about one F) set by the ratio of the correlation volume to the "
    "volume the pump needs to raise the pressure by F P_p. A syringe-pump experiment records the same envelope; "
    "the construction's P_p is the mean resistance, which is the plateau of the noise-free sequence (checked "
    "exactly) and lies inside the measured range. The slip peaks (local maxima of the trace) bound it from above.")




def fig2d(ctx: Context) -> SectionOutput:
    from jaxdeploy.apps.plot.inflation import deployment_figure
    from jaxdeploy.physics.inflation import deployment_model, full_deployment_volume, linear_injection, simulate, summary
    from jaxdeploy.physics.inflation.paper import FLUCTUATION, RADIUS, SHELL_RADIUS, paper_network

    out = SectionOutput()
    steps = ctx.pick(1000, 4000)
    seed = 1
    ratio = SHELL_RADIUS / RADIUS
    models = {
        f"core-shell, F = {FLUCTUATION:g}": deployment_model(paper_network(4, ratio, FLUCTUATION, seed)),
        "core-shell, F = 0": deployment_model(paper_network(4, ratio, 0.0)),
        "balloon, F = 0": deployment_model(paper_network(4, None, 0.0)),
        f"balloon, F = {FLUCTUATION:g}": deployment_model(paper_network(4, None, FLUCTUATION, seed)),
    }
    quiet = models["core-shell, F = 0"]
    inj = linear_injection(1.02 * float(full_deployment_volume(quiet)[0]), steps)
    seqs = {k: simulate(m, inj) for k, m in models.items()}
    sums = {k: summary(s) for k, s in seqs.items()}
    drawn = {k: v for k, v in seqs.items() if k != f"balloon, F = {FLUCTUATION:g}"}
    _, data = save_with(deployment_figure, ctx, "fig2d_deployment", out,
                        "Fig. 2d analogue: supply pressure and cumulative length change of four tubes (bare and "
                        "core-shell, with and without plateau fluctuations); dotted: nucleations.", drawn,
                        title=f"four tubes on one supply, {steps} volume steps")
    cols = {}
    for k, s in seqs.items():
        tag = k.replace(", ", "_").replace(" = ", "").replace(" ", "_")
        lengths = np.asarray(s.lengths)
        cols[f"{tag}_volume_ml"] = np.asarray(s.injected)[:, 0] * 1e6
        cols[f"{tag}_pressure_kpa"] = np.asarray(s.pressure)[:, 0] * 1e-3
        cols[f"{tag}_cumulative_cm"] = (lengths - lengths[0]).sum(axis=1) * 100
    write_csv(ctx, "fig2d_deployment", cols, out)

    pp = float(np.asarray(quiet.propagation_pressure_pa())[0])
    pm = float(np.asarray(quiet.peak_pressure_pa())[0])
    out.rows.append(Row("P_p of the paper's core-shell tubes about 100 kPa", "Jones et al. 2023, Sec. on Fig. 2 "
                        "(latex core, prewrinkled polyester shell)", f"P_p = {pp / 1e3:.1f} kPa (P_m = {pm / 1e3:.1f} "
                        "kPa)", "100 kPa +- 10 %", "pass" if abs(pp - 1e5) < 1e4 else "fail",
                        "The paper gives neither wall H nor modulus mu; we take H = 1.0 mm, mu = 0.54 MPa "
                        "(jaxdeploy.physics.inflation.paper): the row checks the Maxwell plateau 0.681 mu H / R at "
                        "R_s/R = 2.46 with that calibrated scale, not an independent prediction of it."))
    ok_all = all(bool(np.asarray(s.ok)) for s in seqs.values())
    err = max(float(np.max(np.asarray(s.volume_error))) for s in seqs.values())
    out.rows.append(check("the injected volume is conserved at every step (all four runs)", "volume balance",
                          f"max rel. error {err:.1e}; every step bracketed: {ok_all}", ok_all and err < 1e-9,
                          "< 1e-9"))
    for k in ("balloon, F = 0", f"balloon, F = {FLUCTUATION:g}"):
        n = len(sums[k]["order"])
        out.rows.append(check(f"only one bare tube deploys ({k.split(', ')[1]})", _FIG2D, f"{n} of 4 nucleate", n == 1,
                              "exactly 1"))
    s = seqs[f"core-shell, F = {FLUCTUATION:g}"]
    nuc, cap = np.asarray(s.nucleation_volume), np.asarray(s.cap_volume)
    first_cap = float(np.min(cap))
    n_before = int(np.sum(nuc < first_cap))
    out.rows.append(check(f"all shelled tubes deploy with plateau fluctuations (F = {FLUCTUATION:g}, seed {seed})",
                          _FIG2D, f"{n_before} of 4 nucleate before the first is full; synchrony "
                          f"{sums[f'core-shell, F = {FLUCTUATION:g}']['synchrony']:.2f}", n_before == 4,
                          "4 of 4 before the first cap"))
    m = read_plateau(s)
    inside = m["min"] <= pp <= m["max"]
    out.rows.append(Row(f"four-tube plateau with fluctuations (F = {FLUCTUATION:g}) read as the paper reads it equals "
                        "the construction's P_p", _FIG2D + "; design_examples/synchronised_deployment.py",
                        f"mean {m['mean'] / 1e3:.1f} kPa, range {m['min'] / 1e3:.1f} - {m['max'] / 1e3:.1f} kPa, slip "
                        f"peaks {m['peaks'] / 1e3:.1f} kPa; P_p = {pp / 1e3:.1f} kPa "
                        f"({'inside' if inside else ('above' if pp > m['max'] else 'below')} the range)",
                        "mean below P_p by less than 2 F (the lower envelope)", "explained" if
                        (1 - 2 * FLUCTUATION) * pp < m["mean"] < pp else "fail",
                        LOWER_ENVELOPE + " Four tubes on one supply have about four times the compliance of one, so "
                        "the pressure climbs back more slowly after each slip and the envelope lies deeper than for "
                        "a single tube (see the virtual experiment)."))
    nq, cq = np.asarray(seqs["core-shell, F = 0"].nucleation_volume), np.asarray(seqs["core-shell, F = 0"].cap_volume)
    o = np.argsort(nq)
    strict = bool(np.all(np.isfinite(nq))) and bool(np.all(nq[o][1:] >= cq[o][:-1] * (1 - 1e-9)))
    out.rows.append(check("without fluctuations the shelled tubes deploy one after another (each when the previous "
                          "is full)", "Jones et al. 2023, Fig. 2d text (hysteresis of the plateau)",
                          "strict sequence" if strict else "not a strict sequence", strict, "4 nucleate, in sequence"))
    pq = np.asarray(seqs["core-shell, F = 0"].pressure)[:, 0]
    v = np.asarray(seqs["core-shell, F = 0"].injected)[:, 0]
    window = (v > np.min(nq) + (v[1] - v[0])) & (v < np.min(cq) - (v[1] - v[0]))
    rel = float(np.max(np.abs(pq[window] - pp)) / pp)
    out.rows.append(check("the noise-free sequence's plateau is the Maxwell construction's P_p",
                          "Jones et al. 2023, Eq. 1", f"max |P - P_p| / P_p = {rel:.1e} on the plateau", rel < 1e-9,
                          "< 1e-9"))
    return out


def read_plateau(seq):
    """The paper's reading of a recorded trace: mean, min, max and the mean of the slip peaks (local
    maxima) of the supply pressure (Pa) from the first nucleation to the first cap."""
    p = np.asarray(seq.pressure)[:, 0]
    v = np.asarray(seq.injected)[:, 0]
    dv = v[1] - v[0]
    lo, hi = float(np.min(np.asarray(seq.nucleation_volume))), float(np.min(np.asarray(seq.cap_volume)))
    w = p[(v > lo + dv) & (v < hi - dv)]
    if w.size < 3:
        raise ValueError(f"plateau window holds {w.size} steps; use more steps")
    peaks = w[1:-1][(w[1:-1] >= w[:-2]) & (w[1:-1] > w[2:])]
    return dict(mean=float(w.mean()), min=float(w.min()), max=float(w.max()), std=float(w.std()),
                peaks=float(peaks.mean()) if peaks.size else float("nan"), n=int(w.size))


def experiment(ctx: Context) -> SectionOutput:
    import jax.numpy as jnp
    import matplotlib.pyplot as plt

    from jaxdeploy.physics.bulging import maxwell
    from jaxdeploy.physics.inflation import deployment_model, full_deployment_volume, linear_injection, simulate
    from jaxdeploy.physics.inflation.paper import FLUCTUATION, paper_network, paper_tube

    out = SectionOutput()
    steps = ctx.pick(1000, 4000)
    ratios = ctx.pick([1.8, 2.46, 3.5], [1.8, 2.0, 2.2, 2.46, 3.0, 3.5, 4.0, 5.0])
    seeds = ctx.pick([1], [1, 2, 3])
    rows = []
    for r in ratios:
        quiet = deployment_model(paper_network(1, r, 0.0))
        pp = float(np.asarray(quiet.propagation_pressure_pa())[0])
        pm = float(np.asarray(quiet.peak_pressure_pa())[0])
        inj = linear_injection(1.02 * float(full_deployment_volume(quiet)[0]), steps)
        q = read_plateau(simulate(quiet, inj))
        for seed in seeds:
            noisy = deployment_model(paper_network(1, r, FLUCTUATION, seed))
            m = read_plateau(simulate(noisy, inj))
            rows.append(dict(ratio=r, seed=seed, p_prop=pp, p_peak=pm, quiet_mean=q["mean"], **m))
    R = np.array([x["ratio"] for x in rows])
    pp, pm = np.array([x["p_prop"] for x in rows]), np.array([x["p_peak"] for x in rows])
    mean, lo, hi = (np.array([x[k] for x in rows]) for k in ("mean", "min", "max"))
    peaks, quiet_mean = np.array([x["peaks"] for x in rows]), np.array([x["quiet_mean"] for x in rows])
    d = lambda p: (pm - p) / pm  # noqa: E731  measured drop (P_m - P) / P_m

    grid = jnp.linspace(1.05, 7.0, 400)
    _, sl = maxwell(paper_tube(), grid)
    fig, ax = plt.subplots(figsize=(6.2, 4.3))
    ax.plot(np.asarray(grid), np.asarray(sl.drop), "k-", lw=1.5, label="Maxwell construction (sliding)")
    ax.errorbar(R, d(mean), yerr=[d(mean) - d(hi), d(lo) - d(mean)], fmt="o", color="tab:red", ms=4, capsize=3,
                label=f"virtual experiment, F = {FLUCTUATION:g}: mean and range")
    ax.plot(R, d(peaks), "v", color="tab:orange", ms=4, label="slip peaks (mean of local maxima)")
    ax.plot(R, d(quiet_mean), "s", mfc="none", color="tab:blue", ms=6, label="noise-free sequence (mean)")
    ax.axhline(0, color="0.6", lw=0.6)
    ax.set_xlabel(r"shell ratio $R_s/R$")
    ax.set_ylabel(r"pressure drop $(P_m - P)/P_m$")
    ax.set_xlim(1.0, 7.0)
    ax.set_title("virtual experiment on the Fig. 2c master curve (one paper tube per shell ratio)", fontsize=9)
    ax.legend(fontsize=7, loc="lower right")
    save_figure(fig, ctx, "fig2c_virtual_experiment", out,
                "Virtual experiment: plateaus read as the paper reads them (mean, range after the peak) on the master "
                "curve; hollow squares: the same reading without fluctuations.")
    write_csv(ctx, "fig2c_virtual_experiment", {
        "shell_ratio": R, "seed": np.array([x["seed"] for x in rows]), "P_m_pa": pm, "P_p_construction_pa": pp,
        "plateau_mean_pa": mean, "plateau_min_pa": lo, "plateau_max_pa": hi, "slip_peak_mean_pa": peaks,
        "noise_free_mean_pa": quiet_mean}, out)

    rel_q = float(np.max(np.abs(quiet_mean - pp) / pp))
    out.rows.append(check("virtual experiment without fluctuations reads the construction's P_p (every shell ratio)",
                          "Jones et al. 2023, Eq. 1", f"max rel. diff {rel_q:.1e}", rel_q < 1e-9, "< 1e-9"))
    inside = bool(np.all((lo <= pp) & (pp <= hi)))
    out.rows.append(check("with fluctuations the construction's P_p lies inside the measured plateau range",
                          "Jones et al. 2023, Fig. 2c (error bars)", f"{int(np.sum((lo <= pp) & (pp <= hi)))} of "
                          f"{len(rows)} runs", inside, "every run"))
    ratio = mean / pp
    out.rows.append(Row("with fluctuations the measured plateau mean equals the construction's P_p",
                        "Jones et al. 2023, Fig. 2c (markers on the model curve)",
                        f"mean / P_p = {ratio.min():.3f} to {ratio.max():.3f}; slip peaks / P_p = "
                        f"{np.nanmin(peaks / pp):.3f} to {np.nanmax(peaks / pp):.3f}",
                        f"mean below P_p by at most 2 F = {2 * FLUCTUATION:g}, range containing P_p",
                        "explained" if inside and np.all((ratio < 1) & (ratio > 1 - 2 * FLUCTUATION)) else "fail",
                        LOWER_ENVELOPE))
    k = R == R.min()
    neg = float(np.min(d(hi)[k]))
    out.rows.append(Row("for the most constrained shells (R_s/R near 2) the pressure drop can even become negative",
                        "Jones et al. 2023, Fig. 2c text",
                        f"R_s/R = {R.min():g}: measured drop {float(np.mean(d(mean)[k])):.3f} (mean), down to "
                        f"{neg:.3f} (top of the range)", "negative within the measured range",
                        "explained" if neg < 0 else "fail",
                        "A quasi-static Maxwell construction cannot give a negative drop (docs/theory/bulging.md). With "
                        "the plateau fluctuations the front resistance exceeds P_m at times; past its peak the "
                        "unbulged part of the tube takes no more volume, so the pressure follows the resistance up "
                        "and the measured range reaches above P_m (a negative drop), while the mean stays below P_m "
                        "(the lower envelope, note on the plateau mean). The fluctuation amplitude is inferred "
                        "(jaxdeploy.physics.inflation.paper), not measured."))
    table = ["| R_s/R | seed | P_p construction (kPa) | plateau mean (kPa) | range (kPa) | slip peaks (kPa) | "
             "noise-free (kPa) |", "|---:|---:|---:|---:|---:|---:|---:|"]
    for x in rows:
        table.append(f"| {x['ratio']:g} | {x['seed']} | {x['p_prop'] / 1e3:.1f} | {x['mean'] / 1e3:.1f} | "
                     f"{x['min'] / 1e3:.1f} - {x['max'] / 1e3:.1f} | {x['peaks'] / 1e3:.1f} | "
                     f"{x['quiet_mean'] / 1e3:.1f} |")
    out.text = (f"One paper tube (R = 3.7 mm, L = 10 cm) per shell ratio, as the paper measures Fig. 2c, plateau "
                f"fluctuation F = {FLUCTUATION:g} P_p, {steps} volume steps. "
                "The plateau is read as the paper reads it: mean and range (min to max) of the recorded supply "
                "pressure from the nucleation (the peak) to the tube reaching its shell length.\n\n"
                + "\n".join(table) + "\n\n**Which reading, and why the mean is lower.** We keep the paper's reading "
                "and the fluctuation model, and explain the difference. " + LOWER_ENVELOPE + "\n")
    return out
