"""Rule `metrics`: window.csv, the clean fraction of the EoR window per scenario."""

from nonred.analyse.metrics import metrics_table, window_metrics
from nonred.io import read_dataset, write_csv
from nonred.workflow.rules import start

log, config_hash = start(snakemake)
m = snakemake.params.metrics
signal = read_dataset(snakemake.input.signal)
rows = []
for scenario, path in zip(snakemake.params.scenarios, snakemake.input.pspec, strict=True):
    values = window_metrics(read_dataset(path), signal, lowk_kperp=m["lowk_kperp"], lowk_kpar=m["lowk_kpar"])
    rows.append({**scenario, **values})
table = metrics_table(rows)
table["config_sha256"] = config_hash
log.info("\n%s", table.to_string())
write_csv(table, snakemake.output[0], float_format="%.6g", config_hash=config_hash)
