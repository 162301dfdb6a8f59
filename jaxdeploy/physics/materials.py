"""Incompressible hyperelastic membranes: strain energies ``W(l1, l2)`` per reference volume.

Stretches: hoop ``l1``, axial ``l2``, thickness ``l3 = 1 / (l1 l2)`` (incompressibility).
Invariants ``I1 = l1^2 + l2^2 + l3^2`` and ``I2 = l1^-2 + l2^-2 + l3^-2``.
Energies are in Pa (J/m^3) when moduli are in Pa. Derivatives ``W_1 = dW/dl1`` and
``W_2 = dW/dl2`` (with ``l3`` eliminated) come from autodiff: see :func:`stress_derivatives`.

Every material exposes ``mu`` (the small-strain shear modulus, Pa), used as the pressure
scale ``mu H / R``, and ``i1_limit`` (the value of ``I1`` at which the energy diverges:
``3 + Jm`` for Gent, ``inf`` for the others).
"""

from __future__ import annotations

from typing import ClassVar

import equinox as eqx
import jax
import jax.numpy as jnp

from jaxdeploy import _validate

__all__ = ["invariants", "Material", "NeoHookean", "Gent", "MooneyRivlin", "Ogden", "stress_derivatives",
           "LATEX_JM", "latex"]


def invariants(l1, l2):
    """``(I1, I2)`` of the incompressible membrane with principal stretches ``l1, l2, 1/(l1 l2)``."""
    l3sq = 1.0 / (l1 * l2) ** 2
    i1 = l1**2 + l2**2 + l3sq
    i2 = 1.0 / l1**2 + 1.0 / l2**2 + 1.0 / l3sq
    return i1, i2


class Material(eqx.Module):
    """Base class: subclasses implement :meth:`energy` and the ``mu`` property."""

    #: True when ``W`` depends on ``I1`` alone (enables closed-form end conditions).
    i1_only: ClassVar[bool] = False

    def energy(self, l1, l2):  # pragma: no cover - abstract
        """Strain energy per reference volume ``W(l1, l2)`` in Pa."""
        raise NotImplementedError

    @property
    def mu(self):  # pragma: no cover - abstract
        """Small-strain shear modulus, Pa."""
        raise NotImplementedError

    @property
    def i1_limit(self):
        """``I1`` at which the energy diverges (``inf`` if it never does)."""
        return jnp.inf

    def __call__(self, l1, l2):
        return self.energy(l1, l2)


class NeoHookean(Material):
    """Neo-Hookean: ``W = (mu / 2) (I1 - 3)``."""

    shear_modulus: jax.Array | float = 1.0
    i1_only: ClassVar[bool] = True

    def __check_init__(self):
        _validate.positive("mu", self.shear_modulus)

    def energy(self, l1, l2):
        i1, _ = invariants(l1, l2)
        return 0.5 * self.shear_modulus * (i1 - 3.0)

    @property
    def mu(self):
        return self.shear_modulus


class Gent(Material):
    """Gent (1996): ``W = -(mu Jm / 2) ln(1 - (I1 - 3) / Jm)``, locking at ``I1 = 3 + Jm``.

    ``Jm -> inf`` recovers neo-Hookean. A. N. Gent, Rubber Chem. Technol. 69, 59 (1996).
    """

    shear_modulus: jax.Array | float = 1.0
    jm: jax.Array | float = 97.2
    i1_only: ClassVar[bool] = True

    def __check_init__(self):
        _validate.positive("mu", self.shear_modulus)
        _validate.positive("Jm", self.jm)

    def energy(self, l1, l2):
        i1, _ = invariants(l1, l2)
        return -0.5 * self.shear_modulus * self.jm * jnp.log1p(-(i1 - 3.0) / self.jm)

    @property
    def mu(self):
        return self.shear_modulus

    @property
    def i1_limit(self):
        return 3.0 + self.jm


class MooneyRivlin(Material):
    """Mooney-Rivlin: ``W = C1 (I1 - 3) + C2 (I2 - 3)``, ``mu = 2 (C1 + C2)``."""

    c1: jax.Array | float = 0.4
    c2: jax.Array | float = 0.1

    def __check_init__(self):
        _validate.positive("c1", self.c1)
        _validate.nonnegative("c2", self.c2)

    def energy(self, l1, l2):
        i1, i2 = invariants(l1, l2)
        return self.c1 * (i1 - 3.0) + self.c2 * (i2 - 3.0)

    @property
    def mu(self):
        return 2.0 * (self.c1 + self.c2)


class Ogden(Material):
    """Ogden, one or two terms: ``W = sum_p (mu_p / alpha_p) (l1^a_p + l2^a_p + l3^a_p - 3)``.

    Small-strain shear modulus ``mu = sum_p mu_p alpha_p / 2``; each ``mu_p alpha_p > 0``
    (Ogden's stability condition) is required. R. W. Ogden, Proc. R. Soc. A 326, 565 (1972).
    """

    mus: tuple = (1.0,)
    alphas: tuple = (2.0,)

    def __check_init__(self):
        n = len(self.mus)
        if n not in (1, 2) or len(self.alphas) != n:
            raise ValueError(
                f"Ogden needs one or two terms with matching mus and alphas, got mus={self.mus!r}, "
                f"alphas={self.alphas!r}"
            )
        for i, (m, a) in enumerate(zip(self.mus, self.alphas)):
            _validate.finite(f"mus[{i}]", m)
            _validate.finite(f"alphas[{i}]", a)
            if _validate.is_concrete((m, a)) and not float(m) * float(a) > 0:
                raise ValueError(f"Ogden mus[{i}] * alphas[{i}] must be > 0 (a stable term), got mus[{i}]={m}, "
                                 f"alphas[{i}]={a}")

    def energy(self, l1, l2):
        l3 = 1.0 / (l1 * l2)
        total = 0.0
        for m, a in zip(self.mus, self.alphas):
            total = total + (m / a) * (l1**a + l2**a + l3**a - 3.0)
        return total

    @property
    def mu(self):
        return sum(0.5 * m * a for m, a in zip(self.mus, self.alphas))


def stress_derivatives(material: Material, l1, l2):
    """``(W_1, W_2) = (dW/dl1, dW/dl2)`` by autodiff, in Pa."""
    return jax.grad(material.energy, argnums=(0, 1))(l1, l2)


#: Latex calibration used throughout (see ``latex()``).
LATEX_JM = 97.2


def latex(mu=1.0) -> Gent:
    """Gent core calibrated to natural latex tubing; ``mu`` in Pa (default 1: dimensionless).

    See the module ``jaxdeploy.physics.bulging`` docstring and README for the calibration of ``Jm``.
    """
    return Gent(shear_modulus=mu, jm=LATEX_JM)
