"""Rule `study_vis`: every study weighting of one vis file, down to its window metrics."""

import pandas as pd

from nonred.io import read_dataset, write_csv
from nonred.layout import layout_from_dataset
from nonred.metrics import window_metrics
from nonred.names import weighting_kind
from nonred.pipeline import calibrate_vis, pspec_of
from nonred.workflow import scenario_attrs, start

log, config_hash = start(snakemake)
p, wc = snakemake.params, snakemake.wildcards
layout = layout_from_dataset(read_dataset(snakemake.input.layout))
vis = read_dataset(snakemake.input.vis)
signal = read_dataset(snakemake.input.signal)
rows = []
for weighting in p.weightings:
    cal = calibrate_vis(
        vis,
        layout,
        weighting,
        tol=float(p.calibration["tol"]),
        max_iter=int(p.calibration["max_iter"]),
        vis_file=snakemake.input.vis,
    )
    ps = pspec_of(
        vis,
        cal,
        layout,
        beam=wc.beam,
        aperture=float(p.aperture),
        taper=p.pspec["taper"],
        cosmology=p.pspec["cosmology"],
    )
    values = window_metrics(ps, signal, lowk_kperp=p.metrics["lowk_kperp"], lowk_kpar=p.metrics["lowk_kpar"])
    rows.append(
        {
            **scenario_attrs(wc, p.axes),
            "weighting": weighting,
            "weighting_kind": weighting_kind(weighting),
            **values,
            "n_iter_max": int(cal["n_iter"].max()),
            "converged": int(cal["converged"].all()),
            "noise_power": float(ps.attrs.get("noise_power", 0.0)),
        }
    )
    log.info("%s: %s", weighting, values)
table = pd.DataFrame(rows)
table["config_sha256"] = config_hash
write_csv(table, snakemake.output[0], float_format="%.6g", config_hash=config_hash)
