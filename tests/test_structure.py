"""The package's structure: no import cycles, imports at the top of files, rule code inputs read from the imports.

Read from the source with :mod:`ast` (nothing of the package is imported to read it), through the one reader
the workflow uses for the rules' code inputs (:mod:`nonred.workflow.code`).
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

from nonred.workflow.code import PACKAGE, code_inputs, import_cycles, import_graph, imports_of, module_files

ROOT = PACKAGE.parents[1]
SCRIPTS = sorted((ROOT / "workflow" / "scripts").glob("*.py"))
RULES = sorted((ROOT / "workflow" / "rules").glob("*.smk"))

#: Optional heavy dependencies that may be imported inside the function that needs them, and why.
OPTIONAL_IMPORTS = {
    "pyuvdata": "the 'uvdata' extra: export to uvh5/calfits and reading UVBeam files only",
    "py21cmfast": "the 'signal' extra: the 21cmFAST EoR signal only; a large compiled package",
    "astroquery": "the 'vizier' extra: downloading the GLEAM catalogue only; needs the network",
    "healpy": "the diffuse sky only (HEALPix maps); a compiled extension taking ~0.8 s to import",
}

#: Modules that still import inside functions, to be moved by their owners; each is an expected failure
#: (strict: once a module is clean its test passes and the entry must be removed).
PENDING: dict[str, str] = {}


def _inner_imports(path: Path) -> list[tuple[int, str]]:
    """(line, module) of every import inside a function (methods and nested functions included)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    found = []
    for fn in ast.walk(tree):
        if isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
            for node in ast.walk(fn):
                if isinstance(node, ast.Import):
                    found += [(node.lineno, a.name) for a in node.names]
                elif isinstance(node, ast.ImportFrom):
                    found.append((node.lineno, "." * node.level + (node.module or "")))
    return sorted(set(found))


def _forbidden(module: str) -> bool:
    """An import that must sit at the top of its file: the package's own, or any not on the allow-list."""
    top = module.split(".")[0]
    return module.startswith(".") or top == "nonred" or top not in OPTIONAL_IMPORTS


# ---------------------------------------------------------------- (a) no import cycles


def test_the_package_has_no_import_cycle():
    assert import_cycles() == []
    assert len(import_graph()) == len(module_files()) > 50  # the graph covers the package


def test_a_cycle_would_be_found():
    """The test above can fail: a constructed graph with a three-module cycle and a self-contained tail."""
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a", "d"}, "d": set()}
    assert import_cycles(graph) == [["a", "b", "c"]]
    assert import_cycles({"a": {"b"}, "b": set()}) == []


# ---------------------------------------------------------------- (b) imports at the top


def _module_params():
    files = {str(p.relative_to(PACKAGE)): p for p in module_files().values()}
    unknown = set(PENDING) - set(files)
    assert not unknown, f"PENDING names files that do not exist: {sorted(unknown)}"
    return [
        pytest.param(
            path,
            id=rel,
            marks=pytest.mark.xfail(strict=True, reason=f"inner imports to move: {PENDING[rel]}")
            if rel in PENDING
            else (),
        )
        for rel, path in sorted(files.items())
    ]


@pytest.mark.parametrize("path", _module_params())
def test_imports_sit_at_the_top(path):
    """No import inside a function, but of an optional heavy dependency (:data:`OPTIONAL_IMPORTS`)."""
    bad = [f"{path.relative_to(ROOT)}:{line} {mod}" for line, mod in _inner_imports(path) if _forbidden(mod)]
    assert not bad, "imports inside functions (move them to the top of the file):\n" + "\n".join(bad)


def test_the_inner_import_reader_finds_them(tmp_path):
    """The check above can fail: a constructed module with every kind of inner import."""
    src = tmp_path / "m.py"
    src.write_text(
        "import numpy\n"
        "def f():\n    from nonred.names import parse_weighting\n    import pyuvdata\n"
        "class C:\n    def g(self):\n        from . import io\n        def h():\n            import scipy.signal\n"
    )
    found = _inner_imports(src)
    assert found == [(3, "nonred.names"), (4, "pyuvdata"), (7, "."), (9, "scipy.signal")]
    assert [m for _, m in found if _forbidden(m)] == ["nonred.names", ".", "scipy.signal"]


# ---------------------------------------------------------------- (c) rule code inputs from the imports


def _script_modules(script: Path) -> set[str]:
    """The package modules a script names in its imports.

    ``from nonred.a import b`` names ``nonred.a``, and ``nonred.a.b`` if that is a module.
    """
    files = module_files()
    out = set()
    for node in ast.walk(ast.parse(script.read_text())):
        names = []
        if isinstance(node, ast.ImportFrom) and (node.module or "").split(".")[0] == "nonred":
            names = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names if a.name.split(".")[0] == "nonred"]
        out |= {n for n in names if n in files}
    return out


@pytest.mark.parametrize("script", SCRIPTS, ids=[s.name for s in SCRIPTS])
def test_rule_code_inputs_hold_the_scripts_imports(script):
    files = module_files()
    inputs = set(code_inputs(script))
    named = _script_modules(script)
    assert named, f"{script.name} imports nothing of the package"
    for module in named:
        assert str(files[module]) in inputs, f"{script.name}: {module} missing from its code inputs"
        for dep in imports_of(files[module], module=module, modules=files):
            assert str(files[dep]) in inputs, f"{script.name}: {dep} (imported by {module}) missing"


def test_code_inputs_of_a_constructed_package(tmp_path):
    """A known case: the script's import, what that imports, and the package's ``__init__``; nothing else."""
    pkg = tmp_path / "src" / "nonred"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "sub" / "__init__.py").write_text("")
    (pkg / "a.py").write_text("from nonred.sub import b\n\n\ndef f():\n    return b.g()\n")
    (pkg / "sub" / "b.py").write_text("def g():\n    from nonred import c\n    return c.x\n")
    (pkg / "c.py").write_text("x = 1\n")
    (pkg / "unused.py").write_text("import nonred.a\n")
    script = tmp_path / "rule.py"
    script.write_text("from nonred.a import f\n\nf()\n")
    got = [str(Path(p).relative_to(pkg)) for p in code_inputs(script, package=pkg)]
    assert got == ["__init__.py", "a.py", "c.py", "sub/__init__.py", "sub/b.py"]


def test_type_only_imports_are_not_edges(tmp_path):
    """An import under ``if TYPE_CHECKING:`` names a type for an annotation and never runs: no edge, no input."""
    pkg = tmp_path / "src" / "nonred"
    pkg.mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("from typing import TYPE_CHECKING\n\nif TYPE_CHECKING:\n    from nonred.b import B\n")
    (pkg / "b.py").write_text("import nonred.a\n\n\nclass B:\n    pass\n")
    graph = import_graph(pkg)
    assert graph["nonred.a"] == frozenset() and graph["nonred.b"] == {"nonred.a"}
    assert import_cycles(dict(graph)) == []
    script = tmp_path / "rule.py"
    script.write_text("import nonred.a\n")
    assert [Path(p).name for p in code_inputs(script, package=pkg)] == ["__init__.py", "a.py"]


def test_code_inputs_of_the_calibrate_rule():
    """The real calibrate rule runs the solver (through the pipeline) and not the manuscript."""
    inputs = {str(Path(p).relative_to(PACKAGE)) for p in code_inputs(ROOT / "workflow" / "scripts" / "calibrate.py")}
    assert {"calibrate/redcal/_kernels.py", "calibrate/weighting.py", "instrument/gains.py"} <= inputs
    assert "report/manuscript.py" not in inputs


@pytest.mark.parametrize("rules", RULES, ids=[r.name for r in RULES])
def test_no_hand_typed_code_list(rules):
    hand = [
        f"{rules.name}:{k}: {line.strip()}"
        for k, line in enumerate(rules.read_text().splitlines(), 1)
        if re.search(r"(?<![\w.])code\s*\(", line)
    ]
    assert not hand, "code inputs are read from the scripts (code_of), not typed:\n" + "\n".join(hand)


# ---------------------------------------------------------------- (d) one home per name


def _own_and_all(path: Path) -> tuple[set[str], list[str]]:
    """The names a module defines at its top level, and its ``__all__``."""
    tree = ast.parse(path.read_text())
    own: set[str] = set()
    exported: list[str] = []
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            own.add(node.name)
        elif isinstance(node, (ast.Assign, ast.AnnAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            names = {t.id for t in targets if isinstance(t, ast.Name)}
            own |= names
            if "__all__" in names and isinstance(node.value, (ast.List, ast.Tuple)):
                exported = [e.value for e in node.value.elts if isinstance(e, ast.Constant)]
    return own, exported


@pytest.mark.parametrize(
    "path", [p for p in module_files().values() if p.name != "__init__.py"], ids=lambda p: str(p.relative_to(PACKAGE))
)
def test_a_module_exports_only_what_it_defines(path):
    """No re-exports (``nonred.config`` once re-exported ``nonred.names``' parsers): a name has one home.

    Packages' ``__init__`` files gather their modules' names and are left out.
    """
    own, exported = _own_and_all(path)
    foreign = [name for name in exported if name not in own]
    assert not foreign, f"{path.relative_to(PACKAGE)} re-exports {foreign}: import them from their own module"


@pytest.mark.parametrize(
    "path", [p for p in module_files().values() if p.name == "__init__.py"], ids=lambda p: str(p.relative_to(PACKAGE))
)
def test_a_package_init_imports_no_module_of_the_package(path):
    """A package's ``__init__`` is its docstring: importing one module (the diffuse sky's) loads no other.

    (``nonred.sky`` once imported astropy.coordinates for every importer of a sky module, and
    ``nonred.calibrate.redcal`` scipy.signal for every calibration job.)
    """
    own = sorted(imports_of(path, module=".".join(path.relative_to(PACKAGE.parent).parts[:-1])))
    assert not own, f"{path.relative_to(PACKAGE)} imports {own}: import names from their own modules"
