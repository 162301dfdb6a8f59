"""Frictionless contact: a pinned elastica buckling against a rigid wall parallel to its chord
(closed forms below), the declared-effect rule, gradients with contact active, and the
dimension-agnostic distances and broad phase.

Reference (derived here; the problem is Domokos, Holmes & Royce 1997, "Constrained Euler
buckling", J. Nonlinear Sci. 7). An inextensible rod of length ``L``, stiffness ``B``, pinned at
``(0, 0)``, its other end on a roller along ``x`` under the end load ``P``, buckles upwards
against a wall at centre-line height ``h`` (the wall plane at ``h + r`` for a tube of radius
``r``). Point contact at the midpoint ``C`` (force ``Q`` down): by symmetry the left half
``0 <= s <= l = L/2`` carries the constant internal force ``(-P, -Q/2)`` and
``B theta'' = (Q/2) cos theta - P sin theta = -F sin(theta - beta)``, ``F = sqrt(P^2 + Q^2/4)``,
``tan beta = Q/(2P)``: a pendulum in ``psi = theta - beta`` with its turning point at the pin
(zero moment): ``sin(psi/2) = k sn(K - lambda s | k^2)``, ``lambda = sqrt(F/B)``,
``psi(0) = alpha0 = 2 asin k``. The tangent is horizontal at ``C``: ``k sn(K - lambda l) =
-sin(beta/2)``, so ``lambda l = K + F(asin(sin(beta/2)/k) | k^2)``; the height condition
``int_0^l sin(psi + beta) ds = h`` fixes ``k`` for each ``beta``; then ``P = F cos beta``,
``Q = 2 F sin beta``. At ``beta = 0`` this is the free elastica touching the wall
(``k L / K = h``). The point contact becomes a line contact when the curvature at ``C``
vanishes: ``C`` is then an inflection, ``psi(l) = -alpha0``, i.e. ``beta = alpha0``,
``lambda l = 2K``, and both inflections lie on the line of action through the pin, so
``h = l (2E/K - 1) sin(2 asin k)``: one equation for ``k``, then ``F* = 16 K^2 B / L^2``,
``P* = F* cos beta``, ``Q* = 2 F* sin beta``. Beyond ``P*`` the rod lies flat along the wall
over a growing interval whose ends carry the contact force (the midpoint's force falls to 0).
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import brentq
from scipy.special import ellipe, ellipj, ellipk, ellipkinc

from jaxdeploy.rods.planar.contact import contact_report
from jaxdeploy.rods.planar.discrete import assemble, node_positions, split_state, state_from_shape
from jaxdeploy.rods.core.proximity import candidate_segment_pairs, point_segment_distance, segment_distance
from jaxdeploy.rods.planar.scene import Contact, Element, PointLoad, Scene, Supply, Support
from jaxdeploy.rods.planar.solve import continuation, kkt_residual, solve, stack_models
from jaxdeploy.rods.core.stiffness import ConstantStiffness

L, B, H, RAD = 1.0, 1.0, 0.2, 0.02
N = 32


def wall_scene(P, h=H, r=RAD, contact=True):
    return Scene(
        elements=[Element("rod", L, "p", ConstantStiffness(B), radius=r)],
        supplies=[Supply("p", 0.0)],
        supports=[Support("pin", "pinned", "rod", 0.0, (0.0, 0.0)),
                  Support("roller", "roller", "rod", 1.0, (L, 0.0), 0.0)],
        loads=[PointLoad("end", "rod", 1.0, jnp.stack([-jnp.asarray(P, float), jnp.zeros(())]))],
        contact=[Contact("wall", "plane", point=jnp.stack([jnp.zeros(()), jnp.asarray(h + r, float)]),
                         normal=(0.0, -1.0))] if contact else [],
    )


def point_contact(beta):
    """``(P, Q)`` of the point-contact phase at load angle ``beta`` (module doc)."""
    ell = L / 2

    def height(k):
        m = k * k
        K = ellipk(m)
        lam_l = K + ellipkinc(np.arcsin(min(1.0, np.sin(beta / 2) / k)), m)

        def f(u):
            sn, _, dn, _ = ellipj(K - u, m)
            return 2 * k * sn * dn * np.cos(beta) + (1 - 2 * m * sn**2) * np.sin(beta)

        return quad(f, 0, lam_l, epsabs=1e-13, epsrel=1e-13)[0] / lam_l * ell, lam_l

    ks = np.linspace(np.sin(beta / 2) * (1 + 1e-6) + 1e-9, 0.9, 400)
    vals = np.array([height(k)[0] - H for k in ks])
    i = int(np.flatnonzero(np.sign(vals[:-1]) != np.sign(vals[1:]))[0])
    k = brentq(lambda k: height(k)[0] - H, ks[i], ks[i + 1], xtol=1e-15)
    F = B * (height(k)[1] / ell) ** 2
    return F * np.cos(beta), 2 * F * np.sin(beta)


def line_contact_onset():
    """``(P*, Q*)``: the load and the contact force where point contact becomes line contact."""
    k = brentq(lambda k: (2 * ellipe(k * k) / ellipk(k * k) - 1) * np.sin(2 * np.arcsin(k)) - 2 * H / L, 0.01, 0.7)
    F = 16 * ellipk(k * k) ** 2 * B / L**2
    beta = 2 * np.arcsin(k)
    return F * np.cos(beta), 2 * F * np.sin(beta), beta


P_STAR, Q_STAR, BETA_STAR = line_contact_onset()
P_MID, Q_MID = point_contact(0.5 * BETA_STAR)
P_TOUCH = point_contact(0.0)[0]
FRACTIONS = (0.9, 0.95, 0.975, 1.05)


@pytest.fixture(scope="module")
def wall():
    """One continuation in the load, from just above touching to beyond line contact."""
    loads = np.concatenate([np.linspace(1.02 * P_TOUCH, P_MID, 5), [f * P_STAR for f in FRACTIONS]])
    models = [assemble(wall_scene(P), N, contact_margin=0.5) for P in loads]
    s = (np.arange(N) + 0.5) / N
    guess = state_from_shape(models[0], (0.6 * np.cos(np.pi * s))[None], np.zeros((1, 2)))
    eqs = continuation(stack_models(models), guess)
    reps = [contact_report(m, y) for m, y in zip(models, np.asarray(eqs.y))]
    return loads, models, eqs, reps


def _forces(rep):
    return {p["node"]: p["force_n"] for p in rep["planes"]}


def _mid_curvature(y):
    th = np.asarray(y[:N])
    return (th[N // 2] - th[N // 2 - 1]) * N / L


def test_wall_solves_converge_stable_without_penetration(wall):
    loads, models, eqs, reps = wall
    assert bool(jnp.all(eqs.converged)) and bool(jnp.all(eqs.stable))
    for m, y, rep in zip(models, np.asarray(eqs.y), reps):
        assert rep["candidates_ok"]
        assert rep["max_penetration_m"] < 1e-8 * L
        top = np.asarray(node_positions(m, split_state(m, y)[0]))[0, :, 1].max()
        assert top <= H + 1e-8


def test_point_contact_force_matches_the_closed_form(wall):
    """At ``beta = beta*/2`` the midpoint alone carries ``Q`` (closed form, module doc)."""
    loads, _, _, reps = wall
    f = _forces(reps[4])
    assert loads[4] == pytest.approx(P_MID)
    assert sum(f.values()) == pytest.approx(Q_MID, rel=1e-2)
    assert f[N // 2] == pytest.approx(sum(f.values()), rel=1e-9)


def test_point_contact_becomes_line_contact_at_the_closed_form_load(wall):
    """The midpoint curvature (negative in point contact) extrapolates to zero at ``P*``
    (to the discretisation's O(N^-2)); below ``P*`` one node carries the force, beyond it the
    force moves to the ends of the flat interval; ``Q(P*)`` against ``Q*``."""
    loads, _, eqs, reps = wall
    ks = [_mid_curvature(y) for y in np.asarray(eqs.y)[5:8]]
    assert all(k < 0 for k in ks)
    fit = np.polyfit(np.asarray(FRACTIONS[:3]), ks, 2)
    roots = np.roots(fit).real
    onset = roots[np.argmin(np.abs(roots - 1.0))]
    assert onset == pytest.approx(1.0, abs=1e-2)
    below, beyond = _forces(reps[6]), _forces(reps[8])
    assert below[N // 2] > 0.999 * sum(below.values())
    assert beyond[N // 2 - 1] > 0.1 * sum(beyond.values()) and beyond[N // 2 + 1] > 0.1 * sum(beyond.values())
    assert abs(_mid_curvature(np.asarray(eqs.y)[8])) < 1e-6
    # contact force at the onset, interpolated between 0.975 P* and 1.05 P* (linear in P there)
    q1, q2 = sum(_forces(reps[7]).values()), sum(beyond.values())
    q_star = q1 + (q2 - q1) * (1 - 0.975) / (1.05 - 0.975)
    assert q_star == pytest.approx(Q_STAR, rel=1e-2)


def _end_and_force(model, P, h, y0):
    """End position (m) plus a hundredth of the total contact force (N): one scalar, so one
    reverse pass (the implicit adjoint) gives both partial derivatives."""
    m = model.with_scene(wall_scene(P, h))  # candidates are host-built topology: swap values only
    eq = solve(m, y0, stability=False, adjoint="implicit")
    q, _, mu = split_state(m, eq.y)
    x_end = node_positions(m, q)[0, -1, 0]
    return x_end + 0.01 * jnp.sum(mu)  # mu: dimensionless forces (B_ref / L_ref^2 = 1 N here)


@pytest.mark.slow
@pytest.mark.parametrize("i", [4, 8])
def test_gradients_with_contact_active_match_finite_differences(wall, i):
    """d(end position, total contact force)/d(load, wall height), point (i = 4) and line (8)
    contact, implicit adjoint against central differences."""
    loads, models, eqs, _ = wall
    y0 = jax.lax.stop_gradient(eqs.y[i])
    P0 = float(loads[i])
    fn = lambda P, h: _end_and_force(models[i], P, h, y0)  # noqa: E731
    grad = jax.grad(fn, argnums=(0, 1))(jnp.asarray(P0), jnp.asarray(H))
    for arg, step in ((0, 1e-4 * P0), (1, 1e-6)):
        plus = fn(P0 + step, H) if arg == 0 else fn(P0, H + step)
        minus = fn(P0 - step, H) if arg == 0 else fn(P0, H - step)
        fd = (float(plus) - float(minus)) / (2 * step)
        assert float(grad[arg]) == pytest.approx(fd, rel=1e-5, abs=1e-8)
        assert abs(fd) > 1e-3  # the contact force depends on both (a test that could fail)


def test_a_scene_without_contact_compiles_no_contact_term():
    free = assemble(wall_scene(20.0, contact=False), 8)
    touching = assemble(wall_scene(20.0), 8, contact_margin=0.5)
    assert "contact" not in free.effects and free.n_contacts == 0
    assert free.contact_pairs == () and free.contact_planes == ()
    assert "contact" in touching.effects and touching.n_contacts == 9  # every node against the wall
    r_free = kkt_residual(jnp.zeros(free.n_y), free)
    r_touch = kkt_residual(jnp.zeros(touching.n_y), touching)
    assert r_free.shape == (free.n_q + free.n_eq,)
    assert r_touch.shape == (r_free.shape[0] + 9,)
    jaxpr = str(jax.make_jaxpr(lambda y: kkt_residual(y, free))(jnp.zeros(free.n_y)))
    assert "sqrt" not in jaxpr  # no Fischer-Burmeister row, no distance: no contact term traced
    with pytest.raises(ValueError, match="declares no contact"):
        assemble(wall_scene(20.0, contact=False), 8, contact_margin=0.1)


def test_contact_scene_json_round_trip(tmp_path):
    sc = wall_scene(12.0)
    sc.save(tmp_path / "s.json")
    back = Scene.load(tmp_path / "s.json")
    assert back.to_dict() == sc.to_dict()
    assert back.contact[0].kind == "plane" and float(back.elements[0].radius) == RAD
    assert "contact" not in wall_scene(12.0, contact=False).to_dict()


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: Contact("c", "glue"), "kind"),
        (lambda: Contact("c", "plane", point=(0.0, 0.0)), "needs a point and a normal"),
        (lambda: Contact("c", "plane", point=(0.0, 0.0), normal=(0.0, 0.0)), "normal must be a non-zero"),
        (lambda: Contact("c", "elements", point=(0.0, 0.0)), "only meaningful for kind 'plane'"),
        (lambda: Contact("c", "elements", radius=-1.0), "radius must be > 0"),
        (lambda: Contact("c", "elements", exclusion=-1.0), "exclusion must be >= 0"),
        (lambda: Element("e", 1.0, "p", ConstantStiffness(1.0), radius=0.0), "radius must be > 0"),
    ],
)
def test_invalid_contact_inputs(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def test_contact_needs_a_radius_for_every_element():
    with pytest.raises(ValueError, match="needs a radius for element 'rod'"):
        Scene(elements=[Element("rod", 1.0, "p", ConstantStiffness(1.0))], supplies=[Supply("p", 0.0)],
              supports=[Support("c", "clamped", "rod", 0.0, (0.0, 0.0))], contact=[Contact("self", "elements")])


@pytest.mark.parametrize("d", [2, 3])
def test_segment_distances_against_dense_sampling(d):
    rng = np.random.default_rng(d)
    p0, p1, q0, q1, x = (rng.normal(size=(120, d)) for _ in range(5))
    t = np.linspace(0.0, 1.0, 201)
    P = p0[:, None] + t[None, :, None] * (p1 - p0)[:, None]
    Q = q0[:, None] + t[None, :, None] * (q1 - q0)[:, None]
    brute_ss = np.min(np.linalg.norm(P[:, :, None] - Q[:, None, :], axis=-1), axis=(1, 2))
    brute_ps = np.min(np.linalg.norm(x[:, None] - Q, axis=-1), axis=1)
    ss = segment_distance(p0, p1, q0, q1)
    spacing = (np.linalg.norm(p1 - p0, axis=1) + np.linalg.norm(q1 - q0, axis=1)) / 200
    assert np.all(ss <= brute_ss + 1e-12) and np.all(brute_ss - ss <= spacing)
    assert np.sum(ss < 1e-12) > 5 if d == 2 else True  # crossing planar segments: distance 0
    ps = point_segment_distance(x, q0, q1)
    assert np.all(ps <= brute_ps + 1e-12) and np.all(brute_ps - ps <= spacing)
    # the traced version agrees
    assert np.allclose(np.asarray(segment_distance(*(jnp.asarray(a) for a in (p0, p1, q0, q1)), xp=jnp)), ss)
    # parallel and degenerate segments
    par = segment_distance(np.array([0.0, 0, 0][:d]), np.array([1.0, 0, 0][:d]),
                           np.array([0.5, 1, 0][:d]), np.array([2.0, 1, 0][:d]))
    assert par == pytest.approx(1.0)


@pytest.mark.parametrize("d", [2, 3])
def test_broad_phase_finds_exactly_the_close_pairs(d):
    rng = np.random.default_rng(10 + d)
    rods = [np.cumsum(rng.normal(scale=0.1, size=(15, d)), axis=0) + rng.uniform(-1, 1, size=d) for _ in range(12)]
    reach = 0.05
    got = {tuple(r) for r in candidate_segment_pairs(rods, reach)}
    want = set()
    segs = [(i, k) for i, r in enumerate(rods) for k in range(len(r) - 1)]
    for a, (i, k) in enumerate(segs):
        for j, l in segs[a + 1:]:
            if segment_distance(rods[i][k], rods[i][k + 1], rods[j][l], rods[j][l + 1]) < 2 * reach:
                want.add((i, k, j, l))
    assert got == want and len(want) > 20


# -- the reconfigurable loop with contact (docs/theory/contact.md#the-loop) -----------------
def _crossings(nodes):
    """Pairs (inner segment, outer segment) whose centre lines meet, other than at the joints."""
    o, i = nodes[0], nodes[1]
    n = len(o) - 1
    d = segment_distance(i[:-1, None], i[1:, None], o[None, :-1], o[None, 1:])
    at_joints = {(0, 0), (0, n - 1), (n - 1, n // 2 - 1), (n - 1, n // 2)}
    return {(int(k), int(l)) for k, l in zip(*np.nonzero(d < 1e-12))} - at_joints


def test_loop_scene_declares_contact_only_when_asked():
    from jaxdeploy.rods.scenes.loop import loop_scene

    assert loop_scene(li_over_lo=0.6).contact == ()
    m = assemble(loop_scene(li_over_lo=0.6, contact_radius=1.75e-3), 16)
    assert "contact" in m.effects and m.n_contacts > 0
    # no candidate pairs the inner's first segment with the outer's end segments at joint A
    for p in m.contact_pairs:
        if p.element_a == 1 and p.element_b == 0:
            assert not (p.node == 1 and p.segment in (0, 15))


#: The CLI's default stiffness ratios (``jaxdeploy loop``: 9 values over 1e-2..1e2).
CLI_RATIOS = list(np.logspace(-2, 2, 9))


@pytest.mark.slow
@pytest.mark.parametrize("li", [0.55, 0.6, 0.65])
def test_loop_with_contact_never_crosses(li):
    """Without contact the inner arch crosses the outer element (l_i/l_o >= 0.55); with it, at
    the CLI's default 32 segments and over its default ratios: no crossing,
    ``min_gap_over_lo >= -1e-8``, converged, stable and in contact at every ratio."""
    from jaxdeploy.rods.scenes.loop import loop_sweep

    free, free_nodes = loop_sweep(li, CLI_RATIOS, return_nodes=True)
    assert any(_crossings(nd) for nd in free_nodes)
    rows, nodes = loop_sweep(li, CLI_RATIOS, contact_radius=1.75e-3, return_nodes=True)
    for r, nd in zip(rows, nodes):
        assert r["converged"] and r["stable"] and not r["crossed"], r
        assert r["min_gap_over_lo"] >= -1e-8 and r["in_contact"], r
        assert not _crossings(nd)


def test_a_crossing_reads_as_minus_the_contact_distance():
    """The crossing check of the contact homotopy (``crossed``: ``min_gap_over_lo`` below
    ``-CROSSING_TOL``): the drop-and-arch guess at l_i/l_o = 0.65, whose arch passes through
    the outer element, has ``element_gap = -2 r`` (centre lines that meet); the same guess at
    0.4 does not cross."""
    from jaxdeploy.rods.planar.contact import element_gap
    from jaxdeploy.rods.scenes.loop import loop_guess, loop_scene

    r = 1.75e-3
    for li, crossed in ((0.65, True), (0.4, False)):
        m = assemble(loop_scene(li_over_lo=li, contact_radius=r), 16)
        y = loop_guess(m)
        assert bool(_crossings(np.asarray(node_positions(m, split_state(m, y)[0])))) == crossed
        gap = element_gap(m, y, "inner", "outer")
        assert (gap == pytest.approx(-2 * r, abs=1e-12)) if crossed else gap > -2 * r


@pytest.mark.slow
def test_loop_cli_with_contact_at_its_defaults(capsys):
    """``jaxdeploy loop --li-over-lo 0.65 --contact --json`` (32 segments, 9 ratios): every row
    converged, stable, in contact, not crossed, ``min_gap_over_lo >= -1e-8``; exit 0."""
    import json

    from jaxdeploy.apps.cli import main

    rc = main(["loop", "--li-over-lo", "0.65", "--contact", "--json"])
    rows = json.loads(capsys.readouterr().out)["rows"]
    assert rc == 0 and [r["stiffness_ratio"] for r in rows] == pytest.approx(CLI_RATIOS)
    for r in rows:
        assert r["converged"] and r["stable"] and r["in_contact"] and not r["crossed"], r
        assert r["min_gap_over_lo"] >= -1e-8


@pytest.mark.slow
def test_rod_scene_cli_reports_contact_forces(tmp_path, capsys):
    """A cantilever pushed onto the ground: the ground carries part of the tip load (a
    moment balance about the clamp bounds it by the load), nothing penetrates."""
    import json

    from jaxdeploy.apps.cli import main

    sc = Scene(elements=[Element("rod", 1.0, "p", ConstantStiffness(1.0), start=(0.0, 0.05), radius=0.01)],
               supplies=[Supply("p", 0.0)], supports=[Support("clamp", "clamped", "rod", 0.0, (0.0, 0.05))],
               loads=[PointLoad("tip", "rod", 0.5, (0.0, -10.0))],
               contact=[Contact("ground", "plane", point=(0.0, 0.0), normal=(0.0, 2.0))])
    sc.save(tmp_path / "s.json")
    rc = main(["rod-scene", str(tmp_path / "s.json"), "--n-segments", "16", "--load-steps", "4", "--no-plot", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0 and out["converged"] and "contact" in out["effects"]
    f = out["contact"]["plane_forces_n"]["ground"]
    assert 0 < f < 10.0 and out["contact"]["max_penetration_m"] < 1e-9
    assert all(p["node"] > 8 for p in out["contact"]["touching"])  # beyond the load point
    ys = np.asarray(out["elements"][0]["nodes_m"])[:, 1]
    assert ys.min() >= 0.01 - 1e-9


def floors_scene(deltas, F, L=0.1, B=1e-3, r=2e-3):
    """Horizontal cantilevers ``c_i`` (length ``L``, stiffness ``B``, radius ``r``) clamped at
    ``(0, y_i)``, each under a tip load ``F`` downwards above its own floor (a plane item
    listing that element only) whose surface lies ``deltas[i]`` below the unloaded tube;
    consecutive tips joined by slack ties (the scene must be connected; never taut)."""
    from jaxdeploy.rods.planar.scene import Tie

    M = len(deltas)
    ys = [0.05 * i for i in range(M)]
    return Scene(
        elements=[Element(f"c{i}", L, "p", ConstantStiffness(B), start=(0.0, y), angle=0.0, radius=r)
                  for i, y in enumerate(ys)],
        supplies=[Supply("p", 0.0)],
        supports=[Support(f"clamp{i}", "clamped", f"c{i}", 0.0, (0.0, y), 0.0) for i, y in enumerate(ys)],
        loads=[PointLoad(f"tip{i}", f"c{i}", 1.0, (0.0, -F)) for i in range(M)],
        ties=[Tie(f"t{i}", (f"c{i}", 1.0), (f"c{i + 1}", 1.0), 10 * L) for i in range(M - 1)],
        contact=[Contact(f"floor{i}", "plane", elements=[f"c{i}"], point=(0.0, y - r - d), normal=(0.0, 1.0))
                 for i, (y, d) in enumerate(zip(ys, deltas))])


@pytest.mark.slow
def test_contact_on_the_host_packed_path_matches_small_solves_and_the_beam_closed_form():
    """26 cantilevers, each pressed onto its own floor (more than ``PACK_MIN_LEAVES`` array
    leaves: the solve reads the scene from host-stacked arrays, the contact radii and planes
    included). Each floor carries the tip reaction of a propped cantilever, ``R = F - 3 B d / L^3``
    (linear beam theory: the tip deflection ``(F - R) L^3 / (3 B)`` equals the gap ``d``), and
    the packed solve equals, element by element, the unpacked solve of a two-element scene."""
    from jaxdeploy.rods.planar.solve import PACK_MIN_LEAVES

    Lc, Bc, d0, n = 0.1, 1e-3, 1e-3, 4
    F = 4 * 3 * Bc * d0 / Lc**3  # the free tip would sink 4 d0: every tip lands
    M = 26
    deltas = [d0 * (1 + i / M) for i in range(M)]
    big = assemble(floors_scene(deltas, F), n)
    assert sum(isinstance(x, jax.Array) for x in jax.tree_util.tree_leaves(big)) > PACK_MIN_LEAVES
    eq = solve(big, stability=False)
    assert bool(eq.converged)
    rep = contact_report(big, eq)
    assert rep["max_penetration_m"] < 1e-12 and rep["candidates_ok"]
    forces = rep["plane_forces_n"]
    for i, d in enumerate(deltas):
        assert forces[f"floor{i}"] == pytest.approx(F - 3 * Bc * d / Lc**3, abs=0.02 * F)  # n = 4: ~1 %
    # against small (unpacked) solves of the first and last cantilevers
    small = assemble(floors_scene([deltas[0], deltas[-1]], F), n)
    assert sum(isinstance(x, jax.Array) for x in jax.tree_util.tree_leaves(small)) <= PACK_MIN_LEAVES
    eq_s = solve(small, stability=False)
    f_s = contact_report(small, eq_s)["plane_forces_n"]
    assert f_s["floor0"] == pytest.approx(forces["floor0"], rel=1e-9)
    assert f_s["floor1"] == pytest.approx(forces[f"floor{M - 1}"], rel=1e-9)
    rel = lambda x: x - x[:, :1]  # noqa: E731  (shapes relative to the clamps: the rows differ in height)
    np.testing.assert_allclose(rel(np.asarray(eq.nodes)[[0, M - 1]]), rel(np.asarray(eq_s.nodes)), atol=1e-12)


def test_assembling_contact_candidates_from_the_layout_compiles_nothing(count_compiles):
    """The layout's node positions for the broad phase come from NumPy on the host (eager JAX
    compiled a kernel per op and scene size: seconds, benchmarks/RESULTS_contact.md): beyond
    the layout guess's own stiffness evaluation, nothing compiles; they equal
    :func:`node_positions` of the layout state."""
    from jaxdeploy.rods.planar.discrete import _layout_nodes, initial_guess

    sc = floors_scene([1e-3, 2e-3, 3e-3], 1.0)
    initial_guess(assemble(floors_scene([1e-3, 2e-3, 3e-3], 2.0), 6))  # the layout guess's own (stiffness laws)
    with count_compiles() as c:
        m = assemble(sc, 6)
    assert c["n"] == 0 and m.n_contacts == 3 * 7
    np.testing.assert_allclose(_layout_nodes(m), np.asarray(node_positions(m, split_state(m, initial_guess(m))[0])),
                               atol=1e-15)
