"""Fig. 2a-c: pressure against volume, the equal-area construction, the master curve.

Everything is dimensionless (``p = P R / (mu H)``, ``v = l1^2 l2``; ``docs/theory/bulging.md``) and
computed by :mod:`jaxdeploy.physics.bulging` for the latex Gent core (``Jm = 97.2``). The free
construction is checked against an independent equal-area integration written here with SciPy
(``brentq`` for the roots, ``quad`` for Jones et al. 2023, Eq. 1), which shares no code with the library.
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from jaxdeploy.apps.reproduce._common import Context, Row, SectionOutput, check, save_figure, save_with, write_csv

__all__ = ["JM", "scipy_free_construction", "fig2ab", "fig2c"]

JM = 97.2
_FIG2C = "Jones et al. 2023, Fig. 2c and its text"


def _tube(radius=1.0, thickness=0.05, mu=1.0):
    from jaxdeploy.physics.materials import Gent
    from jaxdeploy.physics.tube import Tube

    return Tube(radius=radius, thickness=thickness, material=Gent(mu, JM))


# -- independent free construction (plain SciPy) --------------------------------------------
def _p(l1, jm=JM):
    l2 = math.sqrt(0.25 * (l1**2 + math.sqrt(l1**4 + 8.0 / l1**2)))
    i1 = l1**2 + l2**2 + 1.0 / (l1 * l2) ** 2
    w1 = 2.0 * 0.5 / (1.0 - (i1 - 3.0) / jm) * (l1 - 1.0 / (l1**3 * l2**2))
    return w1 / (l1 * l2)


def _v(l1):
    return l1**2 * math.sqrt(0.25 * (l1**2 + math.sqrt(l1**4 + 8.0 / l1**2)))


def scipy_free_construction(jm=JM):
    """``(p_peak, p_prop)`` of the free closed-end Gent tube by equal areas (Jones et al. 2023, Eq. 1):
    ``int_{v_u}^{v_b} (p - p_p) dv = 0``, integrated in ``l1`` with ``dv = v'(l1) dl1``."""
    from scipy.integrate import IntegrationWarning, quad
    from scipy.optimize import brentq, minimize_scalar

    pk = minimize_scalar(lambda x: -_p(x, jm), bounds=(1.0, 3.0), method="bounded", options={"xatol": 1e-12})
    lpk, ppk = pk.x, -pk.fun
    va = minimize_scalar(lambda x: _p(x, jm), bounds=(lpk, 8.0), method="bounded", options={"xatol": 1e-12})
    lva, pva = va.x, va.fun

    def i1(x):
        l2 = math.sqrt(0.25 * (x**2 + math.sqrt(x**4 + 8.0 / x**2)))
        return x**2 + l2**2 + 1.0 / (x * l2) ** 2

    top = brentq(lambda x: i1(x) - 3.0 - jm, lpk, math.sqrt(3.0 + jm), xtol=1e-14) * (1 - 1e-9)  # locking

    def dv(x, h=1e-6):
        return (_v(x + h) - _v(x - h)) / (2 * h)

    def area(pp):
        lu = brentq(lambda x: _p(x, jm) - pp, 1.0, lpk, xtol=1e-14)
        lb = brentq(lambda x: _p(x, jm) - pp, lva, top, xtol=1e-14)
        return quad(lambda x: (_p(x, jm) - pp) * dv(x), lu, lb, epsabs=1e-12, epsrel=1e-12, limit=200)[0]

    with warnings.catch_warnings():  # quad's roundoff notice near 1e-12: the result agrees to ~1e-11
        warnings.simplefilter("ignore", IntegrationWarning)
        pp = brentq(area, pva * (1 + 1e-9), ppk * (1 - 1e-9), xtol=1e-14)
    return ppk, pp


# -- Fig. 2a-b ------------------------------------------------------------------------------
_JIT = {}


def _jitted(name):
    """Module-level jitted wrappers of library functions (compiled once per shape)."""
    if name not in _JIT:
        import equinox as eqx
        import jax

        from jaxdeploy.physics.bulging import contact_axial_stretch
        from jaxdeploy.physics.tube import uniform_path

        if name == "uniform":
            # uniform_path vmaps eagerly; under jit the whole path is one program per sample count
            _JIT[name] = eqx.filter_jit(lambda t, end, n: {k: v for k, v in uniform_path(t, end, n).items()})
        else:  # the sliding contact branch l2(p) at l1 = l_s
            _JIT[name] = eqx.filter_jit(lambda t, x, q: jax.vmap(lambda qq: contact_axial_stretch(t, x, qq))(q))
    return _JIT[name]


def _uniform(tube, l1_end, n):
    import jax.numpy as jnp

    path = _jitted("uniform")(tube, jnp.asarray(float(l1_end)), n)
    return np.asarray(path["v"]), np.asarray(path["p"])


def _shelled_path(tube, ls, p_top, n):
    """Uniform path up to the shell (``l1 = l_s``), then the sliding contact branch up to ``p_top``."""
    import jax.numpy as jnp

    v, p = _uniform(tube, ls, n)
    p_c = np.linspace(float(p[-1]), p_top, n)
    l2_c = np.asarray(_jitted("contact")(tube, jnp.asarray(float(ls)), jnp.asarray(p_c)))
    return np.r_[v, ls**2 * l2_c], np.r_[p, p_c]


def _equal_areas(ax, v, p, pp, vu, vb, color, label):
    ax.plot(v, p, color=color, lw=2, label=label)
    ax.hlines(pp, vu, vb, color=color, ls="--", lw=1, label=f"plateau $P_p$ = {pp:.4f}")
    sel = (v >= vu) & (v <= vb)
    ax.fill_between(v[sel], p[sel], pp, color=color, alpha=0.25, lw=0)


def fig2ab(ctx: Context) -> SectionOutput:
    import matplotlib.pyplot as plt

    from jaxdeploy.physics.bulging import maxwell

    out = SectionOutput()
    tube = _tube()
    ratios = np.array(ctx.pick([1.8, 2.46, 3.5, 5.0], [1.8, 2.0, 2.46, 3.0, 3.5, 4.0, 5.0]))
    n = ctx.pick(200, 600)
    free, shells = maxwell(tube, ratios)
    p_top = float(free.p_peak) * 1.2
    vf, pf = _uniform(tube, float(free.lambda_bulge_hoop) * 1.05, n)
    paths = [_shelled_path(tube, float(ls), p_top, n) for ls in ratios]

    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    ax.plot(vf, pf, color="0.3", lw=1.5, label=f"no shell: drop {float(free.drop):.3f}")
    ax.hlines(float(free.p_prop), float(free.v_unbulged), float(free.v_bulge), color="0.3", ls="--", lw=1)
    cols = {"free_v": vf, "free_p": pf}
    cmap = plt.get_cmap("plasma")
    for i, (ls, (v, p)) in enumerate(zip(ratios, paths)):
        c = cmap(0.1 + 0.75 * i / max(len(ratios) - 1, 1))
        ax.plot(v, p, color=c, lw=1.5, label=f"$R_s/R$ = {ls:g}: drop {float(shells.drop[i]):.3f}")
        ax.hlines(float(shells.p_prop[i]), float(shells.v_unbulged[i]), float(shells.v_bulge[i]), color=c, ls="--",
                  lw=1)
        cols[f"shell_{ls:g}_v"], cols[f"shell_{ls:g}_p"] = v, p
    ax.axhline(float(free.p_peak), color="0.6", lw=0.6, ls=":")
    ax.set_xlim(0, float(free.v_bulge) * 1.05)
    ax.set_ylim(0, p_top)
    ax.set_xlabel(r"volume per reference length $v = \lambda_1^2\lambda_2$")
    ax.set_ylabel(r"pressure $P R/(\mu H)$")
    ax.set_title(f"Fig. 2a analogue: P(v), Gent core $J_m$ = {JM:g}, sliding shells (dashed: plateaus)", fontsize=9)
    ax.legend(fontsize=7, loc="lower right")
    save_figure(fig, ctx, "fig2a_pv_shell_ratios", out,
                "Fig. 2a analogue: pressure against volume for several shell ratios; dashed lines: Maxwell plateaus.")
    write_csv(ctx, "fig2a_pv_shell_ratios", cols, out)

    k = int(np.argmin(np.abs(ratios - 2.46)))
    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(10.0, 4.2))
    _equal_areas(ax0, vf, pf, float(free.p_prop), float(free.v_unbulged), float(free.v_bulge), "tab:blue", "free core")
    ax0.set_xlim(0, float(free.v_bulge) * 1.05)
    ax0.set_title(f"free core: equal areas (shaded), drop {float(free.drop):.3f}", fontsize=9)
    v, p = paths[k]
    ax1.plot(vf, pf, color="tab:blue", lw=1, alpha=0.5, label="no shell")
    _equal_areas(ax1, v, p, float(shells.p_prop[k]), float(shells.v_unbulged[k]), float(shells.v_bulge[k]), "tab:red",
                 f"shell $R_s/R$ = {ratios[k]:g} (sliding)")
    ax1.set_xlim(0, float(shells.v_bulge[k]) * 1.6)
    ax1.set_title(f"core in a shell: equal areas, drop {float(shells.drop[k]):.3f}", fontsize=9)
    for a in (ax0, ax1):
        a.axhline(float(free.p_peak), color="0.5", lw=0.6, ls=":")
        a.set_ylim(0, p_top)
        a.set_xlabel(r"$v = \lambda_1^2\lambda_2$")
        a.set_ylabel(r"$P R/(\mu H)$")
        a.legend(fontsize=8, loc="lower right")
    save_figure(fig, ctx, "fig2b_equal_areas", out,
                f"Fig. 2b analogue: the equal-area construction, free (left) and in a shell R_s/R = {ratios[k]:g} "
                "(right); the shaded lobes have equal areas.")
    write_csv(ctx, "fig2b_equal_areas", {
        "shell_ratio": np.r_[np.inf, ratios], "p_peak": np.r_[float(free.p_peak), np.asarray(shells.p_peak)],
        "p_prop": np.r_[float(free.p_prop), np.asarray(shells.p_prop)],
        "v_unbulged": np.r_[float(free.v_unbulged), np.asarray(shells.v_unbulged)],
        "v_bulge": np.r_[float(free.v_bulge), np.asarray(shells.v_bulge)],
        "drop": np.r_[float(free.drop), np.asarray(shells.drop)]}, out)

    ppk, pp = scipy_free_construction()
    err = max(abs(float(free.p_prop) - pp) / pp, abs(float(free.p_peak) - ppk) / ppk)
    out.rows.append(check("free Maxwell construction equals an independent equal-area integration (SciPy quad)",
                          "Jones et al. 2023, Eq. 1; Chater & Hutchinson 1984",
                          f"p_p = {float(free.p_prop):.8f} vs {pp:.8f}; max rel. diff {err:.1e}", err < 1e-7,
                          "< 1e-7 (quadrature and root tolerances)"))
    conv = bool(np.all(np.asarray(shells.converged))) and bool(free.converged)
    out.rows.append(check("shelled plateau below the peak and above the free plateau (the shell lowers the drop)",
                          "Jones et al. 2023, Fig. 2b", f"drops {', '.join(f'{d:.3f}' for d in np.asarray(shells.drop))}"
                          f" vs free {float(free.drop):.3f}",
                          conv and np.all(np.asarray(shells.drop) < float(free.drop)) and
                          np.all(np.asarray(shells.p_prop) < float(free.p_peak)), "every shell, all converged"))
    return out


# -- Fig. 2c --------------------------------------------------------------------------------
def fig2c(ctx: Context) -> SectionOutput:
    import jax.numpy as jnp

    from jaxdeploy.apps.plot.bulging import master_curve_figure
    from jaxdeploy.physics.bulging import maxwell
    from jaxdeploy.physics.inflation.paper import FLUCTUATION

    out = SectionOutput()
    tube = _tube()
    n = ctx.pick(200, 1000)
    _, data = save_with(master_curve_figure, ctx, "fig2c_master_curve", out,
                        "Fig. 2c analogue: the drop (P_m - P_p)/P_m against R_s/R, both shell readings; dotted: the "
                        "peak stretch (no drop below) and the free bulge (shell idle above).", tube, n_points=n)
    ratios = np.asarray(data["shell_ratio"])
    free, sl = maxwell(tube, jnp.linspace(1.05, 7.0, n))
    write_csv(ctx, "fig2c_master_curve", {"shell_ratio": ratios, "drop_sliding": data["sliding"],
                                          "drop_wall": data["wall"], "p_prop_sliding": np.asarray(sl.p_prop)}, out)
    hoop = float(free.lambda_bulge_hoop)
    out.rows.append(check("free bulge hoop stretch about 5.8 (for R_s/R >~ 5.8 the shell never acts)", _FIG2C,
                          hoop, abs(hoop - 5.8) < 0.05, "5.8 +- 0.05", fmt="{:.4f}"))
    drop_s = np.asarray(data["sliding"])
    idle = ratios >= hoop
    out.rows.append(check("wider shells are idle: the drop equals the free drop for R_s/R above the free bulge",
                          _FIG2C, f"max |drop - free drop| = {np.max(np.abs(drop_s[idle] - float(free.drop))):.1e}",
                          np.max(np.abs(drop_s[idle] - float(free.drop))) < 1e-12, "< 1e-12"))
    ok = all(np.all(np.diff(np.asarray(data[m])) >= -1e-12) for m in ("sliding", "wall"))
    out.rows.append(check("the drop decreases monotonically as R_s/R decreases (both readings)", _FIG2C,
                          "monotone" if ok else "not monotone", ok, "non-decreasing in R_s/R to 1e-12"))
    d2 = float(np.interp(2.0, ratios, drop_s))
    out.rows.append(check("the drop is about zero near R_s/R = 2", _FIG2C, f"drop(2.0) = {d2:.3f} (free "
                          f"{float(free.drop):.3f})", d2 < 0.1 * float(free.drop), "< 10 % of the free drop"))
    lpk = float(free.lambda_peak)
    step = float(ratios[1] - ratios[0])
    zero = ratios[drop_s <= 1e-12]
    last_zero = float(zero.max()) if zero.size else float("nan")
    out.rows.append(Row("the drop reaches zero at R_s/R = 2", _FIG2C,
                        f"exactly 0 for R_s/R <= {lpk:.3f} (peak hoop stretch; last zero on the grid {last_zero:.3f})",
                        "explained if the zero is at the peak stretch (to one grid step)",
                        "explained" if 0.0 <= lpk - last_zero <= step else "fail",
                        "In the thin-wall closed-end model the drop vanishes exactly where the shell stops the core "
                        "at or before its pressure peak, l_s <= l1_m = 1.597 (regime SHELL_BELOW_PEAK): no "
                        "instability, no drop. The paper reads 'about 2' off measured curves whose drop is within "
                        f"the plateau noise there ({d2:.1%} at 2.0 in this model, against plateau fluctuations of "
                        f"{FLUCTUATION:.0%} of P_p inferred for the paper's tubes) and whose onset of bulging a "
                        "thick-walled, imperfect tube reaches later than the ideal thin wall."))
    # scale invariance: the master curve of a tube of another size and modulus
    with warnings.catch_warnings():  # H/R = 0.22: the documented thin-wall approximation
        warnings.filterwarnings("ignore", message=r"H/R = .* thin-wall")
        other = _tube(radius=7.3e-3, thickness=1.6e-3, mu=0.6e6)
    _, sl2 = maxwell(other, jnp.linspace(1.05, 7.0, n))
    diff = float(np.max(np.abs(np.asarray(sl2.drop) - np.asarray(sl.drop))))
    out.rows.append(check("scale invariance: one master curve for any R, H, mu (R = 7.3 mm, H = 1.6 mm, "
                          "mu = 0.6 MPa against the dimensionless tube)", _FIG2C, f"max drop difference {diff:.1e}",
                          diff < 1e-10, "< 1e-10"))
    return out
