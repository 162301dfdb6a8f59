"""The package's layers point one way: base < physics < rods < design < apps.

Parsed from the source (no import side effects): every ``import``/``from ... import`` of a
``jaxdeploy`` module, at module level or inside a function, must name a module of the same
layer or of a lower one. ``jaxdeploy/__init__.py`` (the public re-exports) is exempt.
"""

import ast
import pathlib

import pytest

PKG = pathlib.Path(__file__).resolve().parents[1] / "jaxdeploy"
RANK = {"base": 0, "physics": 1, "rods": 2, "design": 3, "apps": 4}


def layer(module: str) -> str:
    parts = module.split(".")
    if len(parts) < 2:
        return "apps"  # the top-level package re-exports everything: only apps may import it
    return parts[1] if parts[1] in RANK else "base"


def imported_modules(path: pathlib.Path):
    mod = ".".join(("jaxdeploy",) + path.relative_to(PKG).with_suffix("").parts)
    if mod.endswith(".__init__"):
        mod = mod[: -len(".__init__")] + ".__init__"
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                if a.name.split(".")[0] == "jaxdeploy":
                    yield node.lineno, a.name
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = mod.split(".")[: -node.level]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.split(".")[0] != "jaxdeploy":
                continue
            if target == "jaxdeploy":  # from jaxdeploy import X: X is a subpackage or module
                for a in node.names:
                    yield node.lineno, f"jaxdeploy.{a.name}"
            else:
                yield node.lineno, target


FILES = sorted(p for p in PKG.rglob("*.py") if p != PKG / "__init__.py")


def test_every_layer_has_modules():
    layers = {layer(".".join(("jaxdeploy",) + p.relative_to(PKG).parts)) for p in FILES}
    assert layers == set(RANK)


@pytest.mark.parametrize("path", FILES, ids=lambda p: str(p.relative_to(PKG)))
def test_imports_point_down(path):
    here = layer(".".join(("jaxdeploy",) + path.relative_to(PKG).parts))
    bad = [f"line {ln}: {m} ({layer(m)})" for ln, m in imported_modules(path) if RANK[layer(m)] > RANK[here]]
    assert not bad, f"{path.relative_to(PKG)} ({here}) imports a higher layer: {bad}"


def test_checker_catches_an_upward_import(tmp_path):
    """The checker itself can fail: a physics module importing the CLI is reported."""
    fake = PKG / "physics" / "_probe_upward.py"
    try:
        fake.write_text("from jaxdeploy.apps.cli import main\n")
        found = [m for _, m in imported_modules(fake) if RANK[layer(m)] > RANK["physics"]]
    finally:
        fake.unlink()
    assert found == ["jaxdeploy.apps.cli"]
