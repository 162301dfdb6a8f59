"""Fig. 4a-b: the Chebyshev net of a hemisphere, its flat pattern and the deployed gridshell.

The net comes from the compass method (``docs/theory/gridshells.md#chebyshev-nets``) and is
checked against its defining identities: every edge of length ``a``, Hazzidakis' formula cell
by cell, and the flat pattern's half-extent ``pi R / 2`` along the generators. The gridshell is
the 3D rod network built on the net (scissor joints, ends pinned on the equator) and solved;
its deviation from the hemisphere is reported (``docs/theory/gridshells.md#gridshells``).
"""

from __future__ import annotations

import numpy as np

from jaxdeploy.apps.reproduce._common import Context, SectionOutput, check, save_with, write_csv

__all__ = ["RADIUS", "fig4"]

_NET = "Chebyshev nets (Baek et al., PNAS 115, 75, 2018; docs/theory/gridshells.md)"
RADIUS = 0.25  # m, the hemisphere of Fig. 4a-b


def fig4(ctx: Context) -> SectionOutput:
    from jaxdeploy.apps.examples.gridshell import run_gridshell
    from jaxdeploy.apps.plot.gridshell import plot_crossing_angles, plot_deployed, plot_flat_pattern
    from jaxdeploy.rods.gridshell.nets import cell_angle_defects, cell_curvature, hemisphere

    out = SectionOutput()
    cells = ctx.pick(3, 6)
    net, shell, eq, summary = run_gridshell("hemisphere", RADIUS, cells, stability=True)
    n, d = summary["net"], summary["deployed"]
    a = n["step"]
    edge_err = float(np.max(np.abs(np.asarray(net.edge_length) - a)) / a)
    out.rows.append(check(f"Chebyshev net of the hemisphere (N = {cells}): every edge has length a", _NET,
                          f"max |edge - a| / a = {edge_err:.1e}", edge_err < 1e-12, "< 1e-12"))
    k_area = np.asarray(cell_curvature(net, hemisphere(RADIUS)))
    defects = np.asarray(cell_angle_defects(net))
    haz = float(np.max(np.abs(k_area - defects)))
    out.rows.append(check("Hazzidakis' formula per cell: the curvature a cell encloses equals its angle defect",
                          "Hazzidakis (1879); docs/theory/gridshells.md", f"max |int K dA - defect| = {haz:.1e} rad "
                          f"({len(defects)} cells, largest defect {np.max(np.abs(defects)):.3f} rad)",
                          haz < 1e-2, "< 1e-2 rad (the quadrature of K)"))
    extent = n["axis_half_extent"] / (np.pi * RADIUS / 2)
    out.rows.append(check("flat pattern: half-extent pi R / 2 along the generators (a rounded diamond)", _NET,
                          f"{n['axis_half_extent']:.4f} m = {extent:.4f} pi R / 2", abs(extent - 1) < a / RADIUS,
                          "within one step a"))
    rms = d["rms_distance"] / RADIUS
    out.rows.append(check(f"deployed gridshell (N = {cells}) is converged, stable and close to the hemisphere",
                          "Jones et al. 2023, Fig. 4", f"converged {d['converged']}, stable {d['stable']}, RMS "
                          f"distance {rms:.2%} of R, apex {d['apex_height'] / RADIUS:.3f} R, crossing angles within "
                          f"{d['max_crossing_angle_error_deg']:.1f} deg of the net's",
                          d["converged"] and d["stable"] and rms < 0.02 and d["max_crossing_angle_error_deg"] < 6.0,
                          "RMS < 2 % of R, angles within 6 deg",
                          explanation="the Chebyshev net is the leading-order shape; bending moves the dome by a "
                                      "fraction of a percent of R"))
    save_with(plot_flat_pattern, ctx, "fig4a_flat_pattern", out, "Fig. 4a analogue: flat pattern of the hemisphere's "
              f"Chebyshev net (N = {cells}), element lengths.", net)
    save_with(plot_deployed, ctx, "fig4b_deployed", out, "Fig. 4b analogue: the deployed gridshell over the target "
              "hemisphere.", shell, eq, net)
    save_with(plot_crossing_angles, ctx, "fig4_crossing_angles", out, "Crossing angles on the net.", net)
    pts = np.asarray(net.points)
    write_csv(ctx, "fig4_net", {"x": pts[:, 0], "y": pts[:, 1], "z": pts[:, 2],
                                "flat_x": np.asarray(net.flat)[:, 0], "flat_y": np.asarray(net.flat)[:, 1],
                                "crossing_angle_rad": np.asarray(net.crossing_angle)}, out)
    out.text = (f"Net: {n['n_rods']} rods, {n['n_joints']} joints, {n['n_elements']} elements, step {a * 1e3:.2f} mm; "
                f"deployed solve {d['solve_seconds']:.2f} s warm ({d['unknowns']} unknowns, dense linear algebra).")
    return out
