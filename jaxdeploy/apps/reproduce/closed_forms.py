"""Closed-form checks: the closed-end tube's axial stretch and the pinned elastica with its Euler load.

* Closed, axially free ends give ``2 l2 W_2 = l1 W_1``; for any ``W(I1)`` this is solved by
  ``l2^2 = (l1^2 + sqrt(l1^4 + 8 / l1^2)) / 4`` (``docs/theory/materials-and-tubes.md``). The library uses the
  closed form for ``W(I1)`` materials, so the check is independent twice over: the axial
  balance is evaluated by automatic differentiation of the Gent energy at the closed form, and
  a Mooney-Rivlin core with ``C2 = 0`` (a neo-Hookean energy that the library does not know to
  be ``W(I1)``) is solved by the library's Newton root of the axial balance and compared.
* Pinned elastica, first mode (``docs/theory/rods.md#elastica-closed-forms``): amplitude
  ``a = k L / K(k)`` at end slope ``theta0 = 2 arcsin k``, from
  :func:`jaxdeploy.rods.continuum.elastica_closed_form`, against the discrete rod; Euler load
  ``pi^2 B / L^2`` against the zero of the straight rod's smallest reduced-Hessian eigenvalue,
  which is affine in the end force (interpolated exactly from two solves at 0.98 and 1.02 of it).
"""

from __future__ import annotations

import numpy as np

from jaxdeploy.apps.reproduce._common import Context, SectionOutput, check, save_figure, write_csv

__all__ = ["closed_form_l2", "closed_end", "elastica", "greenhill"]

_SM = "Jones et al. 2023, closed-end tube (docs/theory/materials-and-tubes.md)"


def closed_form_l2(l1):
    """``l2 = sqrt((l1^2 + sqrt(l1^4 + 8 / l1^2)) / 4)`` (closed ends, any ``W(I1)``)."""
    l1 = np.asarray(l1, float)
    return np.sqrt(0.25 * (l1**2 + np.sqrt(l1**4 + 8.0 / l1**2)))


def closed_end(ctx: Context) -> SectionOutput:
    import jax
    import jax.numpy as jnp
    import matplotlib.pyplot as plt

    from jaxdeploy.physics.materials import Gent, MooneyRivlin
    from jaxdeploy.physics.tube import Tube, axial_stretch

    out = SectionOutput()
    l1 = np.linspace(1.01, 6.0, ctx.pick(60, 400))
    l2_cf = closed_form_l2(l1)
    gent = Gent(1.0, 97.2)
    w1, w2 = jax.vmap(jax.grad(gent.energy, argnums=(0, 1)))(jnp.asarray(l1), jnp.asarray(l2_cf))
    balance = np.abs(2 * l2_cf * np.asarray(w2) - l1 * np.asarray(w1)) / np.abs(l1 * np.asarray(w1))
    mr = Tube(1.0, 0.05, material=MooneyRivlin(0.5, 0.0))
    l2_newton, res = jax.vmap(lambda x: axial_stretch(mr, x, with_result=True))(jnp.asarray(l1))
    l2_newton = np.asarray(l2_newton)
    from jaxdeploy.results import is_successful

    converged = bool(np.all(np.asarray(is_successful(res))))
    err = np.abs(l2_newton - l2_cf) / l2_cf
    out.rows.append(check("closed-end tube: l2^2 = (l1^2 + sqrt(l1^4 + 8/l1^2))/4 satisfies 2 l2 W_2 = l1 W_1 "
                          "(Gent, by autodiff)", _SM, f"max rel. residual {balance.max():.2e}",
                          balance.max() < 1e-12, "< 1e-12"))
    out.rows.append(check("closed-end tube: Newton root of the axial balance (neo-Hookean as Mooney-Rivlin C2 = 0) "
                          "equals the closed form", _SM, f"max rel. error {err.max():.2e}, converged: {converged}",
                          converged and err.max() < 1e-10, "< 1e-10, all converged"))
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(9.0, 3.6))
    ax.plot(l1, l2_cf, "k-", lw=2, label="closed form")
    ax.plot(l1[::4], l2_newton[::4], "o", ms=3, color="tab:red", label="Newton (Mooney-Rivlin, C2 = 0)")
    ax.set_xlabel(r"hoop stretch $\lambda_1$")
    ax.set_ylabel(r"axial stretch $\lambda_2$")
    ax.legend(fontsize=8)
    bx.semilogy(l1, np.maximum(err, 1e-17), label="|Newton - closed form| / closed form")
    bx.semilogy(l1, np.maximum(balance, 1e-17), label="axial balance residual (Gent)")
    bx.set_xlabel(r"$\lambda_1$")
    bx.legend(fontsize=8)
    save_figure(fig, ctx, "closed_end_tube", out, "Closed-end tube: axial stretch, closed form against Newton.")
    write_csv(ctx, "closed_end_tube", {"lambda1": l1, "lambda2_closed_form": l2_cf, "lambda2_newton": l2_newton,
                                       "gent_balance_residual": balance}, out)
    return out


def elastica(ctx: Context) -> SectionOutput:
    import matplotlib.pyplot as plt

    from jaxdeploy.rods.continuum import elastica_closed_form
    from jaxdeploy.rods.planar.discrete import assemble
    from jaxdeploy.rods.scenes.elastica import chord_amplitude, pinned_elastica, pinned_elastica_scene, solve_pinned_elastica
    from jaxdeploy.rods.planar.solve import solve

    out = SectionOutput()
    n = ctx.pick(32, 64)
    tol = 4.0 / n**2  # O(n^-2) discretisation error of the reduced-coordinate rod (docs/theory/rods.md)
    slopes = np.deg2rad(ctx.pick([30.0, 90.0, 150.0], [15.0, 30.0, 60.0, 90.0, 120.0, 150.0]))
    a_num, a_cf, ok = [], [], []
    for s in slopes:
        model, guess = pinned_elastica(n, end_slope=float(s))
        amp, eq = solve_pinned_elastica(model, guess)
        a_num.append(float(amp))
        a_cf.append(elastica_closed_form(1.0, 1.0, end_slope=float(s)).amplitude)
        ok.append(bool(eq.converged))
    a_num, a_cf = np.array(a_num), np.array(a_cf)
    err = np.abs(a_num - a_cf)
    out.rows.append(check(f"pinned elastica: mid-span amplitude a = k L / K(k) (end slopes "
                          f"{', '.join(f'{np.rad2deg(s):.0f}' for s in slopes)} deg, {n} segments)",
                          "Euler elastica (Love, Treatise, Sec. 263)", f"max |a - a_cf| / L = {err.max():.2e}",
                          all(ok) and err.max() < tol, f"< 4/n^2 = {tol:.1e} (second order), all converged"))
    # Euler load: the straight rod's smallest reduced eigenvalue is affine in the end force
    lam = []
    for f in (0.98, 1.02):
        eq = solve(assemble(pinned_elastica_scene(f * np.pi**2), n))
        lam.append((float(eq.min_eigenvalue), bool(eq.converged), float(chord_amplitude(eq.nodes[0]))))
    (l0, c0, _), (l1_, c1, _) = lam
    f_c = 0.98 + 0.04 * l0 / (l0 - l1_)
    out.rows.append(check("Euler load pi^2 B / L^2: the straight rod loses stability there", "Euler (1744); "
                          "Timoshenko & Gere, Theory of Elastic Stability", f"F_c L^2 / (pi^2 B) = {f_c:.5f}",
                          c0 and c1 and l0 > 0 > l1_ and abs(f_c - 1) < 1e-2, "within 1 %"))
    fig, ax = plt.subplots(figsize=(5.0, 3.8))
    ss = np.linspace(0.05, np.pi - 0.05, 100)
    ax.plot(np.rad2deg(ss), [elastica_closed_form(1.0, 1.0, end_slope=float(s)).amplitude for s in ss], "k-",
            label="closed form a = k L / K(k)")
    ax.plot(np.rad2deg(slopes), a_num, "o", color="tab:red", label=f"discrete rod, {n} segments")
    ax.set_xlabel("end slope (deg)")
    ax.set_ylabel("amplitude a / L")
    ax.set_title(f"pinned elastica; Euler load from the solver: {f_c:.4f} pi^2 B/L^2", fontsize=9)
    ax.legend(fontsize=8)
    save_figure(fig, ctx, "elastica", out, "Pinned elastica: amplitude against end slope, closed form and solver.")
    write_csv(ctx, "elastica", {"end_slope_rad": slopes, "amplitude_over_L_solver": a_num,
                                "amplitude_over_L_closed_form": a_cf}, out)
    return out


def greenhill(ctx: Context) -> SectionOutput:
    """Greenhill's torsional buckling of the spatial rod (``jaxdeploy.rods.spatial.greenhill``):
    at ``T = pi^2 B / (2 L^2)`` the stability verdict of the spatial solve, bisected on the end
    torque, against the semi-tangential closed form ``M L / B = 3.3907``; the discrete value
    converges from above as ``a h + b h^2`` (the torque acts on the end edge)."""
    import matplotlib.pyplot as plt

    from jaxdeploy.rods.spatial import solve
    from jaxdeploy.rods.spatial.greenhill import critical_torque, twisted_column

    out = SectionOutput()
    T = 0.5 * np.pi**2
    Mc = critical_torque(T)
    sizes = ctx.pick((20, 40), (20, 40, 80))
    verdicts = []

    def stable(M, n):
        eq = solve(twisted_column(M, T, n), linear_solver="sparse", stability=True)
        ok = bool(eq.converged)
        verdicts.append(ok)
        return ok and bool(eq.stable)

    est = []
    for n in sizes:
        lo, hi = 3.0, 4.5
        for _ in range(ctx.pick(10, 14)):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if stable(mid, n) else (lo, mid)
        est.append(0.5 * (lo + hi))
    est = np.asarray(est)
    err = (est - Mc) / Mc
    out.rows.append(check(
        f"Greenhill: a twisted, compressed rod (T = pi^2 B / 2L^2) buckles at the semi-tangential critical torque "
        f"M L / B = {Mc:.4f} (the classical axial-torque value 4.4429 is for a non-conservative torque)",
        "Greenhill (1883); Ziegler, Principles of Structural Stability (1968); derivation in docs/theory/gridshells.md",
        "M_c L / B from the stability verdict: " + ", ".join(f"{e:.4f} ({n} edges)" for e, n in zip(est, sizes)),
        all(verdicts) and bool(np.all(err > 0)) and bool(np.all(np.diff(err) < 0)) and err[-1] < 0.03,
        "from above, decreasing with refinement, within 3 % at the finest; every solve converged"))
    fig, ax = plt.subplots(figsize=(5.0, 3.6))
    ax.loglog(1.0 / np.asarray(sizes), err, "o-", color="tab:red", label="spatial rod, stability verdict")
    ax.set_xlabel("edge length h / L")
    ax.set_ylabel("relative error of M_c")
    ax.set_title(f"Greenhill, semi-tangential torque: M_c L / B = {Mc:.4f}", fontsize=9)
    ax.legend(fontsize=8)
    save_figure(fig, ctx, "greenhill", out, "Greenhill's buckling: the critical end torque located by the "
                "spatial solve's stability verdict converges to the semi-tangential closed form.")
    write_csv(ctx, "greenhill", {"edges": np.asarray(sizes, float), "critical_torque_ML_over_B": est,
                                 "closed_form": np.full(len(sizes), Mc)}, out)
    return out
