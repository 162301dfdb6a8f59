"""Fabrication files of a gridshell (``docs/theory/gridshells.md#fabrication-files``): the cut list's
shell lengths add up per rod to the rod's arc length on the net, the SVG is 1:1 in mm, the OBJ and
JSON reload to the deployed nodes, and the anchors are the net's boundary attachments."""

import csv
import json
import math
import re
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from jaxdeploy.apps.fabrication import SCALE_BAR_BAND_MM, SCALE_BAR_MM, SVG_MARGIN_MM, write_fabrication
from jaxdeploy.rods.gridshell import gridshell
from jaxdeploy.rods.gridshell.cutlist import cut_list, layout_nodes, rod_node_ranges
from jaxdeploy.rods.gridshell.nets import chebyshev_net, paraboloid

SVG = "{http://www.w3.org/2000/svg}"


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    s = paraboloid(0.3, 0.15)
    net = chebyshev_net(s, 0.09)
    shell = gridshell(net, s, 0.01)
    out = tmp_path_factory.mktemp("fab")
    X = layout_nodes(shell)
    rep = write_fabrication(out, net, shell, X, supplies="family", pressure={"s0": 4e4, "s1": 6e4})
    return net, shell, X, out, rep


def _rows(path):
    with open(path) as fh:
        return list(csv.DictReader(fh))


def test_shell_lengths_add_up_to_each_rods_arc_length(built):
    net, shell, _, out, _ = built
    els, rods = _rows(out / "cut_list.csv"), _rows(out / "rods.csv")
    assert len(els) == net.n_elements == len(shell.element_lengths) and len(rods) == net.n_rods
    for r, line in enumerate(net.rods):
        P = np.concatenate([net.attach_point[line.ends[0]][None], net.points[list(line.joints)],
                            net.attach_point[line.ends[1]][None]])
        arc = float(np.sum(np.linalg.norm(np.diff(P, axis=0), axis=1)))
        mine = [e for e in els if int(e["rod"]) == r]
        assert abs(sum(float(e["shell_length_m"]) for e in mine) - arc) < 1e-9
        assert abs(float(rods[r]["total_shell_length_m"]) - arc) < 1e-9
        # joint marks: in order along the rod, at the running sums of the shell lengths
        s = [float(t.split("@")[1]) for t in rods[r]["joints"].split(";")]
        ids = [int(t.split("@")[0]) for t in rods[r]["joints"].split(";")]
        assert ids == list(line.joints)
        np.testing.assert_allclose(s, np.cumsum([float(e["shell_length_m"]) for e in mine])[:-1], rtol=0, atol=1e-15)
        assert all(e["supply"] == ("s0" if line.direction == 0 else "s1") for e in mine)
        assert all(float(e["pressure_Pa"]) == (4e4 if line.direction == 0 else 6e4) for e in mine)
    for e in els:  # the paper's ratio: L = L_s / 1.75; R_s = 9.1 mm
        assert float(e["core_length_m"]) == pytest.approx(float(e["shell_length_m"]) / 1.75, rel=1e-15)
        assert float(e["shell_radius_m"]) == 9.1e-3


def test_svg_is_one_to_one_in_millimetres(built):
    net, _, _, out, rep = built
    root = ET.parse(out / "flat_pattern.svg").getroot()
    w, h = (float(re.fullmatch(r"([0-9.e+-]+)mm", root.get(k)).group(1)) for k in ("width", "height"))
    vb = [float(v) for v in root.get("viewBox").split()]
    assert vb == [0.0, 0.0, w, h]  # 1 user unit = 1 mm
    pts = np.concatenate([net.flat, net.attach_flat]) * 1e3
    ext = pts.max(axis=0) - pts.min(axis=0)
    assert abs(w - (ext[0] + 2 * SVG_MARGIN_MM)) < 1e-9 and abs(h - (ext[1] + 2 * SVG_MARGIN_MM + SCALE_BAR_BAND_MM)) < 1e-9
    # the rods drawn span exactly the pattern's extent, and each polyline has the rod's flat length
    drawn = []
    for k, pl in enumerate(root.iter(SVG + "polyline")):
        xy = np.array([[float(c) for c in p.split(",")] for p in pl.get("points").split()])
        drawn.append(xy)
        line = net.rods[k]
        flat_len = 1e3 * (net.step * (len(line.joints) - 1) + net.attach_length[line.ends[0]]
                          + net.attach_length[line.ends[1]])
        assert abs(np.sum(np.linalg.norm(np.diff(xy, axis=0), axis=1)) - flat_len) < 1e-9
    D = np.concatenate(drawn)
    np.testing.assert_allclose(D.max(axis=0) - D.min(axis=0), ext, rtol=0, atol=1e-9)
    assert len(drawn) == net.n_rods
    assert len(list(root.iter(SVG + "circle"))) == net.n_joints
    assert len([r for r in root.iter(SVG + "rect") if r.get("id", "").startswith("anchor")]) == len(net.attach_joint)
    bar = [ln for g in root.iter(SVG + "g") if g.get("id") == "scale_bar" for ln in g.iter(SVG + "line")][0]
    assert float(bar.get("x2")) - float(bar.get("x1")) == pytest.approx(SCALE_BAR_MM, abs=1e-12)
    assert rep["svg_extent_mm"]["width"] == pytest.approx(ext[0], abs=1e-9)


def test_obj_and_json_reload_to_the_nodes(built):
    trimesh = pytest.importorskip("trimesh")
    net, shell, X, out, _ = built
    text = (out / "deployed.obj").read_text()
    assert text.count("\no rod_") == net.n_rods
    V = np.asarray(trimesh.load(str(out / "deployed.obj")).vertices)
    ranges = rod_node_ranges(shell)
    want = np.concatenate([X[a:b + 1] for a, b in ranges])
    assert V.shape == want.shape and np.max(np.abs(V - want)) <= 1e-12
    doc = json.loads((out / "deployed.json").read_text())
    assert doc["schema"] == "jaxdeploy.gridshell.deployed/1" and doc["units"] == "m"
    for r, (a, b) in enumerate(ranges):
        np.testing.assert_array_equal(np.asarray(doc["rods"][r]["nodes"]), X[a:b + 1])
        # the joints' nodes on this rod are the net's joints
        J = np.asarray(doc["rods"][r]["nodes"])[doc["rods"][r]["joint_nodes"]]
        np.testing.assert_allclose(J, net.points[doc["rods"][r]["joints"]], atol=1e-12)


def test_anchors_are_the_boundary_attachments(built):
    net, _, _, out, _ = built
    rows = _rows(out / "anchors.csv")
    assert [int(r["anchor"]) for r in rows] == list(range(len(net.attach_joint)))
    P = np.array([[float(r[k]) for k in ("x_m", "y_m", "z_m")] for r in rows])
    np.testing.assert_array_equal(P, net.attach_point)
    assert np.max(np.abs(np.hypot(P[:, 0], P[:, 1]) - 0.3)) < 1e-12  # on the paraboloid's rim


def test_bad_options_are_refused(built):
    net, shell, X, out, _ = built
    with pytest.raises(ValueError, match="supplies"):
        cut_list(net, supplies="rod")
    with pytest.raises(ValueError, match="pressure"):
        cut_list(net, supplies="family", pressure={"s0": 1.0})
    with pytest.raises(ValueError, match="shell_ratio"):
        cut_list(net, shell_ratio=0.5)
    with pytest.raises(ValueError, match="lengths"):
        cut_list(net, np.ones(3))
    with pytest.raises(ValueError, match="deployed"):
        write_fabrication(out, net, shell, X[:-1])
    f = out / "cut_list.csv"
    with pytest.raises(ValueError, match="is a file"):
        write_fabrication(f, net, shell, X)
    assert math.isfinite(float(_rows(f)[0]["shell_length_m"]))
