"""The paper's Fig. 2d network: four latex tubes, ``R = 3.7 mm``, ``L = 10 cm``, optionally in
shells ``R_s = 9.1 mm``, ``L_s = 17.5 cm`` (Jones et al. 2023, Fig. 2d text).

Wall and modulus (our choice; the paper gives neither in its main text): ``H = 1.0 mm``
(``H/R = 0.27``, commercial latex tubing of this bore has walls of 0.8-1.6 mm) and
``mu = 0.54 MPa`` (natural latex, Young's modulus ~1.6 MPa); with the Gent core (``Jm = 97.2``)
and the sliding shell model the plateau with the 9.1 mm shell is then
``P_p = 0.681 mu H / R = 99.4 kPa`` (``docs/theory/inflation.md#paper-network``: ~100 kPa) and ``P_m = 110.8 kPa``.
Only ``mu H / R`` matters (the sequence is dimensionless in ``P R / (mu H)``), so any pair with
``mu H = 540 N/m`` gives the same figure. ``H/R = 0.27 >= 0.1`` triggers the tube's
thin-wall warning: we silence it here on purpose, as a documented approximation.

Fluctuation level: our model's drop at ``R_s / R = 9.1 / 3.7 = 2.46`` is 0.103, so the plateau
must overshoot ``P_p`` by ``P_m / P_p - 1 = 0.115`` for a further bulge to nucleate. The paper
says the core-shell plateau is noisy enough to exceed ``P_m`` "at times" after bulging; we
take the standard deviation of the plateau ``F = 0.15 P_p`` (the threshold at 0.77 sigma,
exceeded about 22 % of the time, the plateau range ``+-2 F`` = +-30 %), with a correlation
length of an eighth of a tube's reference volume, ``pi R^2 L / 8 = 0.54 mL`` of injected volume
(about 60 independent excursions while one shelled tube deploys: a noisy plateau, as in the
paper's error bars). With these values all four tubes nucleate before the first is full in 40
of 40 seeds at 1,500 steps (20 of 40 would need F ~ 0.115, the bare threshold); with a
correlation length of ``pi R^2 L / 2`` it is 36 of 40.
"""

from __future__ import annotations

import warnings

import numpy as np

from jaxdeploy.physics.inflation.fluctuations import Fluctuations
from jaxdeploy.physics.inflation.network import Inflatable, Network, SupplyLine
from jaxdeploy.physics.materials import latex
from jaxdeploy.physics.tube import Tube

__all__ = ["RADIUS", "LENGTH", "SHELL_RADIUS", "SHELL_LENGTH", "THICKNESS", "SHEAR_MODULUS", "FLUCTUATION",
           "CORRELATION", "paper_tube", "paper_network"]

RADIUS = 3.7e-3
LENGTH = 0.10
SHELL_RADIUS = 9.1e-3
SHELL_LENGTH = 0.175
THICKNESS = 1.0e-3
SHEAR_MODULUS = 0.54e6
#: The inferred plateau fluctuation (fraction of ``P_p``, standard deviation).
FLUCTUATION = 0.15
#: Correlation length of the fluctuations, m^3 (an eighth of a tube's reference volume).
CORRELATION = 0.125 * np.pi * RADIUS**2 * LENGTH


def paper_tube(radius=RADIUS, length=LENGTH, thickness=THICKNESS, mu=SHEAR_MODULUS) -> Tube:
    """A latex core of the paper's geometry (SI); the thin-wall warning is silenced deliberately."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=r"H/R = .* thin-wall")
        return Tube(radius, thickness, length, latex(mu))


def paper_network(
    n_tubes: int = 4,
    shell_ratio: float | None = SHELL_RADIUS / RADIUS,
    fluctuation: float = 0.0,
    seed: int = 0,
    *,
    shell_length: float = SHELL_LENGTH,
    correlation: float = CORRELATION,
    imperfections=None,
) -> Network:
    """``n_tubes`` paper tubes on one supply; shells ``R_s = shell_ratio R``, ``L_s = shell_length``
    (no shells when ``shell_ratio`` is None); plateau fluctuations declared only when ``fluctuation > 0``."""
    if not (isinstance(n_tubes, (int, np.integer)) and n_tubes >= 1):
        raise ValueError(f"n_tubes must be an integer >= 1 (at least one tube), got {n_tubes!r}")
    tube = paper_tube()
    if shell_ratio is None:
        el = Inflatable(tube)
    else:
        el = Inflatable(tube, shell_radius=float(shell_ratio) * RADIUS, shell_length=shell_length)
    fl = Fluctuations(fluctuation, correlation, int(seed)) if fluctuation > 0 else None
    if fluctuation < 0 or not np.isfinite(fluctuation):
        raise ValueError(f"fluctuation must be finite and >= 0, got {fluctuation}; allowed range [0, 10]")
    return Network(tuple([el] * int(n_tubes)), (SupplyLine(),), imperfections=imperfections, fluctuations=fl)
