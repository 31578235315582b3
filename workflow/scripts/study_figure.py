"""Rule `study_figure`: figures 13-15 of the study (beyond the paper)."""

import pandas as pd

from nonred.plots import study as plots
from nonred.plots.style import save_figure
from nonred.workflow import start

log, config_hash = start(snakemake)
name = snakemake.params.figure
window = pd.read_csv(snakemake.input.window)
optimum = pd.read_csv(snakemake.input.optimum, keep_default_na=False)
draw = {
    "fig13_weighting_curves": lambda: plots.fig13_weighting_curves(window, sep=snakemake.params.sep),
    "fig14_optimum_vs_level": lambda: plots.fig14_optimum_vs_level(optimum, window),
    "fig15_optimum_fields_gains": lambda: plots.fig15_optimum_fields_gains(optimum, window),
}[name]
fig = draw()
save_figure(fig, snakemake.output.pdf, snakemake.output.png, caption=f"{name} [config_sha256 {config_hash}]")
