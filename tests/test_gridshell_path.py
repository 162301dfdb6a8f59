"""A gridshell inflated from flat (jaxdeploy.rods.gridshell.path, docs/theory/path.md#gridshell-from-flat):
the flat first frame in tension, the mode summary (bumps, symmetries), the schedules and their
validation, the CLI's refusals; the whole path (slow) ends on the released dome."""

import json
import subprocess
import sys

import numpy as np
import pytest

from jaxdeploy.rods.gridshell.nets import chebyshev_net, hemisphere, step_for_cells
from jaxdeploy.rods.gridshell.path import (BUMP_THRESHOLD, flat_gridshell, gridshell_path, joint_symmetries,
                                           mode_summary)
from jaxdeploy.rods.gridshell.schedule import Schedule, schedule_from_dict, sequential, simultaneous

R = 0.25


@pytest.fixture(scope="module")
def net4():
    s = hemisphere(R)
    return s, chebyshev_net(s, step_for_cells(s, 4))


def test_symmetries_of_heights(net4):
    _, net = net4
    i, j = np.asarray(net.index).T.astype(float)
    assert set(joint_symmetries(net, 1.0 - i**2 - j**2)) == {"rot90", "rot180", "rot270", "mirror_u", "mirror_v",
                                                             "mirror_diag", "mirror_antidiag"}
    assert set(joint_symmetries(net, i)) == {"mirror_v"}  # odd in i, even in j
    assert "rot180" in joint_symmetries(net, i * j) and "rot90" not in joint_symmetries(net, i * j)


def test_bumps_count_local_extrema_above_the_threshold(net4):
    s, net = net4
    shell = flat_gridshell(net, s)
    X = np.zeros((shell.model.n_nodes, 3))
    i, j = np.asarray(net.index).T.astype(float)
    for k, (a, _) in enumerate(shell.joint_nodes):
        X[a, 2] = np.cos(np.pi * i[k] / 8) * np.cos(np.pi * j[k] / 8)  # one bump at the centre
    ms = mode_summary(shell, net, X, R)
    assert ms["bumps"] == 1 and ms["maxima"] == 1 and ms["apex_height"] == pytest.approx(1.0)
    for k, (a, _) in enumerate(shell.joint_nodes):  # two bumps of opposite sign along i
        X[a, 2] = np.sin(np.pi * i[k] / 3.5) * np.cos(np.pi * j[k] / 8)
    ms = mode_summary(shell, net, X, R)
    assert ms["maxima"] == 1 and ms["minima"] == 1 and "rot90" not in ms["symmetry"]
    X[:, 2] *= BUMP_THRESHOLD / 2  # the threshold is relative: the count does not change with the scale
    assert mode_summary(shell, net, X, R)["bumps"] == 2


def test_schedules_and_their_validation():
    sc = sequential(["u", "v"])
    np.testing.assert_allclose(sc.volumes([0.0, 0.25, 0.5, 0.75, 1.0], ["u", "v"]),
                               [[0, 0], [0.5, 0], [1, 0], [1, 0.5], [1, 1]])
    assert schedule_from_dict(sc.to_dict()).knots == sc.knots
    np.testing.assert_allclose(simultaneous(["main"]).volumes([0.3], ["main"]), [[0.3]])
    with pytest.raises(ValueError, match="schedule.supplies"):
        sequential(["u"]).check(["u", "v"])
    with pytest.raises(ValueError, match="schedule.supplies"):
        Schedule({"u": [[0, 0], [1, 1.5]]})
    with pytest.raises(ValueError, match="schedule.supplies"):
        Schedule({"u": [[0, 0.5], [1, 0.2]]})
    with pytest.raises(ValueError, match="schedule.supplies"):
        Schedule({"u": [[0, 0], [0.5, 1]]})
    with pytest.raises(ValueError, match="schedule"):
        schedule_from_dict({"supply": {}})




def test_rows_network_declares_one_supply_per_family(net4):
    from jaxdeploy.rods.gridshell.path import gridshell_network

    s, net = net4
    shell = flat_gridshell(net, s)
    nw = gridshell_network(shell, net, "rows")  # the Network refused undeclared supplies 'u'/'v' before
    assert nw.supply_names == ("u", "v")
    fam = [e.supply for e in nw.elements]
    n_u = sum(len(line.joints) + 1 for line in net.rods if line.direction == 0)
    assert fam.count("u") == n_u and fam.count("v") == len(fam) - n_u and n_u == len(fam) // 2
    assert gridshell_network(shell, net, "single").supply_names == ("main",)

def test_path_refuses_a_schedule_that_misses_a_supply_before_compiling(net4, count_compiles):
    s, net = net4
    with count_compiles() as c:
        with pytest.raises(ValueError, match=r"schedule\.supplies.*missing \['v'\]"):
            gridshell_path(net, s, frames=3, supplies="rows", schedule=sequential(["u"]))
        with pytest.raises(ValueError, match=r"schedule\.supplies.*unknown \['u', 'v'\]"):
            gridshell_path(net, s, frames=3, supplies="single", schedule=sequential(["u", "v"]))
    assert c["n"] == 0

def _cli(*args):
    return subprocess.run([sys.executable, "-m", "jaxdeploy.apps.cli", "deploy-path", "gridshell", *args],
                          capture_output=True, text=True)


def test_cli_refuses_bad_input(tmp_path):
    r = _cli("--frames", "1", "--cells", "4")
    assert r.returncode == 2 and "--frames" in r.stderr and "Traceback" not in r.stderr
    bad = tmp_path / "s.json"
    bad.write_text(json.dumps({"supplies": {"u": [[0, 0], [1, 1]]}}))
    r = _cli("--frames", "3", "--cells", "4", "--supplies", "rows", "--schedule", str(bad))
    assert r.returncode == 2 and "schedule.supplies" in r.stderr


@pytest.mark.slow
def test_first_frame_is_flat_and_in_tension(net4):
    from jaxdeploy.rods.spatial import solve, stretches

    s, net = net4
    res = gridshell_path(net, s, frames=2, max_refine=0, bisect_tol=0.5)
    p = res["path"]
    assert p.converged[0] and p.stable[0]
    assert np.max(np.abs(p.nodes[0][:, 2])) < 1e-9 * R  # flat
    eps = np.asarray(stretches(res["model_at"](p.t[0]), p.equilibria[0].x))
    assert np.all(eps > 0)  # every edge stretched: the undeployed network is in tension
    assert res["frames"][0]["bumps"] == 0
    del solve


@pytest.mark.slow
@pytest.mark.xfail(reason="known (docs/theory/path.md#gridshell-from-flat, status): the dome-up lift passes the "
                          "out-of-plane buckling smoothly, but an in-plane mode of the grid lines loses stability at "
                          "t = 0.155 and the path does not yet follow that branch to full deployment", strict=False)
def test_path_ends_on_the_released_dome(net4):
    s, net = net4
    res = gridshell_path(net, s, frames=4)
    assert res["path"].converged.all()
    assert res["final"]["all_deployed"] and res["final"]["max_node_distance"] < 1e-3 * R


@pytest.mark.slow
def test_cli_writes_the_frames_json_and_figures(tmp_path):
    r = _cli("--cells", "4", "--frames", "3", "--out", str(tmp_path), "--json")
    assert r.returncode in (0, 1), r.stderr
    out = json.loads(r.stdout)
    fr = out["frames"]
    assert len(fr) == 3 and {"volume", "pressures", "lengths", "converged", "stable", "min_eigenvalue",
                             "apex_height", "bumps", "symmetry"} <= set(fr[0])
    assert set(out["final"]) >= {"matches_released_dome", "max_node_distance"}
    assert isinstance(out["bifurcations"], list) and isinstance(out["snaps"], list)
    for name in ("gridshell_path.json", "gridshell_path.gif", "gridshell_path_strip.png", "gridshell_path_pressure.png"):
        assert (tmp_path / name).stat().st_size > 0




def test_swap_reflection_distance_is_zero_for_mirror_images(net4):
    from jaxdeploy.apps.examples.sequential import swap_reflection_distance

    _, net = net4
    P = np.asarray(net.points, float)
    i, j = np.asarray(net.index).T.astype(float)
    A = P + np.stack([0.01 * i, 0.0 * i, 0.002 * i * j + 0.003 * i], axis=1)  # an end state that favours u
    idx = {(int(a), int(b)): k for k, (a, b) in enumerate(np.asarray(net.index))}
    B = A[[idx[(int(b), int(a))] for a, b in np.asarray(net.index)]][:, [1, 0, 2]]  # its u <-> v mirror image
    assert swap_reflection_distance(net, A, B) < 1e-15
    assert np.max(np.linalg.norm(A - B, axis=1)) > 1e-3  # distinct as states, one up to the symmetry
    assert swap_reflection_distance(net, A, A) > 1e-3  # A is not its own mirror image

@pytest.mark.slow
@pytest.mark.xfail(reason="known (docs/theory/path.md#gridshell-from-flat, sequential deployment): the u-then-v path "
                          "passes an in-plane bifurcation (t = 0.077) and an out-of-plane loss (t = 0.1125), and no "
                          "solve converges past t = 0.1135: neither end state is reached yet", strict=False)
def test_two_schedules_end_in_two_different_stable_states():
    from jaxdeploy.apps.examples.sequential import schedule_end_states

    out = schedule_end_states(radius=R, cells=4, frames=3)
    for label in ("u_then_v", "v_then_u"):
        end = out[label]
        assert end["all_converged"] and end["stable"] and end["min_eigenvalue"] > 0, (label, end)
        assert np.isfinite(end["energy_J"])
    assert out["max_joint_distance"] > 1e-3 * R  # two different end states of the same deployed network

def test_jump_substeps_spread_a_nucleation_over_inner_steps():
    from jaxdeploy.rods.gridshell.path import jump_substeps, lift_load

    s = np.linspace(0.0, 1.0, 5)
    L = np.array([[1.0, 1.0], [1.01, 1.0], [1.02, 1.35], [1.03, 1.36], [1.04, 1.37]])  # element 1 jumps by 0.35
    inner = jump_substeps(s, L, 0.1)
    np.testing.assert_allclose(inner, 0.25 + 0.25 * np.arange(5) / 4)  # both ends and ceil(3.5) - 1 = 3 inside
    assert jump_substeps(s, L, 0.5).size == 0  # no change beyond the step: nothing inserted
    with pytest.raises(ValueError, match="max_length_step"):
        jump_substeps(s, L, 0.0)
    assert lift_load(30.0, 2e-4, 0.25) == pytest.approx(30.0 * 2e-4 / 0.25**3)
    with pytest.raises(ValueError, match="lift"):
        lift_load(-1.0, 2e-4, 0.25)
