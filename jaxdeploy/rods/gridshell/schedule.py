"""Injection schedules of a network's supplies (sequential deployment).

A schedule maps the path parameter ``s`` in ``[0, 1]`` to each supply's injected volume as a
fraction of its full-deployment volume (:func:`jaxdeploy.physics.inflation.full_deployment_volume`),
piecewise linear through knots ``[[s_0, f_0], [s_1, f_1], ...]`` with ``s`` from 0 to 1 increasing
and ``f`` in ``[0, 1]`` non-decreasing (volume is only injected). JSON form::

    {"supplies": {"u": [[0, 0], [0.5, 1], [1, 1]], "v": [[0, 0], [0.5, 0], [1, 1]]}}

(``u`` first, then ``v``). Every supply of the network must be scheduled (``ValueError`` naming
``schedule.supplies`` otherwise).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from jaxdeploy import _validate as V
from jaxdeploy.jsonio import load_json_file

__all__ = ["Schedule", "simultaneous", "sequential", "schedule_from_dict", "load_schedule"]


@dataclasses.dataclass(frozen=True)
class Schedule:
    """``knots``: ``{supply: ((s, f), ...)}`` (module docstring)."""

    knots: dict

    def __post_init__(self):
        if not isinstance(self.knots, dict) or not self.knots:
            raise ValueError(f"schedule.supplies must map each supply name to its knots, got {self.knots!r}")
        for name, k in self.knots.items():
            where = f"schedule.supplies[{name!r}]"
            a = np.asarray(k, float) if isinstance(k, (list, tuple)) else None
            if a is None or a.ndim != 2 or a.shape[1] != 2 or a.shape[0] < 2:
                raise ValueError(f"{where} must be a list of at least two [s, fraction] pairs, got {k!r}")
            V.finite(where, a)
            if a[0, 0] != 0.0 or a[-1, 0] != 1.0 or not np.all(np.diff(a[:, 0]) > 0):
                raise ValueError(f"{where} knots' s must increase from 0 to 1, got {a[:, 0].tolist()}")
            if np.any(a[:, 1] < 0) or np.any(a[:, 1] > 1) or np.any(np.diff(a[:, 1]) < 0):
                raise ValueError(f"{where} fractions must be non-decreasing in [0, 1] (volume is only injected), "
                                 f"got {a[:, 1].tolist()}")

    def check(self, supplies) -> None:
        """Every supply in ``supplies`` scheduled, no other."""
        missing = [s for s in supplies if s not in self.knots]
        extra = [s for s in self.knots if s not in supplies]
        if missing or extra:
            raise ValueError(f"schedule.supplies must cover every supply {list(supplies)} exactly: missing {missing}, "
                             f"unknown {extra}")

    def volumes(self, s, supplies=None):
        """Fractions of full deployment (len(s), supplies) at path parameters ``s``."""
        names = tuple(supplies) if supplies is not None else tuple(self.knots)
        s = np.asarray(s, float)
        return np.stack([np.interp(s, *np.asarray(self.knots[n], float).T) for n in names], axis=1)

    def to_dict(self) -> dict:
        return {"supplies": {n: [list(map(float, p)) for p in k] for n, k in self.knots.items()}}


def simultaneous(supplies) -> Schedule:
    """Every supply from 0 to full deployment alike."""
    return Schedule({n: [[0.0, 0.0], [1.0, 1.0]] for n in supplies})


def sequential(order, overlap: float = 0.0) -> Schedule:
    """Supplies in ``order``, one after another (each over an equal share of ``s``)."""
    order = list(order)
    k = len(order)
    out = {}
    for i, n in enumerate(order):
        a, b = i / k, (i + 1) / k
        pts = [[0.0, 0.0]] + ([[a, 0.0]] if a > 0 else []) + [[b, 1.0]] + ([[1.0, 1.0]] if b < 1 else [])
        out[n] = pts
    return Schedule(out)


def schedule_from_dict(d) -> Schedule:
    """A :class:`Schedule` from its JSON object (module docstring)."""
    if not isinstance(d, dict) or set(d) != {"supplies"}:
        raise ValueError(f"schedule must be an object with the single field 'supplies', got {d!r}")
    if not isinstance(d["supplies"], dict):
        raise ValueError(f"schedule.supplies must be an object {{supply: knots}}, got {d['supplies']!r}")
    return Schedule(dict(d["supplies"]))


def load_schedule(path) -> Schedule:
    """Read a JSON schedule file (strict JSON)."""
    return schedule_from_dict(load_json_file(path, "schedule file"))
