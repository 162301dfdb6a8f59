"""Subcommand ``deploy``: the inflation sequence of a network of the paper's tubes (Fig. 2d).

``jaxdeploy deploy --tubes N [--shell-ratio X] [--fluctuation F] [--seed S] [--steps K] --json
[--out FILE.png]``: ``N`` latex tubes (``R = 3.7 mm``, ``L = 10 cm``, ``H = 1 mm``,
``mu = 0.54 MPa``) on one supply; with ``--shell-ratio`` each in a shell ``R_s = X R``,
``L_s = 17.5 cm``; ``F``: plateau fluctuation (fraction of ``P_p``). Injection runs to 1.02
times the volume at which the shelled network (``R_s = X R``, or 9.1 mm when no ratio is
given) is fully deployed. The figure (``--out``) sets the requested network beside its companion
(bare beside core-shell, same fluctuation and seed), as the paper's Fig. 2d does.
"""

from __future__ import annotations

from jaxdeploy.jsonio import dump_json, with_schema

__all__ = ["register"]


def _run(args) -> int:
    import numpy as np

    from jaxdeploy.physics.inflation import deployment_model, full_deployment_volume, linear_injection, simulate, summary
    from jaxdeploy.physics.inflation.paper import RADIUS, SHELL_RADIUS, paper_network

    if not (isinstance(args.tubes, int) and args.tubes >= 1):
        raise ValueError(f"--tubes must be an integer >= 1 (at least one tube), got {args.tubes}")
    if args.fluctuation < 0 or not np.isfinite(args.fluctuation):
        raise ValueError(f"--fluctuation must be finite and >= 0, got {args.fluctuation}; allowed range [0, 10]")
    if args.steps < 10:
        raise ValueError(f"--steps must be >= 10, got {args.steps}")
    ratio = args.shell_ratio
    network = paper_network(args.tubes, ratio, args.fluctuation, args.seed)
    model = deployment_model(network)
    ref_ratio = ratio if ratio is not None else SHELL_RADIUS / RADIUS
    ref = model if ratio is not None else deployment_model(paper_network(args.tubes, ref_ratio, 0.0))
    v_end = 1.02 * float(full_deployment_volume(ref)[0])
    seq = simulate(model, linear_injection(v_end, args.steps), record=args.out is not None)
    out = summary(seq)
    out.update(
        tubes=args.tubes,
        shell_ratio=ratio,
        fluctuation=args.fluctuation,
        seed=args.seed,
        steps=args.steps,
        injected_volume=v_end,
        peak_pressure_pa=float(np.asarray(model.peak_pressure_pa())[0]),
        propagation_pressure_pa=float(np.asarray(model.propagation_pressure_pa())[0]),
        units="volumes m^3, lengths m, pressures Pa",
    )
    if args.out:
        from jaxdeploy.apps.plot.inflation import deployment_figure

        # The paper's Fig. 2d sets the bare and the core-shell network side by side: draw the
        # requested network next to its companion (same tubes, fluctuation and seed; bare if a
        # shell was asked for, shelled at the reference ratio otherwise).
        companion_ratio = None if ratio is not None else ref_ratio
        companion = simulate(deployment_model(paper_network(args.tubes, companion_ratio, args.fluctuation, args.seed)),
                             linear_injection(v_end, args.steps))
        shelled, bare = (seq, companion) if ratio is not None else (companion, seq)
        panels = {f"core-shell, R_s/R = {ref_ratio:.3g}": shelled, "balloon (bare tubes)": bare}
        path, _ = deployment_figure(panels, args.out, title=f"{args.tubes} tubes, F = {args.fluctuation:g}",
                                    side_by_side=True)
        out["figure"] = str(path)
    if args.json:
        print(dump_json(with_schema("deploy", out)))
    else:
        nv = ["never" if x is None else f"{x * 1e6:.3f} mL" for x in out["nucleation_volumes"]]
        print(f"nucleation volumes: {', '.join(nv)}")
        print(f"order: {out['order']}; synchrony: {out['synchrony']:.3f}")
        print(f"final lengths (m): {', '.join(f'{x:.4f}' for x in out['final_lengths'])}")
        print(f"max relative volume error: {out['max_volume_error']:.2e}")
        if args.out:
            print(f"figure: {out['figure']}")
    return 0


def register(subparsers) -> None:
    p = subparsers.add_parser("deploy", help="inflation sequence of a network of tubes on one supply (Fig. 2d)")
    p.add_argument("--tubes", type=int, default=4, help="number of tubes (default 4)")
    p.add_argument("--shell-ratio", type=float, default=None, help="R_s/R of every shell (L_s = 17.5 cm); none: bare tubes")
    p.add_argument("--fluctuation", type=float, default=0.0, help="plateau fluctuation F, fraction of P_p (default 0)")
    p.add_argument("--seed", type=int, default=0, help="seed of the fluctuations (default 0)")
    p.add_argument("--steps", type=int, default=4000, help="volume steps (default 4000)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument("--out", default=None, help="write the Fig. 2d-style figure to this PNG")
    p.set_defaults(func=_run)
