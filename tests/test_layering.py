"""The package's layering (docs/architecture.md, "Layers"), read from the source with ``ast``.

Every ``import`` and ``from ... import`` of every module of ``src/grainshape`` counts, at module
level and inside functions, relative and absolute. Each module belongs to a component (its
subpackage, or the top-level module itself), each component to a layer; an import may point
to a lower layer or sideways inside its own layer, never up, and the components' imports form
no cycle.
"""

from __future__ import annotations

import ast
from dataclasses import dataclass
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "src" / "grainshape"

#: Low to high. A component is a subpackage or a top-level module of grainshape ("" is the
#: package's own __init__, which exposes the version, errors and the mesh class).
LAYERS: tuple[tuple[str, ...], ...] = (
    ("", "_version", "errors", "mesh", "units", "_params", "_files", "_result_files", "_defaults",
     "_config", "_jit", "_kstest", "parallel"),
    ("sphere", "geometry"),
    ("io", "datasets"),
    ("scan",),
    ("radial",),
    ("pod",),
    ("generate",),
    ("export",),
    ("validate",),
    ("specimen",),
    ("mechanics",),
    ("plot", "report", "figures"),
    ("commands",),
    ("cli", "__main__"),
)

#: Imports that still point up on this branch, as (importing module, imported component). Each
#: is being removed in its own area; the list must shrink to empty, and an entry whose import
#: is gone fails the test (so that the list cannot go stale).
KNOWN_UPWARD: frozenset[tuple[str, str]] = frozenset({
})

#: Module-level import cycles still known inside a subpackage (sets of modules).
KNOWN_MODULE_CYCLES: frozenset[frozenset[str]] = frozenset({
})


@dataclass(frozen=True)
class Import:
    """One imported module: who imports it, where, and how it was written."""

    importer: str   # dotted, without the leading "grainshape." ("" for the package itself)
    imported: str   # dotted, the same way
    path: Path
    line: int
    text: str

    def where(self) -> str:
        return f"{self.path}:{self.line}: {self.text}"


def component(module: str) -> str:
    return module.split(".", 1)[0]


def _module_name(path: Path, root: Path) -> tuple[str, bool]:
    """Dotted name of ``path`` below ``root`` (the package folder) and whether it is a package."""
    parts = list(path.relative_to(root).with_suffix("").parts)
    is_package = parts[-1] == "__init__"
    if is_package:
        parts = parts[:-1]
    return ".".join(parts), is_package


def _exists(module: str, root: Path) -> bool:
    if module == "":
        return True
    base = root.joinpath(*module.split("."))
    return base.with_suffix(".py").is_file() or (base / "__init__.py").is_file()


def imports_of(root: Path) -> list[Import]:
    """Every import of the package at ``root`` of a module of that package, module-level and
    inside functions; ``from a import b`` counts as an import of ``a.b`` when that is a module."""
    top = root.name
    found = []
    for path in sorted(root.rglob("*.py")):
        name, is_package = _module_name(path, root)
        parts = name.split(".") if name else []
        package = parts if is_package else parts[:-1]
        source = path.read_text(encoding="utf-8")
        for node in ast.walk(ast.parse(source, filename=str(path))):
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    if node.level - 1 > len(package):
                        raise AssertionError(f"{path}:{node.lineno}: relative import beyond "
                                             f"the package")
                    base_parts = package[:len(package) - (node.level - 1)]
                    base = ".".join([top, *base_parts, *([node.module] if node.module else [])])
                else:
                    base = node.module or ""
                named = [f"{base}.{a.name}" for a in node.names]
                subs = [t for t in named if t.startswith(top + ".")
                        and _exists(t[len(top) + 1:], root)]
                # the named submodules, and the module itself when it gives other names
                targets = subs + ([base] if len(subs) < len(named) else [])
            for target in targets:
                if target != top and not target.startswith(top + "."):
                    continue
                imported = target[len(top) + 1:] if target != top else ""
                text = ast.get_source_segment(source, node) or ""
                found.append(Import(name, imported, path.relative_to(root.parent),
                                    node.lineno, " ".join(text.split())))
    return found


def layer_of(comp: str) -> int:
    for i, layer in enumerate(LAYERS):
        if comp in layer:
            return i
    raise KeyError(comp)


def upward(imports: list[Import]) -> list[Import]:
    """The imports pointing to a higher layer than their importer's."""
    return [i for i in imports if component(i.importer) != component(i.imported)
            and layer_of(component(i.imported)) > layer_of(component(i.importer))]


def cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one node (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(edges.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            group = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                group.append(w)
                if w == v:
                    break
            if len(group) > 1:
                out.append(sorted(group))

    for v in sorted(edges):
        if v not in index:
            visit(v)
    return out


def _component_edges(imports: list[Import], skip=frozenset()) -> dict[str, set[str]]:
    edges: dict[str, set[str]] = {}
    for i in imports:
        a, b = component(i.importer), component(i.imported)
        if a != b and (i.importer, b) not in skip:
            edges.setdefault(a, set()).add(b)
    return edges


def _module_edges(imports: list[Import]) -> dict[str, set[str]]:
    """Imports between the modules of one subpackage (not counting its own __init__)."""
    edges: dict[str, set[str]] = {}
    for i in imports:
        if (component(i.importer) == component(i.imported) and "." in i.importer
                and "." in i.imported and i.importer != i.imported):
            edges.setdefault(i.importer, set()).add(i.imported)
    return edges


@pytest.fixture(scope="module")
def package_imports() -> list[Import]:
    return imports_of(PACKAGE)


def test_every_component_has_a_layer(package_imports):
    names = {component(_module_name(p, PACKAGE)[0]) for p in PACKAGE.rglob("*.py")}
    missing = sorted(n for n in names if not any(n in layer for layer in LAYERS))
    assert not missing, f"place these modules in a layer of LAYERS: {missing}"


def test_no_import_points_up(package_imports):
    found = upward(package_imports)
    new = [i for i in found if (i.importer, component(i.imported)) not in KNOWN_UPWARD]
    assert not new, "imports pointing up the layering (docs/architecture.md, \"Layers\"):\n" + \
        "\n".join(f"{i.where()}  ({component(i.importer) or 'grainshape'} -> "
                  f"{component(i.imported)})" for i in new)


def test_the_known_upward_imports_still_exist(package_imports):
    found = {(i.importer, component(i.imported)) for i in upward(package_imports)}
    gone = sorted(KNOWN_UPWARD - found)
    assert not gone, f"fixed: remove these from KNOWN_UPWARD: {gone}"


def test_no_import_cycle_among_components(package_imports):
    loops = cycles(_component_edges(package_imports, skip=KNOWN_UPWARD))
    detail = []
    for loop in loops:
        members = set(loop)
        detail += [i.where() for i in package_imports
                   if component(i.importer) in members and component(i.imported) in members
                   and component(i.importer) != component(i.imported)
                   and (i.importer, component(i.imported)) not in KNOWN_UPWARD]
    assert not loops, f"import cycles among {loops}:\n" + "\n".join(detail)


def test_no_new_module_cycle_inside_a_subpackage(package_imports):
    loops = {frozenset(c) for c in cycles(_module_edges(package_imports))}
    new = sorted(map(sorted, loops - KNOWN_MODULE_CYCLES))
    assert not new, f"new module import cycles inside a subpackage: {new}"
    gone = KNOWN_MODULE_CYCLES - loops
    assert not gone, f"fixed: remove from KNOWN_MODULE_CYCLES: {sorted(map(sorted, gone))}"


def test_the_reader_sees_every_kind_of_import(tmp_path):
    """On a package written here: absolute, relative (levels 1 and 2), ``from . import mod``,
    module-level and function-level imports are all found, with their file and line, and the
    upward and cyclic ones are flagged."""
    root = tmp_path / "grainshape"
    (root / "geometry").mkdir(parents=True)
    (root / "export").mkdir()
    files = {
        "__init__.py": "from .errors import E\n",
        "errors.py": "class E(Exception):\n    pass\n",
        "geometry/__init__.py": "from ._a import f\n",
        "geometry/_a.py": ("import numpy\nfrom ..errors import E\n\n\ndef f():\n"
                           "    from ..export import _b\n    return _b\n"),
        "export/__init__.py": "",
        "export/_b.py": "import grainshape.geometry\nfrom . import _c\nfrom .. import errors\n",
        "export/_c.py": "from ._b import x\n",
    }
    for name, text in files.items():
        (root / name).write_text(text)
    found = imports_of(root)
    pairs = {(i.importer, i.imported) for i in found}
    assert {("", "errors"), ("geometry", "geometry._a"), ("geometry._a", "errors"),
            ("geometry._a", "export._b"), ("export._b", "geometry"), ("export._b", "export._c"),
            ("export._b", "errors"), ("export._c", "export._b")} == pairs
    (up,) = upward(found)
    assert (up.importer, up.imported, up.line) == ("geometry._a", "export._b", 6)
    assert up.where() == f"{Path('grainshape/geometry/_a.py')}:6: from ..export import _b"
    assert cycles(_component_edges(found)) == [["export", "geometry"]]
    assert cycles(_component_edges(found, skip={("geometry._a", "export")})) == []
    assert cycles(_module_edges(found)) == [["export._b", "export._c"]]
