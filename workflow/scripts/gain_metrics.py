"""Rule `gain_metrics`: rms and fine spectral structure of the gain errors (Figs. 3 and 10 as numbers)."""

import pandas as pd

from nonred.analyse.metrics import gain_metrics
from nonred.io import read_dataset, write_csv
from nonred.workflow.rules import start

log, config_hash = start(snakemake)
rows = []
for scenario, vis_path, cal_path in zip(
    snakemake.params.scenarios, snakemake.input.vis, snakemake.input.cal, strict=True
):
    values = gain_metrics(
        read_dataset(cal_path),
        read_dataset(vis_path, drop=("vis_obs", "vis_true")),
        delay_min=float(snakemake.params.delay_min),
    )
    rows.append({**scenario, **values})
table = pd.DataFrame(rows)
table["config_sha256"] = config_hash
log.info("\n%s", table.to_string())
write_csv(table, snakemake.output[0], float_format="%.6g", config_hash=config_hash)
