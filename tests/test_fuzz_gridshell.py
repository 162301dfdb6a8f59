"""Property-based checks of gridshell deployment (``jaxdeploy.rods.gridshell``, the length
correction ``jaxdeploy.design.gridshell``, ``jaxdeploy gridshell``). Quick hypothesis profile
in the default run; ``JAXDEPLOY_FUZZ=thorough`` (with ``-m slow``) for the deployed solves.

Valid domain. Builder (quick): over radius, stiffness (a number or a law at a pressure),
segments, end conditions and weight, the gridshell has one rod per grid line, one element per
net edge and attachment, element lengths the step (interior) or the attachment chords, the
effect rule (gravity compiled exactly when a weight is given), and ``with_lengths`` changes
leaves only. Deployed (slow): a converged hemisphere has every rod end at its attachment and
both rods of every scissor joint at one point (measured from the nodes), and, as pure
geometric constraints predict (module doc), its shape does not depend on ``B`` and scales with
the radius (similarity, 1e-8). Invalid input: a ``ValueError`` naming the field, before any
tracing, or exit 2 with one line.
"""

import math
import os
import sys

import jax
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

sys.path.insert(0, os.path.dirname(__file__))
from _invalid_inputs import assert_cli_refused, assert_named_value_error  # noqa: E402

from jaxdeploy.design.gridshell import correct_lengths  # noqa: E402
from jaxdeploy.rods import gridshell as G  # noqa: E402
from jaxdeploy.rods.gridshell import nets as NT  # noqa: E402
from jaxdeploy.rods.core.stiffness import LinearStiffness  # noqa: E402

THOROUGH = os.environ.get("JAXDEPLOY_FUZZ") == "thorough"
PROFILE = settings(max_examples=60 if THOROUGH else 6, deadline=None, derandomize=not THOROUGH,
                   suppress_health_check=[HealthCheck.too_slow])
SOLVE_PROFILE = settings(max_examples=20 if THOROUGH else 2, deadline=None, derandomize=not THOROUGH,
                         suppress_health_check=[HealthCheck.too_slow])

_NETS = {}


def _net(radius, cells):
    """Hemisphere of ``radius`` and its Chebyshev net (the unit net scaled: nets are similar)."""
    key = (radius, cells)
    if key not in _NETS:
        s = NT.hemisphere(radius)
        _NETS[key] = (s, NT.chebyshev_net(s, NT.step_for_cells(s, cells)))
    return _NETS[key]


@PROFILE
@given(radius=st.floats(0.05, 2.0), stiffness=st.floats(1e-5, 1.0) | st.tuples(st.floats(0.0, 1e5)),
       segments=st.integers(1, 3), ends=st.sampled_from(["pinned", "clamped"]), weight=st.none() | st.floats(0.0, 1.0))
def test_gridshell_builder_bookkeeping(radius, stiffness, segments, ends, weight):
    s, net = _net(radius, 4)  # one net size: test_fuzz_spatial's and test_rods_nets' compile
    if isinstance(stiffness, tuple):
        law, pressure = LinearStiffness(1e-4, 1e-8), stiffness[0]
        sh = G.gridshell(net, s, law, pressure=pressure, segments=segments, ends=ends, weight=weight)
        B = 1e-4 + 1e-8 * pressure
    else:
        sh = G.gridshell(net, s, stiffness, segments=segments, ends=ends, weight=weight)
        B = stiffness
    m = sh.model
    assert m.n_rods == net.n_rods and len(sh.joint_nodes) == net.n_joints
    assert len(sh.element_edges) == net.n_elements == len(sh.element_lengths)
    assert m.n_edges == segments * net.n_elements
    assert ("gravity" in m.effects) == (weight is not None)  # declared effects only
    L = np.asarray(sh.element_lengths)
    assert np.all(L > 0) and np.all(L <= net.step * (1 + 1e-12))
    interior = np.isclose(L, net.step, rtol=1e-12)
    assert interior.sum() == net.n_elements - 2 * net.n_rods  # every element but the two attachments per rod
    assert len(sh.end_nodes) == 2 * net.n_rods
    np.testing.assert_allclose(sh.attach_point, np.concatenate([[net.attach_point[a], net.attach_point[b]]
                                                                for a, b in (r.ends for r in net.rods)]), atol=0)
    # attachments on the boundary circle z = 0, |x| = radius
    np.testing.assert_allclose(np.linalg.norm(sh.attach_point[:, :2], axis=1), radius, rtol=1e-9)
    assert np.max(np.abs(sh.attach_point[:, 2])) <= 1e-9 * radius
    np.testing.assert_allclose(np.asarray(m.pair_B), B, rtol=1e-12)  # B_eq(P) on every bending pair
    sh2 = G.with_lengths(sh, L * 1.01)  # new lengths: leaves only (same treedef: a jitted solve is reused)
    assert jax.tree_util.tree_structure(sh2) == jax.tree_util.tree_structure(sh)
    np.testing.assert_allclose(np.asarray(sh2.model.h).sum(), 1.01 * L.sum(), rtol=1e-12)


_REF = {}


def _deployed(radius, B):
    s, net = _net(radius, 2)
    sh = G.gridshell(net, s, B)
    return sh, G.solve_gridshell(sh, stability=False)


@pytest.mark.slow  # one compiled gridshell solve (~20 CPU s): the thorough run
@SOLVE_PROFILE
@given(radius=st.floats(0.1, 1.0), stiffness=st.floats(1e-4, 1e-1))
def test_deployed_gridshell_is_honest_similar_and_independent_of_stiffness(radius, stiffness):
    if "ref" not in _REF:
        _REF["ref"] = _deployed(0.25, 1e-3)
    ref_sh, ref_eq = _REF["ref"]
    sh, eq = _deployed(radius, stiffness)
    assert bool(eq.converged)
    X = np.asarray(eq.nodes)
    assert np.isfinite(X).all()
    assert np.max(np.linalg.norm(X[list(sh.end_nodes)] - sh.attach_point, axis=1)) <= 1e-9 * radius
    assert max(np.linalg.norm(X[a] - X[b]) for a, b in sh.joint_nodes) <= 1e-9 * radius
    np.testing.assert_allclose(X / radius, np.asarray(ref_eq.nodes) / 0.25, atol=1e-8)


# ---------------------------------------------------------------------------------------
_S, _N = _net(0.25, 4)
_SH = G.gridshell(_N, _S, 1e-3)
GRIDSHELL_INVALID = [
    ("net not a net", lambda: G.gridshell("net", _S, 1e-3), "net"),
    ("surface not a surface", lambda: G.gridshell(_N, "hemisphere", 1e-3), "surface"),
    ("surface not the net's", lambda: G.gridshell(_N, NT.hemisphere(0.5), 1e-3), "net's surface"),
    ("stiffness zero", lambda: G.gridshell(_N, _S, 0.0), "stiffness"),
    ("stiffness negative", lambda: G.gridshell(_N, _S, -1.0), "stiffness"),
    ("stiffness nan", lambda: G.gridshell(_N, _S, math.nan), "stiffness"),
    ("stiffness a string", lambda: G.gridshell(_N, _S, "1e-3"), "stiffness"),
    ("stiffness a boolean", lambda: G.gridshell(_N, _S, True), "stiffness"),
    ("stiffness a vector", lambda: G.gridshell(_N, _S, [1e-3, 2e-3]), "stiffness"),
    ("law not positive at the pressure", lambda: G.gridshell(_N, _S, LinearStiffness(-1.0, 0.0)), "stiffness"),
    ("pressure nan with a law", lambda: G.gridshell(_N, _S, LinearStiffness(1e-3, 1e-8), pressure=math.nan),
     "pressure"),
    ("pressure nan with a number", lambda: G.gridshell(_N, _S, 1e-3, pressure=math.nan), "pressure"),
    ("pressure a string", lambda: G.gridshell(_N, _S, LinearStiffness(1e-3, 1e-8), pressure="1"), "pressure"),
    ("segments zero", lambda: G.gridshell(_N, _S, 1e-3, segments=0), "segments"),
    ("segments a float", lambda: G.gridshell(_N, _S, 1e-3, segments=2.0), "segments"),
    ("segments a boolean", lambda: G.gridshell(_N, _S, 1e-3, segments=True), "segments"),
    ("ends unknown", lambda: G.gridshell(_N, _S, 1e-3, ends="free"), "ends"),
    ("weight negative", lambda: G.gridshell(_N, _S, 1e-3, weight=-1.0), "weight"),
    ("weight nan", lambda: G.gridshell(_N, _S, 1e-3, weight=math.nan), "weight"),
    ("weight a string", lambda: G.gridshell(_N, _S, 1e-3, weight="0.1"), "weight"),
    ("weight a vector", lambda: G.gridshell(_N, _S, 1e-3, weight=[0.1, 0.2]), "weight"),
    ("with_lengths wrong count", lambda: G.with_lengths(_SH, np.ones(3)), "lengths"),
    ("with_lengths nan", lambda: G.with_lengths(_SH, np.full(len(_SH.element_lengths), np.nan)), "lengths"),
    ("with_lengths zero", lambda: G.with_lengths(_SH, np.zeros(len(_SH.element_lengths))), "lengths"),
    ("with_lengths a string", lambda: G.with_lengths(_SH, "long"), "lengths"),
    ("with_lengths not a gridshell", lambda: G.with_lengths("shell", np.ones(3)), "shell"),
    ("solve_gridshell not a gridshell", lambda: G.solve_gridshell("shell"), "shell"),
    ("compare not a gridshell", lambda: G.compare_with_target("shell", None, _N, _S), "shell"),
    ("compare not an equilibrium", lambda: G.compare_with_target(_SH, None, _N, _S), "eq"),
    ("distance points not 3-d", lambda: G.distance_to_surface(_S, np.zeros((3, 2)), np.zeros((3, 2))), "points"),
    ("distance guess of another count", lambda: G.distance_to_surface(_S, np.zeros((3, 3)), np.zeros((2, 2))),
     "uv_guess"),
    ("distance surface not a surface", lambda: G.distance_to_surface("S", np.zeros((3, 3)), np.zeros((3, 2))),
     "surface"),
    ("distance points nan", lambda: G.distance_to_surface(_S, np.full((3, 3), np.nan), np.zeros((3, 2))),
     "points"),
    ("correction iterations zero", lambda: correct_lengths(_SH, _N, _S, iterations=0), "iterations"),
    ("correction iterations a float", lambda: correct_lengths(_SH, _N, _S, iterations=2.0), "iterations"),
    ("correction learning rate zero", lambda: correct_lengths(_SH, _N, _S, learning_rate=0.0), "learning_rate"),
    ("correction learning rate nan", lambda: correct_lengths(_SH, _N, _S, learning_rate=math.nan), "learning_rate"),
    ("correction regularisation negative", lambda: correct_lengths(_SH, _N, _S, reg=-1.0), "reg"),
    ("correction shell not a gridshell", lambda: correct_lengths("shell", _N, _S), "shell"),
    ("correction net not a net", lambda: correct_lengths(_SH, "net", _S), "net"),
    ("correction surface not a surface", lambda: correct_lengths(_SH, _N, "S"), "surface"),
]

#: (class, argv, words of the one line); ``{t}``: a folder with ``plain`` (a file). The three
#: classes of ``tests/test_fuzz_cli.py`` for ``gridshell`` stand beside these.
GRIDSHELL_CLI_INVALID = [
    ("cli height given for a hemisphere", ["gridshell", "--height", "0.1", "--no-plot"], "--height"),
    ("cli cap height zero", ["gridshell", "--surface", "cap", "--height", "0", "--cells", "2", "--no-plot"], "height"),
    ("cli cap height above the sphere", ["gridshell", "--surface", "cap", "--height", "0.6", "--cells", "2",
                                         "--no-plot"], "height"),
    ("cli paraboloid height negative", ["gridshell", "--surface", "paraboloid", "--height=-0.1", "--cells", "2",
                                        "--no-plot"], "height"),
    ("cli radius zero", ["gridshell", "--radius", "0", "--cells", "2", "--no-plot"], "radius"),
    ("cli radius given twice", ["gridshell", "--radius", "0.2", "--radius", "0.3"], "more than once"),
    ("cli cells not an integer", ["gridshell", "--cells", "2.5"], "--cells"),
    ("cli cells '--'", ["gridshell", "--cells=--"], "'--'"),
    ("cli segments zero", ["gridshell", "--segments", "0", "--no-plot"], "segments"),
    ("cli weight negative", ["gridshell", "--weight=-1", "--no-plot"], "weight"),
    ("cli weight nan", ["gridshell", "--weight", "nan"], "--weight"),
    ("cli pressure inf", ["gridshell", "--pressure", "inf"], "--pressure"),
    ("cli pressure with a negative stiffness", ["gridshell", "--pressure=-1e9", "--cells", "2", "--no-plot"],
     "stiffness"),
    ("cli design iterations zero", ["gridshell", "--design", "--iterations", "0", "--no-plot"], "iterations"),
    ("cli iterations without --design", ["gridshell", "--iterations", "5", "--no-plot"], "--design"),
    ("cli output folder is a file", ["gridshell", "--out", "{t}/plain"], "is a file"),
    ("cli output under a file", ["gridshell", "--out", "{t}/plain/g"], "is a file"),
]

TABLES = {"gridshell deployment": GRIDSHELL_INVALID + GRIDSHELL_CLI_INVALID}


@pytest.mark.parametrize("name,make,field", GRIDSHELL_INVALID, ids=[c[0] for c in GRIDSHELL_INVALID])
def test_invalid_gridshell_input_is_a_named_value_error(name, make, field, count_compiles):
    with count_compiles() as c:
        assert_named_value_error(name, make, field)
    # nothing traced: no net, solve or distance compiled (evaluating a stiffness law eagerly
    # compiles its two array operations)
    assert c["n"] <= (2 if "law" in name else 0), f"{name}: {c['n']} compilations before the refusal"


@pytest.mark.parametrize("name,argv,words", GRIDSHELL_CLI_INVALID, ids=[c[0] for c in GRIDSHELL_CLI_INVALID])
def test_invalid_gridshell_cli_input_exits_2_with_one_line(name, argv, words, tmp_path, capsys):
    (tmp_path / "plain").write_text("x")
    assert_cli_refused([a.replace("{t}", str(tmp_path)) for a in argv], capsys, words)


def test_gridshell_cli_unwritable_output_is_refused_before_work(tmp_path, capsys, monkeypatch):
    """A read-only output folder (simulated: this suite may run as root)."""
    ro = tmp_path / "ro"
    ro.mkdir()
    real_access = os.access
    monkeypatch.setattr(os, "access", lambda p, m: False if str(p) == str(ro) else real_access(p, m))
    assert_cli_refused(["gridshell", "--out", str(ro / "g")], capsys, "not writable")
