"""The layout rules of docs/design.md, checked on the source (no import of the code needed).

* no import cycle between the modules of gelswell (every static import counts, also those
  inside functions; the top-level ``gelswell/__init__.py`` facade is left out);
* dependencies point one way, down the layers of :data:`LAYERS`;
* no module imports a ``_private`` name of another module;
* the library never imports the CLI.
"""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parent.parent / "src"

#: layer of each top-level part of the package; a module may import from its own layer or
#: below (docs/design.md)
LAYERS = {
    "errors": 0, "mpi": 0, "signals": 0,
    "model": 1,
    "results": 2,
    "geometry": 3, "stepping": 3, "driver": 3,
    "fem": 4, "reduced": 4,
    "api": 5,
    "studies": 6,
    "cli": 7, "__main__": 7,
}


def module_name(path: Path, src: Path) -> str:
    parts = list(path.relative_to(src).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def modules(src: Path, package: str = "gelswell") -> dict[str, Path]:
    return {module_name(p, src): p for p in sorted((src / package).rglob("*.py"))}


def _resolve(node: ast.ImportFrom, mod: str, is_pkg: bool) -> str:
    if not node.level:
        return node.module or ""
    base = mod.split(".") if is_pkg else mod.split(".")[:-1]
    base = base[:len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def imports(src: Path, package: str = "gelswell"):
    """{module: [(imported module, imported name or None, line)]} of every static import."""
    mods = modules(src, package)
    out = {}
    for mod, path in mods.items():
        tree = ast.parse(path.read_text(), str(path))
        found = []
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                found += [(a.name, None, node.lineno) for a in node.names
                          if a.name.split(".")[0] == package]
            elif isinstance(node, ast.ImportFrom):
                target = _resolve(node, mod, path.name == "__init__.py")
                if target.split(".")[0] != package:
                    continue
                for a in node.names:
                    sub = f"{target}.{a.name}"
                    if sub in mods:                      # a submodule
                        found.append((sub, None, node.lineno))
                    else:
                        found.append((target, a.name, node.lineno))
        out[mod] = found
    return out


def graph(src: Path, package: str = "gelswell") -> dict[str, set[str]]:
    g = {}
    for mod, found in imports(src, package).items():
        if mod == package:
            continue
        g[mod] = {m for m, _, _ in found if m != package and m != mod}
    return g


def find_cycle(g: dict[str, set[str]]) -> list[str] | None:
    """One import cycle of ``g`` (a list of modules, first = last), or None."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(n):
        state[n] = 1
        stack.append(n)
        for m in sorted(g.get(n, ())):
            if state.get(m) == 1:
                return stack[stack.index(m):] + [m]
            if m not in state:
                cyc = visit(m)
                if cyc:
                    return cyc
        stack.pop()
        state[n] = 2
        return None

    for n in sorted(g):
        if n not in state:
            cyc = visit(n)
            if cyc:
                return cyc
    return None


def private_imports(src: Path, package: str = "gelswell") -> list[str]:
    """``module:line imports _name from other`` for every private name taken from another
    module."""
    bad = []
    for mod, found in imports(src, package).items():
        for target, name, line in found:
            if name and name.startswith("_") and not name.startswith("__") and target != mod:
                bad.append(f"{mod}:{line} imports {name} from {target}")
    return bad


def part(mod: str) -> str:
    return mod.split(".")[1] if "." in mod else ""


def layer_violations(src: Path, package: str = "gelswell") -> list[str]:
    bad = []
    for mod, deps in graph(src, package).items():
        for dep in deps:
            if LAYERS[part(dep)] > LAYERS[part(mod)]:
                bad.append(f"{mod} (layer {LAYERS[part(mod)]}) imports {dep} "
                           f"(layer {LAYERS[part(dep)]})")
    return bad


# ---------------------------------------------------------------- the rules ----
def test_every_part_has_a_layer():
    parts = {part(m) for m in modules(SRC) if m != "gelswell"}
    assert parts <= set(LAYERS), parts - set(LAYERS)


def test_no_import_cycle():
    assert find_cycle(graph(SRC)) is None


def test_dependencies_point_down_the_layers():
    assert layer_violations(SRC) == []


def test_no_private_name_from_another_module():
    assert private_imports(SRC) == []


def test_library_never_imports_the_cli():
    bad = [f"{mod} imports {dep}" for mod, deps in graph(SRC).items()
           if part(mod) not in ("cli", "__main__") for dep in deps if part(dep) == "cli"]
    assert bad == []


# ----------------------------------------------- the checker catches what it should ----
@pytest.fixture
def toy(tmp_path):
    """A package ``toy`` with a cycle a -> b -> a and a private import."""
    pkg = tmp_path / "toy"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("from toy.b import helper\n\n\ndef f():\n    return helper()\n")
    (pkg / "b.py").write_text("def helper():\n    from . import a\n    return a\n")
    (pkg / "c.py").write_text("from toy.a import _secret  # private\n")
    return tmp_path


def test_checker_finds_a_cycle_and_a_private_import(toy):
    cyc = find_cycle(graph(toy, "toy"))
    assert cyc is not None and set(cyc) == {"toy.a", "toy.b"}
    assert private_imports(toy, "toy") == ["toy.c:1 imports _secret from toy.a"]


def test_checker_passes_a_clean_package(toy):
    (toy / "toy" / "b.py").write_text("def helper():\n    return 1\n")
    (toy / "toy" / "c.py").write_text("from toy.a import f\n")
    assert find_cycle(graph(toy, "toy")) is None
    assert private_imports(toy, "toy") == []
