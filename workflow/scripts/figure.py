"""Figure rules: draw one figure (the paper's 1-12, the study's 13-15) from its input files."""

from nonred.report.plots.make import make_figure
from nonred.report.plots.style import save_figure
from nonred.workflow.rules import start

log, config_hash = start(snakemake)
inputs = {
    kind: [files] if isinstance(files, str) else list(files)
    for kind, files in ((k, snakemake.input[k]) for k in snakemake.params.input_kinds)
}
fig, caption = make_figure(
    snakemake.params.figure, inputs, cutoffs=snakemake.params.cutoffs, sep=snakemake.params.get("sep")
)
log.info("%s: %s", snakemake.params.figure, caption)
save_figure(fig, snakemake.output.pdf, snakemake.output.png, caption=f"{caption} [config_sha256 {config_hash}]")
