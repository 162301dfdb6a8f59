"""Reconfiguration of a two-element loop by pressure (Fig. 3c-d analogue).

Reference scene (``docs/theory/rods.md#paper-scenes``): an outer element of length ``l_o`` whose two ends are pinned
together at joint A, and an inner element of length ``l_i`` from A to the outer element's
midpoint M, pinned at both ends; each element on its own supply. Without the inner element
the outer closes into the torque-free "drop" elastica of zero chord
(``2 E(k) = K(k)``, ``k ~ 0.909``), whose |AM| is ``k l_o / K(k) ~ 0.39 l_o``; the outer can open
|AM| to at most ``l_o / 2``. An inner element longer than |AM| is therefore held in
compression: stiff (high ``B_i``) it pushes the loop open, soft it buckles, and the loop
reconfigures as ``B_o / B_i`` varies.

Gauge: A is pinned at the origin and M rides a roller on the x axis. These supports are
statically determinate, so their reactions vanish at equilibrium (the loop is self-equilibrated).

Branch choice: the inner element bulges towards +y, selected by the initial guess (first
mode) and by an imperfection, a natural curvature ``imperfection / l_i`` (default 1e-3) of
the inner element that unfolds the pitchfork where the inner element straightens; the
sweep runs from the buckled end (large ``B_o/B_i``) down, each step warm-started.
Contact (``contact_radius``, ``docs/theory/contact.md``): without it the inner arch crosses
the outer element for ``l_i/l_o >= 0.55``; with it both elements are tubes of that radius
(the shell radius ``R_s``) whose centre lines stay ``2 R_s`` apart outside the documented
neighbourhoods of the joints A and M.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from jaxdeploy import _validate as V
from jaxdeploy._roots import bracketed_root
from jaxdeploy.rods.discrete import (Model, assemble, node_positions, scales, split_state, state_from_shape,
                                     with_contact_candidates)
from jaxdeploy.rods.scene import Contact, Element, Joint, Scene, Supply, Support
from jaxdeploy.rods.solve import continuation, stack_models
from jaxdeploy.rods.stiffness import LinearStiffness
from jaxdeploy.rods.scenes.elastica import chord_amplitude

__all__ = ["loop_scene", "loop_guess", "loop_sweep", "loop_metrics"]

_SLOPE = 1e-8  # N m^2 / Pa: B = slope * P for both elements


#: Paper's shell radius ``R_s`` (m), ``/work/shared`` PHYSICS: 9.1 mm on ``L_s = 17.5 cm``
#: tubes; the default contact radius of the loop's elements.
SHELL_RADIUS = 9.1e-3


#: Joint neighbourhood of the loop's contact, in ``r_a + r_b`` (``Contact.exclusion``; the
#: default). A wider one (6) made the 16-segment homotopy diverge at l_i/l_o = 0.6.
CONTACT_EXCLUSION = 2.0


def loop_scene(l_o=0.175, li_over_lo=0.5, stiffness_ratio=1.0, pressure=1e5, imperfection=1e-3,
               contact_radius=None) -> Scene:
    """Loop scene; ``stiffness_ratio = B_o / B_i`` is set by the two supply pressures
    ``P_o = pressure sqrt(ratio)``, ``P_i = pressure / sqrt(ratio)`` with ``B = 1e-8 P``.
    ``contact_radius`` (m): declare contact between the two elements (and each with
    itself), both of that radius; None: no contact."""
    V.positive("l_o", l_o)
    V.in_range("li_over_lo", li_over_lo, 0.0, 1.0, lower_open=True, upper_open=True)
    V.positive("stiffness_ratio", stiffness_ratio)
    V.positive("pressure", pressure)
    V.finite("imperfection", imperfection)
    l_i = l_o * li_over_lo
    law = LinearStiffness(0.0, _SLOPE)
    contact = ()
    if contact_radius is not None:
        V.positive("contact_radius", contact_radius)
        contact = (Contact("touch", "elements", radius=contact_radius, exclusion=CONTACT_EXCLUSION),)
    r = jnp.sqrt(jnp.asarray(stiffness_ratio, float))
    c0 = 0.42 * l_o
    return Scene(
        elements=[Element("outer", l_o, "P_o", law, angle=np.pi / 2),
                  Element("inner", l_i, "P_i", law, angle=0.5, curvature=-imperfection / l_i)],
        supplies=[Supply("P_o", pressure * r), Supply("P_i", pressure / r)],
        joints=[Joint("A", "pinned", [("outer", 0.0), ("outer", 1.0), ("inner", 0.0)]),
                Joint("M", "pinned", [("outer", 0.5), ("inner", 1.0)])],
        supports=[Support("pin_A", "pinned", "outer", 0.0, (0.0, 0.0)),
                  Support("axis_M", "roller", "outer", 0.5, (c0, 0.0), 0.0)],
        contact=contact,
    )


def _drop_top(a, u):
    """Tangent angle of the drop's upper half: zero curvature at A, vertical tangent at M."""
    return a - (a + jnp.pi / 2) * u**2


def _drop_closure(a, quad):
    """Height of M above A (per half length) for the drop of parameter ``a``: zero when closed."""
    return jnp.trapezoid(jnp.sin(_drop_top(a, quad)), quad)


def _arch_chord(beta, args):
    """Chord (per length) of the first-mode arch ``theta = beta cos(pi s)`` minus its target."""
    quad, target = args
    return jnp.trapezoid(jnp.cos(beta * jnp.cos(jnp.pi * quad)), quad) - target


def _root(fn, args, lo, hi):
    root, _ = bracketed_root(fn, args, lo, hi, rtol=1e-12, atol=1e-12)
    return float(root)


def loop_guess(model: Model):
    """Drop-shaped outer element and a first-mode inner arch bulging to +y (flat vector)."""
    sc = model.scene
    n = model.n
    l_o, l_i = float(sc.elements[0].length), float(sc.elements[1].length)
    u = (np.arange(n // 2) + 0.5) / (n // 2)
    quad = jnp.linspace(0.0, 1.0, 2001)
    a = _root(_drop_closure, quad, 0.0, np.pi)
    chord = 0.5 * l_o * float(jnp.trapezoid(jnp.cos(_drop_top(a, quad)), quad))
    th_top = np.asarray(_drop_top(a, u))
    th_bot = -np.pi - np.asarray(_drop_top(a, 1 - u))
    th_o = np.concatenate([th_top, th_bot]) if n % 2 == 0 else None
    if th_o is None:
        raise ValueError(f"loop scenes need an even n_segments, got {n}")
    s = (np.arange(n) + 0.5) / n
    if chord >= l_i:
        beta = 1e-2
    else:
        beta = _root(_arch_chord, (quad, jnp.asarray(chord / l_i)), 1e-6, 2.4)
    th_i = beta * np.cos(np.pi * s)
    return state_from_shape(model, np.stack([th_o, th_i]), np.zeros((2, 2)))


@eqx.filter_jit
def loop_metrics(eqs):
    """``(amplitude_over_lo, chord_over_lo)`` of the inner element (batched over leading axes)."""
    nodes = eqs.nodes
    inner = nodes[..., 1, :, :]
    outer = nodes[..., 0, :, :]
    l_o = jnp.sum(jnp.sqrt(jnp.sum(jnp.diff(outer, axis=-2) ** 2, axis=-1) + 1e-300), axis=-1)
    amp = jnp.vectorize(chord_amplitude, signature="(n,d)->()")(inner)
    chord = jnp.sqrt(jnp.sum((inner[..., -1, :] - inner[..., 0, :]) ** 2, axis=-1) + 1e-300)
    return amp / l_o, chord / l_o


def _fill_path(ratios, max_step_decades):
    hi, lo = float(ratios.max()), float(ratios.min())
    n_fill = int(np.ceil(np.log10(hi / lo) / max_step_decades)) + 1 if hi > lo else 1
    return np.unique(np.concatenate([ratios, np.geomspace(hi, lo, n_fill)]))[::-1]


#: Start of the contact homotopy: a length ratio whose contact-free loop does not cross, at
#: the stiff-outer ratio where the drop-and-arch guess is close.
_LI_START = 0.45
_RATIO_START = 100.0


def _contact_path(li_over_lo, path, l_o, imperfection, radius, n_stage):
    """Scenes of the contact homotopy (``docs/theory/contact.md#the-loop``): at the first
    ratio ``path[0]`` (100, stiff outer), ``l_i/l_o`` grows from 0.45 (started from :func:`loop_guess`, whose
    arch does not cross the drop) to its value, then the ratio sweep; stages of ``n_stage``
    steps (one compiled continuation serves them all)."""
    li0 = min(_LI_START, li_over_lo)
    stages = [[loop_scene(l_o, li, path[0], imperfection=imperfection, contact_radius=radius)
               for li in np.linspace(li0, li_over_lo, n_stage)]]
    sweep = [loop_scene(l_o, li_over_lo, r, imperfection=imperfection, contact_radius=radius) for r in path]
    # the sweep in chunks of n_stage (the last one padded by repeating its final scene)
    for i in range(0, len(sweep), n_stage):
        chunk = sweep[i: i + n_stage]
        stages.append(chunk + [chunk[-1]] * (n_stage - len(chunk)))
    return stages, li0


def _loop_contact_sweep(li_over_lo, path, l_o, n_segments, imperfection, radius, margin, n_stage=8, max_rebuilds=3):
    """Contact sweep over ``path``: ``(eqs over path, models over path)``; see :func:`loop_sweep`."""
    from jaxdeploy.rods.contact import contact_report

    stages, li0 = _contact_path(li_over_lo, path, l_o, imperfection, radius, n_stage)
    # candidate shapes: contact-free sweeps from l_i/l_o = 0.45 to the target (union)
    shapes = []
    for li in np.unique([li0, (li0 + li_over_lo) / 2, li_over_lo]):
        free = [assemble(loop_scene(l_o, li, r, imperfection=imperfection), n_segments) for r in path]
        eqs = continuation(stack_models(free), loop_guess(free[0]))
        shapes += list(np.asarray(eqs.nodes))
    for _ in range(max_rebuilds + 1):
        per_stage, y = [], None
        ref = assemble(stages[-1][-1], n_segments, contact_shapes=shapes, contact_margin=margin)
        for k, scenes in enumerate(stages):
            models = [with_contact_candidates(assemble(sc, n_segments), like=ref) for sc in scenes]
            if y is None:
                y = loop_guess(models[0])
            eqs = continuation(stack_models(models), y)
            y = eqs.y[-1]
            per_stage.append((models, eqs))
        sweep_models = [m for models, _ in per_stage[1:] for m in models][: len(path)]
        sweep_y = np.concatenate([np.asarray(e.y) for _, e in per_stage[1:]])[: len(path)]
        all_ok = True
        for models, eqs in per_stage:
            for m, yy in zip(models, np.asarray(eqs.y)):
                if not contact_report(m, yy)["candidates_ok"]:
                    all_ok = False
                    shapes.append(np.asarray(node_positions(m, split_state(m, yy)[0])))
        if all_ok:
            break
    eqs_path = [e for _, e in per_stage[1:]]
    cat = jax.tree_util.tree_map(lambda *x: jnp.concatenate(x)[: len(path)], *eqs_path)
    return cat, sweep_models, sweep_y, all_ok


#: ``min_gap_over_lo`` below ``-CROSSING_TOL``: the elements' tubes overlap (``crossed``).
CROSSING_TOL = 1e-8


def loop_sweep(
    li_over_lo, stiffness_ratios, l_o=0.175, n_segments=32, imperfection=1e-3, return_nodes=False, max_step_decades=0.5,
    contact_radius=None, contact_margin=None,
):
    """Follow the buckled branch over ``stiffness_ratios`` (any order; swept from the largest
    down). Returns a list of dicts: ``stiffness_ratio``, ``amplitude_over_lo``,
    ``chord_over_lo``, ``converged``, ``stable`` (in the order given); with
    ``return_nodes``, also the node positions (m), shape (n_ratios, 2, n_segments + 1, 2).

    Continuation steps are at most ``max_step_decades`` apart: intermediate ratios are
    inserted (and solved, not reported) where the requested ones are sparser, so that a
    request such as ``[0.01, 1, 100]`` follows the branch as a dense sweep would.

    ``contact_radius`` (m, e.g. :data:`SHELL_RADIUS`): solve with contact between the
    elements (``docs/theory/contact.md#the-loop``: a homotopy from a loop that does not
    cross, candidates from contact-free shapes within ``contact_margin`` (m, default
    ``0.03 l_o``), rebuilt while a frame finds them stale); each row then also has
    ``min_gap_over_lo`` (smallest centre-line distance between the two elements minus
    ``2 contact_radius``, over ``l_o``, outside the joints' neighbourhoods), ``in_contact``
    (a contact force between the two elements above ``1e-9 B_ref/L_ref^2``) and
    ``contact_force_n`` (their total, N; each element's self-contact excluded), ``crossed``
    (``min_gap_over_lo < -CROSSING_TOL``: the tubes overlap; such a row is never ``converged``) and
    ``converged`` also requires a valid candidate list.
    """
    # every option before any scene is built or traced (the contact homotopy builds scenes at
    # other length ratios, whose messages would not name the value given)
    V.positive("stiffness_ratios", stiffness_ratios)
    ratios = np.asarray(stiffness_ratios, float).reshape(-1)
    if not ratios.size:
        raise ValueError("stiffness_ratios must hold at least one ratio, got []")
    V.positive("max_step_decades", max_step_decades)
    V.positive("l_o", l_o)
    V.in_range("li_over_lo", li_over_lo, 0.0, 1.0, lower_open=True, upper_open=True)
    V.finite("imperfection", imperfection)
    for name, value in (("contact_radius", contact_radius), ("contact_margin", contact_margin)):
        if value is not None and np.ndim(value) != 0:
            raise ValueError(f"{name} must be one number (m), got {value!r}")
    if contact_margin is not None and contact_radius is None:
        raise ValueError(f"contact_margin needs contact_radius (no contact is solved without it), got "
                         f"contact_margin={contact_margin!r}")
    path = _fill_path(ratios, max_step_decades)
    where = [int(np.flatnonzero(path == r)[0]) for r in ratios]
    if contact_radius is not None:
        V.positive("contact_radius", contact_radius)
        margin = 0.03 * l_o if contact_margin is None else contact_margin
        V.positive("contact_margin", margin)
        full = _fill_path(np.append(path, _RATIO_START), max_step_decades)  # start stiff, sweep down
        eqs, models, ys, ok = _loop_contact_sweep(li_over_lo, full, l_o, n_segments, imperfection,
                                                  contact_radius, margin)
        where = [int(np.flatnonzero(full == r)[0]) for r in ratios]
    else:
        models = [assemble(loop_scene(l_o, li_over_lo, r, imperfection=imperfection), n_segments) for r in path]
        eqs = continuation(stack_models(models), loop_guess(models[0]))
    amp, chord = loop_metrics(eqs)
    out = [
        {"stiffness_ratio": float(r), "amplitude_over_lo": float(amp[k]), "chord_over_lo": float(chord[k]),
         "converged": bool(eqs.converged[k]), "stable": bool(eqs.stable[k])}
        for r, k in zip(ratios, where)
    ]
    if contact_radius is not None:
        from jaxdeploy.rods.contact import contact_report, element_gap

        for row, k in zip(out, where):
            rep = contact_report(models[k], ys[k])
            f = sum(p["force_n"] for p in rep["pairs"] if p["element_a"] != p["element_b"])
            L_ref, B_ref = (float(v) for v in scales(models[k]))
            row["min_gap_over_lo"] = element_gap(models[k], ys[k], "inner", "outer") / l_o
            row["in_contact"] = bool(f > 1e-9 * B_ref / L_ref**2)
            row["contact_force_n"] = float(f)
            # a state whose centre lines cross solves no contact problem (a node that passed
            # through its segment satisfies the one-sided node-segment gap on the wrong side):
            # it is never reported converged
            row["crossed"] = bool(row["min_gap_over_lo"] < -CROSSING_TOL)
            row["converged"] = row["converged"] and ok and rep["candidates_ok"] and not row["crossed"]
    if return_nodes:
        return out, np.asarray(eqs.nodes)[where]
    return out
