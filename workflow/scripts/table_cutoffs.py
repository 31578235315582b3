"""Rule `table_cutoffs`: Table 2 of the paper for the HERA core."""

from nonred.instrument.layout import layout_from_dataset
from nonred.io import read_dataset, write_csv, write_text
from nonred.report.tables import cutoff_table, cutoff_table_latex
from nonred.workflow.rules import start

log, config_hash = start(snakemake)
layout = layout_from_dataset(read_dataset(snakemake.input.layout))
table = cutoff_table(layout, snakemake.params.cutoffs)
log.info("\n%s", table.to_string())
table["config_sha256"] = config_hash
write_csv(table, snakemake.output.csv, float_format="%.6g", config_hash=config_hash)
write_text(f"% nonred Table 2; config_sha256 {config_hash}\n" + cutoff_table_latex(table), snakemake.output.tex)
