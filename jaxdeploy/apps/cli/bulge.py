"""Subcommands of the bulging layer: ``bulge`` (JSON), ``master-curve`` and ``pv`` (figures)."""

from __future__ import annotations


from jaxdeploy.jsonio import dump_json, with_schema

__all__ = ["register"]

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


_FREE_FIELDS = ("lambda_peak", "p_peak", "p_prop", "drop", "lambda_bulge_hoop", "lambda_bulge_axial",
                "lambda_unbulged_hoop")
_SHELL_FIELDS = ("p_prop", "drop", "lambda_bulge_axial", "lambda_bulge_hoop", "lambda_unbulged_hoop")


def _bulge_kernel(mu, jm, radius, thickness, shell_ratios, shell_model):
    """Free and shelled constructions of a Gent tube as a dict of arrays (the exported kernel)."""
    from jaxdeploy.physics.bulging import maxwell
    from jaxdeploy.physics.materials import Gent
    from jaxdeploy.physics.tube import Tube

    tube = Tube(radius=radius, thickness=thickness, material=Gent(mu, jm))
    free, shells = maxwell(tube, shell_ratios if shell_ratios.size else None, shell_model=shell_model)
    out = {f"free/{k}": getattr(free, k) for k in _FREE_FIELDS + ("regime",)}
    out["free/converged"] = free.converged
    if shells is not None:
        out.update({f"shells/{k}": getattr(shells, k) for k in _SHELL_FIELDS + ("regime",)})
        out["shells/converged"] = shells.converged
    return out


def _run_bulge(args) -> int:
    import functools

    import numpy as np

    from jaxdeploy.apps.cli import _aot
    from jaxdeploy.physics.bulging import DEFAULT_SHELL_MODEL, REGIMES, check_inputs
    from jaxdeploy.physics.tube import pressure_scale

    tube, si = _tube(args)
    shell_model = args.shell_model or DEFAULT_SHELL_MODEL
    ratios = check_inputs(tube, args.shell_ratio or None, shell_model)
    ratios = np.zeros((0,)) if ratios is None else np.asarray(ratios)
    mat = tube.material
    r = _aot.run(f"bulge-{shell_model}", functools.partial(_bulge_kernel, shell_model=shell_model),
                 mat.mu, mat.jm, tube.radius, tube.thickness, ratios)
    r = {k: np.asarray(v) for k, v in r.items()}
    scale = float(pressure_scale(tube)) if si else None
    out = {
        "units": "pressures in mu H / R" + ("; *_pa in Pa" if si else ""),
        "jm": args.jm,
        "shell_model": shell_model,
        "unconstrained": {**{k: r[f"free/{k}"] for k in _FREE_FIELDS},
                          "regime": REGIMES[int(r["free/regime"])], "converged": r["free/converged"]},
        "shells": [],
    }
    if si:
        out["unconstrained"]["p_peak_pa"] = float(r["free/p_peak"]) * scale
        out["unconstrained"]["p_prop_pa"] = float(r["free/p_prop"]) * scale
    for i, x in enumerate(args.shell_ratio):
        item = {"shell_ratio": x, **{k: r[f"shells/{k}"][i] for k in _SHELL_FIELDS},
                "regime": REGIMES[int(r["shells/regime"][i])], "converged": r["shells/converged"][i]}
        if si:
            item["p_prop_pa"] = float(r["shells/p_prop"][i]) * scale
        out["shells"].append(item)
    if args.json:
        print(dump_json(with_schema("bulge", out)))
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
    from jaxdeploy.physics.bulging import DEFAULT_SHELL_MODEL, check_inputs

    check_inputs(tube, [args.shell_ratio], args.shell_model or DEFAULT_SHELL_MODEL)  # refuse before computing
    path = pv_figure(tube, args.out, shell_ratio=args.shell_ratio, shell_model=args.shell_model or DEFAULT_SHELL_MODEL)
    print(f"wrote {path}")
    return 0


def register(sub) -> None:
    # No library import here: building the parser must stay cheap. The shell model is checked
    # by the library (a ValueError naming the allowed readings, exit 2).
    p = sub.add_parser("bulge", help="peak and propagation pressures, free and in shells")
    _add_material(p)
    p.add_argument("--shell-ratio", type=float, nargs="*", default=[], help="R_s / R values (> 1)")
    p.add_argument("--shell-model", default=None, help="'sliding' (default) or 'wall'")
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
    p.add_argument("--shell-model", default=None, help="'sliding' (default) or 'wall'")
    p.set_defaults(func=_run_pv)


