"""Rule `paper_numbers`: LaTeX macros with the results quoted by paper/ms.tex."""

import pandas as pd

from nonred.io import read_dataset

from nonred.io import write_text
from nonred.report import paper_macros
from nonred.workflow import start

log, config_hash = start(snakemake)
window = pd.read_csv(snakemake.input.window)
cutoffs = pd.read_csv(snakemake.input.cutoffs, dtype={"cutoff": str})
origin = str(read_dataset(snakemake.input.catalog).attrs.get("origin", ""))
text = paper_macros(window, cutoffs, seed=int(snakemake.params.seed), sky_origin=origin)
write_text(f"% config_sha256 {config_hash}\n" + text, snakemake.output[0])
