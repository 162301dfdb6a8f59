"""Elements and tree-like networks of planar Kirchhoff rods (continuum description).

Topology supported
------------------
A *forest* of elements. Every element runs from its start ``s = 0`` to its end ``s = L``.

- A *root* (``parent=None``) has its own start condition (:class:`EndCondition`).
- A *child* starts at its parent's end node: position continuity ``r_c(0) = r_p(L_p)`` and either a
  rigid joint (``theta_c(0) = theta_p(L_p) + joint_angle``) or a pinned, torque-free one (``m_c(0) = 0``).
- Every element's ``end`` condition describes its end node. For a leaf it is an ordinary end
  condition. For an element with children it is the node's condition: per component either
  imposed (the node is held by the ground) or the balance
  ``n_p(L_p) - sum_c n_c(0) = F_node``, ``m_p(L_p) - sum_c m_c(0) = M_node``
  (the children's start moments vanish for pinned children).

Elements closing loops on each other (an end joined to another element's end or mid-span) are
not supported; loops *through the ground* are (for instance both ends of a rod pinned). A
mid-span attachment is modelled by splitting the parent into two elements joined rigidly.

Every element has the constant bending stiffness ``B`` [N m^2], length ``L`` [m], natural
curvature ``kappa0`` [1/m] and a uniform distributed load ``load = (q_x, q_y)`` [N/m]
(gravity: ``(0, -rho_lin g)``).
"""

from __future__ import annotations

from collections.abc import Sequence

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from jaxdeploy import _validate
from jaxdeploy.rods.continuum._conditions import EndCondition

__all__ = ["JOINTS", "ShootingElement", "Topology", "topology", "Stacked", "as_arrays", "stack"]

JOINTS = ("rigid", "pinned")


class ShootingElement(eqx.Module):
    """One inextensible, unshearable planar rod element.

    Fields: ``B`` bending stiffness [N m^2] (> 0); ``L`` length [m] (> 0); ``end`` condition at
    ``s = L``; ``start`` condition at ``s = 0`` (roots only, ``None`` for children);
    ``kappa0`` natural curvature [1/m]; ``load`` uniform distributed load ``(q_x, q_y)`` [N/m];
    ``joint_angle`` [rad] angle offset of a rigid joint to the parent (for a pinned joint it only seeds
    the default guess);
    static ``parent`` (index into the network, ``None`` for a root) and ``joint`` (``"rigid"`` or ``"pinned"``).
    """

    B: Float[Array, ""]
    L: Float[Array, ""]
    end: EndCondition
    start: EndCondition | None = None
    kappa0: Float[Array, ""] = 0.0
    load: Float[Array, "2"] = (0.0, 0.0)
    joint_angle: Float[Array, ""] = 0.0
    parent: int | None = eqx.field(static=True, default=None)
    joint: str = eqx.field(static=True, default="rigid")

    def __check_init__(self):
        _validate.positive("ShootingElement.B", self.B)
        _validate.positive("ShootingElement.L", self.L)
        _validate.finite("ShootingElement.kappa0", self.kappa0)
        _validate.finite("ShootingElement.joint_angle", self.joint_angle)
        _validate.finite("ShootingElement.load", self.load)
        if jnp.shape(self.load) != (2,):
            raise ValueError(f"ShootingElement.load must have shape (2,) (q_x, q_y) [N/m], got shape {jnp.shape(self.load)}")
        _validate.one_of("ShootingElement.joint", self.joint, JOINTS)
        if self.parent is None and self.start is None:
            raise ValueError("ShootingElement.start must be an EndCondition for a root element (parent=None), got None")
        if self.parent is not None and self.start is not None:
            raise ValueError(
                f"ShootingElement.start must be None for a child element (parent={self.parent}): its start is the parent's end node"
            )


class Topology(eqx.Module):
    """Static (hashable) structure of a network, derived by :func:`topology`."""

    parent: tuple[int, ...] = eqx.field(static=True)  # -1 for roots
    rigid: tuple[bool, ...] = eqx.field(static=True)
    start_fixed: tuple[tuple[bool, bool, bool], ...] = eqx.field(static=True)  # roots; dummy for children
    end_fixed: tuple[tuple[bool, bool, bool], ...] = eqx.field(static=True)

    @property
    def size(self) -> int:
        return len(self.parent)

    def children_matrix(self) -> np.ndarray:
        """``C[p, c] = 1`` when element ``c`` is a child of ``p`` (``(E, E)``)."""
        c = np.zeros((self.size, self.size))
        for child, par in enumerate(self.parent):
            if par >= 0:
                c[par, child] = 1.0
        return c


def topology(elements: Sequence[ShootingElement]) -> Topology:
    """Validate the network structure of ``elements`` and return its static :class:`Topology`.

    Raises ``ValueError`` for an empty network, a parent index out of range or not earlier in the
    list (parents must precede their children, which also rules out cycles), or a network whose
    translations are not fixed (no imposed ``x`` or no imposed ``y`` anywhere).
    """
    if len(elements) == 0:
        raise ValueError("elements must contain at least one ShootingElement, got an empty sequence")
    parent, rigid, sfix, efix = [], [], [], []
    for i, el in enumerate(elements):
        if not isinstance(el, ShootingElement):
            raise ValueError(f"elements[{i}] must be an ShootingElement, got {type(el).__name__}")
        if el.parent is not None and not (isinstance(el.parent, int) and 0 <= el.parent < i):
            raise ValueError(
                f"elements[{i}].parent must be an index in [0, {i - 1}] (parents precede children), got {el.parent!r}"
            )
        parent.append(-1 if el.parent is None else el.parent)
        rigid.append(el.joint == "rigid")
        sfix.append(el.start.fixed if el.start is not None else (False, False, False))
        efix.append(el.end.fixed)
    for comp, name in ((0, "x"), (1, "y")):
        if not any(f[comp] for f in sfix + efix):
            raise ValueError(
                f"the network must impose {name} at some end (start or end condition), got none: "
                "the rigid translation would be undetermined"
            )
    return Topology(tuple(parent), tuple(rigid), tuple(sfix), tuple(efix))


class Stacked(eqx.Module):
    """Per-element numeric data stacked along a leading axis of size ``E`` (differentiable leaves)."""

    B: Float[Array, " E"]
    L: Float[Array, " E"]
    kappa0: Float[Array, " E"]
    load: Float[Array, "E 2"]
    joint_angle: Float[Array, " E"]
    start_value: Float[Array, "E 3"]
    start_load: Float[Array, "E 3"]
    end_value: Float[Array, "E 3"]
    end_load: Float[Array, "E 3"]


def as_arrays(elements: Sequence[ShootingElement]) -> list[ShootingElement]:
    """The elements with every concrete numeric leaf (Python or NumPy scalar) as a float64-or-default
    NumPy array, so that ``jit`` traces it instead of specialising on its value."""

    def conv(x):
        if isinstance(x, (bool, str)) or x is None:
            return x
        if _validate.is_concrete(x) and not isinstance(x, jnp.ndarray):
            return np.asarray(x, dtype=float)
        return x

    return [jax.tree_util.tree_map(conv, el) for el in elements]


def stack(elements: Sequence[ShootingElement]) -> Stacked:
    """Stack the numeric fields of ``elements`` (works on traced values)."""
    zero3 = jnp.zeros(3)

    def col(f):
        return jnp.stack([jnp.asarray(f(el), float) for el in elements])

    return Stacked(
        B=col(lambda e: e.B),
        L=col(lambda e: e.L),
        kappa0=col(lambda e: e.kappa0),
        load=col(lambda e: e.load),
        joint_angle=col(lambda e: e.joint_angle),
        start_value=col(lambda e: e.start.value if e.start is not None else zero3),
        start_load=col(lambda e: e.start.load if e.start is not None else zero3),
        end_value=col(lambda e: e.end.value),
        end_load=col(lambda e: e.end.load),
    )
