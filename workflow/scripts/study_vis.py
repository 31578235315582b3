"""Rule `study_vis`: every study task of one vis file (weighting, smoothing, filter), down to its window metrics."""

import pandas as pd

from nonred.io import read_dataset, write_csv
from nonred.layout import layout_from_dataset
from nonred.pipeline import study_rows
from nonred.workflow import scenario_attrs, start

log, config_hash = start(snakemake)
p, wc = snakemake.params, snakemake.wildcards
layout = layout_from_dataset(read_dataset(snakemake.input.layout))
vis = read_dataset(snakemake.input.vis)
signal = read_dataset(snakemake.input.signal)
rows = study_rows(
    vis,
    layout,
    signal,
    p.tasks,
    beam=wc.beam,
    aperture=float(p.aperture),
    calibration=p.calibration,
    pspec=p.pspec,
    metrics=p.metrics,
    smoothing=p.smoothing,
    filters=p.filters,
    log=log,
)
attrs = scenario_attrs(wc, p.axes)
table = pd.DataFrame([{**attrs, **row} for row in rows])
table["config_sha256"] = config_hash
write_csv(table, snakemake.output[0], float_format="%.6g", config_hash=config_hash)
