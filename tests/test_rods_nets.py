"""Chebyshev nets by the compass method (``docs/theory/gridshells.md#chebyshev-nets``): edge lengths, symmetry, the
cylinder's exact lattice, Hazzidakis' formula per cell, boundary attachments, bad input."""

import math

import jax.numpy as jnp
import numpy as np
import pytest

from jaxdeploy.rods.gridshell.nets import (
    HeightSurface,
    ParametricSurface,
    cell_angle_defects,
    cell_curvature,
    chebyshev_net,
    cylinder,
    ellipsoid_cap,
    hemisphere,
    paraboloid,
    spherical_cap,
    step_for_cells,
)
from jaxdeploy.rods.gridshell.nets._surfaces import levels

R = 0.25


@pytest.fixture(scope="module")
def nets():
    s = hemisphere(R)
    return {N: chebyshev_net(s, step_for_cells(s, N)) for N in (4, 8)}


def _grid(net):
    return {tuple(int(c) for c in ij): k for k, ij in enumerate(net.index)}


def test_every_edge_has_length_step(nets):
    for net in nets.values():
        assert np.max(np.abs(net.edge_length - net.step)) < 1e-12
        assert np.all(np.isfinite(net.points)) and np.all(np.isfinite(net.attach_point))
    for surf, a in ((paraboloid(0.3, 0.2), 0.05), (ellipsoid_cap((0.3, 0.2, 0.25), 0.2), 0.05),
                    (spherical_cap(1.0, 0.6), 0.15)):
        net = chebyshev_net(surf, a)
        assert np.max(np.abs(net.edge_length - a)) < 1e-12
        # boundary attachments lie on the boundary curve, closer than one step
        assert np.max(np.abs(np.asarray(levels(surf, jnp.asarray(net.attach_uv))))) < 1e-12
        assert np.all((net.attach_length > 0) & (net.attach_length <= a + 1e-12))


def test_hemisphere_net_is_symmetric(nets):
    net = nets[8]
    g = _grid(net)
    X = net.points
    for (i, j), k in g.items():
        mx, my, sw = g[(-i, j)], g[(i, -j)], g[(j, i)]
        np.testing.assert_allclose(X[mx], X[k] * [-1, 1, 1], atol=1e-13)
        np.testing.assert_allclose(X[my], X[k] * [1, -1, 1], atol=1e-13)
        np.testing.assert_allclose(X[sw], X[k][[1, 0, 2]], atol=1e-13)
        assert abs(net.crossing_angle[mx] - (math.pi - net.crossing_angle[k])) < 1e-12


def test_hemisphere_generators_and_flat_pattern(nets):
    net = nets[8]
    on_axes = (net.index[:, 0] == 0) | (net.index[:, 1] == 0)
    np.testing.assert_allclose(net.crossing_angle[on_axes], math.pi / 2, atol=1e-12)
    assert net.min_crossing_angle < math.radians(60)  # shear away from the generators
    # rounded diamond with its tips on the generators: half-extent pi R / 2 there (chord steps
    # of the arc step reach slightly past the equator, so the attachment falls just short)
    assert abs(net.axis_half_extent / (math.pi * R / 2) - 1) < 5e-3
    assert net.diagonal_half_extent < net.axis_half_extent
    # the generators' nodes are on the great circles, the apex on top
    g = _grid(net)
    np.testing.assert_allclose(net.points[g[(0, 0)]], [0, 0, R], atol=1e-15)
    np.testing.assert_allclose(np.linalg.norm(net.points, axis=1), R, atol=1e-13)
    # a chord of length a subtends more than the arc a: node N = 8 of a generator lies just
    # past the equator, so the joints run over i, j in -7 .. 7: 2 (2 * 7 + 1) grid lines
    assert net.n_rods == 2 * (2 * 7 + 1)
    assert max(np.abs(net.index).max(axis=0)) == 7


def test_cylinder_net_is_exact_square_lattice():
    net = chebyshev_net(cylinder(0.3, 0.3, 0.3), 0.05)
    np.testing.assert_allclose(net.crossing_angle, math.pi / 2, atol=1e-12)
    g = _grid(net)
    diag = [np.linalg.norm(net.points[g[(i + 1, j + 1)]] - net.points[k]) for (i, j), k in g.items()
            if (i + 1, j + 1) in g]
    # an isometric square lattice: cells are squares (chord diagonal of the developed square,
    # the u-step along the circle being a chord of length a: diagonal a sqrt(2) exactly)
    np.testing.assert_allclose(diag, 0.05 * math.sqrt(2), atol=1e-12)
    np.testing.assert_allclose(cell_angle_defects(net), 0.0, atol=1e-12)


def test_hazzidakis_formula_per_cell(nets):
    """Total Gauss curvature of every cell = its angle defect ``w10 + w01 - w00 - w11``, to the
    net's discretisation error, which falls at least like a^3 per cell."""
    s = hemisphere(R)
    errs = {}
    for N, net in nets.items():
        k = cell_curvature(net, s)
        d = cell_angle_defects(net)
        assert np.all(k > 0)
        errs[N] = np.max(np.abs(d - k))
        assert np.max(np.abs(d - k) / k) < {4: 0.05, 8: 0.02}[N]
    assert math.log2(errs[4] / errs[8]) > 2.8
    # and on a surface with varying curvature
    s = ellipsoid_cap((0.3, 0.2, 0.25), 0.2)
    net = chebyshev_net(s, 0.05)
    k, d = cell_curvature(net, s), cell_angle_defects(net)
    assert np.max(np.abs(d - k) / k) < 0.06  # coarse: a = 0.25 of the smallest semi-axis


def test_degenerate_net_is_reported():
    # a cap well beyond the hemisphere: a Chebyshev quadrilateral cannot enclose a total
    # curvature of 2 pi, cells shear flat before the boundary
    with pytest.raises(ValueError, match=r"degenerates at node \(i, j\)"):
        chebyshev_net(spherical_cap(1.0, 1.8), 0.1)


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: hemisphere(0.0), "radius"),
        (lambda: hemisphere(-1.0), "radius"),
        (lambda: hemisphere(float("nan")), "radius"),
        (lambda: spherical_cap(1.0, 2.0), "height"),
        (lambda: ellipsoid_cap((1.0, 1.0), 0.5), "axes"),
        (lambda: chebyshev_net(hemisphere(1.0), 0.0), "step"),
        (lambda: chebyshev_net(hemisphere(1.0), float("inf")), "step"),
        (lambda: step_for_cells(hemisphere(1.0), 1), "cells"),
        (lambda: step_for_cells(hemisphere(1.0), 2.5), "cells"),
        (lambda: chebyshev_net("sphere", 0.1), "surface"),
        # cone: not differentiable at the apex
        (lambda: chebyshev_net(HeightSurface(lambda x, y: 1 - jnp.sqrt(x * x + y * y),
                                             lambda x, y: x * x + y * y - 1), 0.1), "not finite or not differentiable"),
        # ridge along x = 0.33
        (lambda: chebyshev_net(HeightSurface(lambda x, y: 1 - jnp.abs(x - 0.33),
                                             lambda x, y: x * x + y * y - 1), 0.1), "not smooth"),
        # the height function is not defined over the whole domain
        (lambda: chebyshev_net(HeightSurface(lambda x, y: jnp.sqrt(1 - x * x - y * y),
                                             lambda x, y: x * x + y * y - 1.2), 0.1), "not smooth or not single-valued"),
        # a parametrisation that folds (X_v = 0 on v = 0)
        (lambda: chebyshev_net(ParametricSurface(lambda u, v: jnp.stack([u, v**3, 0 * u]),
                                                 lambda u, v: u * u + v * v - 1), 0.1), "not regular"),
    ],
)
def test_bad_input_names_the_field(make, match):
    with pytest.raises(ValueError, match=match):
        make()
