"""The structure of ``src/nonred`` in numbers, read from the source with ``ast`` (nothing is imported).

``python tools/structure.py`` prints the file and line counts, the largest modules and functions, the
imports that sit inside functions and the import cycles among the package's modules. The test of the
import graph (``tests/test_structure.py``) uses :func:`import_graph` and :func:`cycles`.
"""

from __future__ import annotations

import argparse
import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "src" / "nonred"


def module_name(path: Path, package: Path = PACKAGE) -> str:
    """``nonred.a.b`` for ``src/nonred/a/b.py`` (a package's ``__init__.py`` is the package)."""
    parts = list(path.relative_to(package.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _imported(node: ast.AST, module: str, is_package: bool) -> list[str]:
    """The ``nonred`` modules an import statement names (relative imports resolved)."""
    if isinstance(node, ast.Import):
        return [a.name for a in node.names if a.name.split(".")[0] == "nonred"]
    if isinstance(node, ast.ImportFrom):
        if node.level:
            base = module.split(".") if is_package else module.split(".")[:-1]
            base = base[: len(base) - (node.level - 1)]
            target = ".".join(base + ([node.module] if node.module else []))
        else:
            target = node.module or ""
        if target.split(".")[0] != "nonred":
            return []
        return [target] + [f"{target}.{a.name}" for a in node.names]
    return []


def import_graph(package: Path = PACKAGE, *, top_level_only: bool = False) -> dict[str, set[str]]:
    """Module -> the package's modules it imports (``from a import b`` counts ``a.b`` if that is a module).

    ``top_level_only`` keeps the imports outside functions (those run when the module is imported).
    """
    files = {module_name(p, package): p for p in sorted(package.rglob("*.py"))}
    graph: dict[str, set[str]] = {}
    for name, path in files.items():
        tree = ast.parse(path.read_text())
        nodes = tree.body if top_level_only else list(ast.walk(tree))
        if top_level_only:  # imports under `if TYPE_CHECKING:` do not run
            nodes = [n for n in nodes if not (isinstance(n, ast.If) and "TYPE_CHECKING" in ast.unparse(n.test))]
            nodes = [
                m
                for n in nodes
                for m in ([n] if isinstance(n, (ast.Import, ast.ImportFrom)) else ast.walk(n))
                if not isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)) or m is n
            ]
        targets = set()
        for node in nodes:
            for t in _imported(node, name, path.name == "__init__.py"):
                if t in files and t != name:
                    targets.add(t)
        graph[name] = targets
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []
    counter = [0]

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def _is_package_internal(module: str) -> bool:
    return module.split(".")[0] == "nonred"


def inner_imports(package: Path = PACKAGE) -> tuple[int, int, list[tuple[str, int, str]]]:
    """(all imports, imports inside functions, [(file, line, module)] of the latter)."""
    total = inside = 0
    where: list[tuple[str, int, str]] = []
    for path in sorted(package.rglob("*.py")):
        tree = ast.parse(path.read_text())
        in_func: set[int] = set()
        for fn in ast.walk(tree):
            if isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
                for n in ast.walk(fn):
                    if isinstance(n, (ast.Import, ast.ImportFrom)):
                        in_func.add(id(n))
        for n in ast.walk(tree):
            if isinstance(n, (ast.Import, ast.ImportFrom)):
                mod = n.module if isinstance(n, ast.ImportFrom) else n.names[0].name
                mod = ("." * getattr(n, "level", 0)) + (mod or "")
                total += 1
                if id(n) in in_func:
                    inside += 1
                    where.append((str(path.relative_to(ROOT)), n.lineno, mod))
    return total, inside, where


def functions(package: Path = PACKAGE) -> list[tuple[int, str]]:
    """(lines, ``file:function``) of every function, longest first."""
    out = []
    for path in sorted(package.rglob("*.py")):
        tree = ast.parse(path.read_text())
        for n in ast.walk(tree):
            if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef)):
                out.append((n.end_lineno - n.lineno + 1, f"{path.relative_to(package)}:{n.name}"))
    return sorted(out, reverse=True)


def main() -> None:
    """Print the numbers."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--most", type=int, default=10, help="how many of the largest modules and functions")
    parser.add_argument("--inner", action="store_true", help="list every import inside a function")
    args = parser.parse_args()
    files = sorted(PACKAGE.rglob("*.py"))
    lines = {str(p.relative_to(PACKAGE)): len(p.read_text().splitlines()) for p in files}
    funcs = functions()
    total, inside, where = inner_imports()
    internal_total = sum(len(v) for v in import_graph().values())
    internal_inside = sum(1 for _, _, m in where if m.startswith(("nonred", ".")))
    print(f"files {len(files)}, lines {sum(lines.values())}, folders {len({p.parent for p in files})}")
    print(
        f"files over 400 lines {sum(v > 400 for v in lines.values())}; functions over 80 lines "
        f"{sum(n > 80 for n, _ in funcs)}"
    )
    print(
        f"imports {total}, inside functions {inside}; of the package's own (module edges "
        f"{internal_total}), import statements inside functions {internal_inside}"
    )
    print(
        "largest modules: "
        + ", ".join(f"{k} {v}" for k, v in sorted(lines.items(), key=lambda kv: -kv[1])[: args.most])
    )
    print("largest functions: " + ", ".join(f"{k} {n}" for n, k in funcs[: args.most]))
    cyc = cycles(import_graph())
    print(f"import cycles {len(cyc)}" + "".join(f"\n  {' <-> '.join(c)}" for c in cyc))
    if args.inner:
        for f, line, m in where:
            print(f"  {f}:{line} {m}")


if __name__ == "__main__":
    main()
