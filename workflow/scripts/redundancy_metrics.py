"""Rule `redundancy_metrics`: Fig. 2 as numbers (scatter of the shortest group per error type and level)."""

from nonred.analyse.metrics import scatter_table
from nonred.io import read_dataset, write_csv
from nonred.workflow.rules import start

log, config_hash = start(snakemake)
layout = read_dataset(snakemake.input.layout)
table = scatter_table(
    (read_dataset(p, drop=("vis_obs",)) for p in snakemake.input.vis),
    group=0,
    group_length=float(layout["group_length"].values[0]),
)
table["config_sha256"] = config_hash
log.info("\n%s", table.to_string())
write_csv(table, snakemake.output[0], float_format="%.6g", config_hash=config_hash)
