"""Rule `table_errors`: Table 1 of the paper (the configured error levels)."""

from nonred.io import write_text
from nonred.report.tables import errors_table_latex
from nonred.workflow.rules import start

log, config_hash = start(snakemake)
write_text(
    f"% nonred Table 1; config_sha256 {config_hash}\n" + errors_table_latex(snakemake.params.levels),
    snakemake.output.tex,
)
