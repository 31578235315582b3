"""The package modules a rule script runs, read from the imports (a rule's code inputs).

A rule lists the code it runs as inputs, so that editing a module reruns
the rules that use it, and only those. The list is not typed by hand: it
is the transitive closure, within :mod:`nonred`, of the imports of the
rule's script, read from the source with :mod:`ast` (nothing is
imported; type-only imports, under ``if TYPE_CHECKING:``, do not count).
Importing ``nonred.a.b`` runs ``nonred/__init__.py`` and
``nonred/a/__init__.py`` too, so those count. The same reading gives the
import graph of the package, whose cycles the tests forbid.
"""

from __future__ import annotations

import ast
from collections.abc import Iterable
from functools import cache
from pathlib import Path

__all__ = ["PACKAGE", "module_files", "imports_of", "import_graph", "import_cycles", "code_inputs"]

#: The package's source directory.
PACKAGE = Path(__file__).resolve().parents[1]


def module_files(package: Path = PACKAGE) -> dict[str, Path]:
    """Dotted module name -> source file, for every module of the package (a package is its ``__init__.py``)."""
    out = {}
    for path in sorted(package.rglob("*.py")):
        parts = list(path.relative_to(package.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _parents(module: str) -> list[str]:
    """The packages whose ``__init__`` importing ``module`` runs: ``nonred.a.b`` -> ``nonred``, ``nonred.a``."""
    parts = module.split(".")
    return [".".join(parts[:k]) for k in range(1, len(parts))]


def imports_of(path: Path, *, module: str = "", modules: Iterable[str] = ()) -> set[str]:
    """The modules of the package that the source file ``path`` imports when it runs, anywhere in it.

    Imports in an ``if TYPE_CHECKING:`` block are left out: they name a type
    for an annotation and never run (``nonred.settings`` reads the config
    with the physics modules, whose functions take its objects, so such an
    import is how a physics module names the object it is given).

    Parameters
    ----------
    path : Path
        A Python source file (a module of the package or a rule script).
    module : str, optional
        The file's own dotted name, to resolve relative imports (empty for a script).
    modules : iterable of str
        The package's modules (:func:`module_files`); ``from a import b`` counts ``a.b`` when that is one.
    """
    known = set(modules) or set(module_files())
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found: set[str] = set()
    tree = ast.parse(path.read_text(), filename=str(path))
    type_only = {id(n) for block in ast.walk(tree) if _is_type_checking(block) for n in _walk_body(block)}
    for node in ast.walk(tree):
        if id(node) in type_only:
            continue
        names: list[str] = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(up + ([base] if base else []))
            names = [base] + [f"{base}.{a.name}" for a in node.names]
        for name in names:
            while name and name not in known:
                name = name.rpartition(".")[0]
            if name and name != module:
                found.add(name)
    return found


def _is_type_checking(node: ast.AST) -> bool:
    """An ``if TYPE_CHECKING:`` (or ``typing.TYPE_CHECKING``) block: imports for annotations only."""
    if not isinstance(node, ast.If):
        return False
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _walk_body(block: ast.If) -> Iterable[ast.AST]:
    """Every node in the body of an ``if`` block (not its ``else``)."""
    for stmt in block.body:
        yield from ast.walk(stmt)


@cache
def import_graph(package: Path = PACKAGE) -> dict[str, frozenset[str]]:
    """Module -> the package's modules it imports (edges between a package and its own submodules left out)."""
    files = module_files(package)
    graph = {}
    for name, path in files.items():
        targets = imports_of(path, module=name, modules=files)
        graph[name] = frozenset(t for t in targets if not name.startswith(t + ".") and not t.startswith(name + "."))
    return graph


def import_cycles(graph: dict[str, Iterable[str]] | None = None) -> list[list[str]]:
    """The import cycles: strongly connected components of more than one module (Tarjan), each sorted."""
    graph = import_graph() if graph is None else graph
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                out.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def code_inputs(script: str | Path, package: Path = PACKAGE) -> list[str]:
    """The package's source files a rule script runs: its imports' closure, with their packages' ``__init__``.

    Parameters
    ----------
    script : str or Path
        The rule's script (``workflow/scripts/*.py``).
    package : Path, optional
        The package's directory (default: this package's).

    Returns
    -------
    list of str
        Sorted paths of the source files.
    """
    return list(_code_inputs(str(script), Path(package)))


@cache
def _code_inputs(script: str, package: Path) -> tuple[str, ...]:
    files = module_files(package)
    todo = list(imports_of(Path(script), modules=files))
    seen: set[str] = set()
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        todo.extend(_parents(name))
        todo.extend(imports_of(files[name], module=name, modules=files))
    return tuple(sorted(str(files[name]) for name in seen))
