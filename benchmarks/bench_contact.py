"""Contact's cost against its absence, and its time against the number of elements.

Scenes (``docs/theory/contact.md``):

- the reconfigurable loop (``jaxdeploy.rods.scenes.loop``), ``l_i/l_o = 0.6``, ``B_o/B_i = 1``,
  with and without contact between the elements (contact radius ``0.01 l_o``): one warm solve
  from the converged state perturbed in its angles by 1e-3 rad (the cost of a continuation
  step), dense and sparse linear solvers;
- a comb of ``M`` vertical cantilevers, ``L = 0.1 m``, ``B = 1e-3 N m^2``, clamped on the ground
  at a pitch of ``2.5 r`` (``r = 4 mm``), each pushed sideways at its tip by ``0.2 N`` so that it
  leans onto its neighbour; contact (all pairs declared, the broad phase keeps the
  neighbours) against the same comb without it. Reported: candidates, unknowns, the host broad
  phase (``assemble``), the warm solve from the layout (sparse), and the compile time;
- the loop's whole contact sweep (``loop_sweep(li, 9 ratios 1e-2..1e2, contact_radius=0.01 l_o)``,
  the adaptive homotopy of ``docs/theory/contact.md#the-loop``), cold: CPU seconds with its
  compilations, solves, halvings, candidate rebuilds and the rows converged, stable and uncrossed
  (``--quick``: l_i/l_o = 0.65 at 16 segments; else 0.55, 0.6, 0.65 at 32).

- 3D rods (``jaxdeploy.rods.spatial``, dense and sparse paths): two perpendicular cantilevers ``L = 1 m``,
  ``B = 1 N m^2``, crossing at mid-span with a centre-line gap of ``1e-3 m`` beyond
  ``r_a + r_b`` (``r = 0.01 m``), the upper tip loaded by ``0.05 N`` (five times the load that
  closes the gap; ``tests/test_rods_contact3d.py``), 15 edges each; with the declared contact
  against the same scene without it: one solve from the layout, stability off
  (``--spatial-only`` reruns just this section and rewrites it in the results file).

Times are CPU seconds (``time.process_time``) of the fastest of ``--repeat`` calls on a shared
2-core machine (loaded: ratios within one run are what to read). Run:
``python benchmarks/bench_contact.py [--quick]``; writes ``benchmarks/RESULTS_contact.md``.
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import jax  # noqa: E402

jax.config.update("jax_enable_x64", True)

import jax.numpy as jnp  # noqa: E402

from jaxdeploy.rods.planar.contact import candidates_ok  # noqa: E402
from jaxdeploy.rods.planar.discrete import assemble, with_contact_candidates  # noqa: E402
from jaxdeploy.rods.planar.scene import Contact, Element, PointLoad, Scene, Supply, Support  # noqa: E402
from jaxdeploy.rods.scenes.loop import loop_scene, loop_sweep  # noqa: E402
from jaxdeploy.rods.planar.solve import solve  # noqa: E402
from jaxdeploy.rods.core.stiffness import ConstantStiffness  # noqa: E402

L_O = 0.175


def _best(fn, repeat):
    fn()  # compile / warm
    out = []
    for _ in range(repeat):
        t = time.process_time()
        jax.block_until_ready(fn())
        out.append(time.process_time() - t)
    return min(out)


def _compile_time(fn):
    t = time.process_time()
    jax.block_until_ready(fn())
    return time.process_time() - t


def loop_rows(n, repeat):
    rows = []
    radius = 0.01 * L_O
    _, nodes = loop_sweep(0.6, [1.0], n_segments=n, return_nodes=True)
    free_model = assemble(loop_scene(L_O, 0.6, 1.0), n)
    free_eq = solve(free_model, jnp.asarray(_free_state(n)))
    # contact state: from the contact sweep (its own candidate list, valid at that state)
    from jaxdeploy.rods.scenes import loop as LP

    path = LP._fill_path(np.asarray([1.0, LP._RATIO_START]), 0.5)  # as loop_sweep: from 100 down to 1
    eqs, models, _ = LP._loop_contact_sweep(0.6, path, L_O, n, 1e-3, radius, 0.03 * L_O)
    cmodel, cy = models[-1], eqs[-1].y
    ok = candidates_ok(cmodel, eqs[-1])
    for label, model, y in (("without contact", free_model, free_eq.y), ("with contact", cmodel, cy)):
        y_pert = y.at[: 2 * n].add(1e-3)
        for ls in ("dense", "sparse"):
            comp = _compile_time(lambda: solve(model, y_pert, linear_solver=ls, stability=False).y)
            t = _best(lambda: solve(model, y_pert, linear_solver=ls, stability=False).y, repeat)
            eq = solve(model, y_pert, linear_solver=ls, stability=False)
            rows.append((label, ls, model.n_contacts, model.n_y, int(eq.iterations), bool(eq.converged), t, comp))
    return rows, ok


def sweep_rows(n, lis):
    """The whole contact sweep (``loop_sweep(li, CLI ratios, contact_radius=0.01 l_o)``'s
    homotopy, ``docs/theory/contact.md#the-loop``), cold (compiles included): CPU s, solves,
    halvings, candidate rebuilds, rows converged and not crossed."""
    from jaxdeploy.rods.planar.contact import element_gap
    from jaxdeploy.rods.scenes import loop as LP

    ratios = np.logspace(-2, 2, 9)
    full = LP._fill_path(np.append(LP._fill_path(ratios, 0.5), LP._RATIO_START), 0.5)
    rows = []
    for li in lis:
        t = time.process_time()
        eqs, models, st = LP._loop_contact_sweep(li, full, L_O, n, 1e-3, 0.01 * L_O, 0.03 * L_O)
        t = time.process_time() - t
        good = sum(bool(e.converged) and bool(e.stable) and element_gap(m, e, "inner", "outer") >= -1e-8 * L_O
                   for m, e in zip(models, eqs))
        rows.append((li, n, t, st["solves"], st["halvings"], st["rebuilds"], good, len(eqs)))
        print(rows[-1], flush=True)
    return rows


def _free_state(n):
    from jaxdeploy.rods.scenes.loop import loop_guess

    m = assemble(loop_scene(L_O, 0.6, 1.0), n)
    return solve(m, loop_guess(m)).y


def comb_scene(M, contact, r=4e-3, L=0.1, B=1e-3, F=0.2):
    pitch = 2.5 * r
    els = [Element(f"c{i}", L, "p", ConstantStiffness(B), start=(i * pitch, 0.0), angle=np.pi / 2, radius=r)
           for i in range(M)]
    sup = [Support(f"clamp{i}", "clamped", f"c{i}", 0.0, (i * pitch, 0.0), np.pi / 2) for i in range(M)]
    loads = [PointLoad(f"push{i}", f"c{i}", 1.0, (F, 0.0)) for i in range(M)]
    # the comb is disconnected: join consecutive cantilevers' tips by long slack ties (never taut)
    from jaxdeploy.rods.planar.scene import Tie

    ties = [Tie(f"t{i}", (f"c{i}", 1.0), (f"c{i + 1}", 1.0), 10 * L) for i in range(M - 1)]
    return Scene(elements=els, supplies=[Supply("p", 0.0)], supports=sup, loads=loads, ties=ties,
                 contact=[Contact("touch", "elements")] if contact else [])


def comb_rows(Ms, n, repeat):
    rows = []
    for M in Ms:
        for contact in (False, True):
            sc = comb_scene(M, contact)
            if contact:  # candidates from a leaning shape: every rod rotated by its tip load
                eq_free = solve(assemble(comb_scene(M, False), n), load_steps=4, stability=False)
            t0 = time.process_time()  # assembly and broad phase only (the leaning shape's solve is not timed)
            model = assemble(sc, n)
            if contact:
                model = with_contact_candidates(model, [np.asarray(eq_free.nodes)], 0.5 * 4e-3)
            t_asm = time.process_time() - t0
            fn = lambda: solve(model, load_steps=4, stability=False, linear_solver="sparse").y  # noqa: E731
            comp = _compile_time(fn)
            t = _best(fn, repeat)
            eq = solve(model, load_steps=4, stability=False, linear_solver="sparse")
            rows.append((M, "with" if contact else "without", model.n_contacts, model.n_y, bool(eq.converged),
                         t_asm, t, comp))
            print(rows[-1], flush=True)
    return rows


def crossing_scene3d(contact, F=0.05, r=0.01, gap=1e-3, k=5):
    from jaxdeploy.rods.spatial.scene import Element, PointLoad, Scene3D, Supply, Support

    xs = np.linspace(0.0, 1.0, k + 1)
    U = np.stack([xs, 0 * xs, 0 * xs + 2 * r + gap], 1)
    D = np.stack([0 * xs + 0.5, xs - 0.5, 0 * xs], 1)
    return Scene3D([Element("upper", U, "p", ConstantStiffness(1.0), radius=r),
                    Element("lower", D, "p", ConstantStiffness(1.0), radius=r)], [Supply("p", 0.0)], [],
                   [Support("cu", "clamped", "upper", 0, U[0], tangent=(1, 0, 0)),
                    Support("cd", "clamped", "lower", 0, D[0], tangent=(0, 1, 0))],
                   [PointLoad("F", "upper", k, (0, 0, -F))], [Contact("touch", "elements")] if contact else [])


def spatial_rows(repeat, segments=3):
    from jaxdeploy.rods.spatial.scene import assemble
    from jaxdeploy.rods.spatial import contact_report3, solve

    rows = []
    for ls in ("dense", "sparse"):
        for contact in (False, True):
            m = assemble(crossing_scene3d(contact), segments)
            fn = lambda: solve(m, linear_solver=ls).x  # noqa: E731
            comp = _compile_time(fn)
            t = _best(fn, repeat)
            eq = solve(m, linear_solver=ls)
            force = contact_report3(m, eq)["total_force_n"] if contact else 0.0
            rows.append((ls, "with" if contact else "without", m.n_contacts, m.n_x + m.n_constraints + m.n_contacts,
                         int(eq.iterations), bool(eq.converged), force, t, comp))
            print(rows[-1], flush=True)
    return rows


def spatial_lines(rows, segments=3):
    lines = [f"## 3D rods: two crossing cantilevers, {5 * segments} edges each: contact against none", "",
             "(one solve from the layout; the contact force's closed form is 0.0505 N, "
             "the discretisation's O(h^2) apart)", "",
             "| linear solver | contact | candidates | unknowns | Newton steps | converged | contact force | solve "
             "| compile |",
             "|---|---|---:|---:|---:|---|---:|---:|---:|"]
    for ls, c, nc, ny, it, conv, f, t, comp in rows:
        lines.append(f"| {ls} | {c} | {nc} | {ny} | {it} | {conv} | {f:.4g} N | {t * 1e3:.3g} ms | {comp:.3g} s |")
    return lines


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--spatial-only", action="store_true")
    args = ap.parse_args()
    out = ROOT / "benchmarks" / "RESULTS_contact.md"
    if args.spatial_only:
        load = os.getloadavg()[0]
        head = out.read_text().split("\n## 3D rods")[0].rstrip("\n") if out.exists() else "# Contact"
        lines = [head, "", *spatial_lines(spatial_rows(args.repeat)), "",
                 f"(3D section: `python benchmarks/bench_contact.py --spatial-only` on "
                 f"{datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC, "
                 f"load average {load:.1f} at start.)"]
        out.write_text("\n".join(lines) + "\n")
        print("\n".join(lines))
        return
    n = 16 if args.quick else 32
    Ms = [2, 4, 8] if args.quick else [2, 4, 8, 16, 32]
    load = os.getloadavg()[0]
    lr, ok = loop_rows(n, args.repeat)
    cr = comb_rows(Ms, 8, args.repeat)
    sr = sweep_rows(n, [0.65] if args.quick else [0.55, 0.6, 0.65])
    lines = [
        "# Contact: cost against its absence, and time against the number of elements",
        "",
        f"Generated by `python benchmarks/bench_contact.py{' --quick' if args.quick else ''}` on "
        f"{datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC; {platform.machine()}, "
        f"{os.cpu_count()} cores (shared: load average {load:.1f} at start), CPU only; jax {jax.__version__}, "
        "float64. CPU seconds (process_time), fastest of the repeats; compile = first call. Scenes and method: "
        "the script's docstring.",
        "",
        f"## Loop, l_i/l_o = 0.6, B_o/B_i = 1, {n} segments per element: one warm solve from a perturbed state",
        "",
        f"(contact candidate list valid at the state: {ok})",
        "",
        "| scene | linear solver | candidates | unknowns | Newton steps | converged | warm solve | compile |",
        "|---|---|---:|---:|---:|---|---:|---:|",
    ]
    for label, ls, nc, ny, it, conv, t, comp in lr:
        lines.append(f"| {label} | {ls} | {nc} | {ny} | {it} | {conv} | {t * 1e3:.3g} ms | {comp:.3g} s |")
    lines += [
        "",
        "## Comb of M leaning cantilevers, 8 segments each (sparse): contact against none",
        "",
        "| M | contact | candidates | unknowns | converged | assemble (broad phase) | warm solve | compile |",
        "|---:|---|---:|---:|---|---:|---:|---:|",
    ]
    for M, c, nc, ny, conv, ta, t, comp in cr:
        lines.append(f"| {M} | {c} | {nc} | {ny} | {conv} | {ta * 1e3:.3g} ms | {t * 1e3:.3g} ms | {comp:.3g} s |")
    with_c = [(r[0], r[6]) for r in cr if r[1] == "with"]
    if len(with_c) >= 3:
        Mv, tv = np.log([m for m, _ in with_c]), np.log([t for _, t in with_c])
        p = np.polyfit(Mv[1:], tv[1:], 1)[0]
        lines += ["", f"Fitted exponent of the warm solve with contact, time ~ M^p (M >= {with_c[1][0]}): p = {p:.2f}."]
    lines += [
        "",
        f"## Loop sweep with contact ({n} segments, the CLI's 9 ratios 1e-2..1e2, radius 0.01 l_o): the adaptive homotopy, cold",
        "",
        "| l_i/l_o | segments | CPU (compiles included) | solves | halvings | candidate rebuilds | good rows / frames |",
        "|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for li, nn, t, ns, nh, nr, good, tot in sr:
        lines.append(f"| {li} | {nn} | {t:.3g} s | {ns} | {nh} | {nr} | {good} / {tot} |")
    lines += ["", *spatial_lines(spatial_rows(args.repeat))]
    out = ROOT / "benchmarks" / "RESULTS_contact.md"
    out.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
