"""Target surfaces from files (``docs/theory/gridshells.md#target-surfaces-from-files``): a hemisphere
mesh read from OBJ gives the built-in hemisphere's net to the fit's tolerance, the net follows a
chosen apex and generators, the degeneracy report, CSV height grids, and every bad file refused
with a ValueError naming it."""

import math

import numpy as np
import pytest

trimesh = pytest.importorskip("trimesh")

from jaxdeploy.design.surface_targets import load_surface  # noqa: E402
from jaxdeploy.rods.gridshell.nets import (  # noqa: E402
    HeightSurface,
    chebyshev_net,
    degeneracy_report,
    hemisphere,
    step_for_cells,
    target_net,
)

R = 0.25
NPHI = 96


def dome_mesh(radius=R, rings=32, nphi=NPHI, top=math.pi / 2, ring_radius=None):
    """A sphere cap mesh (polar rings from the pole to polar angle ``top``), consistently wound."""
    th = np.linspace(0, top, rings + 1)[1:]
    ph = np.linspace(0, 2 * np.pi, nphi, endpoint=False)
    V = [[0.0, 0.0, radius]]
    for k, t in enumerate(th):
        r = radius * np.sin(t) if ring_radius is None else ring_radius(k, t)
        V += [[r * np.cos(p), r * np.sin(p), radius * np.cos(t)] for p in ph]
    F = [[0, 1 + p, 1 + (p + 1) % nphi] for p in range(nphi)]
    for k in range(rings - 1):
        o, o2 = 1 + k * nphi, 1 + (k + 1) * nphi
        for p in range(nphi):
            q = (p + 1) % nphi
            F += [[o + p, o2 + p, o2 + q], [o + p, o2 + q, o + q]]
    return np.asarray(V), np.asarray(F)


def write(tmp, name, V, F):
    path = tmp / name
    trimesh.Trimesh(V, F, process=False).export(str(path))
    return str(path)


@pytest.fixture(scope="module")
def hemi(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("mesh")
    path = write(tmp, "hemisphere.obj", *dome_mesh())
    return load_surface(path), tmp


@pytest.fixture(scope="module")
def nets(hemi):
    s, _ = hemi
    h = hemisphere(R)
    a = step_for_cells(h, 4)
    ref = chebyshev_net(h, a)
    net, _ = target_net(s, step=a)
    return ref, net


def _match(ref, net):
    g = {tuple(int(c) for c in ij): k for k, ij in enumerate(ref.index)}
    assert sorted(g) == sorted(tuple(int(c) for c in ij) for ij in net.index)
    return np.array([g[tuple(int(c) for c in ij)] for ij in net.index])


def test_hemisphere_mesh_gives_the_built_in_net(hemi, nets):
    s, _ = hemi
    ref, net = nets
    # a sphere about the base centre is a constant radius: the fit is exact to rounding
    assert s.fit_rms < 1e-7 and s.fit_max < 1e-7
    np.testing.assert_allclose(s.apex_point, [0, 0, R], atol=1e-7)  # default apex: the highest point
    np.testing.assert_allclose(s.plane_generators(), [[1, 0], [0, 1]], atol=1e-12)  # round footprint: axes kept
    k = _match(ref, net)
    d = np.linalg.norm(net.points - ref.points[k], axis=1)
    assert d.max() <= 5 * s.fit_max + 1e-12
    assert net.n_rods == ref.n_rods and net.n_elements == ref.n_elements
    # the attachments sit on the mesh's rim, a 96-gon inside the circle by its sagitta
    sag = R * (1 - math.cos(math.pi / NPHI))
    assert np.max(np.abs(np.linalg.norm(net.attach_point[:, :2], axis=1) - R)) <= sag + 1e-9
    assert abs(net.min_crossing_angle - ref.min_crossing_angle) < 1e-6


@pytest.mark.slow
def test_chosen_generators_rotate_the_net(hemi, nets):
    """On a sphere, generators turned by 45 degrees give the same net turned by 45 degrees."""
    s, _ = hemi
    ref, _ = nets
    c = math.sqrt(0.5)
    net, s2 = target_net(s, step=ref.step, generators=[[c, c], [-c, c]])
    np.testing.assert_allclose(s2.plane_generators(), [[c, c], [-c, c]], atol=1e-9)
    k = _match(ref, net)
    Rz = np.array([[c, -c, 0], [c, c, 0], [0, 0, 1]])
    d = np.linalg.norm(net.points - ref.points[k] @ Rz.T, axis=1)
    assert d.max() < 1e-6


def test_degeneracy_report_and_floor(hemi, nets):
    ref, net = nets
    rep = degeneracy_report(net)
    assert rep["min_crossing_angle_deg"] == pytest.approx(math.degrees(net.min_crossing_angle))
    assert rep["floor_deg"] == pytest.approx(2.0) and rep["margin_deg"] > 30
    i, j = rep["min_crossing_at"]["index"]
    assert abs(i) == abs(j) or min(abs(i), abs(j)) > 0  # off the generators, where the net shears
    # a floor above the net's smallest corner angle: the net is refused, naming the node
    with pytest.raises(ValueError, match="degenerates at node"):
        target_net(hemi[0], step=ref.step, min_angle=math.radians(rep["min_corner_angle_deg"] + 1))


@pytest.mark.slow  # two fits and three nets, each its own compilation (~1 CPU min)
def test_csv_height_grid_matches_its_function(tmp_path):
    def f(x, y):
        return 0.12 + 0.04 * np.cos(np.pi * x / 0.8) * np.cos(np.pi * y / 0.6)

    xs, ys = np.linspace(-0.3, 0.3, 31), np.linspace(-0.2, 0.2, 21)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    path = tmp_path / "grid.csv"
    rows = "\n".join(f"{float(x)!r},{float(y)!r},{float(f(x, y))!r}" for x, y in zip(X.ravel(), Y.ravel()))
    path.write_text("x,y,z\n" + rows + "\n")
    # units: the same grid in mm gives the same surface in m
    path_mm = tmp_path / "grid_mm.csv"
    path_mm.write_text("\n".join(f"{float(1e3 * x)!r},{float(1e3 * y)!r},{float(1e3 * f(x, y))!r}"
                                 for x, y in zip(X.ravel(), Y.ravel())))
    s = load_surface(str(path))
    s_mm = load_surface(str(path_mm), units="mm")
    assert s.fit_max < 2e-5, (s.fit_rms, s.fit_max)
    import jax.numpy as jnp

    ref_surface = HeightSurface(lambda x, y: 0.12 + 0.04 * jnp.cos(jnp.pi * x / 0.8) * jnp.cos(jnp.pi * y / 0.6),
                                lambda x, y: jnp.maximum(jnp.abs(x) / 0.3, jnp.abs(y) / 0.2) - 1.0)
    a = 0.06
    ref = chebyshev_net(ref_surface, a)
    net, _ = target_net(s, step=a)
    net_mm, _ = target_net(s_mm, step=a)
    k = _match(ref, net)
    # at the samples the fit is exact to 2e-9 m; between them the spline interpolates a 20 mm grid,
    # an error of order h^4 max|f''''| / 384 ~ 1e-6 m for this surface: the nets agree to that
    assert np.max(np.linalg.norm(net.points - ref.points[k], axis=1)) < 5e-6
    np.testing.assert_allclose(net_mm.points, net.points, atol=1e-9)
    # the 3:2 rectangle's principal axes are x and y
    np.testing.assert_allclose(s.plane_generators(), [[1, 0], [0, 1]], atol=1e-9)


def test_bad_files_are_refused(tmp_path, hemi):
    V, F = dome_mesh(rings=8, nphi=24)
    empty = tmp_path / "empty.obj"
    empty.write_text("")
    with pytest.raises(ValueError, match="empty"):
        load_surface(str(empty))
    # a fold: ring 4 pulled outside ring 5, so the sheet turns back over itself
    Vf, Ff = dome_mesh(rings=8, nphi=24, ring_radius=lambda k, t: R * (0.95 if k == 4 else np.sin(t)))
    with pytest.raises(ValueError, match="folds over itself"):
        load_surface(write(tmp_path, "fold.obj", Vf, Ff))
    # a third triangle on an edge: not manifold
    nm = np.concatenate([V, [[0.0, 0.0, 2 * R]]])
    Fn = np.concatenate([F, [[F[0, 0], F[0, 1], len(V)]]])
    with pytest.raises(ValueError, match="not manifold"):
        load_surface(write(tmp_path, "nonmanifold.obj", nm, Fn))
    sphere = trimesh.creation.icosphere(subdivisions=2, radius=R)
    with pytest.raises(ValueError, match="closed|folds"):
        load_surface(write(tmp_path, "sphere.stl", sphere.vertices, sphere.faces))
    wall = np.array([[0, 0, 0], [0, 1, 0], [0, 1, 1], [0, 0, 1]], float)
    with pytest.raises(ValueError, match="degenerate"):
        load_surface(write(tmp_path, "wall.obj", wall, np.array([[0, 1, 2], [0, 2, 3]])))
    with pytest.raises(ValueError, match="must end in"):
        load_surface(str(tmp_path / "x.ply"))
    with pytest.raises(ValueError, match="units"):
        load_surface(hemi[1] / "hemisphere.obj", units="furlong")
    s = hemi[0]
    with pytest.raises(ValueError, match="larger than the surface"):
        target_net(s, step=1.0)
    coarse = load_surface(write(tmp_path, "coarse.obj", V, F))
    with pytest.raises(ValueError, match="too coarse"):
        target_net(coarse, step=0.5 * coarse.sample_spacing)
    with pytest.raises(ValueError, match="apex"):
        target_net(s, step=0.1, apex=(1.0, 1.0))
    with pytest.raises(ValueError, match="generators"):
        target_net(s, step=0.1, generators=[[1, 0], [1, 0.01]])


def test_bad_csv_grids_are_refused(tmp_path):
    """Refused while reading, before any fit."""
    cases = {
        "x,y,z\n0,0,1\n0,1\n": "line 3: expected 'x,y,z'",
        "0,0,1\n1,0,1\n0,1,1\n1,1,1\n0,0,2\n": "appears twice",
        "0,0,1\n1,0,1\n2,0,1\n": "at least 2 distinct",
        "0,0,1\n1,0,nan\n": "finite",
        "# nothing\n": "empty",
    }
    for k, (text, word) in enumerate(cases.items()):
        path = tmp_path / f"bad{k}.csv"
        path.write_text(text)
        with pytest.raises(ValueError, match=word):
            load_surface(str(path))
