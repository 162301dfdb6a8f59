"""Spatial scenes: named rods with a 3D layout, supplies, joints, supports and point loads;
strict JSON save/load; assembly into a :class:`~jaxdeploy.rods.spatial.SpatialModel`.

Conventions (SI units; see :mod:`jaxdeploy.rods.planar.scene` for the planar counterpart):

* An element is a rod through the layout ``points`` (k+1, 3) m: ``k`` sub-elements, straight
  in the layout, of deployed lengths ``lengths`` (default: the layout distances), all of the
  element's ``supply`` and stiffness ``law`` (``B = law(P)``, twist ``C = (2/3) B``,
  ``docs/theory/gridshells.md#spatial-rods``). ``normal``: layout hint for the material ``d1``; ``curvature``:
  natural Darboux vector (3,) in material components (1/m; None: not compiled); ``weight``
  (N/m, along -z; None: no gravity compiled); ``radius`` (m): contact radius (the shell radius
  ``R_s``), used only by a declared contact. ``axial_stiffness`` (N, the bare tube's ``EA``;
  None: inextensible, nothing compiled) declares stretching (``docs/theory/stretching.md``);
  ``core_length`` (m, default ``L_s / 1.75`` with ``L_s`` the element's total length) is the
  core length it grows from (:func:`jaxdeploy.rods.spatial._stretch.element_axial_stiffness`).
* Contact (only if listed: ``contact``): :class:`jaxdeploy.rods.planar.scene.Contact` items, the planar
  scene's declaration with 3-vector ``point`` / ``normal`` for planes
  (``docs/theory/contact.md#spatial``).
* A point of an element is ``(element name, node)``, ``node`` the index of a layout point.
* Joints: ``"ball"`` (positions coincide), ``"scissor"`` (two members: positions coincide and
  the two rods share the joint's normal; only the crossing angle is free), ``"rigid"``
  (positions coincide, relative frames keep their layout value).
* Supports: ``"clamped"`` (position; frame with d3 = ``tangent``, d1 = ``normal``),
  ``"pinned"`` (position), ``"roller"`` (position free along ``axis`` only).

Validation (``ValueError`` before tracing): unique names, existing references, node indices
in range, scissor joints with two members of different elements, every connected group of
elements (through joints) holding at least one support.
"""

from __future__ import annotations

import json

import equinox as eqx
import numpy as np

from jaxdeploy import _validate as V
from jaxdeploy.jsonio import read_json, write_atomic
from jaxdeploy.rods.planar.scene import Contact, sections_from_dict
from jaxdeploy._deprecate import alias, module_getattr
from jaxdeploy.rods.spatial import ContactItem3, Joint3, Load3, Rod3, SpatialModel, Support3, with_contact
from jaxdeploy.rods.spatial import assemble as assemble_rods
from jaxdeploy.rods.core.stiffness import AbstractStiffnessLaw, law_to_dict
from jaxdeploy.rods.spatial._stretch import (CORE_RATIO, DEPLOYED_RATIO, check_axial_stiffness, check_core_length,
                                             element_axial_stiffness, with_stretch)

__all__ = ["Element", "Supply", "Joint", "Support", "PointLoad", "Scene3D", "assemble", "contact_items", "edge_axial_stiffness"]

JOINT_KINDS = ("ball", "scissor", "rigid")
SUPPORT_KINDS = ("clamped", "pinned", "roller")


def _name(what, v):
    if not isinstance(v, str) or not v:
        raise ValueError(f"{what} must be a non-empty string, got {v!r}")
    return v


def _vec3(what, v, optional=False):
    if v is None and optional:
        return None
    V.finite(what, v)
    a = np.asarray(v, float)
    if a.shape != (3,):
        raise ValueError(f"{what} must be a 3-vector, got {a.tolist()}")
    return a


def _direction(what, v, optional=False):
    """A nonzero 3-vector (a direction: its length does not matter, but it must have one)."""
    a = _vec3(what, v, optional)
    if a is not None and not np.linalg.norm(a) > 0:
        raise ValueError(f"{what} must be a nonzero 3-vector (a direction), got {a.tolist()}")
    return a


def _node(what, v):
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 0:
        raise ValueError(f"{what} must be a non-negative integer, got {v!r}")
    return int(v)


class Element(eqx.Module):
    name: str = eqx.field(static=True)
    points: np.ndarray
    supply: str = eqx.field(static=True)
    law: AbstractStiffnessLaw
    lengths: np.ndarray | None
    normal: np.ndarray
    curvature: np.ndarray | None
    weight: float | None
    radius: float | None
    axial_stiffness: float | None = None
    core_length: float | None = None

    def __init__(self, name, points, supply, law, lengths=None, normal=(0.0, 0.0, 1.0), curvature=None, weight=None,
                 radius=None, axial_stiffness=None, core_length=None):
        self.name = _name("Element.name", name)
        V.finite(f"element {name!r} points", points)
        P = np.asarray(points, float)
        if P.ndim != 2 or P.shape[1] != 3 or P.shape[0] < 2:
            raise ValueError(f"element {name!r} points must have shape (k + 1, 3), k >= 1, got {list(P.shape)}")
        if np.any(np.linalg.norm(np.diff(P, axis=0), axis=1) <= 0):
            raise ValueError(f"element {name!r} points must be distinct")
        self.points = P
        self.supply = _name(f"element {name!r} supply", supply)
        if not isinstance(law, AbstractStiffnessLaw):
            raise ValueError(f"element {name!r} law must be a stiffness law, got {law!r}")
        self.law = law
        if lengths is not None:
            V.positive(f"element {name!r} lengths", lengths)
            lengths = np.asarray(lengths, float)
            if lengths.ndim > 1 or lengths.size not in (1, P.shape[0] - 1):
                raise ValueError(f"element {name!r} lengths must be one value or one per segment "
                                 f"({P.shape[0] - 1}), got {lengths.tolist()}")
            lengths = np.broadcast_to(lengths, (P.shape[0] - 1,)).copy()
        self.lengths = lengths
        self.normal = _direction(f"element {name!r} normal", normal)
        self.curvature = _vec3(f"element {name!r} curvature", curvature, optional=True)
        if weight is not None:
            V.nonnegative(f"element {name!r} weight", weight)
            weight = float(weight)
        self.weight = weight
        if radius is not None:
            V.positive(f"element {name!r} radius", radius)
            radius = float(radius)
        self.radius = radius
        if axial_stiffness is not None:
            check_axial_stiffness(f"element {name!r} axial_stiffness", axial_stiffness)
            if np.ndim(axial_stiffness) != 0:
                raise ValueError(f"element {name!r} axial_stiffness must be a number (N), got {axial_stiffness!r}")
            axial_stiffness = float(axial_stiffness)
        self.axial_stiffness = axial_stiffness
        if core_length is not None:
            core_length = check_core_length(f"element {name!r} core_length", core_length, self.shell_length)
        self.core_length = core_length

    @property
    def shell_length(self) -> float:
        """``L_s`` (m): the element's deployed length (its lengths, or layout distances, summed)."""
        if self.lengths is not None:
            return float(np.sum(self.lengths))
        return float(np.sum(np.linalg.norm(np.diff(self.points, axis=0), axis=1)))

    @property
    def core(self) -> float:
        """The core length (m): ``core_length``, default ``L_s / CORE_RATIO``."""
        return self.core_length if self.core_length is not None else self.shell_length / CORE_RATIO


class Supply(eqx.Module):
    name: str = eqx.field(static=True)
    pressure: float

    def __init__(self, name, pressure):
        self.name = _name("Supply.name", name)
        V.finite(f"supply {name!r} pressure", pressure)
        self.pressure = float(pressure)


class Joint(eqx.Module):
    name: str = eqx.field(static=True)
    kind: str = eqx.field(static=True)
    members: tuple = eqx.field(static=True)

    def __init__(self, name, kind, members):
        self.name = _name("joint name", name)
        V.one_of(f"joint {name!r} kind", kind, JOINT_KINDS)
        self.kind = kind
        if not isinstance(members, (list, tuple)) or len(members) < 2:
            raise ValueError(f"joint {name!r} members must list at least two (element, node) pairs, got {members!r}")
        mem = []
        for m in members:
            if not isinstance(m, (list, tuple)) or len(m) != 2:
                raise ValueError(f"joint {name!r} member must be (element, node), got {m!r}")
            mem.append((_name(f"joint {name!r} member element", m[0]), _node(f"joint {name!r} member node", m[1])))
        if kind == "scissor" and (len(mem) != 2 or mem[0][0] == mem[1][0]):
            raise ValueError(f"joint {name!r} (scissor) members must be two points of different elements, got {mem}")
        self.members = tuple(mem)


class Support(eqx.Module):
    name: str = eqx.field(static=True)
    kind: str = eqx.field(static=True)
    element: str = eqx.field(static=True)
    node: int = eqx.field(static=True)
    position: np.ndarray
    tangent: np.ndarray | None
    normal: np.ndarray | None
    axis: np.ndarray | None

    def __init__(self, name, kind, element, node, position, tangent=None, normal=None, axis=None):
        self.name = _name("support name", name)
        V.one_of(f"support {name!r} kind", kind, SUPPORT_KINDS)
        self.kind = kind
        self.element = _name(f"support {name!r} element", element)
        self.node = _node(f"support {name!r} node", node)
        self.position = _vec3(f"support {name!r} position", position)
        self.tangent = _direction(f"support {name!r} tangent", tangent, optional=True)
        self.normal = _direction(f"support {name!r} normal", normal, optional=True)
        self.axis = _direction(f"support {name!r} axis", axis, optional=True)
        if kind == "clamped" and self.tangent is None:
            raise ValueError(f"support {name!r} (clamped) needs a tangent")
        if kind == "roller" and self.axis is None:
            raise ValueError(f"support {name!r} (roller) needs an axis")


class PointLoad(eqx.Module):
    name: str = eqx.field(static=True)
    element: str = eqx.field(static=True)
    node: int = eqx.field(static=True)
    force: np.ndarray

    def __init__(self, name, element, node, force):
        self.name = _name("load name", name)
        self.element = _name(f"load {name!r} element", element)
        self.node = _node(f"load {name!r} node", node)
        self.force = _vec3(f"load {name!r} force", force)


_FIELDS = {
    "elements": (Element, ("name", "points", "supply", "law"), ("lengths", "normal", "curvature", "weight", "radius",
                                                                     "axial_stiffness", "core_length")),
    "supplies": (Supply, ("name", "pressure"), ()),
    "joints": (Joint, ("name", "kind", "members"), ()),
    "supports": (Support, ("name", "kind", "element", "node", "position"), ("tangent", "normal", "axis")),
    "loads": (PointLoad, ("name", "element", "node", "force"), ()),
    "contact": (Contact, ("name", "kind"), ("elements", "radius", "point", "normal", "exclusion")),
}


class Scene3D(eqx.Module):
    """A validated spatial scene (module docstring)."""

    elements: tuple
    supplies: tuple
    joints: tuple
    supports: tuple
    loads: tuple
    contact: tuple

    def __init__(self, elements, supplies, joints=(), supports=(), loads=(), contact=()):
        self.elements, self.supplies = tuple(elements), tuple(supplies)
        self.joints, self.supports, self.loads = tuple(joints), tuple(supports), tuple(loads)
        self.contact = tuple(contact)
        _check(self)

    def to_dict(self) -> dict:
        fl = lambda x: None if x is None else np.asarray(x, float).tolist()  # noqa: E731
        els = []
        for e in self.elements:
            d = {"name": e.name, "points": fl(e.points), "supply": e.supply, "law": law_to_dict(e.law),
                 "normal": fl(e.normal)}
            for k in ("lengths", "curvature", "weight", "radius", "axial_stiffness", "core_length"):
                if getattr(e, k) is not None:
                    d[k] = fl(getattr(e, k))
            els.append(d)
        sup = []
        for s in self.supports:
            d = {"name": s.name, "kind": s.kind, "element": s.element, "node": s.node, "position": fl(s.position)}
            for k in ("tangent", "normal", "axis"):
                if getattr(s, k) is not None:
                    d[k] = fl(getattr(s, k))
            sup.append(d)
        out = {
            "elements": els,
            "supplies": [{"name": s.name, "pressure": s.pressure} for s in self.supplies],
            "joints": [{"name": j.name, "kind": j.kind, "members": [list(m) for m in j.members]} for j in self.joints],
            "supports": sup,
            "loads": [{"name": ld.name, "element": ld.element, "node": ld.node, "force": fl(ld.force)}
                      for ld in self.loads],
        }
        if self.contact:  # written only when declared (the planar scene's rule)
            out["contact"] = [{"name": c.name, "kind": c.kind, "exclusion": c.exclusion,
                               **({"elements": list(c.elements)} if c.elements is not None else {}),
                               **({"radius": float(c.radius)} if c.radius is not None else {}),
                               **({"point": fl(c.point), "normal": fl(c.normal)} if c.kind == "plane" else {})}
                              for c in self.contact]
        return out

    def save(self, path) -> None:
        """Write the scene as strict JSON to ``path`` (atomically)."""
        write_atomic(path, json.dumps(self.to_dict(), indent=2, allow_nan=False))

    @classmethod
    def from_dict(cls, d) -> "Scene3D":
        """Build and validate a 3D scene from its JSON object (the planar scenes' rules)."""
        return cls(**sections_from_dict(d, _FIELDS))

    @classmethod
    def load(cls, path) -> "Scene3D":
        """Read and validate a JSON 3D scene (strict: NaN/Infinity literals refused)."""
        return cls.from_dict(read_json(path, "scene file"))


def _check(s: Scene3D) -> None:
    for section, (cls, _, _) in _FIELDS.items():  # types first: a wrong item is named, not an AttributeError
        for i, it in enumerate(getattr(s, section)):
            if not isinstance(it, cls):
                raise ValueError(f"Scene3D.{section}[{i}] must be a {cls.__name__}, got {it!r}")
    for label, items in (("element", s.elements), ("supply", s.supplies), ("joint", s.joints),
                         ("support", s.supports), ("load", s.loads), ("contact", s.contact)):
        names = [it.name for it in items]
        dup = {n for n in names if names.count(n) > 1}
        if dup:
            raise ValueError(f"duplicate {label} names {sorted(dup)}; names must be unique")
    if not s.elements:
        raise ValueError("scene must have at least one element")
    els = {e.name: e for e in s.elements}
    sups = {p.name for p in s.supplies}
    for e in s.elements:
        if e.supply not in sups:
            raise ValueError(f"element {e.name!r} supply {e.supply!r} is not a supply of the scene ({sorted(sups)})")

    def ref(where, el, node):
        if el not in els:
            raise ValueError(f"{where} refers to unknown element {el!r}; elements are {sorted(els)}")
        k = els[el].points.shape[0] - 1
        if node > k:
            raise ValueError(f"{where} node {node} is out of range [0, {k}] of element {el!r}")

    for j in s.joints:
        for el, node in j.members:
            ref(f"joint {j.name!r}", el, node)
    for p in s.supports:
        ref(f"support {p.name!r}", p.element, p.node)
    for ld in s.loads:
        ref(f"load {ld.name!r}", ld.element, ld.node)
    for c in s.contact:
        if not isinstance(c, Contact):
            raise ValueError(f"contact items must be Contact declarations, got {c!r}")
        if c.kind == "plane" and np.shape(c.point) != (3,):
            raise ValueError(f"contact {c.name!r} point must be a 3-vector (x, y, z) in a 3D scene, got "
                             f"{np.asarray(c.point).tolist()}")
        for e in (c.elements if c.elements is not None else tuple(els)):
            if e not in els:
                raise ValueError(f"contact {c.name!r} refers to unknown element {e!r}; elements are {sorted(els)}")
            if els[e].radius is None and c.radius is None:
                raise ValueError(f"contact {c.name!r} needs a radius for element {e!r}: give the element a radius "
                                 "(its shell radius R_s, m) or the contact a default radius")
    # every connected group needs a support
    parent = {n: n for n in els}

    def find(n):
        while parent[n] != n:
            parent[n] = parent[parent[n]]
            n = parent[n]
        return n

    for j in s.joints:
        r = find(j.members[0][0])
        for el, _ in j.members[1:]:
            parent[find(el)] = r
    held = {find(p.element) for p in s.supports}
    free = sorted({n for n in els if find(n) not in held})
    if free:
        raise ValueError(f"elements {free} belong to a group with no support: add a support or a joint")


def contact_items(scene: Scene3D) -> tuple:
    """The scene's contact declarations in index form (:class:`~jaxdeploy.rods.spatial.ContactItem3`)."""
    idx = {e.name: i for i, e in enumerate(scene.elements)}
    out = []
    for c in scene.contact:
        names = c.elements if c.elements is not None else tuple(e.name for e in scene.elements)
        rods = tuple(idx[n] for n in names)
        radii = tuple(float(scene.elements[r].radius if scene.elements[r].radius is not None else c.radius)
                      for r in rods)
        pt = None if c.point is None else tuple(float(v) for v in np.asarray(c.point))
        nr = None if c.normal is None else tuple(float(v) for v in np.asarray(c.normal))
        out.append(ContactItem3(c.name, c.kind, rods, radii, pt, nr, float(c.exclusion)))
    return tuple(out)


def edge_axial_stiffness(scene: Scene3D, segments: int, lengths=None):
    """Per-edge ``EA_eff`` (N) of a scene with declared stretching (None without): element ``e`` at
    current rest length ``lengths[e]`` (m; default its shell length ``L_s``: fully deployed)
    between its core length and ``L_s`` (:func:`~jaxdeploy.rods.spatial._stretch.element_axial_stiffness`);
    elements without ``axial_stiffness`` in such a scene are deployed-stiff
    (``DEPLOYED_RATIO`` times the largest declared ``EA``)."""
    declared = [e.axial_stiffness for e in scene.elements if e.axial_stiffness is not None]
    if not declared:
        return None
    out = []
    for k, e in enumerate(scene.elements):
        Ls = e.shell_length
        l = Ls if lengths is None else float(lengths[k])
        if e.axial_stiffness is None:
            ea = DEPLOYED_RATIO * max(declared)
        else:
            ea = float(element_axial_stiffness(e.axial_stiffness, l, e.core, Ls))
        out.append(np.full((e.points.shape[0] - 1) * segments, ea))
    return np.concatenate(out)


def assemble(scene: Scene3D, n_segments: int = 4, *, contact_shapes=None, contact_margin=None) -> SpatialModel:
    """The :class:`SpatialModel` of ``scene`` with ``n_segments`` edges per sub-element (the
    planar :func:`jaxdeploy.rods.planar.discrete.assemble`'s signature; both behind
    :func:`jaxdeploy.rods.assemble`). A
    declared ``contact`` is compiled with candidates from ``contact_shapes`` (node arrays
    ``(n_nodes, 3)`` m; default the layout) within ``contact_margin`` (m; default a tenth of
    the mean element length); without one there are no contact rows
    (:func:`jaxdeploy.rods.spatial.with_contact`, ``docs/theory/contact.md``)."""
    if not isinstance(scene, Scene3D):
        raise ValueError(f"scene must be a Scene3D, got {scene!r}")
    idx = {e.name: i for i, e in enumerate(scene.elements)}
    P = {p.name: p.pressure for p in scene.supplies}
    rods = []
    for e in scene.elements:
        B = float(e.law(P[e.supply]))
        V.positive(f"element {e.name!r} stiffness B(P)", B)
        rods.append(Rod3(e.points, B, lengths=e.lengths, normal=e.normal, kappa0=e.curvature,
                         weight=e.weight))
    sup = [Support3(p.kind, idx[p.element], p.node, p.position, tangent=p.tangent, normal=p.normal, axis=p.axis)
           for p in scene.supports]
    jts = [Joint3(j.kind, tuple((idx[el], node) for el, node in j.members)) for j in scene.joints]
    lds = [Load3(idx[ld.element], ld.node, ld.force) for ld in scene.loads]
    model = assemble_rods(rods, sup, jts, lds, n_segments=n_segments)
    EA = edge_axial_stiffness(scene, n_segments)
    if EA is not None:  # declared stretching only
        model = with_stretch(model, EA)
    if scene.contact:
        return with_contact(model, contact_items(scene), [e.name for e in scene.elements], contact_shapes,
                            contact_margin)
    if contact_shapes is not None or contact_margin is not None:
        raise ValueError("contact_shapes/contact_margin given, but the scene declares no contact")
    return model


def _assemble_scene3d(scene: Scene3D, segments: int = 4, **kw) -> SpatialModel:
    return assemble(scene, segments, **kw)


#: Deprecated alias of :func:`assemble` (warns once).
assemble_scene3d = alias(_assemble_scene3d, "jaxdeploy.rods.spatial.scene.assemble_scene3d",
                         "jaxdeploy.rods.assemble(scene, n_segments=...)")

__getattr__ = module_getattr(__name__, {
    old: (f"{__name__}.{new}", (lambda new=new: globals()[new])) for old, new in
    {"Element3": "Element", "Supply3": "Supply", "JointSpec3": "Joint", "SupportSpec3": "Support",
     "LoadSpec3": "PointLoad"}.items()})
