"""The structure of ``src/nonred`` in numbers, read from the source with ``ast`` (its modules are not imported).

``python tools/structure.py`` prints the file and line counts, the largest modules and functions, the
imports that sit inside functions and the import cycles among the package's modules. The import graph
and its cycles are those of :mod:`nonred.workflow.code` (the same reading gives the rules' code inputs
and is what ``tests/test_structure.py`` checks); this script only counts and prints.
"""

from __future__ import annotations

import argparse
import ast
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from nonred.workflow.code import PACKAGE, import_cycles, import_graph, module_files  # noqa: E402


def inner_imports(package: Path = PACKAGE) -> tuple[int, int, list[tuple[str, int, str]]]:
    """(all imports, imports inside functions, [(file, line, module)] of the latter)."""
    total = inside = 0
    where: list[tuple[str, int, str]] = []
    for path in module_files(package).values():
        tree = ast.parse(path.read_text())
        in_func = {
            id(n)
            for fn in ast.walk(tree)
            if isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef))
            for n in ast.walk(fn)
            if isinstance(n, (ast.Import, ast.ImportFrom))
        }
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
    for path in module_files(package).values():
        for n in ast.walk(ast.parse(path.read_text())):
            if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef)):
                out.append((n.end_lineno - n.lineno + 1, f"{path.relative_to(package)}:{n.name}"))
    return sorted(out, reverse=True)


def main() -> None:
    """Print the numbers."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--most", type=int, default=10, help="how many of the largest modules and functions")
    parser.add_argument("--inner", action="store_true", help="list every import inside a function")
    args = parser.parse_args()
    files = list(module_files().values())
    lines = {str(p.relative_to(PACKAGE)): len(p.read_text().splitlines()) for p in files}
    funcs = functions()
    total, inside, where = inner_imports()
    edges = sum(len(v) for v in import_graph().values())
    internal_inside = sum(1 for _, _, m in where if m.startswith(("nonred", ".")))
    print(f"files {len(files)}, lines {sum(lines.values())}, folders {len({p.parent for p in files})}")
    print(
        f"files over 400 lines {sum(v > 400 for v in lines.values())}; functions over 80 lines "
        f"{sum(n > 80 for n, _ in funcs)}"
    )
    print(
        f"imports {total}, inside functions {inside}; of the package's own (module edges "
        f"{edges}), import statements inside functions {internal_inside}"
    )
    print(
        "largest modules: "
        + ", ".join(f"{k} {v}" for k, v in sorted(lines.items(), key=lambda kv: -kv[1])[: args.most])
    )
    print("largest functions: " + ", ".join(f"{k} {n}" for n, k in funcs[: args.most]))
    cyc = import_cycles()
    print(f"import cycles {len(cyc)}" + "".join(f"\n  {' <-> '.join(c)}" for c in cyc))
    if args.inner:
        for f, line, m in where:
            print(f"  {f}:{line} {m}")


if __name__ == "__main__":
    main()
