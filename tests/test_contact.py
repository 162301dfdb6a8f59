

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
    # no candidate pairs a node with a segment inside a joint's neighbourhood on both members
    ex = 2.0 * 2 * 1.75e-3 / (0.175 * 0.6 / 16)  # exclusion (r_a + r_b) in inner segments
    for p in m.contact_pairs:
        if p.element_a == 1 and p.element_b == 0:  # inner node against outer segment
            assert not (p.node <= ex and p.segment < 1)


@pytest.mark.slow
@pytest.mark.parametrize("li", [0.55, 0.6, 0.65])
def test_loop_with_contact_never_crosses(li):
    """Without contact the inner arch crosses the outer element (l_i/l_o >= 0.55); with it:
    no crossing, ``min_gap_over_lo >= -1e-8``, converged and stable at every ratio."""
    from jaxdeploy.rods.scenes.loop import loop_sweep

    ratios = [100.0, 1.0, 0.01]
    free, free_nodes = loop_sweep(li, ratios, n_segments=16, return_nodes=True)
    assert any(_crossings(nd) for nd in free_nodes)
    rows, nodes = loop_sweep(li, ratios, n_segments=16, contact_radius=1.75e-3, return_nodes=True)
    for r, nd in zip(rows, nodes):
        assert r["converged"] and r["stable"], r
        assert r["min_gap_over_lo"] >= -1e-8 and r["in_contact"]
        assert not _crossings(nd)
