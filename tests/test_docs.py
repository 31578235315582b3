"""The generated docs are current, every config key is described, and the reproducibility promise holds.

docs/config.md and docs/results.md are written by ``python -m nonred.report.docs``;
docs/design.md and docs/performance.md state what is reproduced bit for bit:
the same inputs on the same machine with the same installed build give the
same bytes. The last tests check that promise for calibration, whose compiled
lincal kernels use ``fastmath``.
"""

from __future__ import annotations

import hashlib
import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import ROOT

from nonred.report import docs

SCHEMA = yaml.safe_load((ROOT / "config" / "schema.yaml").read_text())
CONFIG = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())


def test_every_schema_key_has_a_description():
    assert docs.missing_descriptions(SCHEMA) == []
    paths = [k.path for k in docs.schema_keys(SCHEMA)]
    # the walk reaches named entries, nested sections and list items
    assert {
        "arrays",
        "arrays.<name>.sep",
        "study.slices.<name>.fields",
        "claims.table2[].n_bl",
        "sweeps[].cuts",
    } <= set(paths)


def test_missing_description_is_found():
    schema = {"properties": {"a": {"type": "object", "properties": {"b": {"type": "integer"}}, "description": "A."}}}
    assert docs.missing_descriptions(schema) == ["a.b"]


def test_config_md_is_current():
    """docs/config.md is what `python -m nonred.report.docs config` writes from the schema (else regenerate it)."""
    expected = docs.config_markdown(SCHEMA, CONFIG)
    assert (ROOT / "docs" / "config.md").read_text() == expected
    for key in docs.schema_keys(SCHEMA):
        assert f"`{key.path}`" in expected


def test_cli_check_passes_for_config(capsys):
    assert docs.main(["config", "--check", "--root", str(ROOT)]) == 0


def test_results_page_says_not_run_for_absent_files(tmp_path):
    text = docs.results_markdown(tmp_path)
    assert text.count(f"{docs.NOT_RUN} (") == 8  # every section, the study cost included
    (tmp_path / "claims.md").write_text("| claim | holds |\n|---|---|\n| table2 | True |\n")
    (tmp_path / "study").mkdir()
    (tmp_path / "study" / "optimum.md").write_text("# Optimum\n\nbest: cut4\n")
    text = docs.results_markdown(tmp_path)
    assert "| table2 | True |" in text
    assert "#### Optimum" in text and "best: cut4" in text
    assert text.count(f"{docs.NOT_RUN} (") == 6


def test_results_page_copies_csv_tables(tmp_path):
    (tmp_path / "tables").mkdir()
    (tmp_path / "tables" / "cutoffs.csv").write_text(
        "cutoff,cutoff_sep,n_bl,pct_bl,n_group,pct_group,median_gain_error,config_sha256\n"
        "none,,51040,100.0,1501,100.0,0.057,abcdef0123456789\n"
    )
    text = docs.results_markdown(tmp_path)
    assert "| none |  | 51040 | 100.0 | 1501 | 100.0 | 0.057 |" in text
    assert "abcdef012345" in text


def test_results_page_puts_named_runs_side_by_side(tmp_path):
    header = "array,beam,errors,seed,cut,f_clean_1,f_clean_0.1,f_clean_lowk_1\n"
    (tmp_path / "metrics").mkdir()
    (tmp_path / "metrics" / "window.csv").write_text(header + "hera,airy,fiducial,1,nocut,0.825,0.6,0.198\n")
    run = tmp_path / "runs" / "voltage" / "metrics"
    run.mkdir(parents=True)
    (run / "window.csv").write_text(header + "hera,airy,fiducial,1,nocut,0.842,0.6,0.208\n")
    text = docs.results_markdown(tmp_path)
    assert "| hera | airy | fiducial | 1 | nocut | 0.825 / 0.198 | 0.842 / 0.208 |" in text


def test_default_root_is_the_repository():
    """``python -m nonred.report.docs`` without ``--root`` writes this checkout's pages (not under src/)."""
    assert docs.ROOT == ROOT


# --- generated blocks: the study's cost and the benchmarks' figures --------------------------------------------------


def _study_cost() -> list[dict[str, str]]:
    return docs.read_study_cost((ROOT / "docs" / "study_cost.csv").read_text())


def test_readme_study_time_is_the_rendering_of_study_cost_csv():
    readme = (ROOT / "README.md").read_text()
    block = docs.study_cost_markdown(_study_cost())
    assert docs.block_of(readme, begin=docs.STUDY_COST_BEGIN, end=docs.STUDY_COST_END) == block
    assert "h " in block or " min" in block  # a time, not a placeholder


def test_results_page_cost_table_is_the_rendering_of_study_cost_csv():
    """docs/results.md and the README's time come from the same numbers (docs/study_cost.csv)."""
    section = "\n".join(docs.study_cost_section(_study_cost()))
    assert section.rstrip() in (ROOT / "docs" / "results.md").read_text()


def test_study_cost_sentence_adds_up():
    rows = [
        {"slice": "a", "jobs": "2", "rows": "4", "cpu_min": "50.0", "wall_sum_min": "60.0", "missing": "0"},
        {"slice": "b", "jobs": "3", "rows": "9", "cpu_min": "70.0", "wall_sum_min": "94.0", "missing": "0"},
    ]
    text = docs.study_cost_markdown(rows)
    # (60 + 94) / 2 = 77 min on two cores; the costliest slice by wall time is b
    assert "about 1 h 17 min on 2 cores" in text and "154.0 min (120.0 CPU-minutes)" in text
    assert "94.0 min of it the `b` slice" in text
    assert docs.read_study_cost(docs.study_cost_csv(rows)) == rows


def test_study_cost_rows_need_the_study(tmp_path):
    assert docs.study_cost_rows(tmp_path) == f"{docs.NOT_RUN} (`make study`)"


def test_performance_page_is_the_rendering_of_the_benchmark_results():
    records = docs.read_benchmark_results(ROOT / "benchmarks" / "results")
    page = (ROOT / "docs" / "performance.md").read_text()
    block = docs.performance_markdown(records)
    assert docs.block_of(page, begin=docs.PERFORMANCE_BEGIN, end=docs.PERFORMANCE_END) == block
    assert docs.main(["performance", "--check", "--root", str(ROOT)]) == 0
    # every benchmark the page describes has a result file, and every result file is described
    described = set(re.findall(r"^\| `(bench_[a-z_0-9]+)` \|", page, flags=re.MULTILINE))
    assert described == {r["benchmark"] for r in records}


def test_benchmark_result_files_are_complete(tmp_path):
    (tmp_path / "bench_x.json").write_text('{"benchmark": "bench_x", "date": "2026-12-20"}')
    with pytest.raises(ValueError, match="bench_x.json: missing key.*command"):
        docs.read_benchmark_results(tmp_path)


def test_performance_table_marks_copied_figures():
    rec = {
        "benchmark": "bench_x",
        "command": "python benchmarks/bench_x.py",
        "date": "2026-12-16",
        "machine": {"nproc": 2, "cpu": "CPU", "load_start": 0.1, "load_end": 0.5},
        "source": "published, not rerun",
        "figures": [{"name": "wall", "value": 1.2345, "unit": "s"}, {"name": "rows", "value": 1234.0, "unit": ""}],
    }
    text = docs.performance_markdown([rec, {**rec, "benchmark": "bench_y", "source": "measured"}])
    assert "| `bench_x` | wall | 1.23 s | 2026-12-16 (published, not rerun) | 2 cores, CPU | 0.1-0.5 |" in text
    assert "| `bench_y` | rows | 1,234 | 2026-12-16 | 2 cores, CPU | 0.1-0.5 |" in text
    quiet = {**rec, "machine": {**rec["machine"], "load_start": 0.3, "load_end": 0.3}}
    assert "| 2 cores, CPU | 0.3 |" in docs.performance_markdown([quiet])
    assert "- `bench_x`: `python benchmarks/bench_x.py`" in text


def test_all_pages_leave_the_results_page_alone_without_a_run(tmp_path):
    """`python -m nonred.report.docs` in a checkout without results/ rewrites nothing and --check passes."""
    import shutil

    for item in ("README.md", "docs", "config", "benchmarks/results"):
        src = ROOT / item
        (shutil.copytree if src.is_dir() else shutil.copy2)(src, tmp_path / item)
    before = (tmp_path / "docs" / "results.md").read_text()
    assert docs.main(["--root", str(tmp_path)]) == 0
    assert (tmp_path / "docs" / "results.md").read_text() == before
    assert docs.main(["--check", "--root", str(tmp_path)]) == 0
    # an explicit `results` writes the page from the (absent) results: every section says "not run"
    assert docs.main(["results", "--root", str(tmp_path)]) == 0
    assert f"{docs.NOT_RUN} (`make study`)" in (tmp_path / "docs" / "results.md").read_text()
    assert (tmp_path / "docs" / "study_cost.csv").read_text() == (ROOT / "docs" / "study_cost.csv").read_text()


def test_readme_stays_short():
    assert len((ROOT / "README.md").read_text().splitlines()) < 200


def test_no_module_names_a_design_file_outside_the_repository():
    for path in (ROOT / "src").rglob("*.py"):
        assert "DESIGN.md" not in path.read_text(), path


def test_docs_links_resolve():
    """Every relative link of README.md and docs/*.md points to a file of the repository."""
    pages = [ROOT / "README.md", ROOT / "config" / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
    for page in pages:
        for target in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", page.read_text()):
            if "://" in target or target.startswith("mailto:"):
                continue
            assert (page.parent / target).exists(), f"{page.name}: broken link {target}"


# --- reproducibility -------------------------------------------------------------------------------------------------

_CALIBRATE = textwrap.dedent(
    """
    import hashlib, sys
    import numpy as np
    from nonred.io import write_dataset
    from nonred.calibrate.weighting import Weighting
    from nonred.instrument.layout import build_layout
    from nonred.calibrate.redcal.calibration import calibrate

    lay = build_layout(4, 14.6)
    freqs = np.linspace(140e6, 160e6, 4)
    rng = np.random.default_rng(5)
    gamma, tau = rng.normal(0, 0.2, lay.n_ant), rng.normal(0, 0.5e-9, lay.n_ant)
    g = np.exp(gamma[None] + 2j * np.pi * tau[None] * freqs[:, None])
    v = rng.normal(size=(freqs.size, lay.n_group)) + 1j * rng.normal(size=(freqs.size, lay.n_group))
    vg = v[:, lay.bl_group]
    vg = np.where(lay.bl_sign > 0, vg, np.conj(vg))
    vis = g[:, lay.ant1] * np.conj(g[:, lay.ant2]) * vg
    vis = vis * (1 + 0.02 * (rng.normal(size=vis.shape) + 1j * rng.normal(size=vis.shape)))
    ds = calibrate(vis, lay, weighting=Weighting.binary(sys.argv[2]), gain0=g, vis0=v, gain_ref=g, freqs=freqs)
    write_dataset(ds, sys.argv[1], config_hash="test")
    """
)


def _calibrate_in_subprocess(tmp_path: Path, name: str, cutoff: str) -> bytes:
    script = tmp_path / "calibrate_once.py"
    script.write_text(_CALIBRATE)
    out = tmp_path / name
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "PYTHONPATH": str(ROOT / "src")}
    subprocess.run([sys.executable, str(script), str(out), cutoff], check=True, env=env, cwd=tmp_path, timeout=300)
    return out.read_bytes()


@pytest.mark.parametrize("cutoff", ["none", "3"])
def test_calibration_is_byte_identical_across_processes(tmp_path, cutoff):
    """Same inputs, same machine, same build: two processes write the same cal file, byte for byte."""
    first = _calibrate_in_subprocess(tmp_path, "a.nc", cutoff)
    second = _calibrate_in_subprocess(tmp_path, "b.nc", cutoff)
    assert hashlib.sha256(first).hexdigest() == hashlib.sha256(second).hexdigest()


def test_compiled_kernels_repeat_exactly():
    """The fastmath kernels are deterministic: the same call twice gives the same bits."""
    from nonred.calibrate.redcal import _kernels, linsys
    from nonred.instrument.layout import build_layout

    lay = build_layout(4, 14.6)
    order = np.argsort(lay.bl_group, kind="stable")
    plan = linsys.BaselinePlan.build(lay.ant1[order], lay.ant2[order], lay.bl_group[order], lay.n_ant, lay.n_group)
    rng = np.random.default_rng(3)
    n = 3
    d = rng.normal(size=(n, plan.a.size)) + 1j * rng.normal(size=(n, plan.a.size))
    w = rng.uniform(0.2, 3.0, (n, plan.a.size))
    g = np.exp(0.1 * (rng.normal(size=(n, plan.n_ant)) + 1j * rng.normal(size=(n, plan.n_ant))))
    v = rng.normal(size=(n, plan.n_grp)) + 1j * rng.normal(size=(n, plan.n_grp))
    rows = np.arange(n)

    def once():
        out = np.zeros(n)
        _kernels.residual_power(d, w, g, v, rows, plan.gstart, plan.a, plan.b, out)
        return out

    first, second = once(), once()
    assert first.tobytes() == second.tobytes()
    assert np.all(first > 0)
