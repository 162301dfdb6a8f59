"""The outcome of a design run, saved and loaded as strict JSON (no NaN: non-finite -> null).

A :class:`DesignResult` holds the design (``values``: ``{key: float}`` in SI), the design
space (bounds, freezing), the history (one list per quantity, one entry per iteration:
``loss``, ``term/<name>``, ``grad_norm``, ``accepted``, ``converged``,
``solver_iterations``, ``residual``, ``time`` in s since the start), the final loss and
terms, the stop ``status`` (``"max_steps"``, ``"target_loss"``, ``"gtol"``, ``"ftol"`` (the
L-BFGS step predicts no decrease above round-off: converged, see
:func:`jaxdeploy.design.optimize.optimize`) or ``"failed"``),
the optimiser, the problem description (its scene as JSON) and free-form ``report``
entries (metrics of the example that produced it).
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np

from jaxdeploy.design.params import DesignSpace
from jaxdeploy.jsonio import read_json, write_atomic

__all__ = ["DesignResult", "raise_if_unconverged", "CONVERGED_STATUSES"]

FORMAT = "jaxdeploy.design.result/1"
#: Stop statuses that mean the run converged.
CONVERGED_STATUSES = ("target_loss", "gtol", "ftol")


def _jsonable(obj):
    from jaxdeploy.jsonio import to_jsonable

    return to_jsonable(obj)


@dataclasses.dataclass
class DesignResult:
    """See the module docstring. ``outputs`` and ``start_outputs`` (evaluator outputs at the
    result and at the start) are kept in memory only."""

    values: dict
    space: DesignSpace
    history: dict
    final: dict
    status: str = "max_steps"
    iterations: int = 0
    elapsed: float = 0.0
    optimizer: dict = dataclasses.field(default_factory=dict)
    problem: dict = dataclasses.field(default_factory=dict)
    report: dict = dataclasses.field(default_factory=dict)
    outputs: dict | None = None
    start_outputs: dict | None = None

    @property
    def result(self):
        """The stop ``status`` as a :class:`jaxdeploy.results.RESULTS` member: ``successful`` for
        the converged stops (``target_loss``, ``gtol``, ``ftol``), ``max_steps_reached`` for
        ``max_steps``, ``not_converged`` for ``failed``."""
        from jaxdeploy.results import RESULTS

        if self.status in CONVERGED_STATUSES:
            return RESULTS.successful
        return RESULTS.max_steps_reached if self.status == "max_steps" else RESULTS.not_converged

    @property
    def converged(self) -> bool:
        """The run reached a converged stop (derived from :attr:`result`)."""
        return self.status in CONVERGED_STATUSES

    @property
    def scene(self):
        """The evaluator's scene (JSON dict) with the design's lengths and pressures, or None."""
        ev = self.problem.get("evaluator", {})
        sc = ev.get("scene", ev.get("rod", {}).get("scene"))  # a chain evaluator holds its scene in "rod"
        if sc is None:
            return None
        sc = json.loads(json.dumps(sc))
        for k, v in self.values.items():
            fam, name = k.split("/")
            if fam == "length":
                for e in sc["elements"]:
                    if e["name"] == name:
                        e["length"] = v
            if fam == "pressure":
                for s in sc["supplies"]:
                    if s["name"] == name:
                        s["pressure"] = v
        return sc

    def to_dict(self) -> dict:
        return _jsonable({
            "schema": FORMAT, "format": FORMAT, "values": self.values, "space": self.space.to_dict(),
            "status": self.status,
            "iterations": self.iterations, "elapsed_s": self.elapsed, "final": self.final,
            "optimizer": self.optimizer, "problem": self.problem, "scene": self.scene, "report": self.report,
            "history": self.history,
        })

    def save(self, path) -> None:
        """Write strict JSON to ``path`` (parent folders created)."""
        write_atomic(path, json.dumps(self.to_dict(), indent=1, allow_nan=False))

    @classmethod
    def from_dict(cls, d) -> "DesignResult":
        if not isinstance(d, dict) or d.get("format") != FORMAT:
            raise ValueError(f"not a jaxdeploy design result (format {FORMAT!r}), got format "
                             f"{d.get('format') if isinstance(d, dict) else type(d).__name__!r}")
        space = DesignSpace.from_dict(d["space"])
        values = {k: float(v) for k, v in d["values"].items()}
        if set(values) != set(space.keys):
            raise ValueError(f"result values {sorted(values)} do not match its design space {sorted(space.keys)}")
        return cls(values=values, space=space, history=d.get("history", {}), final=d.get("final", {}),
                   status=d.get("status", "max_steps"), iterations=int(d.get("iterations", 0)),
                   elapsed=float(d.get("elapsed_s") or 0.0), optimizer=d.get("optimizer", {}),
                   problem=d.get("problem", {}), report=d.get("report", {}))

    @classmethod
    def load(cls, path) -> "DesignResult":
        return cls.from_dict(read_json(path, "result file"))

    def summary(self) -> str:
        vals = ", ".join(f"{k}={v:.6g}" for k, v in self.values.items())
        return (f"{self.status} after {self.iterations} iterations ({self.elapsed:.1f} s): "
                f"loss {self.final.get('loss', float('nan')):.3e}; {vals}")

    def __eq__(self, other):  # arrays inside make the dataclass default unusable
        return isinstance(other, DesignResult) and self.to_dict() == other.to_dict()

    def history_array(self, name) -> np.ndarray:
        if name not in self.history:
            raise ValueError(f"history has no {name!r}; it has {sorted(self.history)}")
        return np.asarray([np.nan if v is None else v for v in self.history[name]], float)


def raise_if_unconverged(res: DesignResult, throw: bool, where: str) -> DesignResult:
    """``res`` unchanged; with ``throw``, a ``RuntimeError`` naming ``where``, the
    :class:`~jaxdeploy.results.RESULTS` member's message and the status when ``res.result`` is
    not ``successful`` (the ``throw`` of every design entry point)."""
    if throw and not res.converged:
        from jaxdeploy.results import RESULTS

        raise RuntimeError(f"{where}: {RESULTS[res.result]} (status {res.status!r} after {res.iterations} iterations)")
    return res
