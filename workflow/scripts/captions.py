"""Rule `captions`: the report's figure captions (the paper's point and this run's numbers)."""

from pathlib import Path

import pandas as pd

from nonred.io import read_dataset, write_text
from nonred.report.captions import captions_from_files, figure_captions, table_caption
from nonred.workflow.rules import start

log, config_hash = start(snakemake)
inp = snakemake.input
vis = read_dataset(inp.vis[0], variables=())  # its attributes only
sky = str(vis.attrs.get("sky_label") or vis.attrs.get("sky_origin", ""))
tables = captions_from_files(dict(inp), seed=snakemake.params.seed, sky=sky)
captions = figure_captions(tables)
for path in snakemake.output.figures:
    write_text(captions[Path(path).stem] + f"\nconfig_sha256 ``{config_hash}``\n", path)
write_text(table_caption(pd.read_csv(inp.claims, keep_default_na=False, dtype={"holds": str})), snakemake.output.claims)
