"""Rule `claims`: every testable claim of the paper, checked on this run's results."""

import pandas as pd

from nonred.io import write_csv, write_text
from nonred.report.claims import claims_markdown, claims_table, evaluate_claims
from nonred.workflow.rules import start

log, config_hash = start(snakemake)
inp = snakemake.input
claims = evaluate_claims(
    cutoffs=pd.read_csv(inp.cutoffs, keep_default_na=False),
    window=pd.read_csv(inp.window),
    scatter=pd.read_csv(inp.scatter),
    gains=pd.read_csv(inp.gains),
    config={"claims": snakemake.params.claims, "calibration": {"cutoffs": snakemake.params.cutoffs}},
)
table = claims_table(claims)
table["config_sha256"] = config_hash
log.info("\n%s", table.to_string())
write_csv(table, snakemake.output.csv, config_hash=config_hash)
write_text(claims_markdown(table) + f"\nconfig_sha256 {config_hash}\n", snakemake.output.md)
