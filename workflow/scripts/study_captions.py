"""Rule `study_captions`: report captions of the study's figures (13-19) with this run's optima and answer."""

from pathlib import Path

import pandas as pd

from nonred.io import write_text
from nonred.report.captions import study_captions
from nonred.workflow.rules import start

log, config_hash = start(snakemake)
captions = study_captions(
    pd.read_csv(snakemake.input.optimum, keep_default_na=False),
    answer=pd.read_csv(snakemake.input.answer, keep_default_na=False),
)
for path in snakemake.output:
    write_text(captions[Path(path).stem] + f"\nconfig_sha256 ``{config_hash}``\n", path)
