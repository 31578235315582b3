"""Rule `study_tables`: results/study/window.csv (one row per scenario and slice), optimum.csv/.md, answer.csv/.md."""

from pathlib import Path

import pandas as pd

from nonred.io import write_csv, write_text
from nonred.study.answer import answer_markdown, answer_table, table_metrics
from nonred.study.plan import optimum_markdown, optimum_table, study_window
from nonred.workflow.rules import start

log, config_hash = start(snakemake)
rows = {Path(path).name.removesuffix(".csv"): pd.read_csv(path) for path in snakemake.input.rows}
window = study_window(pd.DataFrame(snakemake.params.plan), rows)
window["config_sha256"] = config_hash
optimum = optimum_table(window)
optimum["config_sha256"] = config_hash
log.info("%d study rows, %d optimum rows", len(window), len(optimum))
write_csv(window, snakemake.output.window, float_format="%.6g", config_hash=config_hash)
write_csv(optimum, snakemake.output.optimum, float_format="%.6g", config_hash=config_hash)
write_text(optimum_markdown(optimum) + f"\nconfig_sha256 {config_hash}\n", snakemake.output.markdown)
answer = answer_table(window, metrics=table_metrics(window))
log.info("answer: %d rows (slice hera)", len(answer))
answer["config_sha256"] = config_hash
write_csv(answer, snakemake.output.answer, float_format="%.6g", config_hash=config_hash)
write_text(answer_markdown(answer) + f"\nconfig_sha256 {config_hash}\n", snakemake.output.answer_markdown)
