"""The rods layer's verbs, one name each for planar and spatial models: :func:`assemble` a scene,
:func:`solve` a model, and its :func:`energy`, :func:`constraints` and :func:`lagrangian`.

Each dispatches on the type of its first argument to the model's own module, whose functions
have the same signature (``docs/architecture.md#one-vocabulary``):

| first argument | planar | spatial |
|---|---|---|
| scene (``assemble``) | :class:`~jaxdeploy.rods.planar.scene.Scene` | :class:`~jaxdeploy.rods.spatial.scene.Scene3D` |
| model (``solve``, ``energy``, ...) | :class:`~jaxdeploy.rods.planar.discrete.Model` | :class:`~jaxdeploy.rods.spatial.SpatialModel` |
| result | :class:`~jaxdeploy.rods.planar.solve.Equilibrium` | :class:`~jaxdeploy.rods.spatial.Equilibrium` |

Both results carry the fields of :class:`jaxdeploy.rods.core.equilibrium.Equilibrium`. A
:class:`~jaxdeploy.rods.gridshell.Gridshell` is solved too (its spatial model, stability on).
Why one dispatching name rather than two modules: a caller holding a scene from a file (the
command line's ``rod-scene``, which reads planar and 3D files) need not know its kind.
"""

from __future__ import annotations

__all__ = ["assemble", "solve", "energy", "constraints", "lagrangian"]


#: ``(module, class, kind)`` accepted by each verb, tried in order; imported only when reached (a
#: planar call never imports the spatial modules).
_KINDS = {
    "scene": (("jaxdeploy.rods.planar.scene", "Scene", "planar"), ("jaxdeploy.rods.spatial.scene", "Scene3D", "spatial")),
    "model": (("jaxdeploy.rods.planar.discrete", "Model", "planar"), ("jaxdeploy.rods.spatial", "SpatialModel", "spatial"),
              ("jaxdeploy.rods.gridshell.shell", "Gridshell", "gridshell")),
}


def _kind(obj, what: str) -> str:
    import importlib

    for mod, cls, kind in _KINDS[what]:
        if isinstance(obj, getattr(importlib.import_module(mod), cls)):
            return kind
    names = " or ".join(cls for _, cls, _ in _KINDS[what])
    raise ValueError(f"{what} must be a {names}, got {type(obj).__name__}")


def assemble(scene, n_segments: int | None = None, **kw):
    """The model of ``scene`` with ``n_segments`` segments per element (``None``: the model's own
    default, 32 planar (:func:`jaxdeploy.rods.planar.discrete.assemble`), 4 spatial
    (:func:`jaxdeploy.rods.spatial.scene.assemble`); discretisation error ``O(n_segments^-2)``);
    ``kw``: that function's options (``contact_shapes``, ``contact_margin``, ...)."""
    kind = _kind(scene, "scene")
    if kind == "planar":
        from jaxdeploy.rods.planar.discrete import assemble as build
    else:
        from jaxdeploy.rods.spatial.scene import assemble as build
    return build(scene, **kw) if n_segments is None else build(scene, n_segments, **kw)


def solve(model, guess=None, **kw):
    """Static equilibrium of ``model`` from ``guess`` (``None``: the layout; a previous
    equilibrium: warm start): :func:`jaxdeploy.rods.planar.solve.solve`,
    :func:`jaxdeploy.rods.spatial.solve` or :func:`jaxdeploy.rods.gridshell.solve_gridshell`, with
    their options in ``kw`` (``max_steps``, ``rtol``, ``atol``, ``linear_solver``, ``stability``,
    ``throw``, ...). Every path takes ``throw=False`` and returns a result whose ``result`` is a
    :class:`jaxdeploy.results.RESULTS` member."""
    kind = _kind(model, "model")
    if kind == "planar":
        from jaxdeploy.rods.planar.solve import solve as run
    elif kind == "spatial":
        from jaxdeploy.rods.spatial import solve as run
    else:
        from jaxdeploy.rods.gridshell.shell import solve_gridshell

        if guess is not None:
            kw["guess"] = guess
        return solve_gridshell(model, **kw)
    return run(model, guess, **kw)


def _model_module(model):
    kind = _kind(model, "model")
    if kind == "gridshell":
        raise ValueError("model must be a Model or SpatialModel, got Gridshell (use its .model)")
    if kind == "planar":
        from jaxdeploy.rods.planar import discrete as mod
    else:
        from jaxdeploy.rods import spatial as mod
    return mod


def energy(model, q):
    """Total potential energy at the primal unknowns ``q``: planar dimensionless (``B_ref / L_ref``),
    spatial in J."""
    return _model_module(model).energy(model, q)


def constraints(model, q):
    """Equality-constraint residuals ``c(q)`` of the model."""
    return _model_module(model).constraints(model, q)


def lagrangian(model, q, lam, mu=None):
    """``E(q) + lam . c(q)`` plus the inequality (ties, contact) terms ``mu . g(q)``."""
    return _model_module(model).lagrangian(model, q, lam, mu)
