"""Rod solvers on one scene: jaxdeploy (discrete and continuum) vs PyElastica vs scipy's solve_bvp.

Scene: the post-buckled planar elastica, length ``L = 1 m``, stiffness ``B = 1 N m^2``, pinned at
``s = 0``, on a roller along ``y = 0`` at ``s = L``, pushed by the first-mode end force of end slope
``theta0 = pi/3`` (``k = sin(theta0/2) = 1/2``): ``F = (2K(k)/L)^2 B``, closed-form mid-span amplitude
``a = k L / K(k)`` (docs/theory/rods.md). Every solver starts from the same kind of rough first-mode
guess, ``theta(s) = theta_g cos(pi s / L)`` with ``theta_g`` from ``F/F_c = 1 + k^2/2``.

Solvers:
- jaxdeploy discrete (``jaxdeploy.rods.scenes.pinned_elastica`` + ``solve_pinned_elastica``): reduced
  coordinates, KKT Newton, ``n`` segments; warm (compiled) solve timed, compile time apart.
- jaxdeploy continuum (``jaxdeploy.rods.continuum.solve_elastica_force``): Dopri8 shooting + Newton.
- PyElastica 1.0.0: ``CosseratRod`` with 100 elements, stretch/shear stiffness ``E A = 4 B / r^2``
  with ``r = 0.01 m`` (axial strain ~3e-4: close to inextensible), position Verlet with
  ``AnalyticalLinearDamper`` (uniform damping tuned near critical for the slowest mode), stepped
  until the largest node speed falls below ``--pe-vtol`` or the wall-time cap.
- scipy ``solve_bvp`` on the elastica BVP ``(theta, m, x, y)`` with the unknown reaction ``n_y``.

Scaling sections (issue 9): warm public call against unknowns (dense and sparse KKT Newton,
``linear_solver=``) from 30 to 1e5 unknowns with the fitted exponent; a lattice of N x N square cells
(rigid joints, left edge clamped, gravity) on the sparse path; Richardson extrapolation (n, 2n) error
against time; the figure ``benchmarks/rods_scaling.png``.

Run: ``python benchmarks/bench_rods.py [--quick] [--pe-cap S] [--lattice-max N] [--scaling-only]``;
writes ``benchmarks/RESULTS_rods.md`` and ``benchmarks/rods_scaling.png``.
Targets (reported, not asserted): >= 1000x faster than PyElastica, >= 10x faster than solve_bvp at
equal accuracy, gradient <= 3 solves, warm solve <= 5 ms.
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import jax  # noqa: E402

jax.config.update("jax_enable_x64", True)

import equinox as eqx  # noqa: E402
import jax.numpy as jnp  # noqa: E402
from scipy.integrate import solve_bvp  # noqa: E402
from scipy.special import ellipk  # noqa: E402

from jaxdeploy.rods import continuum  # noqa: E402

L, B, THETA0 = 1.0, 1.0, np.pi / 3
K_MOD = np.sin(THETA0 / 2)
FORCE = B * (2 * ellipk(K_MOD**2) / L) ** 2
AMP = K_MOD * L / ellipk(K_MOD**2)
F_EULER = np.pi**2 * B / L**2


def guess_slope():
    """Rough first-mode end slope from ``F/F_c = 1 + k^2/2`` (shared by every solver's guess)."""
    kg = np.sqrt(np.clip(2 * (FORCE / F_EULER - 1), 1e-6, 0.81))
    return 2 * np.arcsin(kg)


def timed(fn, repeats):
    """Median and minimum wall time [s] of ``fn()`` (outputs blocked on), after one untimed call."""
    jax.block_until_ready(fn())
    ts = []
    for _ in range(repeats):
        t = time.perf_counter()
        jax.block_until_ready(fn())
        ts.append(time.perf_counter() - t)
    return statistics.median(ts), min(ts)


def first_call(fn):
    t = time.perf_counter()
    out = jax.block_until_ready(fn())
    return out, time.perf_counter() - t


# ----------------------------------------------------------------------------- jaxdeploy discrete


def discrete_available():
    try:
        from jaxdeploy.rods.scenes import pinned_elastica, solve_pinned_elastica  # noqa: F401
        from jaxdeploy.rods.planar.solve import solve  # noqa: F401
    except Exception as err:  # the benchmark still runs the other solvers
        return f"{type(err).__name__}: {err}"
    return None


def bench_discrete(n, repeats, rtol=None, atol=None):
    from jaxdeploy.rods.scenes import pinned_elastica
    from jaxdeploy.rods.scenes.elastica import chord_amplitude
    from jaxdeploy.rods.planar.solve import solve

    model, guess = pinned_elastica(n, force=FORCE, length=L, stiffness=B)

    def run():  # the public call alone; the amplitude is read afterwards (eager ops cost ~0.1 ms)
        return solve(model, guess, rtol=rtol, atol=atol, stability=False)

    eq, t_first = first_call(run)
    t_med, t_min = timed(run, repeats)
    amp = chord_amplitude(eq.nodes[0])
    return dict(n=n, rtol=rtol, err=float(amp) - AMP, converged=bool(eq.converged), iters=int(eq.iterations),
                compile=t_first - t_med, warm=t_med, warm_min=t_min, model=model, guess=guess)


def bench_discrete_gradient(model, guess, repeats):
    """Jitted value vs jitted value-and-gradient of the amplitude w.r.t. the end force."""
    from jaxdeploy.rods.scenes.elastica import chord_amplitude
    from jaxdeploy.rods.planar.solve import solve

    def amp_of(F):
        scene = eqx.tree_at(lambda s: s.loads[0].force, model.scene, jnp.stack([-F, jnp.zeros_like(F)]))
        eq = solve(model.with_scene(scene), guess, stability=False)
        return chord_amplitude(eq.nodes[0])

    value = jax.jit(amp_of)
    vgrad = jax.jit(jax.value_and_grad(amp_of))
    F = jnp.asarray(FORCE)
    t_v = timed(lambda: value(F), repeats)[1]
    _, t_vg_first = first_call(lambda: vgrad(F))
    t_vg = timed(lambda: vgrad(F), repeats)[1]
    g = float(vgrad(F)[1])
    h = 1e-5 * FORCE
    fd = (float(value(F + h)) - float(value(F - h))) / (2 * h)
    return dict(value=t_v, value_and_grad=t_vg, ratio=t_vg / t_v, grad=g, fd=fd, compile=t_vg_first - t_vg)


# ----------------------------------------------------------------------------- jaxdeploy continuum


def bench_continuum(rtol, repeats):
    cfg = continuum.ShootingConfig(rtol=rtol, atol=rtol * 1e-2, newton_rtol=max(rtol, 1e-10),
                                   newton_atol=max(rtol, 1e-10))
    ag = float(guess_slope())

    def run():
        return continuum.solve_elastica_force(B, L, FORCE, angle_guess=ag, config=cfg, throw=False)

    res, t_first = first_call(run)
    t_med, t_min = timed(run, repeats)
    return dict(rtol=rtol, err=float(continuum.midspan_amplitude(res)) - AMP, converged=bool(res.converged),
                iters=int(res.newton_steps), compile=t_first - t_med, warm=t_med, warm_min=t_min, cfg=cfg)


def bench_continuum_gradient(cfg, repeats):
    ag = float(guess_slope())

    def amp_of(F):
        return continuum.midspan_amplitude(continuum.solve_elastica_force(B, L, F, angle_guess=ag, config=cfg))

    value = jax.jit(amp_of)
    vgrad = jax.jit(jax.value_and_grad(amp_of))
    F = jnp.asarray(FORCE)
    t_v = timed(lambda: value(F), repeats)[1]
    t_vg = timed(lambda: vgrad(F), repeats)[1]
    return dict(value=t_v, value_and_grad=t_vg, ratio=t_vg / t_v)


# ----------------------------------------------------------------------------- scipy solve_bvp


def _bvp_rhs(s, u, p):
    th, m, x, y = u
    ny, nx = p[0], -FORCE
    return np.vstack([m / B, nx * np.sin(th) - ny * np.cos(th), np.cos(th), np.sin(th)])


def _bvp_bc(ua, ub, p):
    return np.array([ua[1], ub[1], ua[2], ua[3], ub[3]])  # m(0)=m(L)=0, x(0)=y(0)=0, y(L)=0


def solve_bvp_elastica(tol, nodes=11):
    """scipy ``solve_bvp``: ``theta' = m/B, m' = n_x sin(theta) - n_y cos(theta), x' = cos, y' = sin``."""
    s = np.linspace(0.0, L, nodes)
    thg = guess_slope()
    th = thg * np.cos(np.pi * s / L)
    m = -B * thg * np.pi / L * np.sin(np.pi * s / L)
    y = thg * L / np.pi * np.sin(np.pi * s / L)
    sol = solve_bvp(_bvp_rhs, _bvp_bc, s, np.vstack([th, m, s.copy(), y]), p=[0.0], tol=tol, max_nodes=100000)
    return sol


def bench_bvp(tol, repeats):
    t_med, t_min = timed(lambda: solve_bvp_elastica(tol), repeats)
    sol = solve_bvp_elastica(tol)
    return dict(tol=tol, err=float(sol.sol(L / 2)[3]) - AMP, status=int(sol.status), nodes=len(sol.x),
                warm=t_med, warm_min=t_min)


# ----------------------------------------------------------------------------- PyElastica


def run_pyelastica(n=100, cap=120.0, vtol=1e-6, r=0.01, rho=1000.0, cfl=0.5, gamma=16.0, check_every=1000):
    """Damped dynamics of a PyElastica Cosserat rod to static equilibrium (see module doc).

    ``gamma`` [1/s]: uniform damping, near critical for the slowest (post-buckled) mode
    (``2 omega``, ``omega ~ 8 rad/s`` here); ``dt = cfl * ds / sqrt(E / rho)``. Returns the wall time,
    steps, final speed and amplitude error, and the first wall time at which the amplitude came
    within 1e-3 of the closed form.
    """
    import elastica as ea

    I = np.pi * r**4 / 4
    E = B / I

    class Sim(ea.BaseSystemCollection, ea.Constraints, ea.Forcing, ea.Damping):
        pass

    sim = Sim()
    rod = ea.CosseratRod.straight_rod(n, np.zeros(3), np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0]),
                                      L, r, rho, youngs_modulus=E, shear_modulus=E / 3)
    ds = L / n
    th = guess_slope() * np.cos(np.pi * (np.arange(n) + 0.5) / n)
    rod.position_collection[0] = np.concatenate([[0.0], np.cumsum(np.cos(th) * ds)])
    rod.position_collection[1] = np.concatenate([[0.0], np.cumsum(np.sin(th) * ds)])
    rod.position_collection[2] = 0.0
    for i in range(n):  # directors (d1, d2, d3) = (e_z, t x e_z, t): shear free initial shape
        t = np.array([np.cos(th[i]), np.sin(th[i]), 0.0])
        d1 = np.array([0.0, 0.0, 1.0])
        rod.director_collection[:, :, i] = np.stack([d1, np.cross(t, d1), t])
    sim.append(rod)
    sim.constrain(rod).using(ea.GeneralConstraint, constrained_position_idx=(0,),
                             translational_constraint_selector=np.array([True, True, True]))  # pin
    sim.constrain(rod).using(ea.GeneralConstraint, constrained_position_idx=(-1,),
                             translational_constraint_selector=np.array([False, True, True]))  # roller
    sim.add_forcing_to(rod).using(ea.EndpointForces, np.zeros(3), np.array([-FORCE, 0.0, 0.0]), ramp_up_time=1e-12)
    dt = cfl * ds / np.sqrt(E / rho)
    sim.dampen(rod).using(ea.AnalyticalLinearDamper, uniform_damping_constant=gamma, time_step=dt)
    sim.finalize()
    stepper = ea.PositionVerlet()
    t0 = time.perf_counter()
    tm, steps, t_1e3 = 0.0, 0, None
    while True:
        for _ in range(check_every):
            tm = stepper.step(sim, tm, dt)
        steps += check_every
        wall = time.perf_counter() - t0
        vmax = float(np.max(np.abs(rod.velocity_collection)))
        err = float(np.max(rod.position_collection[1])) - AMP
        if t_1e3 is None and abs(err) < 1e-3:
            t_1e3 = wall
        if vmax < vtol or wall > cap or not np.isfinite(vmax):
            break
    return dict(wall=wall, steps=steps, sim_time=tm, vmax=vmax, err=err, dt=dt, capped=vmax >= vtol,
                t_1e3=t_1e3, r=r, gamma=gamma)


# ----------------------------------------------------------------------------- report


# ----------------------------------------------------------------------------- scaling (issue 9)


def lattice_scene(N, n_cell=None, weight=0.05, stiffness=1.0, size=1.0):
    """N x N square cells of side ``size / N``: horizontal and vertical elements rigidly joined
    at every grid node, the nodes of the left edge (x = 0) clamped (the edge's own verticals
    left out: clamped at both ends they would only add redundant constraints), gravity ``weight`` (N/m) on every element."""
    from jaxdeploy.rods.planar.scene import Element, Joint, Scene, Supply, Support
    from jaxdeploy.rods.core.stiffness import ConstantStiffness

    a = size / N
    law = ConstantStiffness(stiffness)
    els, at = [], {}
    for j in range(N + 1):
        for i in range(N):
            nm = f"h{i}_{j}"
            els.append(Element(nm, a, "p", law, start=(i * a, j * a), angle=0.0, weight=weight))
            at.setdefault((i, j), []).append((nm, 0.0))
            at.setdefault((i + 1, j), []).append((nm, 1.0))
    for i in range(1, N + 1):  # no verticals on the clamped edge: clamped at both ends and
        for j in range(N):       # inextensible, they would make the constraints redundant
            nm = f"v{i}_{j}"
            els.append(Element(nm, a, "p", law, start=(i * a, j * a), angle=1.5707963267948966, weight=weight))
            at.setdefault((i, j), []).append((nm, 0.0))
            at.setdefault((i, j + 1), []).append((nm, 1.0))
    joints = [Joint(f"n{i}_{j}", "rigid", mem) for (i, j), mem in at.items() if len(mem) > 1]
    supports = [Support(f"c{j}", "clamped", f"h0_{j}", 0.0, (0.0, j * a), 0.0) for j in range(N + 1)]
    return Scene(els, [Supply("p", 0.0)], joints=joints, supports=supports)


def bench_richardson_jit(n, repeats):
    """Richardson pair (n, 2n segments, ``richardson_pair``) with both solves and the
    extrapolated amplitude in one ``jax.jit``: the cheapest way to call the accuracy knob. The
    coarse solve starts from the rough guess shared by every solver, the fine one from the
    coarse equilibrium (``richardson_pair``'s default, ``richardson.prolong``)."""
    from jaxdeploy.rods.core.richardson import richardson_pair
    from jaxdeploy.rods.scenes import pinned_elastica
    from jaxdeploy.rods.scenes.elastica import chord_amplitude

    mc, gc = pinned_elastica(n, force=FORCE, length=L, stiffness=B)
    mf, gf = pinned_elastica(2 * n, force=FORCE, length=L, stiffness=B)

    @jax.jit
    def pair(mc, mf, gc):
        r = richardson_pair(lambda m, eq: chord_amplitude(eq.nodes[0]), mc, mf, gc, stability=False)
        return r.value, r.converged

    (a, ok), _ = first_call(lambda: pair(mc, mf, gc))
    t_med, t_min = timed(lambda: pair(mc, mf, gc), repeats)
    return dict(n=n, err=float(a) - AMP, converged=bool(ok), warm=t_med, warm_min=t_min)


def bench_scaling_rod(n, kind, repeats):
    """Warm public call of the pinned elastica with ``linear_solver=kind``."""
    from jaxdeploy.rods.scenes import pinned_elastica
    from jaxdeploy.rods.scenes.elastica import chord_amplitude
    from jaxdeploy.rods.planar.solve import solve

    model, guess = pinned_elastica(n, force=FORCE, length=L, stiffness=B)

    def run():  # the public call alone; the amplitude is read afterwards (eager ops cost ~0.1 ms)
        return solve(model, guess, stability=False, linear_solver=kind)

    eq, t_first = first_call(run)
    t_med, t_min = timed(run, repeats)
    amp = chord_amplitude(eq.nodes[0])
    return dict(n=n, n_y=model.n_y, err=float(amp) - AMP, converged=bool(eq.converged), iters=int(eq.iterations),
                warm=t_med, warm_min=t_min, compile=t_first - t_med)


def bench_stability_cost(n, repeats):
    """Pinned elastica (bent, stable) at ``n`` segments, sparse: warm public call with and
    without the stability verdict and eigenpair."""
    from jaxdeploy.rods.scenes import pinned_elastica
    from jaxdeploy.rods.planar.solve import solve

    model, guess = pinned_elastica(n, force=FORCE, length=L, stiffness=B)
    out = dict(n=n, n_q=model.n_q)
    for stab in (False, True):
        def run():
            return solve(model, guess, stability=stab, linear_solver="sparse")

        eq, _ = first_call(run)
        out["stab" if stab else "plain"] = timed(run, repeats)[1]
        if stab:
            out.update(stable=bool(eq.stable), lmin=float(eq.min_eigenvalue))
    return out


def bench_lattice(N, kind, repeats, n_seg=4):
    from jaxdeploy.rods.planar.discrete import assemble
    from jaxdeploy.rods.planar.solve import solve

    t = time.perf_counter()
    model = assemble(lattice_scene(N), n_seg)
    t_asm = time.perf_counter() - t

    def run():
        return solve(model, stability=False, linear_solver=kind)

    c0 = time.process_time()
    eq, t_first = first_call(run)
    cpu_first = time.process_time() - c0
    t_med, t_min = timed(run, repeats)
    return dict(N=N, E=model.n_elements, n_y=model.n_y, converged=bool(eq.converged), iters=int(eq.iterations),
                sag=-float(jnp.min(eq.nodes[..., 1])), warm=t_med, warm_min=t_min, compile=t_first - t_med,
                compile_cpu=cpu_first, assemble=t_asm)


def bench_wing(n, kind, repeats, membrane=True, pressure=1e5):
    """The paper's wing network (``jaxdeploy.rods.scenes.wing``: 8 elements, 3 rigid and 3
    pinned joints, two closed loops, gravity, membrane ties) at ``n`` segments per element:
    warm public call without and with the stability verdict."""
    from jaxdeploy.rods.planar.discrete import assemble
    from jaxdeploy.rods.scenes.wing import wing_scene
    from jaxdeploy.rods.planar.solve import solve

    model = assemble(wing_scene(pressures=pressure, membrane=membrane), n)
    out = dict(n=n, n_y=model.n_y, kind=kind)
    for stab in (False, True):
        def run():
            return solve(model, stability=stab, linear_solver=kind)

        eq, t_first = first_call(run)
        t_med, t_min = timed(run, repeats)
        key = "stab_" if stab else ""
        out.update({f"{key}warm": t_med, f"{key}warm_min": t_min, f"{key}compile": t_first - t_med})
        if stab:
            out.update(stable=bool(eq.stable), lmin=float(eq.min_eigenvalue))
        else:
            out.update(converged=bool(eq.converged), iters=int(eq.iterations), tip=float(eq.nodes[7, -1, 1]))
    return out


def fit_exponent(xs, ts):
    return float(np.polyfit(np.log(np.asarray(xs, float)), np.log(np.asarray(ts, float)), 1)[0])


def scaling_sections(emit, quick, lattice_max, figure_path):
    """Issue 9: dense vs sparse against unknowns, the lattice network, Richardson extrapolation."""
    reps = 3 if quick else 10
    segs = [25, 100, 400, 1600, 6400] if quick else [25, 100, 400, 1600, 6400, 25600, 100000]
    emit("## Scaling: dense vs sparse KKT Newton (pinned elastica, warm public call)")
    emit()
    emit("| segments | unknowns | solver | amplitude error [m] | Newton steps | warm (median) | (min) | compile |")
    emit("|---:|---:|---|---:|---:|---:|---:|---:|")
    res = {"dense": [], "sparse": []}
    for n in segs:
        for kind in ("dense", "sparse"):
            if kind == "dense" and n > 400:
                continue
            r = bench_scaling_rod(n, kind, reps if n <= 6400 else 2)
            res[kind].append(r)
            emit(f"| {n} | {r['n_y']} | {kind} | {r['err']:+.3e} | {r['iters']} | {fmt_t(r['warm'])} | "
                 f"{fmt_t(r['warm_min'])} | {fmt_t(r['compile'])} |")
    emit()
    sp = [r for r in res["sparse"] if r["n_y"] >= 100]
    e_sp = fit_exponent([r["n_y"] for r in sp], [r["warm_min"] for r in sp])
    dn = [r for r in res["dense"] if r["n_y"] >= 100]
    e_dn = fit_exponent([r["n_y"] for r in dn], [r["warm_min"] for r in dn]) if len(dn) > 1 else float("nan")
    emit(f"Fitted exponent (time ~ unknowns^p, fastest warm calls, unknowns >= 100): sparse p = {e_sp:.2f} "
         f"({sp[0]['n_y']} to {sp[-1]['n_y']} unknowns), dense p = {e_dn:.2f} (up to {dn[-1]['n_y'] if dn else 0}).")
    emit()
    # --- stability cost
    emit("## Stability verdict and smallest eigenvalue: cost against the solve (pinned elastica, sparse)")
    emit()
    from jaxdeploy.rods.planar.stability import DENSE_STABILITY_MAX

    emit(f"Above {DENSE_STABILITY_MAX} primal unknowns: inertia of one symmetric sparse factorisation, then "
         "shift-invert Lanczos (full reorthogonalisation) on one sparse LU of the saddle matrix.")
    emit()
    emit("| segments | primal unknowns | solve (min) | solve + stability (min) | ratio | stable | min eigenvalue |")
    emit("|---:|---:|---:|---:|---:|---|---:|")
    stab = []
    for n in ([600, 1600] if quick else [600, 1600, 6400]):
        r = bench_stability_cost(n, reps)
        stab.append(r)
        emit(f"| {n} | {r['n_q']} | {fmt_t(r['plain'])} | {fmt_t(r['stab'])} | {r['stab'] / r['plain']:.2f} | "
             f"{'yes' if r['stable'] else 'no'} | {r['lmin']:.4e} |")
    emit()
    # --- lattice
    emit("## Lattice network: N x N square cells, rigid joints, left edge clamped, gravity (sparse, 4 segments per element)")
    emit()
    emit("| N | elements | unknowns | Newton steps | largest sag [m] | warm (median) | (min) | compile | first call CPU | assemble |")
    emit("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    lat = []
    N = 2
    while N <= lattice_max:
        r = bench_lattice(N, "sparse", 5 if N <= 8 else 3)  # a single call at N >= 16 can catch a 2-3x pause
        lat.append(r)
        emit(f"| {N} | {r['E']} | {r['n_y']} | {r['iters']} | {r['sag']:.4e} | {fmt_t(r['warm'])} | "
             f"{fmt_t(r['warm_min'])} | {fmt_t(r['compile'])} | {fmt_t(r['compile_cpu'])} | {fmt_t(r['assemble'])} |"
             + ("" if r["converged"] else " **not converged**"))
        N *= 2
    e_lat = fit_exponent([r["n_y"] for r in lat[1:]], [r["warm_min"] for r in lat[1:]]) if len(lat) > 2 else float("nan")
    emit()
    emit(f"Fitted exponent (lattice, N >= 4): p = {e_lat:.2f}.")
    emit()
    # --- wing
    emit("## The paper's wing network (Fig. 1 analogue: 8 elements, rigid and pinned joints, two loops, "
         "gravity, membrane ties; P = 1e5 Pa)")
    emit()
    emit("`jaxdeploy.rods.scenes.wing.wing_scene(pressures=1e5, membrane=True)`; warm public call of `solve`, "
         f"without and with the stability verdict (dense eigenpair up to {DENSE_STABILITY_MAX} primal unknowns, "
         "inertia and shift-invert Lanczos above, on the sparse path).")
    emit()
    emit("| segments/element | unknowns | solver | Newton steps | trailing tip y [m] | warm (min) | compile "
         "| with stability (min) | stable | min eigenvalue |")
    emit("|---:|---:|---|---:|---:|---:|---:|---:|---|---:|")
    wing = []
    for n in ([16, 64] if quick else [16, 64, 256]):
        for kind in ("dense", "sparse"):
            if kind == "dense" and n > 64:
                continue
            r = bench_wing(n, kind, reps)
            wing.append(r)
            emit(f"| {n} | {r['n_y']} | {kind} | {r['iters']} | {r['tip']:+.6e} | {fmt_t(r['warm_min'])} | "
                 f"{fmt_t(r['compile'])} | {fmt_t(r['stab_warm_min'])} | {'yes' if r['stable'] else 'no'} | "
                 f"{r['lmin']:.4e} |" + ("" if r["converged"] else " **not converged**"))
    emit()
    # --- Richardson
    emit("## Accuracy knob: Richardson extrapolation across n and 2n segments")
    emit()
    emit("`a_R = (4 a(2n) - a(n)) / 3` (the discretisation error is O(n^-2), docs/theory/rods.md). Time = both "
         "warm solves (sparse path where auto picks it).")
    emit()
    emit("| n | error a(n) [m] | time a(n) | error a(2n) [m] | error a_R [m] | time a_R |")
    emit("|---:|---:|---:|---:|---:|---:|")
    rich = []
    for n in ([10, 20, 50] if quick else [10, 20, 50, 100, 200]):
        a1 = bench_scaling_rod(n, "auto" if n >= 60 else "dense", reps)
        a2 = bench_scaling_rod(2 * n, "auto" if 2 * n >= 60 else "dense", reps)
        ar = (4 * (a2["err"] + AMP) - (a1["err"] + AMP)) / 3 - AMP
        rich.append((n, a1, a2, ar))
        emit(f"| {n} | {a1['err']:+.3e} | {fmt_t(a1['warm_min'])} | {a2['err']:+.3e} | {ar:+.3e} | "
             f"{fmt_t(a1['warm_min'] + a2['warm_min'])} |")
    emit()
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(1, 2, figsize=(10, 4))
        for kind, mk in (("dense", "s-"), ("sparse", "o-")):
            if res[kind]:
                ax[0].loglog([r["n_y"] for r in res[kind]], [r["warm_min"] for r in res[kind]], mk, label=f"rod, {kind}")
        if lat:
            ax[0].loglog([r["n_y"] for r in lat], [r["warm_min"] for r in lat], "^-", label="lattice, sparse")
        ax[0].set_xlabel("unknowns")
        ax[0].set_ylabel("warm solve [s]")
        ax[0].legend()
        ax[0].grid(True, which="both", alpha=0.3)
        ax[1].loglog([r[1]["warm_min"] for r in rich], [abs(r[1]["err"]) for r in rich], "o-", label="discrete, n segments")
        ax[1].loglog([r[1]["warm_min"] + r[2]["warm_min"] for r in rich], [max(abs(r[3]), 1e-16) for r in rich], "s-",
                     label="Richardson (n, 2n)")
        ax[1].set_xlabel("time [s]")
        ax[1].set_ylabel("amplitude error [m]")
        ax[1].legend()
        ax[1].grid(True, which="both", alpha=0.3)
        fig.tight_layout()
        fig.savefig(figure_path, dpi=120)
        emit(f"Figure: `{Path(figure_path).name}` (left: time against unknowns; right: error against time).")
        emit()
    except Exception as err:  # noqa: BLE001
        emit(f"(figure not written: {type(err).__name__}: {err})")
        emit()
    return dict(e_sparse=e_sp, e_dense=e_dn, e_lattice=e_lat, lattice=lat, rich=rich, rod=res, wing=wing, stab=stab)


def error_time_figure(series, path, target):
    """Log-log amplitude error |a - a_exact| (m) against time (s) for every solver of the run
    (``series``: label -> [(time, error)]); True when written."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except Exception:  # noqa: BLE001
        return False
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    for (label, pts), mk in zip(series.items(), ("o-", "s-", "^-", "v-", "*", "D")):
        pts = sorted((t, max(abs(e), 1e-16)) for t, e in pts if t is not None)
        if pts:
            ax.loglog(*zip(*pts), mk, label=label, ms=5)
    ax.axhline(target, color="0.4", ls=":", lw=1)
    ax.set_xlabel("time, fastest warm call [s]")
    ax.set_ylabel("amplitude error [m]")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return True


def fmt_t(t):
    return "n/a" if t is None else (f"{t * 1e3:.3g} ms" if t < 1 else f"{t:.3g} s")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer sweeps and repeats, PyElastica capped at 20 s")
    ap.add_argument("--pe-cap", type=float, default=None, help="PyElastica wall-time cap [s] (default 120, quick 20)")
    ap.add_argument("--pe-vtol", type=float, default=1e-6, help="PyElastica equilibrium speed tolerance [m/s]")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "RESULTS_rods.md"))
    ap.add_argument("--lattice-max", type=int, default=16, help="largest lattice N (powers of 2 from 2)")
    ap.add_argument("--scaling-only", action="store_true", help="only the scaling, lattice and Richardson sections")
    args = ap.parse_args(argv)
    quick = args.quick
    reps = 5 if quick else 50
    cap = args.pe_cap if args.pe_cap is not None else (20.0 if quick else 120.0)
    segs = [10, 50, 100] if quick else [10, 20, 50, 100, 200, 400]
    newton_tols = [1e-4, 1e-8] if quick else [1e-4, 1e-6, 1e-8, 1e-10]
    cont_rtols = [1e-6, 1e-10] if quick else [1e-4, 1e-6, 1e-8, 1e-10, 1e-12]
    bvp_tols = [1e-2, 1e-3, 2e-4, 1e-4, 1e-6] if quick else [1e-2, 1e-3, 5e-4, 2e-4, 1e-4, 1e-5, 1e-6, 1e-8]
    load0 = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    out = []

    def emit(line=""):
        print(line, flush=True)
        out.append(line)

    emit("# Rod solvers: accuracy and time on the post-buckled pinned elastica")
    emit()
    emit(f"Generated by `python benchmarks/bench_rods.py{' --quick' if quick else ''}` on "
         f"{datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M UTC}; {platform.processor() or platform.machine()}, "
         f"{os.cpu_count()} cores (shared: load average {load0:.1f} at start), CPU only; jax {jax.__version__}, "
         "float64. Warm calls timed after one untimed call; compile time = first call minus median warm call.")
    emit()
    emit(f"Scene: L = {L} m, B = {B} N m^2, pinned + roller, end force F = {FORCE:.10g} N "
         f"(= {FORCE / F_EULER:.4f} F_Euler, end slope pi/3); closed-form amplitude a = k L / K(k) = {AMP:.12f} m.")
    emit()

    disc_missing = discrete_available()
    summary = {}
    if disc_missing is None:
        summary["scaling"] = scaling_sections(emit, quick, args.lattice_max, str(Path(args.out).with_name("rods_scaling.png")))
    if args.scaling_only:
        Path(args.out).write_text("\n".join(out) + "\n")
        print(f"wrote {args.out}")
        return
    # --- discrete
    if disc_missing is None:
        emit("## jaxdeploy discrete solver (reduced-coordinate rod, KKT Newton)")
        emit()
        emit("| segments | amplitude error [m] | Newton steps | warm solve (median) | (min) | compile |")
        emit("|---:|---:|---:|---:|---:|---:|")
        rows = {}
        for n in segs:
            r = bench_discrete(n, reps)
            rows[n] = r
            emit(f"| {n} | {r['err']:+.3e} | {r['iters']} | {fmt_t(r['warm'])} | {fmt_t(r['warm_min'])} | "
                 f"{fmt_t(r['compile'])} |")
        emit()
        emit("Newton tolerance (rtol = atol) at 100 segments:")
        emit()
        emit("| Newton tol | amplitude error [m] | Newton steps | warm solve (median) | (min) |")
        emit("|---:|---:|---:|---:|---:|")
        for tol in newton_tols:
            r = bench_discrete(100, reps, rtol=tol, atol=tol)
            emit(f"| {tol:.0e} | {r['err']:+.3e} | {r['iters']} | {fmt_t(r['warm'])} | {fmt_t(r['warm_min'])} |")
        emit()
        d100 = rows[100]
        g = bench_discrete_gradient(d100["model"], d100["guess"], reps)
        emit(f"Gradient d a / d F at 100 segments: {g['grad']:.8e} (central FD {g['fd']:.8e}); jitted value "
             f"{fmt_t(g['value'])}, jitted value-and-gradient {fmt_t(g['value_and_grad'])}: ratio {g['ratio']:.2f} "
             f"(gradient compile {fmt_t(g['compile'])}).")
        emit()
        summary["discrete"] = (d100["err"], d100["warm_min"])
        summary["discrete_jit"] = g["value"]
        summary["grad_ratio"] = g["ratio"]
    else:
        emit(f"## jaxdeploy discrete solver: not available ({disc_missing}); the continuum solver stands in.")
        emit()
    # --- continuum
    emit("## jaxdeploy continuum solver (Dopri8 shooting + Newton)")
    emit()
    emit("| ODE rtol | amplitude error [m] | Newton steps | warm solve (median) | (min) | compile |")
    emit("|---:|---:|---:|---:|---:|---:|")
    crow = {}
    for rt in cont_rtols:
        r = bench_continuum(rt, reps)
        crow[rt] = r
        emit(f"| {rt:.0e} | {r['err']:+.3e} | {r['iters']} | {fmt_t(r['warm'])} | {fmt_t(r['warm_min'])} | "
             f"{fmt_t(r['compile'])} |")
    emit()
    c_ref = crow[1e-6]
    cg = bench_continuum_gradient(c_ref["cfg"], reps)
    emit(f"Continuum gradient (rtol 1e-6): jitted value {fmt_t(cg['value'])}, value-and-gradient "
         f"{fmt_t(cg['value_and_grad'])}: ratio {cg['ratio']:.2f}.")
    emit()
    summary["continuum"] = (c_ref["err"], c_ref["warm_min"])
    if "discrete" not in summary:
        summary["discrete"] = summary["continuum"]
        summary["grad_ratio"] = cg["ratio"]
    # --- solve_bvp
    emit("## scipy.integrate.solve_bvp")
    emit()
    emit("| tol | amplitude error [m] | mesh nodes | time (median) | (min) |")
    emit("|---:|---:|---:|---:|---:|")
    brow = []
    for tol in bvp_tols:
        r = bench_bvp(tol, reps)
        brow.append(r)
        emit(f"| {tol:.0e} | {r['err']:+.3e} | {r['nodes']} | {fmt_t(r['warm'])} | {fmt_t(r['warm_min'])} |")
    emit()
    ref_err, ref_t = summary["discrete"]
    eq_bvp = next((r for r in brow if abs(r["err"]) <= abs(ref_err)), brow[-1])
    # --- the solve_bvp target: amplitude accuracy 1e-5 of L, cheapest configuration of each
    target = 1e-5 * L
    emit(f"### At amplitude accuracy {target:.0e} m (1e-5 of L): the cheapest configuration of each")
    emit()
    emit("jaxdeploy: Richardson pair (n, 2n) with the smallest n that reaches it, both solves and the "
         "extrapolation in one `jax.jit` (`jaxdeploy.rods.core.richardson.richardson_pair`); solve_bvp: the fastest "
         "tolerance above that reaches it. Same run.")
    emit()
    emit("| solver | configuration | amplitude error [m] | time (median) | (min) |")
    emit("|---|---|---:|---:|---:|")
    rj = None
    for n in range(10, 25):
        r = bench_richardson_jit(n, reps)
        if abs(r["err"]) <= target and r["converged"]:
            rj = r
            break
    bt = min((r for r in brow if abs(r["err"]) <= target), key=lambda r: r["warm_min"], default=None)
    if rj is not None:
        emit(f"| jaxdeploy | Richardson n = {rj['n']}, {2 * rj['n']} | {rj['err']:+.3e} | {fmt_t(rj['warm'])} | "
             f"{fmt_t(rj['warm_min'])} |")
    if bt is not None:
        emit(f"| solve_bvp | tol {bt['tol']:.0e}, {bt['nodes']} nodes | {bt['err']:+.3e} | {fmt_t(bt['warm'])} | "
             f"{fmt_t(bt['warm_min'])} |")
    r_bvp5 = bt["warm_min"] / rj["warm_min"] if (rj is not None and bt is not None) else None
    emit()
    if r_bvp5 is not None:
        emit(f"Ratio (fastest calls): solve_bvp / jaxdeploy = {r_bvp5:.3g}.")
        emit()
    # --- PyElastica
    emit("## PyElastica 1.0.0 (damped Cosserat dynamics to rest)")
    emit()
    run_pyelastica(n=10, cap=0.0, check_every=10)  # numba JIT warm-up, not timed
    pe = run_pyelastica(n=100, cap=cap, vtol=args.pe_vtol)
    emit(f"100 elements, r = {pe['r']} m (E A / B = {4 / pe['r'] ** 2:.0e}), dt = {pe['dt']:.3e} s, damping "
         f"{pe['gamma']} 1/s, stopped at max node speed < {args.pe_vtol:g} m/s: {pe['steps']} steps ({pe['sim_time']:.3f} s simulated) in {fmt_t(pe['wall'])}, "
         f"final max speed {pe['vmax']:.2e} m/s, amplitude error {pe['err']:+.3e} m; within 1e-3 after "
         f"{fmt_t(pe['t_1e3'])}." + (f" **Capped at {cap:.0f} s before reaching {args.pe_vtol:g} m/s: the ratio "
                                      "below is a lower bound.**" if pe["capped"] else ""))
    emit()
    # --- summary
    name = "discrete (100 segments)" if disc_missing is None else "continuum (rtol 1e-6)"
    r_pe = pe["wall"] / ref_t
    r_bvp = eq_bvp["warm_min"] / ref_t
    emit("## Summary")
    emit()
    emit("| solver | amplitude error [m] | time (fastest warm call) | time / jaxdeploy discrete |")
    emit("|---|---:|---:|---:|")
    emit(f"| jaxdeploy {name}, warm | {ref_err:+.3e} | {fmt_t(ref_t)} | 1 |")
    if disc_missing is None:
        tj = summary["discrete_jit"]
        emit(f"| jaxdeploy discrete (100 segments) inside a user's `jax.jit` | {ref_err:+.3e} | {fmt_t(tj)} | "
             f"{tj / ref_t:.2f} |")
        ce, ct = summary["continuum"]
        emit(f"| jaxdeploy continuum (rtol 1e-6), warm | {ce:+.3e} | {fmt_t(ct)} | {ct / ref_t:.2f} |")
        ceq = next((r for r in sorted(crow.values(), key=lambda r: -r["rtol"]) if abs(r["err"]) <= abs(ref_err)), None)
        if ceq is not None:
            emit(f"| jaxdeploy continuum (rtol {ceq['rtol']:.0e}, loosest at equal or better accuracy), warm | "
                 f"{ceq['err']:+.3e} | {fmt_t(ceq['warm_min'])} | {ceq['warm_min'] / ref_t:.2f} |")
    emit(f"| solve_bvp tol {eq_bvp['tol']:.0e} (loosest at equal or better accuracy) | {eq_bvp['err']:+.3e} | "
         f"{fmt_t(eq_bvp['warm_min'])} | {r_bvp:.3g} |")
    emit(f"| PyElastica to rest{' (capped)' if pe['capped'] else ''} | {pe['err']:+.3e} | {fmt_t(pe['wall'])} | "
         f"{'>= ' if pe['capped'] else ''}{r_pe:.3g} |")
    emit()
    emit("Times in this summary are the fastest of the warm calls of each public function (the machine is shared "
         "with other jobs, so medians, in the tables above, are noisy); PyElastica is one run after a numba "
         "warm-up, slowed by the same load, so its ratio is indicative only. Gradient: fastest jitted "
         "value-and-gradient over fastest jitted value.")
    emit()
    ge = summary["grad_ratio"]
    emit("| target | measured | met |")
    emit("|---|---:|---|")
    emit(f"| >= 10^4x faster than PyElastica | {'>= ' if pe['capped'] else ''}{r_pe:.3g}x | {'yes' if r_pe >= 1e4 else 'no'} |")
    if r_bvp5 is not None:
        emit(f"| >= 10x faster than solve_bvp at amplitude accuracy 1e-5 of L (cheapest of each) | {r_bvp5:.3g}x | "
             f"{'yes' if r_bvp5 >= 10 else 'no'} |")
    emit(f"| (same, discrete 100 segments against solve_bvp at its accuracy) | {r_bvp:.3g}x | "
         f"{'yes' if r_bvp >= 10 else 'no'} |")
    emit(f"| gradient <= 3 solves | {ge:.2f} | {'yes' if ge <= 3 else 'no'} |")
    tj = summary.get("discrete_jit")
    inside = f" (inside `jax.jit`: {fmt_t(tj)})" if tj is not None else ""
    emit(f"| warm solve <= 5 ms | {fmt_t(ref_t)}{inside} | {'yes' if ref_t <= 5e-3 else 'no'}"
         f"{'' if tj is None or ref_t <= 5e-3 else (' (yes inside jit)' if tj <= 5e-3 else '')} |")
    sc = summary.get("scaling")
    if sc is not None:
        emit(f"| 100 segments: warm public call <= 0.3 ms | {fmt_t(ref_t)} | {'yes' if ref_t <= 3e-4 else 'no'} |")
        if tj is not None:
            emit(f"| 100 segments: inside a user's jit <= 0.1 ms | {fmt_t(tj)} | {'yes' if tj <= 1e-4 else 'no'} |")
        emit(f"| cost exponent <= 1.2, single rod (sparse) | {sc['e_sparse']:.2f} | {'yes' if sc['e_sparse'] <= 1.2 else 'no'} |")
        emit(f"| cost exponent <= 1.2, lattice | {sc['e_lattice']:.2f} | {'yes' if sc['e_lattice'] <= 1.2 else 'no'} |")
        big = sc["lattice"][-1] if sc["lattice"] else None
        if big is not None:
            emit(f"| 32 x 32 lattice: warm <= 2 s, compile <= 30 s | N = {big['N']}: {fmt_t(big['warm_min'])}, compile "
                 f"{fmt_t(big['compile'])} (first call CPU {fmt_t(big['compile_cpu'])}) | "
                 f"{'yes' if big['N'] >= 32 and big['warm_min'] <= 2 and big['compile'] <= 30 else 'no'} |")
        st = [r for r in sc["stab"] if r["n"] == 600]
        if st:
            ratio = st[0]["stab"] / st[0]["plain"]
            emit(f"| stability verdict and eigenvalue <= 2x the solve (600 segments) | {ratio:.2f} | "
                 f"{'yes' if ratio <= 2 else 'no'} |")
    emit()
    series = {"jaxdeploy discrete, n segments": [(r["warm_min"], r["err"]) for r in rows.values()] if disc_missing is None
              else [],
              "jaxdeploy Richardson (n, 2n)": [(r[1]["warm_min"] + r[2]["warm_min"], r[3]) for r in sc["rich"]]
              if sc is not None else [],
              "jaxdeploy continuum, ODE rtol": [(r["warm_min"], r["err"]) for r in crow.values()],
              "scipy solve_bvp, tol": [(r["warm_min"], r["err"]) for r in brow],
              "PyElastica to rest": [(pe["wall"], pe["err"])]}
    if rj is not None:
        series["jaxdeploy Richardson pair in one jit"] = [(rj["warm_min"], rj["err"])]
    fig_path = Path(args.out).with_name("rods_error_time.png")
    if error_time_figure(series, fig_path, target):
        emit(f"Figure: `{fig_path.name}` (amplitude error against the fastest warm call, every solver of this run; "
             f"dotted: the 1e-5 L accuracy of the solve_bvp target).")
        emit()
    load1 = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    emit(f"Load average at the end: {load1:.1f} (on {os.cpu_count()} cores).")
    Path(args.out).write_text("\n".join(out) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
