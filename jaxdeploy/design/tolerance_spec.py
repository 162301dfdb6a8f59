"""The ``tolerances`` and ``outputs`` sections of a design spec, validated into objects.

A design spec (:mod:`jaxdeploy.design.spec`) may carry two more top-level sections, read only
by the tolerance analysis (:mod:`jaxdeploy.design.tolerance`; the design run ignores them):

.. code-block:: text

    "tolerances": [
      {"key": "length/*", "sigma": "1 mm"},                      normal (default), absolute std
      {"key": "pressure/*", "sigma": "2 kPa", "correlation": 1.0},  one regulator for all supplies
      {"key": "stiffness/*", "relative": 0.05, "distribution": "lognormal"},   each element's own law
      {"key": "material/mu", "relative": 0.1, "distribution": "lognormal"}     one latex batch
    ],
    "outputs": [
      {"kind": "point", "element": "s3", "fraction": 1.0, "name": "tip"},   -> tip.x, tip.y (m)
      {"kind": "outline_rms"},                  RMS distance (m) to the spec's outline target
      {"kind": "amplitude", "element": "v3"},   largest distance from the chord (m)
      {"kind": "apex"},                         largest node height y (m); a gridshell's: the
                                                height z of its apex joint (net joint (0, 0))
      {"kind": "surface_rms"},                  gridshell: RMS distance (m) of the joints and
                                                element midpoints to the target surface
      {"kind": "deploy"},                       min over shells of P / P_p (needs shell_ratio/*)
      {"kind": "synchrony"}                     max over shells of drop / (1 - drop)
      {"kind": "deploy", "element": "s1"}       the same for one shelled element (a gridshell's:
                                                one shell group, e.g. "family0")
    ]

A gridshell spec (``"kind": "gridshell"``) reads the families ``length``, ``pressure``,
``shell_ratio``, ``material`` and the outputs ``apex``, ``surface_rms``, ``deploy``,
``synchrony``; its ``length/*`` expands over the elements ``e<k>`` (``length/rod*``: the rods'
total lengths, each scaled over its elements in proportion; ``length/family*``: the two
families'), as for its parameters. Without a load the deployed shape does not depend on the
stiffness scale, only on the ratio between supplies: a pressure or the modulus moves the
shape only when the supplies' stiffnesses change apart, and always moves the margins.

Tolerance keys (``fnmatch`` globs, as for parameters):

* ``length/<element>`` (m) and ``pressure/<supply>`` (Pa): nominal from the spec's parameter
  ``initial`` when the key is a parameter, else from the scene;
* ``shell_ratio/<element>`` (dimensionless): only keys that are parameters of the spec;
* ``stiffness/<element>``: a dimensionless factor ``s`` (nominal 1) on the element's bending
  stiffness law, ``B_eq(P) -> s B_eq(P)``: an element's own scatter of the whole law
  (``{"key": "stiffness/*", "relative": 0.1, "correlation": 1}`` scales every law alike).
  The modulus of one latex batch is ``material/mu``, which scales a law differently;
* ``material/mu`` (Pa): the shear modulus ``mu`` of the latex of every core, which sets both
  layers (:class:`jaxdeploy.design.tolerance.ToleranceModel`): the propagation pressure
  ``P_p = p_p mu H / R`` of a chain spec's core tube, and every element's stiffness law by the
  tube's scale invariance, ``B_eq(P) -> s B_eq(P / s)`` with ``s = mu / mu_0``
  (:class:`jaxdeploy.rods.core.stiffness.ModulusScaled`). Nominal ``mu_0``: the spec's
  ``tube`` (``"paper"`` included); a spec without a tube knows the modulus only relative to
  its fitted laws: nominal 1 (the factor ``s``), and the entry must give ``relative``.

Each entry gives exactly one of ``sigma`` (the standard deviation of the parameter, in the
family's units; a number or ``"<number> <unit>"``, ``material/mu`` in pressure units) or
``relative`` (std as a fraction of the nominal value). ``distribution``: ``"normal"`` (default), ``"uniform"`` (half-width
``sqrt(3) sigma``) or ``"lognormal"`` (mean the nominal value, std ``sigma``; nominal > 0).
Every distribution has mean the nominal value and standard deviation ``sigma``.
``correlation`` ``rho`` in ``[0, 1]`` (default 0): the keys of one entry are equicorrelated
through a common normal draw (a Gaussian copula): ``z_k = sqrt(rho) w_0 + sqrt(1 - rho) w_k``.
A later entry overrides an earlier one for the keys it matches (it takes them out of the
earlier entry's group).

Output names default to the kind (``point``: ``<element>@<fraction>``) and must be unique;
a ``point`` gives two scalar outputs ``<name>.x`` and ``<name>.y``. The min and max over shells
are not smooth where shells are alike (the critical shell switches): first order then follows
the nominal critical shell only, and the Monte Carlo sees the order statistic; ask for one
element to compare the two. Errors are ``ValueError``
naming the field, its value and what is allowed.
"""

from __future__ import annotations

import dataclasses
import fnmatch
import re

from jaxdeploy.design.spec_fields import check_keys, number

__all__ = ["Tolerance", "ToleranceGroup", "OutputSpec", "parse_tolerances", "parse_outputs",
           "TOLERANCE_FAMILIES", "DISTRIBUTIONS", "OUTPUT_KINDS", "GRIDSHELL_TOLERANCE_FAMILIES",
           "GRIDSHELL_OUTPUT_KINDS", "is_gridshell"]

TOLERANCE_FAMILIES = ("length", "pressure", "shell_ratio", "stiffness", "material")
DISTRIBUTIONS = ("normal", "uniform", "lognormal")
OUTPUT_KINDS = ("point", "outline_rms", "amplitude", "apex", "surface_rms", "deploy", "synchrony")
#: The tolerance families and output kinds a gridshell spec reads (a gridshell has no planar
#: element laws to scale, no named points, outline or chord amplitudes).
GRIDSHELL_TOLERANCE_FAMILIES = ("length", "pressure", "shell_ratio", "material")
GRIDSHELL_OUTPUT_KINDS = ("apex", "surface_rms", "deploy", "synchrony")
_TOL_FIELDS = ("key", "sigma", "relative", "distribution", "correlation")
_OUT_FIELDS = {"point": ("element", "fraction"), "outline_rms": (), "amplitude": ("element",), "apex": (),
               "surface_rms": (),
               "deploy": ("element",), "synchrony": ("element",)}
#: The unit family (:data:`jaxdeploy.design.spec_fields.UNITS`) of each tolerance family's
#: ``sigma`` (None: a plain number); a modulus reads as a pressure (Pa).
_UNIT_FAMILY = {"length": "length", "pressure": "pressure", "material": "pressure", "shell_ratio": None,
                "stiffness": None}


@dataclasses.dataclass(frozen=True)
class Tolerance:
    """One toleranced scalar: ``key``, ``nominal`` value, ``sigma`` (its standard deviation, SI),
    ``distribution``, ``group`` (index into the groups), ``entry`` (the spec entry's key)."""

    key: str
    nominal: float
    sigma: float
    distribution: str
    group: int
    entry: str


@dataclasses.dataclass(frozen=True)
class ToleranceGroup:
    """The keys of one spec entry: ``entry`` (its key pattern), ``correlation`` ``rho``,
    ``members`` (indices into the tolerances)."""

    entry: str
    correlation: float
    members: tuple


@dataclasses.dataclass(frozen=True)
class OutputSpec:
    """One quantity of interest: ``kind``, ``name``, ``element``, ``fraction``; ``names`` are its
    scalar output names."""

    kind: str
    name: str
    element: str | None = None
    fraction: float = 1.0

    @property
    def names(self) -> tuple:
        return (f"{self.name}.x", f"{self.name}.y") if self.kind == "point" else (self.name,)


def is_gridshell(scene) -> bool:
    """Whether ``scene`` is a gridshell spec's (:class:`~jaxdeploy.design.gridshell_design.GridshellScene`)."""
    from jaxdeploy.design.gridshell_design import GridshellScene

    return isinstance(scene, GridshellScene)


def _names(scene, parameter_keys):
    """``{family: tiers of names}`` a key's glob expands over (the first tier with a match is
    used, as for parameters): a planar scene has one tier; a gridshell's lengths read its
    elements ``e<k>``, then its rods ``rod<r>``, then its families ``family0/1``."""
    shells = [[k.split("/", 1)[1] for k in parameter_keys if k.startswith("shell_ratio/")]]
    if is_gridshell(scene):
        from jaxdeploy.design.gridshell_design import element_tiers

        return {"length": element_tiers(scene), "pressure": [list(scene.supplies)], "material": [["mu"]],
                "shell_ratio": shells}
    return {"length": [list(scene.element_names)], "pressure": [[s.name for s in scene.supplies]],
            "stiffness": [list(scene.element_names)], "material": [["mu"]], "shell_ratio": shells}


def _nominal(key, values, scene, mu):
    if key in values:
        return float(values[key])
    fam, name = key.split("/", 1)
    if fam == "material":
        return 1.0 if mu is None else float(mu)
    if is_gridshell(scene):
        raise ValueError(f"values must give the nominal {key!r} of a gridshell (see "
                         "jaxdeploy.design.tolerance.nominal_values)")
    if fam == "length":
        return float(scene.element(name).length)
    if fam == "pressure":
        return float({s.name: s.pressure for s in scene.supplies}[name])
    return 1.0  # stiffness factor


def parse_tolerances(raw, values, scene, *, mu=None) -> tuple:
    """``(tolerances, groups)`` from the spec's ``tolerances`` list (module docstring).

    ``values``: the design's nominal values ``{key: value}`` (every spec parameter; other
    length and pressure keys read the scene; a gridshell's: every ``length/<e, rod, family>``
    and ``pressure/<supply>`` key at the nominal design, which the scene alone cannot give,
    :func:`jaxdeploy.design.tolerance.nominal_values`); ``scene``: the planar scene (element
    and supply names, nominal values, stiffness laws) or a gridshell spec's; ``mu``: the nominal shear modulus (Pa) of the
    spec's core tube, None without one (``material/mu`` is then a factor, nominal 1). Keys
    are ordered as matched (entry by entry, each in scene order)."""
    from jaxdeploy.rods.core.stiffness import ConstantStiffness, LinearStiffness

    if not isinstance(raw, list) or not raw:
        raise ValueError(f"spec.tolerances must be a non-empty list, got {raw!r}")
    names = _names(scene, tuple(values))
    families = GRIDSHELL_TOLERANCE_FAMILIES if is_gridshell(scene) else TOLERANCE_FAMILIES
    owner: dict = {}  # key -> (entry index, fields)
    entries = []
    for i, it in enumerate(raw):
        where = f"spec.tolerances[{i}]"
        check_keys(where, it, _TOL_FIELDS, ("key",))
        key = it["key"]
        if not isinstance(key, str) or not key:
            raise ValueError(f"{where}.key must be a non-empty string, got {key!r}")
        fam, sep, pat = key.partition("/")
        if not sep or fam not in families or not pat:
            kind = "a gridshell spec" if families is GRIDSHELL_TOLERANCE_FAMILIES else "a planar spec"
            raise ValueError(f"{where}.key must read '<family>/<name or glob>' with family in "
                             f"{list(families)} ({kind}), got {key!r}")
        matched = []
        for tier in names[fam]:
            matched = [n for n in tier if fnmatch.fnmatchcase(n, pat)]
            if matched:
                break
        if not matched:
            what = {"length": "elements", "stiffness": "elements", "pressure": "supplies",
                    "shell_ratio": "shell_ratio parameters of the spec", "material": "material keys"}[fam]
            listed = [n for tier in names[fam] for n in tier]
            shown = listed if len(listed) <= 12 else listed[:6] + ["..."] + listed[-3:]
            raise ValueError(f"{where}.key {key!r} matches nothing; {what} are {shown}")
        if ("sigma" in it) == ("relative" in it):
            raise ValueError(f"{where} must give exactly one of 'sigma' (absolute std) or 'relative' "
                             f"(std / nominal), got {sorted(k for k in it if k in ('sigma', 'relative'))}")
        if "sigma" in it:
            if fam == "material" and mu is None:
                raise ValueError(f"{where}.sigma: the spec has no tube, so the modulus is known only relative to "
                                 f"its fitted stiffness laws; give 'relative' for {key!r}, got sigma {it['sigma']!r}")
            sigma = number(f"{where}.sigma", it["sigma"], family=_UNIT_FAMILY[fam])
            if sigma < 0:
                raise ValueError(f"{where}.sigma must be >= 0, got {sigma!r}")
            rel = None
        else:
            rel = number(f"{where}.relative", it["relative"])
            if rel < 0:
                raise ValueError(f"{where}.relative must be >= 0, got {rel!r}")
            sigma = None
        dist = it.get("distribution", "normal")
        if dist not in DISTRIBUTIONS:
            raise ValueError(f"{where}.distribution must be one of {list(DISTRIBUTIONS)}, got {dist!r}")
        rho = number(f"{where}.correlation", it.get("correlation", 0.0))
        if not 0.0 <= rho <= 1.0:
            raise ValueError(f"{where}.correlation must lie in [0, 1], got {rho!r}")
        entries.append((key, sigma, rel, dist, rho))
        for n in matched:
            k = f"{fam}/{n}"
            owner.pop(k, None)  # a later entry takes the key (and re-orders it)
            owner[k] = i
    tols, groups = [], []
    for i, (key, sigma, rel, dist, rho) in enumerate(entries):
        members = [k for k, j in owner.items() if j == i]
        if not members:
            continue
        idx = []
        for k in members:
            where = f"spec.tolerances[{i}] ({k})"
            x0 = _nominal(k, values, scene, mu)
            s = sigma if sigma is not None else rel * abs(x0)
            if dist == "lognormal" and not x0 > 0:
                raise ValueError(f"{where}: a lognormal tolerance needs a nominal value > 0, got {x0!r}")
            if k.startswith("stiffness/"):
                law = scene.element(k.split("/", 1)[1]).law
                if not isinstance(law, (LinearStiffness, ConstantStiffness)):
                    raise ValueError(f"{where}: a stiffness tolerance scales a linear or constant law, got "
                                     f"{type(law).__name__}")
            idx.append(len(tols))
            tols.append(Tolerance(k, x0, float(s), dist, len(groups), key))
        groups.append(ToleranceGroup(key, rho, tuple(idx)))
    return tuple(tols), tuple(groups)


def parse_outputs(raw, scene, *, has_shells: bool, has_outline_target: bool) -> tuple:
    """:class:`OutputSpec` s from the spec's ``outputs`` list (module docstring); ``has_shells``:
    the spec has ``shell_ratio/*`` parameters (deploy, synchrony); ``has_outline_target``: it
    has an outline objective (outline_rms). A gridshell ``scene`` reads the kinds of
    :data:`GRIDSHELL_OUTPUT_KINDS` (``deploy``/``synchrony`` ``element``: a shell group such as
    ``family0``), a planar one every other kind."""
    if not isinstance(raw, list) or not raw:
        raise ValueError(f"spec.outputs must be a non-empty list, got {raw!r}")
    grid = is_gridshell(scene)
    if grid:
        from jaxdeploy.design.gridshell_design import element_tiers

        elements = [n for tier in element_tiers(scene) for n in tier]
        kinds = GRIDSHELL_OUTPUT_KINDS
    else:
        elements = list(scene.element_names)
        kinds = tuple(k for k in OUTPUT_KINDS if k != "surface_rms")
    out, used = [], set()
    for i, it in enumerate(raw):
        where = f"spec.outputs[{i}]"
        if not isinstance(it, dict) or it.get("kind") not in kinds:
            got = it.get("kind") if isinstance(it, dict) and it.get("kind") in OUTPUT_KINDS else it
            raise ValueError(f"{where} must be an object with a 'kind' in {list(kinds)} "
                             f"({'a gridshell' if grid else 'a planar'} spec), got {got!r}")
        kind = it["kind"]
        required = ("element",) if kind in ("point", "amplitude") else ()
        check_keys(where, it, ("kind", "name") + _OUT_FIELDS[kind], required)
        el, frac = None, 1.0
        if "element" in it:
            el = it["element"]
            if el not in elements:
                shown = elements if len(elements) <= 12 else elements[:6] + ["..."] + elements[-3:]
                raise ValueError(f"{where}.element names element {el!r}, which does not exist; elements are {shown}")
        if "fraction" in it:
            frac = number(f"{where}.fraction", it["fraction"])
            if not 0.0 <= frac <= 1.0:
                raise ValueError(f"{where}.fraction must lie in [0, 1], got {frac!r}")
        if kind in ("deploy", "synchrony") and not has_shells:
            raise ValueError(f"{where}.kind {kind!r} needs shell_ratio/<element> parameters, and the spec has none")
        if kind == "outline_rms" and not has_outline_target:
            raise ValueError(f"{where}.kind 'outline_rms' needs an outline objective (its target), and the spec has none")
        default = (f"{el}@{frac:g}" if kind == "point" else f"{kind}/{el}" if el is not None else kind)
        name = it.get("name", default)
        if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z0-9_@./-]+", name):
            raise ValueError(f"{where}.name must be a non-empty string of letters, digits and '_@./-', got {name!r}")
        if name in used:
            raise ValueError(f"{where}.name {name!r} is already used; output names must be unique")
        used.add(name)
        out.append(OutputSpec(kind, name, el, frac))
    return tuple(out)
