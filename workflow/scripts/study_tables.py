"""Rule `study_tables`: results/study/window.csv (one row per scenario and slice) and optimum.csv/.md."""

import pandas as pd

from nonred.io import write_csv, write_text
from nonred.study import optimum_markdown, optimum_table
from nonred.workflow import start

log, config_hash = start(snakemake)
rows = pd.concat([pd.read_csv(path) for path in snakemake.input.rows], ignore_index=True)
rows["vis_stem"] = [
    path.rsplit("/", 1)[-1].removesuffix(".csv") for path in snakemake.input.rows for _ in range(len(pd.read_csv(path)))
]
plan = pd.DataFrame(snakemake.params.plan)[["slice", "vis_stem", "weighting", "stem"]]
window = plan.merge(rows.drop(columns=["config_sha256"]), on=["vis_stem", "weighting"], how="left", validate="m:1")
missing = window["f_clean_1"].isna() & window["n_window"].isna()
if missing.any():
    raise ValueError(
        f"study rows missing for {missing.sum()} planned scenarios, e.g. {window.loc[missing, 'stem'].iloc[0]}"
    )
first = [
    "slice",
    "array",
    "beam",
    "errors",
    "seed",
    "weighting",
    "noise",
    "field",
    "gains",
    "n_window",
    "f_clean_1",
    "f_clean_0.1",
    "f_clean_lowk_1",
]
window = window[first + [c for c in window.columns if c not in first]]
window["config_sha256"] = config_hash
optimum = optimum_table(window)
optimum["config_sha256"] = config_hash
log.info("%d study rows, %d optimum rows", len(window), len(optimum))
write_csv(window, snakemake.output.window, float_format="%.6g", config_hash=config_hash)
write_csv(optimum, snakemake.output.optimum, float_format="%.6g", config_hash=config_hash)
write_text(optimum_markdown(optimum) + f"\nconfig_sha256 {config_hash}\n", snakemake.output.markdown)
