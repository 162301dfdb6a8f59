"""Subcommands of the bulging layer: ``bulge`` (JSON), ``master-curve`` and ``pv`` (figures)."""

from __future__ import annotations


from jaxdeploy.jsonio import dump_json

_DEFAULT_JM = 97.2


def _tube(args):
    from jaxdeploy.physics.materials import Gent
    from jaxdeploy.physics.tube import Tube

    si = [args.mu, args.thickness, args.radius]
    if any(x is not None for x in si) and not all(x is not None for x in si):
        raise ValueError("--mu, --thickness and --radius must be given together (SI values)")
    if args.mu is None:
        # Dimensionless run: pressures in units of mu H / R; the thin-wall model's results do
        # not depend on R and H otherwise.
        return Tube(radius=1.0, thickness=0.05, material=Gent(1.0, args.jm)), False
    return Tube(radius=args.radius, thickness=args.thickness, material=Gent(args.mu, args.jm)), True


def _add_material(parser):
    parser.add_argument("--jm", type=float, default=_DEFAULT_JM, help="Gent locking parameter Jm (default: latex, 97.2)")
    parser.add_argument("--mu", type=float, default=None, help="shear modulus, Pa (SI output)")
    parser.add_argument("--thickness", type=float, default=None, help="wall thickness H, m (SI output)")
    parser.add_argument("--radius", type=float, default=None, help="mid-surface radius R, m (SI output)")


def _run_bulge(args) -> int:
    from jaxdeploy.physics.bulging import maxwell
    from jaxdeploy.physics.tube import pressure_scale

    tube, si = _tube(args)
    free, shells = maxwell(tube, args.shell_ratio or None, shell_model=args.shell_model)
    scale = float(pressure_scale(tube)) if si else None
    out = {
        "units": "pressures in mu H / R" + ("; *_pa in Pa" if si else ""),
        "jm": args.jm,
        "shell_model": args.shell_model,
        "unconstrained": {
            "lambda_peak": free.lambda_peak,
            "p_peak": free.p_peak,
            "p_prop": free.p_prop,
            "drop": free.drop,
            "lambda_bulge_hoop": free.lambda_bulge_hoop,
            "lambda_bulge_axial": free.lambda_bulge_axial,
            "lambda_unbulged_hoop": free.lambda_unbulged_hoop,
            "regime": free.regime_name(),
            "converged": free.converged,
        },
        "shells": [],
    }
    if si:
        out["unconstrained"]["p_peak_pa"] = float(free.p_peak) * scale
        out["unconstrained"]["p_prop_pa"] = float(free.p_prop) * scale
    if shells is not None:
        names = shells.regime_name()
        for i, x in enumerate(args.shell_ratio):
            item = {
                "shell_ratio": x,
                "p_prop": shells.p_prop[i],
                "drop": shells.drop[i],
                "lambda_bulge_axial": shells.lambda_bulge_axial[i],
                "lambda_bulge_hoop": shells.lambda_bulge_hoop[i],
                "lambda_unbulged_hoop": shells.lambda_unbulged_hoop[i],
                "regime": names[i],
                "converged": shells.converged[i],
            }
            if si:
                item["p_prop_pa"] = float(shells.p_prop[i]) * scale
            out["shells"].append(item)
    if args.json:
        print(dump_json(out))
    else:
        u = out["unconstrained"]
        print(f"free core (Jm = {args.jm:g}): P_m = {float(u['p_peak']):.6g} at l1 = {float(u['lambda_peak']):.6g}, "
              f"P_p = {float(u['p_prop']):.6g}, drop = {float(u['drop']):.4f} [{u['regime']}]")
        if si:
            print(f"  in SI: P_m = {u['p_peak_pa']:.6g} Pa, P_p = {u['p_prop_pa']:.6g} Pa")
        for item in out["shells"]:
            extra = f" ({item['p_prop_pa']:.6g} Pa)" if si else ""
            print(f"  R_s/R = {item['shell_ratio']:g}: P_p = {float(item['p_prop']):.6g}{extra}, "
                  f"drop = {float(item['drop']):.4f} [{item['regime']}]")
    return 0


def _run_master_curve(args) -> int:
    from jaxdeploy.apps.plot.bulging import master_curve_figure

    tube, _ = _tube(args)
    path, _ = master_curve_figure(tube, args.out, n_points=args.points)
    print(f"wrote {path}")
    return 0


def _run_pv(args) -> int:
    from jaxdeploy.apps.plot.bulging import pv_figure

    tube, _ = _tube(args)
    path = pv_figure(tube, args.out, shell_ratio=args.shell_ratio, shell_model=args.shell_model)
    print(f"wrote {path}")
    return 0


def register(sub) -> None:
    from jaxdeploy.physics.bulging import DEFAULT_SHELL_MODEL, SHELL_MODELS

    p = sub.add_parser("bulge", help="peak and propagation pressures, free and in shells")
    _add_material(p)
    p.add_argument("--shell-ratio", type=float, nargs="*", default=[], help="R_s / R values (> 1)")
    p.add_argument("--shell-model", default=DEFAULT_SHELL_MODEL, choices=SHELL_MODELS)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_run_bulge)

    p = sub.add_parser("master-curve", help="figure: pressure drop against R_s/R (Fig. 2c analogue)")
    _add_material(p)
    p.add_argument("--out", default="out/master_curve.png")
    p.add_argument("--points", type=int, default=1000, help="number of shell ratios")
    p.set_defaults(func=_run_master_curve)

    p = sub.add_parser("pv", help="figure: P(v) with and without shell, equal areas (Fig. 2b analogue)")
    _add_material(p)
    p.add_argument("--out", default="out/pv.png")
    p.add_argument("--shell-ratio", type=float, default=9.1 / 3.7)
    p.add_argument("--shell-model", default=DEFAULT_SHELL_MODEL, choices=SHELL_MODELS)
    p.set_defaults(func=_run_pv)


