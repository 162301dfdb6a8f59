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
from jaxdeploy.results import RESULTS
from jaxdeploy.rods.planar.discrete import (Model, assemble, scales, split_state, state_from_shape,
                                     with_contact_candidates)
from jaxdeploy.rods.planar.scene import Contact, Element, Joint, Scene, Supply, Support
from jaxdeploy.rods.planar.solve import continuation, solve, stack_models
from jaxdeploy.rods.core.stiffness import LinearStiffness
from jaxdeploy.rods.scenes.elastica import chord_amplitude

__all__ = ["loop_scene", "loop_guess", "loop_sweep", "loop_metrics"]

_SLOPE = 1e-8  # N m^2 / Pa: B = slope * P for both elements


#: Paper's shell radius ``R_s`` (m; the paper's Methods): 9.1 mm on ``L_s = 17.5 cm``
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


#: Starts of the contact homotopy, tried in turn (:func:`_start`): length ratios whose
#: contact-free loop may be apart, at the stiff-outer ratio where the drop-and-arch guess is close.
_LI_STARTS = (0.45, 0.4, 0.35, 0.3)
_RATIO_START = 100.0
#: Knots of the contact homotopy's ``l_i/l_o`` stage (equal steps from the start, :func:`_start`).
_LI_KNOTS = 8
#: Halvings of a homotopy step (``docs/theory/contact.md#the-loop``) before a knot is given up.
MAX_HALVINGS = 8
#: Candidate-list rebuilds of one contact sweep (each one recompiles the solve once).
MAX_REBUILDS = 10


def _knots(li0, li_over_lo, path):
    """Knots ``(l_i/l_o, B_o/B_i)`` of the contact homotopy (``docs/theory/contact.md#the-loop``):
    at the first ratio ``path[0]`` (100, stiff outer) ``l_i/l_o`` grows from ``li0`` to its value
    in ``_LI_KNOTS`` equal steps, then the ratio sweep follows ``path``."""
    lis = np.linspace(li0, li_over_lo, _LI_KNOTS + 1) if li_over_lo > li0 else np.asarray([li0])
    return [(float(li), float(path[0])) for li in lis] + [(float(li_over_lo), float(r)) for r in path[1:]]


def _between(a, b, t):
    """The point ``t`` in [0, 1] of the way from knot ``a`` to knot ``b`` (linear in ``l_i``,
    geometric in the ratio)."""
    return a[0] + t * (b[0] - a[0]), float(np.exp(np.log(a[1]) + t * (np.log(b[1]) - np.log(a[1]))))


def _rescale(y, m_old, m_new):
    """Warm start across a change of the scales ``(L_ref, B_ref)``: the element origins keep
    their positions (m) and the multipliers their forces (N; all of the loop's equalities and
    contacts are position rows, multipliers in ``B_ref / L_ref^2``)."""
    (L0, B0), (L1, B1) = ((float(v) for v in scales(m)) for m in (m_old, m_new))
    y = np.array(y, float)
    E, n = m_new.n_elements, m_new.n
    y[E * n: E * n + 2 * E] *= L0 / L1
    y[m_new.n_q:] *= (B0 / L0**2) / (B1 / L1**2)
    return jnp.asarray(y)


def _carry(y, old, new):
    """``y`` of model ``old`` as a state of ``new`` (same scene, rebuilt candidate list): the
    multipliers of the candidates present in both lists are kept, new ones start at zero."""
    q, lam, mu = split_state(old, np.asarray(y))
    nt = len(old.ties)
    have = dict(zip(old.contact_pairs + old.contact_planes, np.asarray(mu[nt:]).tolist()))
    mu_c = [have.get(c, 0.0) for c in new.contact_pairs + new.contact_planes]
    return jnp.asarray(np.concatenate([np.asarray(q), np.asarray(lam), np.asarray(mu[:nt]), np.asarray(mu_c, float)]))


def _frame_gap(model, eq):
    """Smallest gap (m) of the frame: inner against outer, and the outer against itself."""
    from jaxdeploy.rods.planar.contact import element_gap

    return min(element_gap(model, eq, "inner", "outer"), element_gap(model, eq, "outer", "outer"))


def _start(li_over_lo, ratio, l_o, n_segments, imperfection, radius):
    """Start of the contact homotopy: ``(li0, y, nodes)``, the largest ``l_i/l_o`` of
    ``_LI_STARTS`` (at most the target) whose contact-free loop at ``ratio`` converges with its
    tubes apart (the gap of :func:`_frame_gap` ``>= 0``), its state and nodes (m). Its
    contact problem has no active contact: the contact-free state solves it (at 32 segments
    the contact-free loop at 0.45 already overlaps, at 0.4 it does not)."""
    for li in dict.fromkeys([x for x in _LI_STARTS if x < li_over_lo] + [min(li_over_lo, min(_LI_STARTS))]):
        free = assemble(loop_scene(l_o, li, ratio, imperfection=imperfection), n_segments)
        eq = solve(free, loop_guess(free), stability=False)
        probe = assemble(loop_scene(l_o, li, ratio, imperfection=imperfection, contact_radius=radius), n_segments,
                         contact_shapes=[np.asarray(eq.nodes)], contact_margin=0.0)
        if bool(eq.converged) and _frame_gap(probe, eq) >= 0.0:
            break
    return float(li), eq.y, np.asarray(eq.nodes)


def _loop_contact_sweep(li_over_lo, path, l_o, n_segments, imperfection, radius, margin,
                        max_halvings=None, max_rebuilds=None):
    """Contact sweep over ``path`` by the adaptive homotopy of ``docs/theory/contact.md#the-loop``.

    Returns ``(eqs, models, stats)``: per ratio of ``path`` the :class:`Equilibrium` (with its
    stability verdict) and the model it solves, and counters (``solves``, ``halvings``,
    ``rebuilds``, ``failed_knots``; ``log``: ``((l_i/l_o, ratio), verdict, Newton steps)`` per
    attempted step). A step from the last accepted state is accepted when it
    converges, crosses nothing (:func:`_frame_gap` ``>= -CROSSING_TOL l_o``) and its candidate
    list is still valid; a stale list is rebuilt with that shape added (one recompilation) and
    the step retried; any other failure halves the step, at most ``max_halvings`` times, after
    which the knot is reported as it stands (not converged) and the sweep goes on from the last
    accepted state."""
    from jaxdeploy.rods.planar.contact import candidates_ok

    max_halvings = MAX_HALVINGS if max_halvings is None else max_halvings
    max_rebuilds = MAX_REBUILDS if max_rebuilds is None else max_rebuilds
    scene = lambda k: loop_scene(l_o, k[0], k[1], imperfection=imperfection, contact_radius=radius)  # noqa: E731
    li0, y_free, free_nodes = _start(li_over_lo, path[0], l_o, n_segments, imperfection, radius)
    knots = _knots(li0, li_over_lo, path)
    # candidate shapes: the start, and contact-free sweeps from li0 to the target (their union)
    shapes = [free_nodes]
    for li in np.unique([li0, (li0 + li_over_lo) / 2, li_over_lo]):
        free = [assemble(loop_scene(l_o, li, r, imperfection=imperfection), n_segments) for r in path]
        shapes += list(np.asarray(continuation(stack_models(free), loop_guess(free[0])).nodes))
    # the list is built for the scene it serves: its joint neighbourhoods are arc lengths, so the
    # excluded segment pairs depend on l_i (a list from a longer inner element checks pairs that
    # lie in the fused joint of a shorter one); l_i only grows, so a list excludes at least the
    # pairs of every later scene, and candidates_ok catches what it lacks
    ref = assemble(scene(knots[0]), n_segments, contact_shapes=shapes, contact_margin=margin)
    stats = {"solves": 0, "halvings": 0, "rebuilds": 0, "failed_knots": 0, "log": []}
    tol = CROSSING_TOL * l_o

    def attempt(k, y, m_prev):
        """Solve at knot point ``k`` from ``y`` (a state of ``m_prev``): ``(verdict, model, eq)``."""
        nonlocal ref
        while True:
            m = ref.with_scene(scene(k))
            guess = _rescale(_carry(y, m_prev, m) if m_prev.n_y != m.n_y or m_prev.contact_pairs != m.contact_pairs
                             else y, m_prev, m)
            eq = solve(m, guess, stability=False)
            stats["solves"] += 1
            if not bool(eq.converged):
                return "unconverged", m, eq
            if candidates_ok(m, eq):
                if _frame_gap(m, eq) < -tol:
                    return "crossed", m, eq
                return "ok", m, eq
            if stats["rebuilds"] >= max_rebuilds:
                return "stale", m, eq
            shapes.append(np.asarray(eq.nodes))
            ref = with_contact_candidates(m, shapes, margin)
            stats["rebuilds"] += 1

    m_acc = ref.with_scene(scene(knots[0]))
    y0 = jnp.concatenate([y_free, jnp.zeros((m_acc.n_y - y_free.shape[0],), y_free.dtype)])
    verdict, m_acc, eq_acc = attempt(knots[0], y0, m_acc)
    stats["log"].append((knots[0], verdict, int(eq_acc.iterations)))
    y_acc = eq_acc.y
    at = [(m_acc, eq_acc, verdict == "ok")]
    dt = 1.0
    for a, b in zip(knots[:-1], knots[1:]):
        t = 0.0
        while t < 1.0:
            tn = min(1.0, t + dt)
            verdict, m, eq = attempt(_between(a, b, tn), y_acc, m_acc)
            stats["log"].append((_between(a, b, tn), verdict, int(eq.iterations)))
            if verdict == "ok":
                t, m_acc, eq_acc, y_acc = tn, m, eq, eq.y
                dt = min(1.0, 2 * dt)
            elif dt > 2.0**-max_halvings:
                dt = (tn - t) / 2
                stats["halvings"] += 1
            else:  # give up on this knot: report it as it stands, go on from the last accepted state
                stats["failed_knots"] += 1
                break
        if t < 1.0:
            at.append((m, eq, False))
        else:
            at.append((m_acc, eq_acc, True))
    # the reported rows: the knots of the ratio sweep (the first one ends the l_i stage), with
    # the stability verdict, on the final candidate list
    first = len(knots) - len(path)
    if float(ref.scene.elements[1].length) != float(at[-1][0].scene.elements[1].length):  # the reported l_i's list
        ref = with_contact_candidates(ref.with_scene(scene(knots[-1])),
                                      shapes + [np.asarray(e.nodes) for _, e, _ in at[first:]], margin)
        stats["rebuilds"] += 1
    eqs, models = [], []
    for m, eq, ok in at[first:]:
        m2 = ref.with_scene(m.scene)
        eq2 = solve(m2, _carry(eq.y, m, m2) if m2.contact_pairs != m.contact_pairs else eq.y)
        stats["solves"] += 1
        if not ok:  # a failed knot stays failed (its state is not on the followed branch)
            eq2 = eqx.tree_at(lambda e: e.result, eq2, RESULTS.not_converged)
        eqs.append(eq2)
        models.append(m2)
    return eqs, models, stats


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
    elements (``docs/theory/contact.md#the-loop``: an adaptive homotopy from a loop whose
    tubes are apart, each step accepted only if it converges, crosses nothing and its
    candidate list (from contact-free shapes within ``contact_margin``, m, default
    ``0.03 l_o``) is still valid, else the list is rebuilt or the step halved); each row then also has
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
        eq_list, models, _ = _loop_contact_sweep(li_over_lo, full, l_o, n_segments, imperfection, contact_radius,
                                                 margin)
        eqs = jax.tree_util.tree_map(lambda *x: jnp.stack(x), *eq_list)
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
        from jaxdeploy.rods.planar.contact import contact_report, element_gap

        for row, k in zip(out, where):
            rep = contact_report(models[k], eq_list[k])
            f = sum(p["force_n"] for p in rep["pairs"] if p["element_a"] != p["element_b"])
            L_ref, B_ref = (float(v) for v in scales(models[k]))
            row["min_gap_over_lo"] = element_gap(models[k], eq_list[k], "inner", "outer") / l_o
            row["in_contact"] = bool(f > 1e-9 * B_ref / L_ref**2)
            row["contact_force_n"] = float(f)
            # a state whose centre lines cross solves no contact problem (a node that passed
            # through its segment satisfies the one-sided node-segment gap on the wrong side):
            # it is never reported converged
            row["crossed"] = bool(row["min_gap_over_lo"] < -CROSSING_TOL)
            row["converged"] = row["converged"] and rep["candidates_ok"] and not row["crossed"]
    if return_nodes:
        return out, np.asarray(eqs.nodes)[where]
    return out
