"""Subcommands of the rod layer: ``three-point``, ``loop``, ``wing`` and ``rod-scene`` (JSON and figures;
``rod-scene`` reads planar and 3D scene files, told apart by their content: :func:`is_spatial_scene`)."""

from __future__ import annotations

import os

from jaxdeploy.apps.examples.beams import run_three_point, run_wing
from jaxdeploy.jsonio import dump_json, with_schema

__all__ = ["LOOP_CONTACT_RADIUS_OVER_LO", "is_spatial_scene", "register"]

#: ``loop --contact`` default contact radius over ``l_o`` (docs/theory/contact.md#the-loop: the
#: paper's ``R_s = 9.1 mm`` is half the loop's height at ``l_o = 17.5 cm``, beyond a slender rod).
LOOP_CONTACT_RADIUS_OVER_LO = 0.01


def _three_point(args) -> int:
    curves, fit = run_three_point(args.pressure, args.span, args.max_deflection, args.n_forces, args.n_segments)
    out = {
        "span_m": args.span,
        "fit": {"offset_Nm2": float(fit.law.offset), "offset_std": fit.offset_std,
                "slope_Nm2_per_Pa": float(fit.law.slope), "slope_std": fit.slope_std},
        "curves": [{"pressure_pa": P, "force_n": F, "deflection_m": d, "converged": ok, "B_fit_Nm2": float(B)}
                   for (P, F, d, ok), B in zip(curves, fit.stiffness)],
    }
    if not args.no_plot:
        from jaxdeploy.apps.plot.rods import plot_three_point

        out["figure"] = str(plot_three_point(curves, fit, args.span, os.path.join(args.out, "three_point_bending.png")))
    if args.json:
        print(dump_json(with_schema("three-point", out)))
    else:
        print(f"B_eq(P) = {float(fit.law.offset):.4g} (+-{fit.offset_std:.2g}) + "
              f"{float(fit.law.slope):.4g} (+-{fit.slope_std:.2g}) P   [N m^2, Pa]")
        if "figure" in out:
            print(f"figure: {out['figure']}")
    return 0 if all(c[3].all() for c in curves) else 1


def _loop(args) -> int:
    import numpy as np

    from jaxdeploy.rods.scenes.loop import loop_sweep

    ratios = args.stiffness_ratio or list(np.logspace(-2, 2, 9))
    radius = None
    if args.contact:
        radius = args.contact_radius if args.contact_radius is not None else LOOP_CONTACT_RADIUS_OVER_LO * args.l_o
    elif args.contact_radius is not None:
        raise ValueError("--contact-radius needs --contact")
    rows = loop_sweep(args.li_over_lo, ratios, l_o=args.l_o, n_segments=args.n_segments, contact_radius=radius)
    if args.plot:
        from jaxdeploy.apps.plot.rods import plot_loop

        path = plot_loop({args.li_over_lo: rows}, os.path.join(args.out, f"loop_li{args.li_over_lo:g}.png"))
        if not args.json:
            print(f"figure: {path}")
    if args.json:
        print(dump_json(with_schema("loop", rows)))
    else:
        for r in rows:
            extra = (f"  gap/l_o = {r['min_gap_over_lo']:.3g}  in_contact={r['in_contact']}  crossed={r['crossed']}"
                     if "min_gap_over_lo" in r else "")
            print(f"B_o/B_i = {r['stiffness_ratio']:10.4g}  a/l_o = {r['amplitude_over_lo']:.5f}  "
                  f"chord/l_o = {r['chord_over_lo']:.5f}  converged={r['converged']}  stable={r['stable']}{extra}")
    return 0 if all(r["converged"] for r in rows) else 1


def _wing(args) -> int:
    nodes, ok, stable = run_wing(args.pressure, args.n_segments, args.membrane)
    out = [{"pressure_pa": float(P), "converged": bool(c), "stable": bool(s),
            "spar_tip_m": n[2, -1], "trailing_tip_m": n[7, -1]} for P, n, c, s in zip(args.pressure, nodes, ok, stable)]
    if not args.no_plot:
        from jaxdeploy.apps.plot.rods import plot_shapes

        path = plot_shapes(list(nodes), [f"P = {P / 1e3:g} kPa" for P in args.pressure],
                           os.path.join(args.out, "wing_network.png"), "wing network deployed at increasing pressure")
    if args.json:
        print(dump_json(with_schema("wing", out)))
    else:
        for r in out:
            print(f"P = {r['pressure_pa']:9.4g} Pa  spar tip = ({r['spar_tip_m'][0]:.4f}, {r['spar_tip_m'][1]:.4f}) m  "
                  f"converged={r['converged']}  stable={r['stable']}")
        if not args.no_plot:
            print(f"figure: {path}")
    return 0 if ok.all() else 1


def is_spatial_scene(d) -> bool:
    """A scene JSON object describes a 3D scene: an element carries layout ``points`` or a
    ``normal`` (the planar elements have ``start``/``angle`` instead)."""
    els = d.get("elements") if isinstance(d, dict) else None
    return isinstance(els, list) and any(isinstance(e, dict) and ("points" in e or "normal" in e) for e in els)


def _scene(args) -> int:
    from jaxdeploy.jsonio import read_json

    data = read_json(args.file, "scene file")
    if is_spatial_scene(data):
        return _scene3d(args, data)
    import numpy as np

    from jaxdeploy.rods.api import assemble, solve
    from jaxdeploy.rods.planar.scene import Scene

    scene = Scene.from_dict(data)
    model = assemble(scene, args.n_segments)
    eq = solve(model, load_steps=args.load_steps)
    nodes = np.asarray(eq.nodes)
    out = _report(eq, model, [(n, nodes[i]) for i, n in enumerate(scene.element_names)])
    if "contact" in model.effects:  # declared only: a scene without contact keeps its JSON shape
        from jaxdeploy.rods.planar.contact import contact_report
        from jaxdeploy.rods.planar.discrete import scales

        rep = contact_report(model, eq)
        L_ref, B_ref = (float(v) for v in scales(model))
        tiny = 1e-9 * B_ref / L_ref**2  # the smoothed complementarity's floor on inactive forces
        _contact_keys(out, rep, tiny)
    if not args.no_plot:
        from jaxdeploy.apps.plot.rods import plot_shapes

        out["figure"] = str(plot_shapes([nodes], [args.file], os.path.join(args.out, "scene.png"), args.file))
    return _print_scene(args, out)


def _scene3d(args, data) -> int:
    """``rod-scene`` of a 3D scene file: the planar report's keys (``elements[].nodes_m`` rows of
    three coordinates), stability from the spatial solve (its sparse path from
    :data:`jaxdeploy.rods.spatial.AUTO_SPARSE_MIN_UNKNOWNS` unknowns on)."""
    import numpy as np

    from jaxdeploy.rods.api import assemble, solve
    from jaxdeploy.rods.spatial.scene import Scene3D

    if args.load_steps != 1:
        raise ValueError(f"--load-steps applies to planar scenes only, got {args.load_steps} for the 3D scene "
                         f"{args.file!r}")
    if isinstance(args.n_segments, bool) or args.n_segments < 1:
        raise ValueError(f"--n-segments must be an integer >= 1, got {args.n_segments}")
    scene = Scene3D.from_dict(data)
    model = assemble(scene, args.n_segments)
    eq = solve(model, stability=True)
    nodes = np.asarray(eq.nodes)
    rod = np.asarray(model.node_rod)
    per = [(e.name, nodes[rod == i]) for i, e in enumerate(scene.elements)]
    out = _report(eq, model, per)
    if model.contact is not None:
        from jaxdeploy.rods.spatial import contact_report3, contact_scales

        rep = contact_report3(model, eq)
        _contact_keys(out, rep, 1e-9 * float(contact_scales(model)[1]))  # the planar floor, in N
    if not args.no_plot:
        from jaxdeploy.apps.plot.rods import plot_shapes

        out["figure"] = str(plot_shapes([el[None, :, :2] for _, el in per], [n for n, _ in per],
                                        os.path.join(args.out, "scene.png"), f"{args.file} (x-y projection)"))
    return _print_scene(args, out)


def _report(eq, model, elements) -> dict:
    """The ``rod-scene`` report's keys, the same for planar and 3D scenes (``residual_norm``: the
    equilibrium's ``residual``, under the key the planar report always had)."""
    return {"converged": bool(eq.converged), "stable": bool(eq.stable), "iterations": int(eq.iterations),
            "residual_norm": float(eq.residual), "min_eigenvalue": float(eq.min_eigenvalue),
            "effects": list(model.effects), "elements": [{"name": n, "nodes_m": x} for n, x in elements]}


def _contact_keys(out, rep, tiny) -> None:
    out["contact"] = {"plane_forces_n": rep["plane_forces_n"], "max_penetration_m": rep["max_penetration_m"],
                      "candidates_ok": rep["candidates_ok"],
                      "touching": [p for p in rep["pairs"] + rep.get("segments", []) + rep["planes"]
                                   if p["force_n"] > tiny]}
    out["converged"] = out["converged"] and rep["candidates_ok"]


def _print_scene(args, out) -> int:
    if args.json:
        print(dump_json(with_schema("rod-scene", out)))
    else:
        print(f"converged={out['converged']} stable={out['stable']} iterations={out['iterations']} "
              f"residual={out['residual_norm']:.3g} effects={out['effects']}")
        for el in out["elements"]:
            end = ", ".join(f"{v:.6g}" for v in el["nodes_m"][-1])
            print(f"  {el['name']}: end at ({end}) m")
    return 0 if out["converged"] else 1


def _positive_float(text):
    value = float(text)
    if not (value > 0 and value < float("inf")):
        raise ValueError(f"value must be finite and > 0, got {value}")
    return value


def register(subparsers) -> None:
    p = subparsers.add_parser("three-point", help="three-point bending of one element: F(delta) and B_eq(P) fit")
    p.add_argument("--pressure", type=float, nargs="+", default=[2e4, 5e4, 1e5, 1.5e5], help="pressures, Pa")
    p.add_argument("--span", type=float, default=0.14, help="distance between the supports, m (beam 0.175 m)")
    p.add_argument("--max-deflection", type=float, default=0.12, help="largest delta/L (linear-law estimate)")
    p.add_argument("--n-forces", type=int, default=24, help="force steps per curve")
    p.add_argument("--n-segments", type=int, default=32, help="segments per element (error ~ n^-2)")
    p.add_argument("--out", default="out", help="figure folder (default ./out/)")
    p.add_argument("--no-plot", action="store_true", help="skip the figure")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=_three_point)

    p = subparsers.add_parser("loop", help="two-element loop reconfiguration: inner amplitude vs B_o/B_i")
    p.add_argument("--li-over-lo", type=float, required=True, help="inner/outer length ratio in (0, 1)")
    p.add_argument("--stiffness-ratio", type=_positive_float, nargs="+", default=None,
                   help="B_o/B_i values (default: 9 values over 1e-2..1e2)")
    p.add_argument("--l-o", type=float, default=0.175, help="outer length, m")
    p.add_argument("--n-segments", type=int, default=32, help="segments per element (even)")
    p.add_argument("--contact", action="store_true",
                   help="elements touch instead of crossing (rows gain min_gap_over_lo, in_contact, contact_force_n, crossed)")
    p.add_argument("--contact-radius", type=_positive_float, default=None,
                   help="tube (shell) radius for --contact, m (default 0.01 l_o)")
    p.add_argument("--plot", action="store_true", help="also write a figure to --out")
    p.add_argument("--out", default="out", help="figure folder (default ./out/)")
    p.add_argument("--json", action="store_true", help="print JSON: {schema, rows: [one object per stiffness ratio]}")
    p.set_defaults(func=_loop)

    p = subparsers.add_parser("rod-scene", help="solve a JSON rod scene, planar or 3D (see Scene.save, Scene3D.save)")
    p.add_argument("file", help="scene JSON file")
    p.add_argument("--n-segments", type=int, default=32,
                   help="segments per element (per sub-element of a 3D element; error ~ n^-2)")
    p.add_argument("--load-steps", type=int, default=1, help="ramp the loads in this many steps (large deflection)")
    p.add_argument("--out", default="out", help="figure folder (default ./out/)")
    p.add_argument("--no-plot", action="store_true", help="skip the figure")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=_scene)

    p = subparsers.add_parser("wing", help="winglike vein network deployed at increasing pressure")
    p.add_argument("--pressure", type=float, nargs="+", default=[1e4, 2e4, 5e4, 1e5], help="pressures, Pa")
    p.add_argument("--n-segments", type=int, default=16, help="segments per element")
    p.add_argument("--membrane", action="store_true", help="add the tension-only membrane ties")
    p.add_argument("--out", default="out", help="figure folder (default ./out/)")
    p.add_argument("--no-plot", action="store_true", help="skip the figure")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=_wing)
