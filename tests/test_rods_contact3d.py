"""Contact of spatial (3D) rods against independent answers (float64).

References (small-deflection Euler-Bernoulli cantilevers, stiffness ``B``; the rods are
inextensible, the deflections here ~1e-2 L so the geometric nonlinearity is ~1e-4):

* Cantilever deflection at ``x`` from a force ``F`` at ``xi``: ``G(x, xi) F`` with
  ``G(x, xi) = min^2 (3 max - min) / (6 B)`` (``min, max`` of ``x, xi``).
* **Crossing cantilevers** (segment against segment): rod U along ``x``, clamped at the origin,
  tip load ``F`` down; rod D along ``y`` below it, clamped at ``(a, -b, 0)``; they cross at
  ``x = a`` on U and at ``b`` from D's clamp with the centre-line gap ``gap`` above
  ``r_U + r_D``. Once the gap closes the contact force ``Q`` makes the two deflections at the
  crossing differ by ``gap``: ``Q = (G_U(a, L) F - gap) / (G_U(a, a) + G_D(b, b))`` (the form
  ``F k_D / (k_U + k_D)`` of two springs in series, with ``k = 1 / G``), and contact starts at
  ``F_0 = gap / G_U(a, L)``. Both crossings lie in the middle of an edge (odd edge counts): the
  closest points are interior on both segments, the skew segment-segment gap carries it.
* **Cantilever on a tilted plane** (node against plane): a cantilever in a plane tilted out of
  ``xy``, loaded by ``F`` at mid-span towards a rigid plane parallel to it at ``gap`` below the
  tip's contact distance: the tip reaction is ``R = (G(L, L/2) F - gap) / G(L, L)`` once
  ``F > F_0 = gap / G(L, L/2)``.
* **Elastica in a V-groove** (the planar wall check of ``tests/test_rods_contact.py`` in 3D): a
  pinned elastica in a plane tilted out of ``xy`` buckles into a right-angled groove whose two
  faces contain the chord direction; the centre line touches both faces at the height ``h`` of
  the planar wall, so the resultant of the two faces' forces is the planar wall force ``Q``
  (each face ``Q / sqrt 2``), and the groove holds the rod in its plane (a single wall would
  let it swing about its chord).
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxdeploy.rods.core.proximity import point_segment_distance, segment_distance
from jaxdeploy.rods.planar.scene import Contact, Element, Scene, Supply, Support
from jaxdeploy.rods.spatial.scene import Element3, LoadSpec3, Scene3D, Supply3, SupportSpec3, assemble_scene3d
from jaxdeploy.rods.spatial import contact_report3, kkt_residual, refresh_contact3, solve
from jaxdeploy.rods.spatial._contact import SegmentCandidate, contact_scales
from jaxdeploy.rods.spatial._solve import stability3_contact
from jaxdeploy.rods.core.stiffness import ConstantStiffness

L, B, R_TUBE, GAP = 1.0, 1.0, 0.01, 1e-3
A_X = 0.5  # crossing on U (from its clamp) and on D (from its clamp)
K = 5  # layout elements per rod; edges per rod = K * segments (odd: crossings mid-edge)


def G(x, xi, b=B):
    lo, hi = min(x, xi), max(x, xi)
    return lo**2 * (3 * hi - lo) / (6 * b)


def crossing_scene(F, contact=True, gap=GAP, lower=(A_X, -A_X)):
    xs = np.linspace(0.0, L, K + 1)
    U = np.stack([xs, 0 * xs, 0 * xs + 2 * R_TUBE + gap], 1)
    D = np.stack([0 * xs + lower[0], xs + lower[1], 0 * xs], 1)
    return Scene3D(
        [Element3("upper", U, "p", ConstantStiffness(B), radius=R_TUBE),
         Element3("lower", D, "p", ConstantStiffness(B), radius=R_TUBE)],
        [Supply3("p", 0.0)], [],
        [SupportSpec3("cu", "clamped", "upper", 0, U[0], tangent=(1, 0, 0), normal=(0, 0, 1)),
         SupportSpec3("cd", "clamped", "lower", 0, D[0], tangent=(0, 1, 0), normal=(0, 0, 1))],
        [LoadSpec3("F", "upper", K, (0, 0, -F))],
        [Contact("touch", "elements")] if contact else [])


F0_CROSS = GAP / G(A_X, L)


def q_cross(F):
    return max(0.0, (G(A_X, L) * F - GAP) / (G(A_X, A_X) + G(A_X, A_X)))


# ---------------------------------------------------------------- fast: declaration, topology, gaps


def test_a_scene_without_contact_has_no_contact_rows():
    free = assemble_scene3d(crossing_scene(0.05, contact=False), 1)
    touching = assemble_scene3d(crossing_scene(0.05), 1)
    assert free.contact is None and "contact" not in free.effects and free.n_contacts == 0
    assert "contact" in touching.effects and touching.n_contacts > 0
    y = lambda m: jnp.zeros(m.n_x + m.n_constraints + m.n_contacts)  # noqa: E731
    shape = lambda m: jax.eval_shape(kkt_residual, y(m), m).shape  # noqa: E731
    assert shape(free) == (free.n_x + free.n_constraints,)
    assert shape(touching) == (touching.n_x + touching.n_constraints + touching.n_contacts,)
    # the skew crossing is one interior segment-segment candidate (edge 2 of each rod)
    assert touching.contact.segments == (SegmentCandidate(0, 2, 1, 2, 0),)
    with pytest.raises(ValueError, match="declares no contact"):
        assemble_scene3d(crossing_scene(0.05, contact=False), 1, contact_margin=0.1)


def test_parallel_neighbours_get_node_segment_gaps_only():
    """Two parallel rods side by side: no segment-segment candidate (not C^1 there)."""
    xs = np.linspace(0.0, L, 4)
    a = np.stack([xs, 0 * xs, 0 * xs], 1)
    b = a + np.array([0.0, 2 * R_TUBE + 1e-3, 0.0])
    sc = Scene3D([Element3("a", a, "p", ConstantStiffness(B), radius=R_TUBE),
                  Element3("b", b, "p", ConstantStiffness(B), radius=R_TUBE)], [Supply3("p", 0.0)], [],
                 [SupportSpec3("ca", "clamped", "a", 0, a[0], tangent=(1, 0, 0)),
                  SupportSpec3("cb", "clamped", "b", 0, b[0], tangent=(1, 0, 0))], [],
                 [Contact("touch", "elements")])
    m = assemble_scene3d(sc, 1, contact_margin=0.01)
    assert m.contact.segments == () and len(m.contact.pairs) > 0
    # each node faces the other rod's segments: both ways round, never its own rod
    assert all(p.element_a != p.element_b for p in m.contact.pairs)


@pytest.mark.parametrize("side", [-1.0, 1.0])
def test_segment_gap_is_c1_across_the_clamp(side):
    """The clamped segment-segment distance: its gradient is continuous where a closest-point
    parameter reaches 1 (the pair is again the unique minimiser), and it equals the
    node-segment distance beyond."""
    q0, q1 = jnp.array([0.5, -1.0, 0.3]), jnp.array([0.5, 1.0, 0.3])

    def d(t_end):  # segment [p0, p1] along x ending near the crossing at x = 0.5
        return segment_distance(jnp.array([0.0, 0.1, 0.0]), jnp.array([t_end, 0.1 + 0.2 * side * t_end, 0.0]),
                                q0, q1, xp=jnp)

    g = jax.grad(d)
    eps = 1e-7
    assert float(g(0.5 - eps)) == pytest.approx(float(g(0.5 + eps)), abs=1e-5)
    p1 = jnp.array([0.4, 0.1 + 0.08 * side, 0.0])
    beyond = segment_distance(jnp.array([0.0, 0.1, 0.0]), p1, q0, q1, xp=jnp)
    assert float(beyond) == pytest.approx(float(point_segment_distance(p1, q0, q1, xp=jnp)), rel=1e-14)


def test_contact_scene3d_json_round_trip(tmp_path):
    sc = crossing_scene(0.05)
    sc = Scene3D(sc.elements, sc.supplies, sc.joints, sc.supports, sc.loads,
                 [*sc.contact, Contact("ground", "plane", point=(0, 0, -0.1), normal=(0, 0.2, 1.0), radius=0.02)])
    path = tmp_path / "c.json"
    sc.save(path)
    back = Scene3D.load(path)
    assert back.to_dict() == sc.to_dict()
    assert [c.kind for c in back.contact] == ["elements", "plane"]
    assert "contact" not in crossing_scene(0.05, contact=False).to_dict()


def _with_contact(d, **kw):
    d["contact"] = [dict({"name": "c", "kind": "plane", "point": [0, 0, 0], "normal": [0, 0, 1]}, **kw)]
    return d


@pytest.mark.parametrize("edit, match", [
    (lambda d: _with_contact(d, point=[0, 0]), "same number of components"),
    (lambda d: _with_contact(d, point=[0, 0], normal=[0, 1]), "3-vector"),
    (lambda d: _with_contact(d, normal=[0, 0, 0]), "non-zero"),
    (lambda d: _with_contact(d, kind="glue"), "kind"),
    (lambda d: _with_contact(d, elements=["nope"]), "unknown element 'nope'"),
    (lambda d: _with_contact(d, radius=-1.0), "radius"),
    (lambda d: _with_contact(d, colour="red"), "unknown fields"),
])
def test_invalid_3d_contact_inputs(edit, match):
    d = crossing_scene(0.05, contact=False).to_dict()
    for e in d["elements"]:
        e.pop("radius")
    if match != "radius":
        d["elements"][0]["radius"] = d["elements"][1]["radius"] = 0.01
    with pytest.raises(ValueError, match=match):
        Scene3D.from_dict(edit(d))


def test_a_3d_contact_needs_a_radius_and_a_planar_scene_a_planar_plane():
    d = crossing_scene(0.05).to_dict()
    d["elements"][1].pop("radius")
    with pytest.raises(ValueError, match="needs a radius for element 'lower'"):
        Scene3D.from_dict(d)
    with pytest.raises(ValueError, match=r"pair \(x, y\) in a planar scene"):
        Scene([Element("rod", 1.0, "p", ConstantStiffness(1.0), radius=0.01)], [Supply("p", 0.0)],
              supports=[Support("c", "clamped", "rod", 0.0, (0.0, 0.0), 0.0)],
              contact=[Contact("w", "plane", point=(0, 0, 1.0), normal=(0, 0, -1.0))])


# ---------------------------------------------------------------- slow: solves against closed forms

LOADS = (0.5 * F0_CROSS, 2.0 * F0_CROSS, 4.0 * F0_CROSS, 8.0 * F0_CROSS)
SEG = 3  # 15 edges per rod; crossing in the middle of edge 7 of each


@pytest.fixture(scope="module")
def crossing():
    models = [assemble_scene3d(crossing_scene(F), SEG) for F in LOADS]
    eqs = [solve(m, stability=True) for m in models]
    return models, eqs, [contact_report3(m, e) for m, e in zip(models, eqs)]


@pytest.mark.slow
def test_crossing_beams_contact_force_and_onset(crossing):
    models, eqs, reps = crossing
    for F, m, eq, rep in zip(LOADS, models, eqs, reps):
        assert bool(eq.converged) and bool(eq.stable), F
        assert rep["candidates_ok"] and rep["max_penetration_m"] < 1e-9 * L
        assert np.all(np.isfinite(np.asarray(eq.contact_forces)))
    below = reps[0]
    assert below["total_force_n"] < 1e-9 and below["segments"][0]["gap_m"] > 0.4 * GAP
    for F, rep in zip(LOADS[1:], reps[1:]):
        # the interior segment-segment gap carries the whole force (no node is near)
        seg = rep["segments"][0]
        assert (seg["element_a"], seg["segment_a"], seg["element_b"], seg["segment_b"]) == ("upper", 7, "lower", 7)
        assert seg["force_n"] == pytest.approx(rep["total_force_n"], rel=1e-9)
        assert rep["forces_n"]["touch"] == pytest.approx(rep["total_force_n"], rel=1e-12)
        # O(h^2) at 15 edges, relative to the load's share G_U(a, L) F / (G_U + G_D) (Q is a difference)
        assert seg["force_n"] == pytest.approx(q_cross(F), abs=3e-3 * F * G(A_X, L) / (2 * G(A_X, A_X)))
    # Q is linear in F beyond the onset: it extrapolates to zero at F_0
    q = [r["total_force_n"] for r in reps[1:3]]
    onset = LOADS[1] - q[0] * (LOADS[2] - LOADS[1]) / (q[1] - q[0])
    assert onset == pytest.approx(F0_CROSS, rel=1e-2)


def tilted_cantilever_scene(F, gap=GAP, plane_shift=0.0):
    """A cantilever along ``e1`` in the plane (e1, e2), tilted out of xy; the plane below the tip
    (normal ``e2``, the load ``-F e2`` at mid-span)."""
    c, s = np.cos(0.5), np.sin(0.5)
    e1 = np.array([c, 0.0, s])
    e2 = np.array([-s * 0.6, 0.8, c * 0.6])
    e2 = e2 - (e2 @ e1) * e1
    e2 /= np.linalg.norm(e2)
    pts = np.stack([t * e1 for t in np.linspace(0, L, 3)])
    point = -(R_TUBE + gap + plane_shift) * e2
    return Scene3D([Element3("rod", pts, "p", ConstantStiffness(B), normal=e2, radius=R_TUBE)], [Supply3("p", 0.0)],
                   [], [SupportSpec3("c", "clamped", "rod", 0, pts[0], tangent=e1, normal=e2)],
                   [LoadSpec3("F", "rod", 1, -F * e2)],
                   [Contact("ground", "plane", point=point, normal=e2)]), e1, e2


F0_TIP = GAP / G(L, L / 2)


@pytest.mark.slow
def test_cantilever_pressed_on_a_tilted_plane():
    out = []
    for F in (0.5 * F0_TIP, 3.0 * F0_TIP):
        sc, e1, e2 = tilted_cantilever_scene(F)
        m = assemble_scene3d(sc, 8, contact_margin=0.05)
        eq = solve(m, stability=True)
        rep = contact_report3(m, eq)
        assert bool(eq.converged) and bool(eq.stable) and rep["candidates_ok"]
        assert rep["max_penetration_m"] < 1e-9
        X = np.asarray(eq.nodes)
        assert np.max(np.abs(X @ np.cross(e1, e2))) < 1e-10  # stays in the tilted plane
        out.append(rep)
    assert out[0]["total_force_n"] < 1e-9
    R = (G(L, L / 2) * 3.0 * F0_TIP - GAP) / G(L, L)
    assert out[1]["plane_forces_n"]["ground"] == pytest.approx(R, rel=5e-3)  # 16 edges, O(h^2)
    tip = max(out[1]["planes"], key=lambda p: p["force_n"])
    assert tip["node"] == 16 and tip["force_n"] > 0.99 * out[1]["total_force_n"]


def _force(models, i, F, rad):
    """Total contact force (N) of crossing ``i`` with the load ``F`` and contact distance ``rad``
    (values swapped into the compiled model: no new topology)."""
    m = eqx.tree_at(lambda m: (m.load_force, m.contact.rad_seg), models[i],
                    (jnp.array([[0.0, 0.0, -1.0]]) * F, jnp.atleast_1d(rad)))
    eq = solve(m)
    return jnp.sum(eq.contact_forces)


@pytest.mark.slow
def test_gradients_with_contact_active_match_finite_differences(crossing):
    models, eqs, _ = crossing
    i = 2
    F = LOADS[i]
    rad = float(models[i].contact.rad_seg[0])
    f = lambda F, rad: _force(models, i, F, rad)  # noqa: E731
    gF, gr = jax.grad(f, argnums=(0, 1))(jnp.asarray(F), jnp.asarray(rad))
    assert np.isfinite(float(gF)) and np.isfinite(float(gr))
    for g, (dF, dr) in ((gF, (1e-4 * F, 0.0)), (gr, (0.0, 1e-7))):
        h = dF + dr
        fd = (float(f(F + dF, rad + dr)) - float(f(F - dF, rad - dr))) / (2 * h)
        assert float(g) == pytest.approx(fd, rel=1e-5)
    # and the closed form's slopes: dQ/dF = G_U(a, L) / (G_U + G_D); dQ/d(r_U + r_D) = 1 / (G_U + G_D)
    # (the discrete compliances' O(h^2) at 15 edges: 0.9 % measured)
    assert float(gF) == pytest.approx(G(A_X, L) / (2 * G(A_X, A_X)), rel=1.5e-2)
    assert float(gr) == pytest.approx(1 / (2 * G(A_X, A_X)), rel=1.5e-2)


@pytest.mark.slow
def test_unconverged_contact_solve_is_reported_without_nan():
    m = assemble_scene3d(crossing_scene(8 * F0_CROSS), 1)
    eq = solve(m, max_steps=1)
    assert not bool(eq.converged)
    assert np.all(np.isfinite(np.asarray(eq.nodes))) and np.all(np.isfinite(np.asarray(eq.contact_forces)))
    # a stale list is reported, and a rebuild keeps the shapes
    new, guess = refresh_contact3(m, eq)
    assert new.n_contacts >= 1 and guess[2].shape == (new.n_contacts,)


@pytest.mark.slow
def test_elastica_in_a_tilted_v_groove_matches_the_planar_wall_force():
    """The point-contact phase of the planar wall check (``tests/test_rods_contact.py``) through the
    3D rods: the two faces' forces are equal and their resultant is the planar ``Q``, at
    ``beta = beta*/2`` and ``beta = 0.9 beta*`` (``P = 0.85 P*``)."""
    from scipy.spatial.transform import Rotation
    from test_rods_contact import BETA_STAR, H, P_MID, P_TOUCH, Q_MID, point_contact

    P_09, Q_09 = point_contact(0.9 * BETA_STAR)
    Rm = Rotation.from_euler("xz", [30, 20], degrees=True).as_matrix()
    e1, e2, e3 = Rm[:, 0], Rm[:, 1], Rm[:, 2]
    n = 32
    apex = (H + np.sqrt(2) * 0.02) * e2

    def scene(P):
        faces = [Contact(f"face{i}", "plane", point=apex, normal=(-e2 + s * e3) / np.sqrt(2))
                 for i, s in enumerate((-1, 1))]
        return Scene3D([Element3("rod", np.stack([np.zeros(3), e1]), "p", ConstantStiffness(1.0), normal=e2,
                                 radius=0.02)], [Supply3("p", 0.0)], [],
                       [SupportSpec3("pin", "pinned", "rod", 0, np.zeros(3)),
                        SupportSpec3("roller", "roller", "rod", 1, e1, axis=e1)],
                       [LoadSpec3("end", "rod", 1, -P * e1)], faces)

    th = 0.6 * np.cos(np.pi * (np.arange(n) + 0.5) / n)
    guess = jnp.concatenate([jnp.zeros(3), jnp.asarray((2 * np.tan(th / 2)[:, None] * e3).ravel())])
    loads = [*np.linspace(1.02 * P_TOUCH, P_MID, 5), 0.5 * (P_MID + P_09), P_09]
    reps = {}
    for P in loads:
        m = assemble_scene3d(scene(P), n, contact_margin=0.5)
        # the sparse path (its diagonal shift copes with the pinned rod's exact twist symmetry)
        guess = solve(m, guess, stability=True, linear_solver="sparse")
        assert bool(guess.converged) and bool(guess.stable), P
        reps[P] = contact_report3(m, guess)
    for P, Q in ((P_MID, Q_MID), (P_09, Q_09)):
        rep = reps[P]
        f = rep["plane_forces_n"]
        assert rep["candidates_ok"] and rep["max_penetration_m"] < 1e-8
        assert f["face0"] == pytest.approx(f["face1"], rel=1e-8)
        assert (f["face0"] + f["face1"]) / np.sqrt(2) == pytest.approx(Q, rel=1e-2)
        assert {p["node"] for p in rep["planes"] if p["force_n"] > 1e-6} == {n // 2}


@pytest.mark.slow
def test_sparse_path_matches_the_dense_one_with_contact(crossing):
    """The maximal-coordinate sparse KKT (contact rows in its stencil pattern) gives the dense
    path's state, forces and stability verdict."""
    models, eqs, _ = crossing
    m, dense = models[2], eqs[2]
    sparse = solve(m, linear_solver="sparse", stability=True)  # 96 reduced unknowns: inertia + Lanczos verdict
    assert bool(sparse.converged) and bool(sparse.stable) and float(sparse.min_eigenvalue) > 0
    np.testing.assert_allclose(np.asarray(sparse.nodes), np.asarray(dense.nodes), atol=1e-12)
    np.testing.assert_allclose(np.asarray(sparse.contact_forces), np.asarray(dense.contact_forces), atol=1e-10)
    # the dense reduced-Hessian eigenvalue at the sparse state is the dense solve's (the sparse
    # path's own value is in maximal coordinates: its sign is the dense one's, its value is not)
    F_ref = contact_scales(m)[1]
    ok, lo = stability3_contact(m, sparse.x, sparse.multipliers, sparse.contact_forces / F_ref)
    ok_d, lo_d = stability3_contact(m, dense.x, dense.multipliers, dense.contact_forces / F_ref)
    assert bool(ok) and bool(ok_d) and float(lo) == pytest.approx(float(lo_d), rel=1e-8)
