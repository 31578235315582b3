"""Rule `diffuse_captions`: report captions of the diffuse-sky figures (fig06d, fig11d)."""

from pathlib import Path

import pandas as pd

from nonred.io import write_text
from nonred.report.captions import diffuse_captions
from nonred.workflow.rules import start

log, config_hash = start(snakemake)
captions = diffuse_captions(pd.read_csv(snakemake.input.window), seed=snakemake.params.seed)
for path in snakemake.output:
    write_text(captions[Path(path).stem] + f"\nconfig_sha256 ``{config_hash}``\n", path)
