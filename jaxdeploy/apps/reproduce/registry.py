"""The registry of the reproduction: one :class:`Section` per figure family or check.

A section names the paper's panels it reproduces and the module-level function that builds
them (``"module:function"`` in this package, imported only when the section runs). A panel the
library cannot make yet is a section without a builder and with the reason instead: the report
lists it as missing. Adding a figure later is one entry here (give it a builder and drop the
reason).
"""

from __future__ import annotations

import dataclasses
import importlib

__all__ = ["Section", "SECTIONS", "keys", "select"]


@dataclasses.dataclass(frozen=True)
class Section:
    """``key``: name for ``--only``; ``title``; ``panels``: the paper's panels (text);
    ``builder``: ``"module:function"`` of this package, called as ``function(ctx)`` and returning
    a :class:`~jaxdeploy.apps.reproduce._common.SectionOutput`; ``missing``: why the section
    cannot be built yet (then ``builder`` is None); ``quick_skip``: why a ``--quick`` run leaves
    it out (the report lists it with that reason; the full run builds it)."""

    key: str
    title: str
    panels: str
    builder: str | None = None
    missing: str | None = None
    quick_skip: str | None = None

    def __post_init__(self):
        if (self.builder is None) == (self.missing is None):
            raise ValueError(f"Section {self.key!r}: give exactly one of builder or missing")

    @property
    def available(self) -> bool:
        return self.builder is not None

    def build(self, ctx):
        module, func = self.builder.split(":")
        return getattr(importlib.import_module(f"{__package__}.{module}"), func)(ctx)


SECTIONS = (
    Section("closed-end", "Closed-end tube: axial stretch in closed form", "Sec. 1 of the model (Jones et al. SM)",
            "closed_forms:closed_end"),
    Section("elastica", "Pinned elastica and Euler load", "Fig. 3 model check (classical closed forms)",
            "closed_forms:elastica"),
    Section("greenhill", "Greenhill's torsional buckling of the spatial rod", "Fig. 4 model check (classical closed form)",
            "closed_forms:greenhill",
            quick_skip="left out of --quick: about 40 spatial solves with stability; the full run builds it"),
    Section("fig1", "Wing network at full deployment", "Fig. 1b (final state)", "rods:fig1"),
    Section("fig1-path", "Wing network along its deployment path", "Fig. 1b (frames)", "path:fig1_path"),
    Section("fig2ab", "Pressure against volume; equal-area construction", "Fig. 2a-b", "bulging:fig2ab"),
    Section("fig2c", "Master curve", "Fig. 2c", "bulging:fig2c"),
    Section("fig2d", "Deployment of four tubes on one supply", "Fig. 2d", "inflation:fig2d"),
    Section("experiment", "Virtual experiment: measured plateaus on the master curve", "Fig. 2c (markers)",
            "inflation:experiment"),
    Section("fig3ab", "Three-point bending and the B_eq(P) fit", "Fig. 3a-b", "rods:fig3ab"),
    Section("fig3cd", "Loop reconfiguration", "Fig. 3c-d", "rods:fig3cd"),
    Section("fig4", "Chebyshev net, flat pattern and deployed gridshell", "Fig. 4a-b", "gridshells:fig4",
            quick_skip="left out of --quick: the 3D gridshell solve compiles for about 30 s; the full run builds it"),
)


def keys() -> tuple:
    return tuple(s.key for s in SECTIONS)


def select(only=None) -> tuple:
    """The sections named in ``only`` (all when None or empty), in registry order."""
    if not only:
        return SECTIONS
    unknown = [k for k in only if k not in keys()]
    if unknown:
        raise ValueError(f"--only: unknown section(s) {unknown}; allowed: {list(keys())}")
    return tuple(s for s in SECTIONS if s.key in only)
