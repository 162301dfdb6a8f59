"""Fabrication tolerance analysis of a design: first-order propagation and Monte Carlo.

The toleranced parameters ``x`` (lengths, pressures, shell ratios, stiffness factors, the
latex modulus; see :mod:`jaxdeploy.design.tolerance_spec`) scatter about their nominal values ``x0`` with
covariance ``Sigma``; the outputs ``y = f(x)`` (tip positions, outline RMS, ...) are read from
the deployed equilibrium. Theory: ``docs/theory/tolerance.md``.

* **First order** (:func:`first_order`): ``Cov[y] ~= J Sigma J^T`` with ``J = df/dx`` at ``x0``
  from one ``jax.jacrev`` through the equilibrium's implicit adjoint (no sampling). The
  variance of output ``i`` splits over independent *units* (one key of an uncorrelated
  entry, or a whole correlated entry): ``V_iu = (J_u Sigma_u J_u^T)_ii``, and the share of
  unit ``u`` is ``V_iu / sum_u V_iu`` (shares sum to one; an output with zero first-order
  variance gets zero shares).
* **Monte Carlo** (:func:`monte_carlo`): sample ``i`` draws ``w ~ N(0, I)`` from the key
  ``jax.random.fold_in(jax.random.key(seed), i)`` alone, so a sample's values never depend on
  the batch or process that solves it; batches of a fixed size run one compiled
  ``vmap`` of the warm-started equilibrium (the nominal equilibrium is the start of every
  sample); a sample whose equilibrium does not converge, whose outputs are not finite, or
  whose parameters leave the physical range (a length <= 0, a pressure < 0, a stiffness
  factor or a modulus <= 0, a shell ratio <= 1) is *failed*: counted, listed by index, and excluded from
  the statistics (:func:`statistics`).

Parameter distributions (mean ``x0``, standard deviation ``sigma`` for each): normal
``x0 + sigma z``; uniform ``x0 + sqrt(3) sigma (2 Phi(z) - 1)``; lognormal
``x0 exp(s z - s^2 / 2)`` with ``s^2 = ln(1 + (sigma / x0)^2)``. The covariance used to first
order is the exact covariance of these ``x``: within a correlated entry (copula correlation
``rho``) the parameter correlation is ``rho`` (normal), ``(6 / pi) asin(rho / 2)`` (uniform)
or ``(exp(rho s_j s_k) - 1) / sqrt((exp(s_j^2) - 1)(exp(s_k^2) - 1))`` (lognormal).

Accuracy knobs: ``rtol``, ``atol``, ``max_steps`` of the equilibrium (defaults of
:class:`~jaxdeploy.design.scene_eval.SceneEvaluator`: 60 Newton steps; a smaller ``max_steps``
is faster and fails more samples); the Monte Carlo's standard error falls as ``1/sqrt(K)``.
``batch_size`` (default 64) trades memory for dispatch overhead only: results do not depend
on it.
"""

from __future__ import annotations

import dataclasses
import math
import time

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from jaxdeploy.design.tolerance_spec import OutputSpec, parse_outputs, parse_tolerances

__all__ = ["ToleranceModel", "FirstOrder", "MonteCarlo", "build_model", "first_order", "monte_carlo",
           "sample_batch", "nominal_jacobian", "spec_modulus", "variance_shares", "statistics", "parameter_covariance",
           "summary", "tolerance_table", "check_sections", "nominal_values", "NOMINAL_STEPS"]

_DIST = {"normal": 0, "uniform": 1, "lognormal": 2}
#: Newton steps at least for the nominal equilibrium (from the scene layout, not warm started).
NOMINAL_STEPS = 60


class ToleranceModel(eqx.Module):
    """The outputs ``y = f(x)`` of the toleranced parameters ``x`` and their scatter.

    ``evaluator``: the equilibrium (a scene or chain evaluator built for the outputs);
    ``values``: the nominal design ``{key: value}``; ``carry``: the nominal equilibrium (the
    warm start of every sample); ``x0``, ``sigma``: nominal values and standard deviations
    of the toleranced ``keys``; ``target``: the outline target (m) or None. Build with
    :func:`build_model`. Arrays are traced, the rest is static: one compilation serves every
    batch of one size."""

    evaluator: eqx.Module
    values: dict
    carry: tuple
    x0: jax.Array
    sigma: jax.Array
    target: jax.Array | None
    keys: tuple = eqx.field(static=True)
    distributions: tuple = eqx.field(static=True)
    group_of: tuple = eqx.field(static=True)
    correlations: tuple = eqx.field(static=True)
    entries: tuple = eqx.field(static=True)
    outputs: tuple = eqx.field(static=True)
    batching: str = eqx.field(static=True, default="vmap")

    @property
    def output_names(self) -> tuple:
        return tuple(n for o in self.outputs for n in o.names)

    # -- sampling ------------------------------------------------------------------------
    def draw(self, key, index):
        """Parameter values ``x`` of sample ``index`` (traceable); ``key`` is ``jax.random.key(seed)``."""
        n, g = len(self.keys), len(self.correlations)
        w = jax.random.normal(jax.random.fold_in(key, index), (n + g,), dtype=self.x0.dtype)
        rho = jnp.asarray([self.correlations[j] for j in self.group_of], self.x0.dtype)
        z = jnp.sqrt(rho) * w[n + jnp.asarray(self.group_of, jnp.int32)] + jnp.sqrt(1.0 - rho) * w[:n]
        code = jnp.asarray([_DIST[d] for d in self.distributions], jnp.int32)
        s = self.sigma
        normal = self.x0 + s * z
        uniform = self.x0 + math.sqrt(3.0) * s * (2.0 * jax.scipy.special.ndtr(z) - 1.0)
        safe_x0 = jnp.where(code == 2, self.x0, 1.0)
        sl = jnp.sqrt(jnp.log1p((s / safe_x0) ** 2))
        lognormal = self.x0 * jnp.exp(sl * z - 0.5 * sl**2)
        return jnp.where(code == 0, normal, jnp.where(code == 1, uniform, lognormal))

    # -- the physics ---------------------------------------------------------------------
    def _valid(self, x):
        """Every parameter in its physical range (module docstring) and finite."""
        ok = jnp.asarray(True)
        for i, k in enumerate(self.keys):
            fam = k.split("/", 1)[0]
            ok = ok & (x[i] >= 0.0 if fam == "pressure" else x[i] > (1.0 if fam == "shell_ratio" else 0.0))
        return ok & jnp.all(jnp.isfinite(x))

    def evaluate(self, x):
        """``(y, ok, nodes)``: the scalar outputs (in :attr:`output_names` order), whether the
        sample is usable (valid parameters, converged equilibrium, finite outputs), and the
        deployed nodes (m). An invalid ``x`` is solved at the nominal values (no NaN) and
        flagged."""
        valid = self._valid(x)
        x = jnp.where(valid, x, self.x0)
        values = dict(self.values)
        factors, mu = {}, None
        for i, k in enumerate(self.keys):
            fam, name = k.split("/", 1)
            if fam == "stiffness":
                factors[name] = x[i]
            elif fam == "material":
                mu = (x[i], self.x0[i])
            else:
                values[k] = x[i]
        ev = _scale_stiffness(self.evaluator, factors)
        if mu is not None:
            ev = _scale_modulus_gridshell(ev, *mu) if _is_gridshell_ev(ev) else _scale_modulus(ev, *mu)
        out, _, diag = ev(values, self.carry)
        parts = []
        shells = tuple(k.split("/", 1)[1] for k in getattr(self.evaluator, "shell_keys", ()))
        for o in self.outputs:
            parts.append(_read(o, out, self.target, shells))
        y = jnp.concatenate([jnp.reshape(p, (-1,)) for p in parts])
        ok = valid & diag["converged"] & jnp.all(jnp.isfinite(y))
        return y, ok, out["nodes"]

    def outputs_of(self, x):
        """The scalar outputs ``y`` alone (what :func:`first_order` differentiates)."""
        return self.evaluate(x)[0]

    def sample(self, key, index):
        """``{"x", "y", "ok", "nodes"}`` of sample ``index`` (traceable)."""
        x = self.draw(key, index)
        y, ok, nodes = self.evaluate(x)
        return {"x": x, "y": y, "ok": ok, "nodes": nodes}


def _rod(ev):
    return getattr(ev, "rod", ev)


def _scale_stiffness(ev, factors):
    """``ev`` with element laws scaled, ``B_eq -> s B_eq`` (every coefficient of a linear or
    constant law times ``s``)."""
    if not factors:
        return ev
    rod = _rod(ev)
    scene = rod.model.scene
    idx = {n: i for i, n in enumerate(scene.element_names)}
    names = list(factors)
    laws = [jax.tree_util.tree_map(lambda a, f=factors[n]: a * f, scene.elements[idx[n]].law) for n in names]
    scene = eqx.tree_at(lambda s: [s.elements[idx[n]].law for n in names], scene, laws)
    new_rod = eqx.tree_at(lambda r: r.model.scene, rod, scene)
    return new_rod if rod is ev else eqx.tree_at(lambda e: e.rod, ev, new_rod)


def _scale_modulus(ev, mu, mu0):
    """``ev`` built from latex of shear modulus ``mu`` instead of ``mu0`` (Pa; or two factors
    when the spec has no tube), ``s = mu / mu0``: every element's law becomes
    :class:`~jaxdeploy.rods.core.stiffness.ModulusScaled` ``(law, s)``, ``B_eq(P) -> s
    B_eq(P / s)`` (the tube's scale invariance), and a chain's core tube gets the modulus
    ``s mu_tube``, so that the chain's own ``pressure_scale`` and ``bulge`` give ``P_p``."""
    from jaxdeploy.rods.core.stiffness import ModulusScaled

    s = mu / mu0
    rod = _rod(ev)
    scene = rod.model.scene
    laws = [ModulusScaled(e.law, s) for e in scene.elements]
    scene = eqx.tree_at(lambda sc: [e.law for e in sc.elements], scene, laws)
    new_rod = eqx.tree_at(lambda r: r.model.scene, rod, scene)
    if rod is ev:
        return new_rod
    ev = eqx.tree_at(lambda e: e.rod, ev, new_rod)
    return eqx.tree_at(lambda e: e.tube.material.shear_modulus, ev, s * ev.tube.material.shear_modulus)


def _is_gridshell_ev(ev) -> bool:
    from jaxdeploy.design.gridshell_eval import GridshellDesignEvaluator

    return isinstance(ev, GridshellDesignEvaluator)


def _scale_modulus_gridshell(ev, mu, mu0):
    """A gridshell evaluator built from latex of shear modulus ``mu`` instead of ``mu0``
    (:func:`_scale_modulus`): its stiffness law ``B(P) -> s B(P / s)`` and its shells' core
    tube's modulus ``s mu_tube`` (``P_p`` scales with it)."""
    from jaxdeploy.rods.core.stiffness import ModulusScaled

    s = mu / mu0
    ev = eqx.tree_at(lambda e: e.law, ev, ModulusScaled(ev.law, s))
    if ev.tube is None:
        return ev
    return eqx.tree_at(lambda e: e.tube.material.shear_modulus, ev, s * ev.tube.material.shear_modulus)


def _read(o: OutputSpec, out, target, shells):
    if o.kind == "point":
        return out["points"][o.name]
    if o.kind == "outline_rms":
        from jaxdeploy.design.objectives import rms_outline_distance

        return rms_outline_distance(out["outline"], target)
    if o.kind == "amplitude":
        return out[f"amplitude/{o.element}"]
    if o.kind == "apex":
        return out["apex_height"] if "apex_height" in out else jnp.max(out["nodes"][..., 1])
    if o.kind == "surface_rms":
        return jnp.sqrt(out["mean_sq_surface_distance"])
    key = "deploy_ratio" if o.kind == "deploy" else "required_fluctuation"
    if o.element is not None:
        return out[key][shells.index(o.element)]
    return jnp.min(out[key]) if o.kind == "deploy" else jnp.max(out[key])


def spec_modulus(spec):
    """The nominal shear modulus ``mu`` (Pa) of a spec's core tube (``spec.tube``), None
    without one: the nominal value of the ``material/mu`` tolerance key."""
    tube = spec.evaluator.core_tube()
    return None if tube is None else float(tube.material.mu)


@eqx.filter_jit
def _nominal_solve(ev, values, carry):
    return ev(values, carry)


def build_model(spec, *, values=None, rtol=None, atol=None, max_steps: int = 60, batching="vmap") -> ToleranceModel:
    """The :class:`ToleranceModel` of a design spec with ``tolerances`` and ``outputs`` sections.

    ``values``: the nominal design ``{key: value}`` (default: the spec's initial values; e.g.
    an optimised design's parameters); ``rtol``, ``atol``, ``max_steps``: the equilibrium's
    Newton options of every sample (module docstring). Solves the nominal equilibrium once,
    from the scene layout, with ``max(max_steps, NOMINAL_STEPS)`` Newton steps at most; raises ``ValueError`` when a section is missing or invalid, or when the nominal
    equilibrium does not converge (the analysis linearises about it). ``batching``: ``"vmap"``
    or ``"map"`` (:func:`sample_batch`; the statistics agree to rounding). A
    gridshell's equilibrium keeps its own Newton options (``rtol``, ``atol``, ``max_steps``
    are ignored there)."""
    from jaxdeploy.design.chain import ChainEvaluator
    from jaxdeploy.design.scene_eval import SceneEvaluator

    for k in ("tolerances", "outputs"):
        if getattr(spec, k) is None:
            raise ValueError(f"spec.{k} is required for a tolerance analysis (see jaxdeploy.design.tolerance_spec)")
    if not (isinstance(max_steps, int) and not isinstance(max_steps, bool) and max_steps >= 1):
        raise ValueError(f"max_steps must be an integer >= 1, got {max_steps!r}")
    if batching not in ("vmap", "map"):
        raise ValueError(f"batching must be one of ['vmap', 'map'], got {batching!r}")
    nominal = {k: float(v) for k, v in spec.space.initial_values().items()}
    if values is not None:
        unknown = sorted(set(values) - set(nominal))
        if unknown:
            raise ValueError(f"values name parameters {unknown} the spec does not define; parameters are {sorted(nominal)}")
        for k, v in values.items():
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"values[{k!r}] must be a finite number, got {v!r}")
            nominal[k] = float(v)
    prob = spec.problem()
    full = nominal_values(spec, nominal, prob.evaluator)
    tols, groups = parse_tolerances(spec.tolerances, full, spec.scene, mu=spec_modulus(spec))
    i_out = spec.outline_term_index()
    has_shells = bool(spec.space.family("shell_ratio"))
    outs = parse_outputs(spec.outputs, spec.scene, has_shells=has_shells, has_outline_target=i_out is not None)
    shelled = [k.split("/", 1)[1] for k in spec.space.family("shell_ratio")]
    for i, o in enumerate(outs):
        if o.kind in ("deploy", "synchrony") and o.element is not None and o.element not in shelled:
            raise ValueError(f"spec.outputs[{i}].element {o.element!r} has no shell_ratio parameter; shelled elements "
                             f"are {shelled}")
    ev = prob.evaluator
    if spec.kind == "gridshell":
        ev, nominal = _gridshell_evaluator(spec, ev, full, tols)

        def evaluator(steps):
            return ev
    else:
        rod = _rod(ev)
        points = tuple((o.name, o.element, o.fraction) for o in outs if o.kind == "point")
        amps = tuple(dict.fromkeys(o.element for o in outs if o.kind == "amplitude"))
        outline = tuple(spec.objectives[i_out].elements) if i_out is not None else ()

        def evaluator(steps):
            r = SceneEvaluator(rod.model, points=points, outline=outline, amplitudes=amps, rtol=rtol, atol=atol,
                               max_steps=steps)
            return ChainEvaluator(r, ev.tube, ev.shell_keys, ev.shell_model) if ev is not rod else r

    target = jnp.asarray(spec.targets[i_out], float) if i_out is not None else None
    vals = {k: jnp.asarray(v, float) for k, v in nominal.items()}
    first = evaluator(max(max_steps, NOMINAL_STEPS))
    _, carry, diag = _nominal_solve(first, vals, first.init_carry(vals))
    ev = evaluator(max_steps)
    if not bool(diag["converged"]):
        raise ValueError(f"the nominal design's equilibrium did not converge (residual {float(diag['residual']):.3g} "
                         f"after {int(diag['solver_iterations'])} Newton steps); the tolerance "
                         "analysis linearises about it")
    return ToleranceModel(
        evaluator=ev, values=vals, carry=jax.lax.stop_gradient(carry),
        x0=jnp.asarray([t.nominal for t in tols], float), sigma=jnp.asarray([t.sigma for t in tols], float),
        target=target, keys=tuple(t.key for t in tols), distributions=tuple(t.distribution for t in tols),
        group_of=tuple(t.group for t in tols), correlations=tuple(g.correlation for g in groups),
        entries=tuple(g.entry for g in groups), outputs=outs, batching=batching)


def nominal_values(spec, nominal, evaluator=None) -> dict:
    """The nominal value of every key a tolerance may name: ``nominal`` (the design's
    parameters), and for a gridshell spec also every ``length/<e, rod, family>`` (m) and
    ``pressure/<supply>`` (Pa) of the nominal design (its element lengths and pressures,
    :func:`jaxdeploy.design.gridshell_design.group_values`). ``evaluator``: the spec's
    (default ``spec.problem().evaluator``). No solve."""
    if spec.kind != "gridshell":
        return dict(nominal)
    from jaxdeploy.design.gridshell_design import group_values

    ev = spec.problem().evaluator if evaluator is None else evaluator
    vals = {k: jnp.asarray(v, float) for k, v in nominal.items()}
    full = group_values(spec.scene, np.asarray(ev.lengths(vals)), np.asarray(ev.pressures(vals)))
    full.update(nominal)
    return full


def _gridshell_evaluator(spec, design_ev, full, tols):
    """``(evaluator, values)`` of a gridshell's tolerance model: the gridshell at the nominal
    design's element lengths, reading the toleranced ``length/`` keys (each scaling its
    elements in proportion), every supply's ``pressure/`` key (the law ``B(P)`` is evaluated,
    so that ``material/mu`` reaches it) and the design's ``shell_ratio/`` keys; ``values``
    their nominal values."""
    from jaxdeploy.design.gridshell_eval import gridshell_evaluator
    from jaxdeploy.design.params import DesignSpace, Param
    from jaxdeploy.rods.gridshell.shell import with_lengths

    sc = spec.scene
    keys = [t.key for t in tols if t.key.startswith("length/")]
    keys += [f"pressure/{n}" for n in sc.supplies]
    keys += [k for k in spec.space.family("shell_ratio")]
    keys += [t.key for t in tols if t.key.startswith("shell_ratio/") and t.key not in keys]
    space = DesignSpace(tuple(Param(k, float(full[k])) for k in keys))
    design = {k: jnp.asarray(v, float) for k, v in full.items()}
    L, P = np.asarray(design_ev.lengths(design)), np.asarray(design_ev.pressures(design))
    try:
        ev = gridshell_evaluator(with_lengths(sc.shell, L), sc.net, sc.surface, space, supplies=sc.supplies,
                                 rod_supply=sc.rod_supply, pressures=tuple(P), law=sc.law, tube=design_ev.tube,
                                 shell_model=design_ev.shell_model)
    except ValueError as err:
        raise ValueError(f"spec.tolerances: {err}") from None
    return ev, {k: float(full[k]) for k in keys}


# -- first order -------------------------------------------------------------------------------
def parameter_covariance(model: ToleranceModel) -> np.ndarray:
    """The exact covariance ``Sigma`` (n x n, SI units squared) of the sampled parameters
    (module docstring: the correlation of each distribution under the copula)."""
    x0, s = np.asarray(model.x0), np.asarray(model.sigma)
    n = len(model.keys)
    corr = np.eye(n)
    for a in range(n):
        for b in range(n):
            g = model.group_of[a]
            if a == b or g != model.group_of[b]:
                continue
            rho, dist = model.correlations[g], model.distributions[a]
            if dist == "normal":
                corr[a, b] = rho
            elif dist == "uniform":
                corr[a, b] = 6.0 / math.pi * math.asin(rho / 2.0)
            else:
                sa2, sb2 = math.log1p((s[a] / x0[a]) ** 2), math.log1p((s[b] / x0[b]) ** 2)
                den = math.sqrt(math.expm1(sa2) * math.expm1(sb2))
                corr[a, b] = math.expm1(rho * math.sqrt(sa2 * sb2)) / den if den > 0 else 0.0
    return corr * np.outer(s, s)


@dataclasses.dataclass
class FirstOrder:
    """``nominal`` (m,), ``jacobian`` (m, n), ``covariance`` (m, m) = ``J Sigma J^T``, ``std``
    (m,), ``units`` (names of the independent units: a key, or a correlated entry's pattern),
    ``shares`` (m, n_units; rows sum to one, or zero where the variance is zero),
    ``seconds`` (wall time of the Jacobian, compilation included), ``nodes`` (the nominal
    deployed nodes, m)."""

    nominal: np.ndarray
    jacobian: np.ndarray
    covariance: np.ndarray
    std: np.ndarray
    units: tuple
    shares: np.ndarray
    seconds: float
    nodes: np.ndarray


@eqx.filter_jit
def nominal_jacobian(model):
    """``(y0, J, nodes)`` at the nominal values: outputs, ``dy/dx`` (m, n) by ``jax.jacrev``
    through the equilibrium's implicit adjoint, and the deployed nodes (one compiled call)."""
    y, _, nodes = model.evaluate(model.x0)
    return y, jax.jacrev(model.outputs_of)(model.x0), nodes


def variance_shares(model: ToleranceModel, J) -> tuple:
    """``(units, shares)``: the independent units (a key of an uncorrelated entry, or a
    correlated entry's pattern) and each one's share of each output's first-order variance,
    ``V_iu / sum_u V_iu`` with ``V_iu = (J_u Sigma_u J_u^T)_ii`` (rows sum to one; zero where the
    variance is zero). ``J``: (m, n) Jacobian over ``model.keys``."""
    J = np.asarray(J, float)
    Sigma = parameter_covariance(model)
    units, cols = [], []
    for g, entry in enumerate(model.entries):
        members = [i for i, gi in enumerate(model.group_of) if gi == g]
        if model.correlations[g] > 0 and len(members) > 1:
            units.append(entry)
            cols.append(members)
        else:
            units.extend(model.keys[i] for i in members)
            cols.extend([i] for i in members)
    V = np.stack([np.einsum("ij,jk,ik->i", J[:, c], Sigma[np.ix_(c, c)], J[:, c]) for c in cols], axis=1)
    V = np.maximum(V, 0.0)
    tot = V.sum(axis=1, keepdims=True)
    return tuple(units), np.divide(V, tot, out=np.zeros_like(V), where=tot > 0)


def first_order(model: ToleranceModel) -> FirstOrder:
    """First-order propagation ``J Sigma J^T`` and the variance shares (module docstring)."""
    t0 = time.perf_counter()
    y0, J, nodes = jax.device_get(nominal_jacobian(model))
    seconds = time.perf_counter() - t0
    y0, J = np.asarray(y0, float), np.asarray(J, float)
    C = J @ parameter_covariance(model) @ J.T
    units, shares = variance_shares(model, J)
    std = np.sqrt(np.maximum(np.diag(C), 0.0))
    return FirstOrder(y0, J, C, std, units, shares, seconds, np.asarray(nodes))


# -- Monte Carlo -------------------------------------------------------------------------------
@eqx.filter_jit
def sample_batch(model: ToleranceModel, key, indices):
    """Samples ``indices`` (an int array of a fixed length) as one compiled computation:
    ``{"x": (b, n), "y": (b, m), "ok": (b,), "nodes": (b, E, N + 1, 2)}`` (a gridshell's nodes
    ``(b, n_nodes, 3)``). ``model.batching``: ``"vmap"`` (default: one batched equilibrium,
    every Newton step of the batch together) or ``"map"`` (``jax.lax.map``: the samples one
    after the other inside the compiled call, each stopping at its own convergence). On a
    gridshell at N = 6 vmap is the faster of the two, with or without failed samples
    (``benchmarks/RESULTS_tolerance.md``)."""
    if model.batching == "map":
        return jax.lax.map(lambda i: model.sample(key, i), indices)
    return jax.vmap(lambda i: model.sample(key, i))(indices)


@dataclasses.dataclass
class MonteCarlo:
    """Per-sample results in index order: ``indices`` (K,), ``x`` (K, n), ``y`` (K, m), ``ok``
    (K,), ``nodes`` (the first ``keep_shapes`` samples' nodes), ``seconds`` (wall time),
    ``batches`` (batch steps made), ``first_batch_seconds`` (the first step's wall time: it
    includes the compilation when the batch size is new)."""

    indices: np.ndarray
    x: np.ndarray
    y: np.ndarray
    ok: np.ndarray
    nodes: np.ndarray
    seconds: float
    batches: int
    first_batch_seconds: float


def monte_carlo(model: ToleranceModel, indices, *, seed: int = 0, batch_size: int = 64, devices=None,
                progress: bool = False, keep_shapes: int = 40) -> MonteCarlo:
    """Solve the samples ``indices`` (e.g. ``range(K)``, or this process's share of them) in
    batches of ``batch_size`` per device over ``devices`` (default: the local devices; each
    device runs its block of every batch, asynchronously, with the same compiled function;
    the last batch is padded by repeating an index, and the padding is dropped). ``progress``:
    a tqdm bar over batches. Sample ``i`` depends on ``seed`` and ``i`` alone."""
    indices = np.asarray(indices, dtype=np.int64).reshape(-1)
    if indices.size == 0:
        raise ValueError("indices must name at least one sample, got none")
    if not (isinstance(batch_size, int) and not isinstance(batch_size, bool) and batch_size >= 1):
        raise ValueError(f"batch_size must be an integer >= 1, got {batch_size!r}")
    if not (isinstance(seed, int) and not isinstance(seed, bool) and 0 <= seed < 2**32):
        raise ValueError(f"seed must be an integer in [0, 2**32), got {seed!r}")
    devices = list(jax.local_devices() if devices is None else devices)
    if not devices:
        raise ValueError("devices must hold at least one device")
    step = batch_size * len(devices)
    n_steps = -(-indices.size // step)
    padded = np.concatenate([indices, np.repeat(indices[-1:], n_steps * step - indices.size)])
    arrays, static = eqx.partition(model, eqx.is_array)
    placed = [(eqx.combine(jax.device_put(arrays, d), static), jax.device_put(jax.random.key(seed), d), d)
              for d in devices]
    from tqdm.auto import tqdm

    bar = tqdm(total=n_steps, desc="tolerance", unit="batch", disable=not progress, leave=False)
    t0 = time.perf_counter()
    parts = []
    try:
        for s in range(n_steps):
            block = padded[s * step:(s + 1) * step].reshape(len(devices), batch_size)
            outs = [sample_batch(m, k, jax.device_put(block[j].astype(np.int32), d))
                    for j, (m, k, d) in enumerate(placed)]
            parts.extend(jax.device_get(outs))
            if s == 0:
                first = time.perf_counter() - t0
            bar.update(1)
    finally:
        bar.close()
    seconds = time.perf_counter() - t0
    cat = {k: np.concatenate([p[k] for p in parts], axis=0)[:indices.size] for k in parts[0]}
    keep = min(int(keep_shapes), indices.size)
    return MonteCarlo(indices, cat["x"], cat["y"], cat["ok"].astype(bool), cat["nodes"][:keep], seconds, n_steps,
                      first)


def statistics(y, ok) -> dict:
    """Statistics of the usable samples (``ok``): ``mean``, ``std`` (ddof 1), ``stderr``
    (of the mean, ``std / sqrt(n)``), ``stderr_std`` (of the std, ``std / sqrt(2 (n - 1))``,
    normal approximation), ``q05``, ``q95`` (linear interpolation), ``n`` used and
    ``failed`` indices into ``y``. With fewer than 2 usable samples the statistics are None."""
    y, ok = np.asarray(y, float), np.asarray(ok, bool)
    good = y[ok]
    n = good.shape[0]
    failed = np.flatnonzero(~ok)
    if n < 2:
        none = [None] * y.shape[1]
        return {"mean": none, "std": none, "stderr": none, "stderr_std": none, "q05": none, "q95": none, "n": n,
                "failed": failed}
    std = good.std(axis=0, ddof=1)
    return {"mean": good.mean(axis=0), "std": std, "stderr": std / math.sqrt(n),
            "stderr_std": std / math.sqrt(2.0 * (n - 1)), "q05": np.quantile(good, 0.05, axis=0),
            "q95": np.quantile(good, 0.95, axis=0), "n": n, "failed": failed}


def summary(model: ToleranceModel, fo: FirstOrder, y, ok, *, seconds: float) -> dict:
    """The JSON-ready report: ``outputs`` ``[{name, nominal, mean, std_linear, std_mc,
    stderr_mc, stderr_std_mc, q05, q95}]``, ``contributions`` ``{output: {unit: share}}``,
    ``tolerances`` (key, nominal, sigma, distribution), ``samples``, ``failed``,
    ``failed_indices``, ``seconds`` (Monte Carlo wall time), ``seconds_first_order``."""
    st = statistics(y, ok)

    def f(a, i):
        return None if a[i] is None else float(a[i])

    outs = []
    for i, name in enumerate(model.output_names):
        outs.append({"name": name, "nominal": float(fo.nominal[i]), "mean": f(st["mean"], i),
                     "std_linear": float(fo.std[i]), "std_mc": f(st["std"], i), "stderr_mc": f(st["stderr"], i),
                     "stderr_std_mc": f(st["stderr_std"], i), "q05": f(st["q05"], i), "q95": f(st["q95"], i)})
    contrib = {name: {u: float(fo.shares[i, j]) for j, u in enumerate(fo.units)}
               for i, name in enumerate(model.output_names)}
    tols = [{"key": k, "nominal": float(model.x0[i]), "sigma": float(model.sigma[i]),
             "distribution": model.distributions[i], "entry": model.entries[model.group_of[i]],
             "correlation": model.correlations[model.group_of[i]]} for i, k in enumerate(model.keys)]
    return {"outputs": outs, "contributions": contrib, "tolerances": tols, "samples": int(np.asarray(ok).size),
            "used": int(st["n"]), "failed": int(st["failed"].size), "failed_indices": st["failed"].tolist(),
            "seconds": float(seconds), "seconds_first_order": float(fo.seconds)}


# -- the design report's table -------------------------------------------------------------------
def check_sections(spec, values=None) -> None:
    """Validate a spec's ``tolerances`` and ``outputs`` sections without solving (cheap):
    ``ValueError`` naming the field, as :func:`build_model` would raise it. ``values``: the
    nominal design (default the spec's initial values)."""
    for k in ("tolerances", "outputs"):
        if getattr(spec, k) is None:
            raise ValueError(f"spec.{k} is required for a tolerance analysis (see jaxdeploy.design.tolerance_spec)")
    nominal = {k: float(v) for k, v in spec.space.initial_values().items()}
    nominal.update(values or {})
    parse_tolerances(spec.tolerances, nominal_values(spec, nominal), spec.scene, mu=spec_modulus(spec))
    parse_outputs(spec.outputs, spec.scene, has_shells=bool(spec.space.family("shell_ratio")),
                  has_outline_target=spec.outline_term_index() is not None)


def tolerance_table(spec, values=None, *, top: int = 3) -> dict:
    """The first-order tolerance table of a design (what ``jaxdeploy design SPEC.json`` adds to
    its report when the spec has ``tolerances`` and ``outputs``): at the design ``values``
    (default the spec's initial values), ``outputs`` ``[{name, nominal, std_linear,
    largest: [{tolerance, share}]}]`` with the ``top`` largest variance shares (largest first,
    zero shares left out), ``tolerances`` (the toleranced keys) and ``seconds`` (the Jacobian's
    wall time, compilation included). No sampling: ``jaxdeploy tolerance`` adds the Monte
    Carlo. Raises ``ValueError`` as :func:`build_model` (e.g. an unconverged nominal
    equilibrium)."""
    if isinstance(top, bool) or not isinstance(top, int) or top < 1:
        raise ValueError(f"top must be an integer >= 1, got {top!r}")
    model = build_model(spec, values=None if values is None else {k: float(v) for k, v in values.items()})
    fo = first_order(model)
    rows = []
    for i, name in enumerate(model.output_names):
        order = [j for j in np.argsort(-fo.shares[i], kind="stable")[:top] if fo.shares[i, j] > 0]
        rows.append({"name": name, "nominal": float(fo.nominal[i]), "std_linear": float(fo.std[i]),
                     "largest": [{"tolerance": fo.units[j], "share": float(fo.shares[i, j])} for j in order]})
    return {"outputs": rows, "tolerances": list(model.keys), "seconds": float(fo.seconds)}
