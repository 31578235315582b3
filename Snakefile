# nonred: Orosz et al. (2019) as a Snakemake workflow.
# `snakemake -c2` builds every table and figure; see README.md.
import os
from pathlib import Path

from snakemake.utils import min_version, validate

from nonred.names import AXIS_WILDCARDS, WEIGHTING_PATTERN, errors_pattern
from nonred.config import check_config, check_cutoffs

min_version("9.0")

# One BLAS thread per job: with -c2 two jobs already fill both cores, and
# oversubscribed OpenBLAS threads slowed lincal ten-fold on this machine.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")


configfile: "config/config.yaml"


report: "workflow/report/workflow.rst"


validate(config, "config/schema.yaml")

check_config(config)
check_cutoffs(config)

wildcard_constraints:
    array="[A-Za-z][A-Za-z0-9]*",
    beam="airy|gaussian|poly|uvbeam",
    errors=errors_pattern(config.get("error_sets") or None),
    seed="[0-9]+",
    cut=WEIGHTING_PATTERN,
    # {axes}, {calaxes}, {psaxes} and the wildcards named after an axis, from the registry nonred.axes.AXES
    **AXIS_WILDCARDS,


include: "workflow/rules/common.smk"
include: "workflow/rules/layout.smk"
include: "workflow/rules/tables.smk"
include: "workflow/rules/sky.smk"
include: "workflow/rules/simulate.smk"
include: "workflow/rules/calibrate.smk"
include: "workflow/rules/pspec.smk"
include: "workflow/rules/signal.smk"
include: "workflow/rules/metrics.smk"
include: "workflow/rules/figures.smk"
include: "workflow/rules/claims.smk"
include: "workflow/rules/study.smk"
include: "workflow/rules/paper.smk"
include: "workflow/rules/export.smk"
include: "workflow/rules/diffuse.smk"


rule all:
    default_target: True
    input:
        rules.tables.input,
        rules.figures.input,
        R("metrics/window.csv"),
        rules.claims.output,
        rules.captions.output,
