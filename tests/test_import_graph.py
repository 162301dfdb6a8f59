"""The package's import graph, parsed from the source (no import side effects): no cycle between
jaxdeploy modules, and no private name (``_x``) imported from another module.

Rules (``docs/architecture.md#import-rules``):

* a *private name* (``from jaxdeploy.a import _x``, or ``a._x`` through an imported module) is
  used only inside its own module: make it public or move it where both users live;
* a *private module* (``jaxdeploy.a.b._m``) may be imported by the modules of its own package
  ``jaxdeploy.a.b`` and its subpackages (a package's own private modules), never from outside;
  ``jaxdeploy._validate`` and the other base private modules belong to the whole package;
* imports inside a function count like module-level ones (a cycle through a deferred import is
  still a cycle); ``jaxdeploy/__init__.py`` and the lazy ``__getattr__`` re-exports are edges too.
"""

import ast
import pathlib

import pytest

PKG = pathlib.Path(__file__).resolve().parents[1] / "jaxdeploy"


def module_name(path: pathlib.Path) -> str:
    parts = ("jaxdeploy",) + path.relative_to(PKG).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


FILES = sorted(PKG.rglob("*.py"))
MODULES = {module_name(p): p for p in FILES}


def is_package(mod: str) -> bool:
    return MODULES.get(mod, pathlib.Path()).name == "__init__.py"


def resolve(mod: str, node: ast.ImportFrom) -> str:
    if not node.level:
        return node.module or ""
    here = mod if is_package(mod) else mod.rpartition(".")[0]
    base = here.split(".")[: len(here.split(".")) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def imports(mod: str, source: str):
    """``(line, target module, imported name or None)`` for every jaxdeploy import in ``source``."""
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            for a in node.names:
                if a.name.split(".")[0] == "jaxdeploy":
                    yield node.lineno, a.name, None
        elif isinstance(node, ast.ImportFrom):
            target = resolve(mod, node)
            if target.split(".")[0] != "jaxdeploy":
                continue
            for a in node.names:
                if f"{target}.{a.name}" in MODULES:  # from package import module
                    yield node.lineno, f"{target}.{a.name}", None
                else:
                    yield node.lineno, target, a.name
        elif isinstance(node, ast.Call) and getattr(node.func, "attr", getattr(node.func, "id", "")) == "import_module":
            if node.args and isinstance(node.args[0], ast.Constant) and str(node.args[0].value).startswith("jaxdeploy"):
                yield node.lineno, node.args[0].value, None


def edges():
    out = {}
    for mod, path in MODULES.items():
        out[mod] = [(ln, t, n) for ln, t, n in imports(mod, path.read_text()) if t in MODULES and t != mod]
    return out


GRAPH = edges()


def find_cycle(graph):
    """One cycle as a list of modules (first == last), or None. Iterative DFS."""
    colour = {m: 0 for m in graph}
    for start in sorted(graph):
        if colour[start]:
            continue
        stack = [(start, iter(sorted({t for _, t, _ in graph[start]})))]
        path = [start]
        colour[start] = 1
        while stack:
            node, it = stack[-1]
            nxt = next(it, None)
            if nxt is None:
                colour[node] = 2
                stack.pop()
                path.pop()
                continue
            if colour.get(nxt, 2) == 1:
                return path[path.index(nxt):] + [nxt]
            if colour.get(nxt) == 0:
                colour[nxt] = 1
                path.append(nxt)
                stack.append((nxt, iter(sorted({t for _, t, _ in graph.get(nxt, [])}))))
    return None


def cycle_graph(graph):
    """The graph without the edges a package's ``__init__`` gets from its own members (a package
    re-exporting its modules, which import siblings through it, is not a cycle of meaning: the
    member imports the sibling's module, resolved by Python before the package finishes)."""
    return {m: [(ln, t, n) for ln, t, n in es if not (is_package(t) and m.startswith(t + "."))
                and not (is_package(m) and t.startswith(m + "."))]
            for m, es in graph.items()}


def test_no_import_cycle():
    cyc = find_cycle(cycle_graph(GRAPH))
    assert cyc is None, "import cycle: " + " -> ".join(cyc)


def test_the_cycle_finder_finds_a_cycle():
    g = {"a": [(1, "b", None)], "b": [(1, "c", None)], "c": [(1, "a", None)], "d": []}
    assert find_cycle(g) == ["a", "b", "c", "a"]
    assert find_cycle({"a": [(1, "b", None)], "b": []}) is None


def private_module(mod: str):
    """The package owning the first private part of ``mod`` (None: ``mod`` is public)."""
    parts = mod.split(".")
    for i, p in enumerate(parts):
        if p.startswith("_") and not p.startswith("__"):
            return ".".join(parts[:i])
    return None


def violations(mod: str, source: str):
    bad = []
    for ln, target, name in imports(mod, source):
        if name is not None and name.startswith("_") and not name.startswith("__") and target != mod:
            bad.append(f"line {ln}: private name {name} from {target}")
        owner = private_module(target)
        if owner is not None and not (mod == owner or mod.startswith(owner + ".")):
            bad.append(f"line {ln}: private module {target} from outside {owner}")
    # attribute access to a private name of an imported module: ``M._x``
    aliases = {}
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            for a in node.names:
                full = a.name if isinstance(node, ast.Import) else f"{resolve(mod, node)}.{a.name}"
                if full in MODULES and a.asname:
                    aliases[a.asname] = full
                elif full in MODULES and isinstance(node, ast.ImportFrom):
                    aliases[a.name] = full
    for node in ast.walk(ast.parse(source)):
        if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id in aliases
                and node.attr.startswith("_") and not node.attr.startswith("__")):
            bad.append(f"line {node.lineno}: private name {aliases[node.value.id]}.{node.attr}")
    return bad


@pytest.mark.parametrize("mod", sorted(MODULES))
def test_no_private_name_crosses_a_module(mod):
    bad = violations(mod, MODULES[mod].read_text())
    assert not bad, f"{mod}: {bad}"


def test_the_private_checker_can_fail():
    src = ("from jaxdeploy.rods.planar.solve import _strong\n"
           "from jaxdeploy.rods.spatial import _sparse as S\n"
           "from jaxdeploy.rods.planar import discrete as R\n"
           "x = R._scene_arrays\n")
    bad = violations("jaxdeploy.design.probe", src)
    assert len(bad) == 3, bad
    # a package's own private module is allowed
    assert violations("jaxdeploy.rods.spatial._solve", "from jaxdeploy.rods.spatial import _sparse as S\n") == []
    assert violations("jaxdeploy.rods.planar.solve", "from jaxdeploy import _validate as V\n") == []


def test_docstrings_name_no_tracker_or_outside_file():
    """The package's text cites the project's own docs and tests, never a tracker entry or a file
    outside the project."""
    import re

    pattern = re.compile(r"\bissue\s*#?\d|github\.com|/work/|\.\./shared", re.IGNORECASE)
    bad = [f"{p.relative_to(PKG)}:{i}" for p in FILES for i, line in enumerate(p.read_text().splitlines(), 1)
           if pattern.search(line)]
    assert not bad, bad


def test_every_module_declares_all():
    """Every module lists its public names in ``__all__`` (the ``__main__`` entry point aside), and
    each listed name is defined, imported or served by the module's ``__getattr__``."""
    missing, unknown = [], []
    for mod, path in MODULES.items():
        if mod.endswith("__main__"):
            continue
        tree = ast.parse(path.read_text())
        decl = [n for n in tree.body if isinstance(n, ast.Assign)
                and any(getattr(t, "id", None) == "__all__" for t in n.targets)]
        if not decl:
            missing.append(mod)
            continue
        try:
            names = ast.literal_eval(decl[0].value)
        except ValueError:  # computed (e.g. sorted(...)): checked by importing elsewhere
            continue
        defined = set()
        for n in ast.walk(tree):
            if isinstance(n, (ast.FunctionDef, ast.ClassDef)):
                defined.add(n.name)
            elif isinstance(n, ast.Assign):
                defined |= {t.id for t in n.targets if isinstance(t, ast.Name)}
            elif isinstance(n, (ast.Import, ast.ImportFrom)):
                defined |= {(a.asname or a.name).split(".")[0] for a in n.names}
        if "__getattr__" in defined:  # lazy re-exports (PEP 562): resolve them
            import importlib

            module = importlib.import_module(mod)
            unknown += [f"{mod}.{x}" for x in names if x not in defined and not hasattr(module, x)]
        else:
            unknown += [f"{mod}.{x}" for x in names if x not in defined]
    assert not missing, f"modules without __all__: {missing}"
    assert not unknown, f"names in __all__ that the module does not define: {unknown}"
