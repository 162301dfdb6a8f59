"""Planar scenes of deployed elements: elements, supplies, joints, supports, loads, ties.

A scene is a frozen PyTree (``equinox.Module``): every number that a design may change
(lengths, pressures, stiffness-law coefficients, support positions and angles, loads,
natural curvatures, weights, tie lengths, rigid-joint offsets) is a leaf; names, kinds and
arc-length fractions are static topology. Units are SI (m, Pa, N, N m, rad).

Conventions
-----------
* Each element is straight in its *layout* (``start``, ``angle``: position of its arc-length
  origin and its initial tangent angle, rad from +x); the layout is the solver's default
  initial guess and fixes the default rest offsets of rigid joints.
* A point of an element is named by ``(element name, fraction)``, ``fraction = s / L`` in
  [0, 1]. Fractions are static.
* Joints: ``"pinned"`` (positions coincide, torque free) or ``"rigid"`` (positions coincide
  and the tangent angles keep the offsets ``offsets[m] = theta_m - theta_first``).
* Supports: ``"clamped"`` (position and tangent angle ``angle`` imposed), ``"pinned"``
  (position imposed), ``"roller"`` (the point slides along the line through ``position``
  with direction ``angle``), ``"slider"`` (frictionless contact: the element passes through
  the fixed point ``position`` and may slide along itself; ``fraction`` is the initial
  contact point and ``angle`` the element's layout tangent there, used for validation).
* Effects are declared by the scene: gravity exists only if some element has a
  ``weight`` (N/m, acting along -y), natural curvature only if some element has a
  ``curvature`` (1/m), point loads / torques / ties only if listed, contact (elements
  against each other, against rigid planes) only if a :class:`Contact` is listed.

Validation (``ValueError`` before any tracing): positive lengths and stiffness, unique
names, references to existing elements/supplies, fractions in [0, 1], a connected scene,
and supports that remove all three planar rigid-body motions and leave no rigid-element
mechanism (Gruebler count).
"""

from __future__ import annotations

import json

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from jaxdeploy import _validate as V
from jaxdeploy.jsonio import read_json, write_atomic
from jaxdeploy.rods.core.stiffness import AbstractStiffnessLaw, law_from_dict, law_to_dict

__all__ = [
    "Element",
    "Supply",
    "Joint",
    "Support",
    "PointLoad",
    "Torque",
    "Tie",
    "Contact",
    "Scene",
    "JOINT_KINDS",
    "SUPPORT_KINDS",
    "CONTACT_KINDS",
]

JOINT_KINDS = ("pinned", "rigid")
SUPPORT_KINDS = ("clamped", "pinned", "roller", "slider")


def _f(x):
    return jnp.asarray(x, dtype=float)


def _vec2(name, x):
    V.finite(name, x)
    a = np.asarray(x, float) if V.is_concrete(x) else None
    if a is not None and a.shape != (2,):
        raise ValueError(f"{name} must be a pair (x, y), got {a.tolist()}")
    return _f(x)


def _vec23(name, x):
    """A point or direction of the plane (2 components) or of space (3: the 3D scene's)."""
    V.finite(name, x)
    a = np.asarray(x, float) if V.is_concrete(x) else None
    if a is not None and a.shape not in ((2,), (3,)):
        raise ValueError(f"{name} must have 2 components (planar scene) or 3 (3D scene), got {a.tolist()}")
    return _f(x)


def _frac(name, f):
    V.in_range(name, f, 0.0, 1.0)
    return float(f)


def _point(element, fraction):
    """``(element name, fraction)`` of a point on an element: a string and a real number (a
    number as element name, or a string or a boolean as fraction, is a ``TypeError``)."""
    if not isinstance(element, str) or isinstance(fraction, (bool, np.bool_, str, bytes)):
        raise TypeError(f"({element!r}, {fraction!r}) is not an (element name, fraction) pair")
    return element, float(fraction)


def _name(name, value):
    if not isinstance(value, str) or not value:
        raise ValueError(f"{name} must be a non-empty string, got {value!r}")
    return value


class Element(eqx.Module):
    """One deployed element: an inextensible, unshearable rod.

    length (m) > 0; ``supply``: name of its pressure supply; ``law``: B(P) law;
    ``start`` (m), ``angle`` (rad): straight layout; ``curvature`` (1/m): natural curvature
    (None: straight, no term compiled); ``weight`` (N/m): weight per length along -y
    (None: no gravity term compiled); ``radius`` (m): contact radius, the shell radius ``R_s``
    of the deployed tube (used only by a declared :class:`Contact`; None: the contact's own
    ``radius`` applies).
    """

    name: str = eqx.field(static=True)
    length: jnp.ndarray
    supply: str = eqx.field(static=True)
    law: AbstractStiffnessLaw
    start: jnp.ndarray
    angle: jnp.ndarray
    curvature: jnp.ndarray | None
    weight: jnp.ndarray | None
    radius: jnp.ndarray | None

    def __init__(self, name, length, supply, law, start=(0.0, 0.0), angle=0.0, curvature=None, weight=None,
                 radius=None):
        self.name = _name("Element.name", name)
        V.positive(f"element {name!r} length", length)
        self.length = _f(length)
        self.supply = _name(f"element {name!r} supply", supply)
        if not isinstance(law, AbstractStiffnessLaw):
            raise ValueError(f"element {name!r} law must be a stiffness law, got {law!r}")
        self.law = law
        self.start = _vec2(f"element {name!r} start", start)
        V.finite(f"element {name!r} angle", angle)
        self.angle = _f(angle)
        if curvature is not None:
            V.finite(f"element {name!r} curvature", curvature)
            curvature = _f(curvature)
        self.curvature = curvature
        if weight is not None:
            V.nonnegative(f"element {name!r} weight", weight)
            weight = _f(weight)
        self.weight = weight
        if radius is not None:
            V.positive(f"element {name!r} radius", radius)
            radius = _f(radius)
        self.radius = radius


class Supply(eqx.Module):
    """A pressure supply (Pa) shared by the elements that name it."""

    name: str = eqx.field(static=True)
    pressure: jnp.ndarray

    def __init__(self, name, pressure):
        self.name = _name("Supply.name", name)
        V.finite(f"supply {name!r} pressure", pressure)
        self.pressure = _f(pressure)


class Joint(eqx.Module):
    """A joint between two or more element points ``members = ((element, fraction), ...)``.

    ``kind`` "pinned" (torque free) or "rigid" (tangent offsets preserved; ``offsets`` in
    rad, relative to the first member, default from the layout).
    """

    name: str = eqx.field(static=True)
    kind: str = eqx.field(static=True)
    members: tuple = eqx.field(static=True)
    offsets: jnp.ndarray | None

    def __init__(self, name, kind, members, offsets=None):
        self.name = _name("Joint.name", name)
        V.one_of(f"joint {name!r} kind", kind, JOINT_KINDS)
        self.kind = kind
        try:
            members = tuple(_point(e, f) for e, f in members)
        except (TypeError, ValueError) as err:
            raise ValueError(f"joint {name!r} members must be (element name, fraction) pairs, got {members!r}") from err
        if len(members) < 2:
            raise ValueError(f"joint {name!r} members must hold at least 2 points, got {len(members)}")
        for i, (_, f) in enumerate(members):
            _frac(f"joint {name!r} members[{i}] fraction", f)
        if len(set(members)) != len(members):
            raise ValueError(f"joint {name!r} members must be distinct, got {list(members)}")
        self.members = members
        if offsets is not None:
            if kind != "rigid":
                raise ValueError(f"joint {name!r} offsets are only meaningful for kind 'rigid'")
            V.finite(f"joint {name!r} offsets", offsets)
            offsets = _f(offsets)
            if V.is_concrete(offsets) and offsets.shape != (len(members),):
                raise ValueError(f"joint {name!r} offsets must have one angle per member ({len(members)}), got shape {offsets.shape}")
        self.offsets = offsets


class Support(eqx.Module):
    """Support of point ``(element, fraction)``: "clamped", "pinned" or "roller".

    ``position`` (m); ``angle`` (rad): clamped tangent angle, or the roller's sliding direction.
    """

    name: str = eqx.field(static=True)
    kind: str = eqx.field(static=True)
    element: str = eqx.field(static=True)
    fraction: float = eqx.field(static=True)
    position: jnp.ndarray
    angle: jnp.ndarray

    def __init__(self, name, kind, element, fraction, position, angle=0.0):
        self.name = _name("Support.name", name)
        V.one_of(f"support {name!r} kind", kind, SUPPORT_KINDS)
        self.kind = kind
        self.element = _name(f"support {name!r} element", element)
        self.fraction = _frac(f"support {name!r} fraction", fraction)
        self.position = _vec2(f"support {name!r} position", position)
        V.finite(f"support {name!r} angle", angle)
        self.angle = _f(angle)


class PointLoad(eqx.Module):
    """A dead force ``force = (Fx, Fy)`` (N) at point ``(element, fraction)``."""

    name: str = eqx.field(static=True)
    element: str = eqx.field(static=True)
    fraction: float = eqx.field(static=True)
    force: jnp.ndarray

    def __init__(self, name, element, fraction, force):
        self.name = _name("PointLoad.name", name)
        self.element = _name(f"load {name!r} element", element)
        self.fraction = _frac(f"load {name!r} fraction", fraction)
        self.force = _vec2(f"load {name!r} force", force)


class Torque(eqx.Module):
    """A dead couple ``torque`` (N m, counter-clockwise) at point ``(element, fraction)``."""

    name: str = eqx.field(static=True)
    element: str = eqx.field(static=True)
    fraction: float = eqx.field(static=True)
    torque: jnp.ndarray

    def __init__(self, name, element, fraction, torque):
        self.name = _name("Torque.name", name)
        self.element = _name(f"torque {name!r} element", element)
        self.fraction = _frac(f"torque {name!r} fraction", fraction)
        V.finite(f"torque {name!r} torque", torque)
        self.torque = _f(torque)


class Tie(eqx.Module):
    """Tension-only inextensible tie (a membrane pleat) of rest length ``length`` (m).

    The distance between points ``a`` and ``b`` (``(element, fraction)`` each) is at most
    ``length``; the tie pulls (never pushes) when taut.
    """

    name: str = eqx.field(static=True)
    a: tuple = eqx.field(static=True)
    b: tuple = eqx.field(static=True)
    length: jnp.ndarray

    def __init__(self, name, a, b, length):
        self.name = _name("Tie.name", name)
        pts = []
        for label, p in (("a", a), ("b", b)):
            try:
                e, f = p
                e, f = _point(e, f)
                pts.append((e, _frac(f"tie {name!r} {label} fraction", f)))
            except (TypeError, ValueError) as err:
                if isinstance(err, ValueError) and "fraction" in str(err):
                    raise
                raise ValueError(f"tie {name!r} {label} must be an (element, fraction) pair, got {p!r}") from err
        self.a, self.b = pts
        V.positive(f"tie {name!r} length", length)
        self.length = _f(length)


CONTACT_KINDS = ("elements", "plane")


class Contact(eqx.Module):
    """A declared frictionless non-penetration effect (``docs/theory/contact.md``).

    ``kind`` "elements": the centre lines of the listed ``elements`` (default: all), each
    with itself and with every other, stay at least ``r_a + r_b`` apart (``r``: each
    element's ``radius``, else this item's ``radius``, m). Pairs of points closer along one
    element than ``pi r`` (they cannot touch without a curvature above ``1/r``), and pairs
    within arc length ``exclusion (r_a + r_b)`` of a joint or a support point the two
    elements share, are not checked (the tubes are fused there).
    ``kind`` "plane": a rigid half-plane (ground, wall) through ``point`` (m) with outward
    ``normal`` (towards the free side, any length): every listed element keeps
    ``normal_hat . (x - point) >= r``. ``point`` and ``normal`` have 2 components in a planar
    :class:`Scene`, 3 in a :class:`jaxdeploy.rods.spatial.scene.Scene3D` (one declaration type for both).
    """

    name: str = eqx.field(static=True)
    kind: str = eqx.field(static=True)
    elements: tuple | None = eqx.field(static=True)
    exclusion: float = eqx.field(static=True)
    radius: jnp.ndarray | None
    point: jnp.ndarray | None
    normal: jnp.ndarray | None

    def __init__(self, name, kind, elements=None, radius=None, point=None, normal=None, exclusion=2.0):
        self.name = _name("Contact.name", name)
        V.one_of(f"contact {name!r} kind", kind, CONTACT_KINDS)
        self.kind = kind
        if elements is not None:
            if not isinstance(elements, (list, tuple)) or not all(isinstance(e, str) and e for e in elements):
                raise ValueError(f"contact {name!r} elements must be a list of element names, got {elements!r}")
            elements = tuple(elements)
            if not elements:
                raise ValueError(f"contact {name!r} elements must name at least one element, got []")
            if len(set(elements)) != len(elements):
                raise ValueError(f"contact {name!r} elements must name each element once, got {list(elements)}")
        self.elements = elements
        if radius is not None:
            V.positive(f"contact {name!r} radius", radius)
            if V.is_concrete(radius) and np.ndim(radius) != 0:
                raise ValueError(f"contact {name!r} radius must be one number (m), got {radius!r}")
            radius = _f(radius)
        self.radius = radius
        V.nonnegative(f"contact {name!r} exclusion", exclusion)
        if np.ndim(exclusion) != 0:
            raise ValueError(f"contact {name!r} exclusion must be one number, got {exclusion!r}")
        self.exclusion = float(exclusion)
        if kind == "plane":
            if point is None or normal is None:
                raise ValueError(f"contact {name!r} of kind 'plane' needs a point and a normal")
            self.point = _vec23(f"contact {name!r} point", point)
            self.normal = _vec23(f"contact {name!r} normal", normal)
            if np.shape(self.point) != np.shape(self.normal):
                raise ValueError(f"contact {name!r} point and normal must have the same number of components, "
                                 f"got {np.shape(self.point)[0]} and {np.shape(self.normal)[0]}")
            nn = np.asarray(normal, float) if V.is_concrete(normal) else None
            if nn is not None and not np.linalg.norm(nn) > 0:
                raise ValueError(f"contact {name!r} normal must be a non-zero vector, got {nn.tolist()}")
        else:
            if point is not None or normal is not None:
                raise ValueError(f"contact {name!r} point and normal are only meaningful for kind 'plane'")
            self.point = self.normal = None


def _section(label: str, items) -> tuple:
    """A scene section as a tuple; a single item, a string or a mapping in place of the list
    is refused (``Scene(..., contact=Contact(...))`` would otherwise fail as a ``TypeError``)."""
    if isinstance(items, (str, bytes, dict, eqx.Module)):
        raise ValueError(f"scene {label} must be a list of items, got {type(items).__name__}")
    try:
        return tuple(items)
    except TypeError as err:
        raise ValueError(f"scene {label} must be a list of items, got {type(items).__name__}") from err


def _tangent(el: Element, f: float):
    """Layout tangent angle (rad) at fraction ``f`` (traceable)."""
    if el.curvature is None:
        return el.angle
    return el.angle + el.curvature * f * el.length


class Scene(eqx.Module):
    """A planar network: elements on supplies, joints, supports, loads, torques, ties and contacts."""

    elements: tuple
    supplies: tuple
    joints: tuple
    supports: tuple
    loads: tuple
    torques: tuple
    ties: tuple
    contact: tuple

    def __init__(self, elements, supplies, joints=(), supports=(), loads=(), torques=(), ties=(), contact=(), *,
                 check=True):
        self.elements = _section("elements", elements)
        self.supplies = _section("supplies", supplies)
        self.loads = _section("loads", loads)
        self.torques = _section("torques", torques)
        self.ties = _section("ties", ties)
        self.contact = _section("contact", contact)
        self.supports = _section("supports", supports)
        joints = _section("joints", joints)
        for label, items, cls in (
            ("elements", self.elements, Element), ("supplies", self.supplies, Supply),
            ("joints", tuple(joints), Joint), ("supports", self.supports, Support),
            ("loads", self.loads, PointLoad), ("torques", self.torques, Torque), ("ties", self.ties, Tie),
            ("contact", self.contact, Contact),
        ):
            for i, it in enumerate(items):
                if not isinstance(it, cls):
                    raise ValueError(f"scene {label}[{i}] must be a {cls.__name__}, got {type(it).__name__}")
        if not self.elements:
            raise ValueError("scene elements must hold at least one element, got 0")
        by_name = {e.name: e for e in self.elements}
        # default rigid offsets from the layout
        js = []
        for j in joints:
            if j.kind == "rigid" and j.offsets is None and all(e in by_name for e, _ in j.members):
                ref = _tangent(by_name[j.members[0][0]], j.members[0][1])
                offs = [_tangent(by_name[e], f) - ref for e, f in j.members]
                j = Joint(j.name, j.kind, j.members, jnp.stack(offs))
            js.append(j)
        self.joints = tuple(js)
        if check:
            _check_scene(self)

    # -- lookups ---------------------------------------------------------------------------
    @property
    def element_names(self) -> tuple:
        return tuple(e.name for e in self.elements)

    def element(self, name: str) -> Element:
        for e in self.elements:
            if e.name == name:
                return e
        raise ValueError(f"no element named {name!r}; elements are {list(self.element_names)}")

    def stiffness(self):
        """Bending stiffness ``B_eq(P)`` (N m^2) of each element, shape (n_elements,)."""
        p = {s.name: s.pressure for s in self.supplies}
        return jnp.stack([jnp.asarray(e.law(p[e.supply]), dtype=float) for e in self.elements])

    # -- JSON ------------------------------------------------------------------------------
    def to_dict(self) -> dict:
        fl = lambda x: np.asarray(x, float).tolist()  # noqa: E731
        els = []
        for e in self.elements:
            d = {"name": e.name, "length": fl(e.length), "supply": e.supply, "law": law_to_dict(e.law),
                 "start": fl(e.start), "angle": fl(e.angle)}
            if e.curvature is not None:
                d["curvature"] = fl(e.curvature)
            if e.weight is not None:
                d["weight"] = fl(e.weight)
            if e.radius is not None:
                d["radius"] = fl(e.radius)
            els.append(d)
        out = {
            "elements": els,
            "supplies": [{"name": s.name, "pressure": fl(s.pressure)} for s in self.supplies],
            "joints": [{"name": j.name, "kind": j.kind, "members": [list(m) for m in j.members],
                        **({"offsets": fl(j.offsets)} if j.offsets is not None else {})} for j in self.joints],
            "supports": [{"name": s.name, "kind": s.kind, "element": s.element, "fraction": s.fraction,
                          "position": fl(s.position), "angle": fl(s.angle)} for s in self.supports],
            "loads": [{"name": l.name, "element": l.element, "fraction": l.fraction, "force": fl(l.force)}
                      for l in self.loads],
            "torques": [{"name": t.name, "element": t.element, "fraction": t.fraction, "torque": fl(t.torque)}
                        for t in self.torques],
            "ties": [{"name": t.name, "a": list(t.a), "b": list(t.b), "length": fl(t.length)} for t in self.ties],
        }
        if self.contact:  # written only when declared (older readers see the same file)
            out["contact"] = [{"name": c.name, "kind": c.kind, "exclusion": c.exclusion,
                               **({"elements": list(c.elements)} if c.elements is not None else {}),
                               **({"radius": fl(c.radius)} if c.radius is not None else {}),
                               **({"point": fl(c.point), "normal": fl(c.normal)} if c.kind == "plane" else {})}
                              for c in self.contact]
        return out

    def save(self, path) -> None:
        """Write the scene as strict JSON to ``path`` (atomically)."""
        write_atomic(path, json.dumps(self.to_dict(), indent=2, allow_nan=False))

    @classmethod
    def from_dict(cls, d) -> "Scene":
        return _scene_from_dict(d)

    @classmethod
    def load(cls, path) -> "Scene":
        """Read and validate a JSON scene; malformed files raise ``ValueError``."""
        return _scene_from_dict(read_json(path, "scene file"))


_ITEM_FIELDS = {
    "elements": (Element, ("name", "length", "supply", "law"), ("start", "angle", "curvature", "weight", "radius")),
    "supplies": (Supply, ("name", "pressure"), ()),
    "joints": (Joint, ("name", "kind", "members"), ("offsets",)),
    "supports": (Support, ("name", "kind", "element", "fraction", "position"), ("angle",)),
    "loads": (PointLoad, ("name", "element", "fraction", "force"), ()),
    "torques": (Torque, ("name", "element", "fraction", "torque"), ()),
    "ties": (Tie, ("name", "a", "b", "length"), ()),
    "contact": (Contact, ("name", "kind"), ("elements", "radius", "point", "normal", "exclusion")),
}


def sections_from_dict(d, fields) -> dict:
    """Validate a scene's JSON object against ``fields`` (``{section: (class, required fields,
    optional fields)}``) and build each item; ``ValueError`` naming the section, item and field.
    Shared by the planar and the 3D scenes (``elements`` and ``supplies`` are required; an
    element's ``law`` is a stiffness-law dict)."""
    if not isinstance(d, dict):
        raise ValueError(f"scene must be a JSON object, got {type(d).__name__}")
    extra = set(d) - set(fields)
    if extra:
        raise ValueError(f"scene has unknown sections {sorted(extra)}; allowed {sorted(fields)}")
    for req in ("elements", "supplies"):
        if req not in d:
            raise ValueError(f"scene is missing the section {req!r}")
    built = {}
    for section, (cls, required, optional) in fields.items():
        items = d.get(section, [])
        if not isinstance(items, list):
            raise ValueError(f"scene section {section!r} must be a list, got {type(items).__name__}")
        out = []
        for i, it in enumerate(items):
            where = f"{section}[{i}]"
            if not isinstance(it, dict):
                raise ValueError(f"{where} must be an object, got {it!r}")
            unknown = set(it) - set(required) - set(optional)
            if unknown:
                raise ValueError(f"{where} has unknown fields {sorted(unknown)}; allowed {list(required + optional)}")
            missing = [k for k in required if k not in it]
            if missing:
                raise ValueError(f"{where} is missing fields {missing}")
            kw = dict(it)
            if section == "elements":
                kw["law"] = law_from_dict(kw["law"], f"{where}.law")
            try:
                out.append(cls(**kw))
            except TypeError as err:
                raise ValueError(f"{where} is malformed: {err}") from err
        built[section] = out
    return built


def _scene_from_dict(d) -> Scene:
    return Scene(**sections_from_dict(d, _ITEM_FIELDS))


# -- structural checks ---------------------------------------------------------------------
def _check_unique(label, names):
    seen = set()
    for n in names:
        if n in seen:
            raise ValueError(f"duplicate {label} name {n!r}; names must be unique")
        seen.add(n)


def _check_scene(s: Scene) -> None:
    _check_unique("element", [e.name for e in s.elements])
    _check_unique("supply", [p.name for p in s.supplies])
    _check_unique("joint/support/load/torque/tie/contact",
                  [x.name for x in s.joints + s.supports + s.loads + s.torques + s.ties + s.contact])
    names = {e.name: i for i, e in enumerate(s.elements)}
    supplies = {p.name for p in s.supplies}

    def ref(where, e):
        if e not in names:
            raise ValueError(f"{where} names element {e!r}, which does not exist; elements are {list(names)}")
        return names[e]

    for e in s.elements:
        if e.supply not in supplies:
            raise ValueError(f"element {e.name!r} names supply {e.supply!r}, which does not exist; supplies are {sorted(supplies)}")
    B = s.stiffness()
    if V.is_concrete(B):
        for e, b in zip(s.elements, np.asarray(B)):
            if not (np.isfinite(b) and b > 0):
                p = [q.pressure for q in s.supplies if q.name == e.supply][0]
                raise ValueError(
                    f"element {e.name!r} bending stiffness B_eq(P={float(p)!r} Pa) must be > 0, got {float(b)!r} N m^2"
                )
    # connectivity (joints and ties) and Gruebler count
    parent = list(range(len(names)))

    def find(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    removed = 0
    for j in s.joints:
        idx = [ref(f"joint {j.name!r}", e) for e, _ in j.members]
        for k in idx[1:]:
            parent[find(k)] = find(idx[0])
        removed += (2 if j.kind == "pinned" else 3) * (len(idx) - 1)
    for t in s.ties:
        a, b = ref(f"tie {t.name!r}", t.a[0]), ref(f"tie {t.name!r}", t.b[0])
        parent[find(a)] = find(b)
    for x in s.loads:
        ref(f"load {x.name!r}", x.element)
    for x in s.torques:
        ref(f"torque {x.name!r}", x.element)
    for c in s.contact:
        if c.kind == "plane" and np.shape(c.point) != (2,):
            raise ValueError(f"contact {c.name!r} point must be a pair (x, y) in a planar scene, got "
                             f"{np.shape(c.point)[0]} components")
        for e in (c.elements if c.elements is not None else tuple(names)):
            el = s.elements[ref(f"contact {c.name!r}", e)]
            if el.radius is None and c.radius is None:
                raise ValueError(f"contact {c.name!r} needs a radius for element {e!r}: give the element a radius "
                                 "(its shell radius R_s, m) or the contact a default radius")
    rows = []
    concrete = V.is_concrete([sp.position for sp in s.supports] + [sp.angle for sp in s.supports])
    for sp in s.supports:
        ref(f"support {sp.name!r}", sp.element)
        p = np.asarray(sp.position, float) if V.is_concrete(sp.position) else np.zeros(2)
        a = float(sp.angle) if V.is_concrete(sp.angle) else 0.0
        if sp.kind in ("clamped", "pinned"):
            rows += [[1.0, 0.0, -p[1]], [0.0, 1.0, p[0]]]
        if sp.kind == "clamped":
            rows.append([0.0, 0.0, 1.0])
        if sp.kind in ("roller", "slider"):
            n = np.array([-np.sin(a), np.cos(a)])
            rows.append([n[0], n[1], n[0] * -p[1] + n[1] * p[0]])
        removed += {"clamped": 3, "pinned": 2, "roller": 1, "slider": 1}[sp.kind]
    comps = {find(i) for i in range(len(names))}
    if len(comps) > 1:
        groups = {}
        for n, i in names.items():
            groups.setdefault(find(i), []).append(n)
        raise ValueError(f"scene is disconnected: {len(comps)} groups of elements {list(groups.values())}; "
                         "join them by joints or ties")
    rank = np.linalg.matrix_rank(np.asarray(rows)) if rows else 0
    if not concrete:
        rank = 3  # traced support positions: the geometric check ran on concrete values already
    if rank < 3:
        raise ValueError(f"scene is under-supported: supports remove {rank} of the 3 planar rigid-body motions "
                         "(add clamped/pinned/roller supports)")
    mech = 3 * len(names) - removed
    if mech > 0:
        raise ValueError(f"scene is under-supported: {mech} mechanism degree(s) of freedom are left free "
                         "(Gruebler count with rigid elements); add supports or rigid joints")
