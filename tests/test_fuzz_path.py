"""Property-based checks of the deployment path (``jaxdeploy.rods.path``) and of
``jaxdeploy deploy-path``. Quick hypothesis profile in the default run;
``JAXDEPLOY_FUZZ=thorough`` for more examples.

Valid domain: a cantilever inflated as the paper's tube (frames, nucleation side,
fluctuation level and seed drawn). The frames' volumes rise from 0; bulged fractions stay in
[0, 1] and never shrink; lengths never shrink and never pass the element's length (its cap);
nothing is NaN. Every frame reported converged is re-checked independently of the solver,
from its nodes alone: the rod is inextensible at the frame's length, clamped at the origin,
and its Lagrangian is stationary (``jax.grad`` of the energy of the frame's model, multipliers
fitted by least squares to the constraint Jacobian). At full deployment the tip deflection is
the closed form ``F L^3 / (3 B_eq)``. Invalid input: a ``ValueError`` naming the field before
anything is traced (the inflation sequence included), or exit 2 with one line.
"""

import json
import math
import os
import sys

import jax
import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

sys.path.insert(0, os.path.dirname(__file__))
from _invalid_inputs import assert_cli_refused, assert_named_value_error  # noqa: E402

from jaxdeploy.rods.planar import discrete as R  # noqa: E402
from jaxdeploy.rods import path as P  # noqa: E402
from jaxdeploy.rods.scenes import cantilever_scene  # noqa: E402
from jaxdeploy.rods.scenes.wing import wing_scene  # noqa: E402

THOROUGH = os.environ.get("JAXDEPLOY_FUZZ") == "thorough"
PATH_PROFILE = settings(max_examples=30 if THOROUGH else 1, deadline=None, derandomize=not THOROUGH,
                        suppress_health_check=[HealthCheck.too_slow])

F_TIP, L_TIP, B_TIP, N_SEG, STEPS = 1e-4, 0.2, 2e-3, 8, 120


def _stationarity(model, nodes):
    """Max-norm of ``grad E + J^T lam`` at the state rebuilt from ``nodes`` (E, n+1, 2), with
    ``lam`` the least-squares multipliers: zero at an equilibrium, whoever computed it."""
    d = np.diff(nodes, axis=1)
    theta = np.arctan2(d[..., 1], d[..., 0])
    y = R.state_from_shape(model, theta, nodes[:, 0])
    q = y[: model.n_q]
    g = np.asarray(jax.grad(R.energy, argnums=1)(model, q))
    J = np.asarray(jax.jacfwd(lambda x: R.constraints(model, x))(q))
    lam = np.linalg.lstsq(J.T, -g, rcond=None)[0]
    return float(np.max(np.abs(g + J.T @ lam)))


@pytest.mark.slow  # 10 s of compiles; the thorough profile (-m "slow or not slow") runs it, test_rods_path.py covers paths by default
@PATH_PROFILE
@example(frames=4, nucleation="start", fluctuation=0.125, seed=39)  # found thorough: stiff share 0.998 at v_end
@example(frames=4, nucleation="start", fluctuation=0.25, seed=4)  # found thorough: 0.4 % short of L_s
@given(frames=st.integers(3, 6) if THOROUGH else st.just(4),
       nucleation=st.sampled_from(P.NUCLEATION), fluctuation=st.just(0.0) | st.floats(0.0, 0.3),
       seed=st.integers(0, 50))
def test_deployment_path_frames_are_honest(frames, nucleation, fluctuation, seed):
    scene = cantilever_scene((0.0, -F_TIP), L_TIP, B_TIP)
    network = P.network_for_scene(scene, fluctuation=fluctuation, seed=seed)
    pr = P.deployment_path(scene, network, frames=frames, inflation_steps=STEPS, n_segments=N_SEG,
                           nucleation=nucleation)
    v, s, L = pr.volume, pr.fraction[:, 0], pr.lengths[:, 0]
    assert v[0] == 0.0 and np.all(np.diff(v) > 0)
    assert np.all((s >= 0) & (s <= 1)) and np.all(np.diff(s) >= -1e-12)
    core = network.elements[0].tube.length
    assert np.all(np.diff(L) >= -1e-12) and np.all(L <= L_TIP * (1 + 1e-12)) and np.all(L >= float(core) * (1 - 1e-12))
    assert len(pr.result) == frames and pr.ok == bool(np.all(pr.converged))
    pm = P.PathModel(scene, pr.states, [P.bare_tube_stiffness(e.tube) for e in network.elements], N_SEG, nucleation)
    for i in np.flatnonzero(pr.converged):
        nodes = pr.nodes[i]
        assert np.isfinite(nodes).all() and math.isfinite(pr.min_eigenvalue[i])
        seg = np.linalg.norm(np.diff(nodes[0], axis=0), axis=1)
        np.testing.assert_allclose(seg, L[i] / N_SEG, rtol=1e-9)  # inextensible at the frame's length
        np.testing.assert_allclose(nodes[0, 0], 0.0, atol=1e-12)  # clamped at the origin
        assert _stationarity(pm.at(v[i]), nodes) <= 1e-8
    bent = pr.nodes[-1].copy()  # the check can fail: a shape bent off the equilibrium is not stationary
    bent[0, :, 1] += 1e-3 * (bent[0, :, 0] / L_TIP) ** 2 * L_TIP
    assert _stationarity(pm.at(v[-1]), bent) > 1e-6
    # without fluctuations: fully bulged at v_end (stiff share 1, B_eq over the whole element) at
    # the nominal length L_s; with them, within 1 % of both (v_end is 1.02 times the nominal
    # full-deployment volume: found by the thorough run, documented in docs/reliability.md)
    share = pr.states.stiff_share[-1, 0]
    assert pr.converged[-1]
    if fluctuation == 0.0:
        assert share == 1.0 and L[-1] == pytest.approx(L_TIP, rel=1e-9)
    else:
        assert share >= 0.99 and 0.99 * L_TIP <= L[-1] <= L_TIP * (1 + 1e-12)
    if share == 1.0:  # B_eq everywhere (the bare tube is 14 times softer); 8 segments: 1 % discretisation
        assert pr.nodes[-1, 0, -1, 1] == pytest.approx(-F_TIP * L[-1] ** 3 / (3 * B_TIP), rel=1.5e-2)
    doc = json.loads(json.dumps(pr.to_dict(), allow_nan=False))  # strict: no NaN in the frames JSON
    assert doc["schema"] == P.SCHEMA and len(doc["frames"]) == frames


# ---------------------------------------------------------------------------------------
_SC = cantilever_scene((0.0, -1e-6), 0.2, 2e-3)


_WING_NETWORK = P.network_for_scene(wing_scene())


def _dp(**kw):
    return lambda: P.deployment_path(_SC, **kw)


PATH_INVALID = [
    ("network_for_scene scene not a Scene", lambda: P.network_for_scene("wing"), "scene"),
    ("network_for_scene length ratio zero", lambda: P.network_for_scene(_SC, length_ratio=0.0), "length_ratio"),
    ("network_for_scene length ratio one", lambda: P.network_for_scene(_SC, length_ratio=1.0), "length_ratio"),
    ("network_for_scene length ratio nan", lambda: P.network_for_scene(_SC, length_ratio=math.nan), "length_ratio"),
    ("network_for_scene fluctuation negative", lambda: P.network_for_scene(_SC, fluctuation=-0.1), "fluctuation"),
    ("network_for_scene fluctuation a string", lambda: P.network_for_scene(_SC, fluctuation="0.1"), "fluctuation"),
    ("network_for_scene fluctuation too large", lambda: P.network_for_scene(_SC, fluctuation=100.0), "amplitude"),
    ("network_for_scene seed a float", lambda: P.network_for_scene(_SC, seed=1.5), "seed"),
    ("network_for_scene seed a string", lambda: P.network_for_scene(_SC, seed="a"), "seed"),
    ("network_for_scene seed negative", lambda: P.network_for_scene(_SC, seed=-1), "seed"),
    ("network_for_scene core radius zero", lambda: P.network_for_scene(_SC, radius=0.0), "R"),
    ("network_for_scene shell narrower than the core", lambda: P.network_for_scene(_SC, shell_radius=1e-3),
     "shell_radius"),
    ("deployment_path scene not a Scene", lambda: P.deployment_path("wing"), "scene"),
    ("frames one", _dp(frames=1), "frames"),
    ("frames a float", _dp(frames=4.0), "frames"),
    ("frames a boolean", _dp(frames=True), "frames"),
    ("inflation steps zero", _dp(inflation_steps=0), "inflation_steps"),
    ("inflation steps a boolean", _dp(inflation_steps=True), "inflation_steps"),
    ("max refine negative", _dp(max_refine=-1), "max_refine"),
    ("max refine above twelve", _dp(max_refine=13), "max_refine"),
    ("max refine a boolean", _dp(max_refine=True), "max_refine"),
    ("snap tolerance zero", _dp(snap_tol=0.0), "snap_tol"),
    ("snap tolerance nan", _dp(snap_tol=math.nan), "snap_tol"),
    ("bisection tolerance zero", _dp(bisect_rtol=0.0), "bisect_rtol"),
    ("bisection tolerance above one", _dp(bisect_rtol=2.0), "bisect_rtol"),
    ("branch amplitude negative", _dp(branch_amplitude=-0.1), "branch_amplitude"),
    ("nucleation unknown", _dp(nucleation="middle"), "nucleation"),
    ("network not a Network", _dp(network="net"), "network"),
    ("network of another element count", lambda: P.deployment_path(_SC, _WING_NETWORK),
     "one inflatable per scene element"),
    ("v_end zero", _dp(v_end=0.0), "v_end"),
    ("v_end nan", _dp(v_end=math.nan), "v_end"),
    ("v_end a string", _dp(v_end="1e-6"), "v_end"),
    ("n_segments one, before the sequence", _dp(n_segments=1), "n_segments"),
    ("n_segments a float", _dp(n_segments=8.0), "n_segments"),
    ("stability tolerance nan", _dp(stability_tol=math.nan), "stability_tol"),
    ("linear solver unknown", _dp(linear_solver="qr"), "linear_solver"),
    ("max steps zero", _dp(max_steps=0), "max_steps"),
    ("segment_profile nucleation unknown", lambda: P.segment_profile([0.5], [0.1], 4, "middle"), "nucleation"),
    ("segment_profile n zero", lambda: P.segment_profile([0.5], [0.1], 0), "n"),
    ("segment_profile n a float", lambda: P.segment_profile([0.5], [0.1], 4.5), "n"),
    ("segment_profile phi nan", lambda: P.segment_profile([math.nan], [0.1], 4), "phi"),
    ("segment_profile ratio zero", lambda: P.segment_profile([0.5], [0.0], 4), "ratio"),
    ("segment_profile shapes differ", lambda: P.segment_profile([0.5, 0.2], [0.1, 0.1, 0.1], 4), "phi and ratio"),
    ("segment_profile phi 2-d", lambda: P.segment_profile([[0.5]], [[0.1]], 4), "phi and ratio"),
    ("bare_tube_stiffness not a tube", lambda: P.bare_tube_stiffness("tube"), "tube"),
    ("element_states not a sequence", lambda: P.element_states("seq", None), "seq"),
    ("PathModel scene not a Scene", lambda: P.PathModel("scene", None, [1.0], 4, "start"), "scene"),
    ("PathModel nucleation unknown", lambda: P.PathModel(_SC, None, [1.0], 4, "x"), "nucleation"),
]

#: (class, argv, words of the one line); ``{t}``: the fixture's folder. The seven classes of
#: ``tests/test_fuzz_cli.py`` for ``deploy-path`` stand beside these.
PATH_CLI_INVALID = [
    ("cli n-segments one", ["deploy-path", "wing", "--n-segments", "1"], "n_segments"),
    ("cli n-segments not an integer", ["deploy-path", "wing", "--n-segments", "x"], "--n-segments"),
    ("cli nucleation unknown", ["deploy-path", "wing", "--nucleation", "middle"], "--nucleation"),
    ("cli inflation steps zero", ["deploy-path", "wing", "--inflation-steps", "0"], "inflation_steps"),
    ("cli seed negative", ["deploy-path", "wing", "--seed=-1"], "seed"),
    ("cli seed not an integer", ["deploy-path", "wing", "--seed", "1.5"], "--seed"),
    ("cli fluctuation negative", ["deploy-path", "wing", "--fluctuation=-0.1"], "--fluctuation"),
    ("cli fluctuation nan", ["deploy-path", "wing", "--fluctuation", "nan"], "--fluctuation"),
    ("cli frames not an integer", ["deploy-path", "wing", "--frames", "2.5"], "--frames"),
    ("cli frames given twice", ["deploy-path", "wing", "--frames", "3", "--frames", "4"], "more than once"),
    ("cli frames '--'", ["deploy-path", "wing", "--frames=--"], "'--'"),
    ("cli weight inf", ["deploy-path", "wing", "--weight", "inf"], "--weight"),
    ("cli scene truncated", ["deploy-path", "{t}/cut.json"], "not valid JSON"),
    ("cli scene not text", ["deploy-path", "{t}/binary.json"], "cannot be read"),
    ("cli scene a 3D scene", ["deploy-path", "{t}/scene3d.json"], "unknown"),
    ("cli scene dangling supply", ["deploy-path", "{t}/dangling.json"], "supply"),
    ("cli scene name misspelt", ["deploy-path", "wingg"], "no such file"),
    ("cli no scene", ["deploy-path"], "scene"),
]

TABLES = {"paths": PATH_INVALID + PATH_CLI_INVALID}


@pytest.mark.parametrize("name,make,field", PATH_INVALID, ids=[c[0] for c in PATH_INVALID])
def test_invalid_path_input_is_a_named_value_error(name, make, field, count_compiles):
    with count_compiles() as c:
        assert_named_value_error(name, make, field)
    assert c["n"] == 0, f"{name}: {c['n']} compilations before the refusal"


@pytest.fixture
def path_files(tmp_path):
    _SC.save(tmp_path / "good.json")
    (tmp_path / "cut.json").write_text((tmp_path / "good.json").read_text()[:40])
    (tmp_path / "binary.json").write_bytes(b"\xff\xfe\x00")
    d = json.loads((tmp_path / "good.json").read_text())
    d["elements"][0]["supply"] = "q"
    (tmp_path / "dangling.json").write_text(json.dumps(d))
    (tmp_path / "scene3d.json").write_text(json.dumps({"elements": [], "supplies": [], "loads3d": []}))
    return tmp_path


@pytest.mark.parametrize("name,argv,words", PATH_CLI_INVALID, ids=[c[0] for c in PATH_CLI_INVALID])
def test_invalid_path_cli_input_exits_2_with_one_line(name, argv, words, path_files, capsys):
    assert_cli_refused([a.replace("{t}", str(path_files)) for a in argv], capsys, words)
