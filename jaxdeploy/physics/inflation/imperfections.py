"""Effect ``"imperfections"``: seeded per-tube scatter of wall thickness or radius.

Each tube's ``H`` (or ``R``) is multiplied by ``1 + scatter * z_i``, ``z_i`` standard normal
(clipped to ``|z| <= 3``), drawn from ``numpy.random.default_rng(seed)`` at assembly time:
the scatter is part of the model's data, no random number is drawn in compiled code.

Consequences (thin-wall model): the dimensionless curve ``p(l1) = P R / (mu H)`` does not
depend on ``H`` or ``R``, so a thickness scatter scales ``P_m`` and ``P_p`` by ``H_i / H``
(the drop is unchanged); a radius scatter at fixed shell radius also changes ``R_s / R`` and
hence the drop, and the volume scale ``pi R^2 L``.
"""

from __future__ import annotations

import equinox as eqx
import numpy as np

from jaxdeploy import _validate

__all__ = ["FIELDS", "Imperfections", "factors", "apply"]

FIELDS = ("thickness", "radius")


class Imperfections(eqx.Module):
    """Relative scatter (standard deviation, dimensionless, in [0, 0.3]) of ``field``; ``seed`` an int."""

    scatter: float = 0.02
    field: str = eqx.field(default="thickness", static=True)
    seed: int = eqx.field(default=0, static=True)

    def __check_init__(self):
        _validate.in_range("Imperfections.scatter", self.scatter, 0.0, 0.3)
        _validate.one_of("Imperfections.field", self.field, FIELDS)
        if not isinstance(self.seed, (int, np.integer)):
            raise ValueError(f"Imperfections.seed must be an int, got {self.seed!r}")


def factors(imp: Imperfections, n: int) -> np.ndarray:
    """The ``n`` multiplicative factors ``1 + scatter * clip(z, -3, 3)`` (deterministic in ``seed``)."""
    z = np.random.default_rng(int(imp.seed)).standard_normal(n)
    return 1.0 + float(imp.scatter) * np.clip(z, -3.0, 3.0)


def apply(imp: Imperfections, elements: tuple) -> tuple:
    """Elements with the scattered field (eager; returns new :class:`Inflatable` objects)."""
    f = factors(imp, len(elements))
    out = []
    for el, fi in zip(elements, f):
        tube = el.tube
        if imp.field == "thickness":
            tube = eqx.tree_at(lambda t: t.thickness, tube, float(np.asarray(tube.thickness)) * fi)
        else:
            tube = eqx.tree_at(lambda t: t.radius, tube, float(np.asarray(tube.radius)) * fi)
        out.append(eqx.tree_at(lambda e: e.tube, el, tube))
    return tuple(out)
