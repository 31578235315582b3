"""Rule `calibrate`: redundant calibration of one scenario with one cutoff."""

from nonred.config import parse_cut
from nonred.io import read_dataset, write_dataset
from nonred.layout import layout_from_dataset
from nonred.redcal import calibrate
from nonred.workflow import start

log, config_hash = start(snakemake)
p, wc = snakemake.params, snakemake.wildcards
layout = layout_from_dataset(read_dataset(snakemake.input.layout))
vis = read_dataset(snakemake.input.vis)
cal = calibrate(
    vis["vis_obs"].values,
    layout,
    cutoff=parse_cut(wc.cut),
    gain0=vis["gain_true"].values,
    vis0=vis["vis_redundant"].values,
    gain_ref=vis["gain_true"].values,
    tol=float(p.calibration["tol"]),
    max_iter=int(p.calibration["max_iter"]),
)
cal = cal.assign_coords(freq=vis["freq"])
cal.attrs.update(array=wc.array, beam=wc.beam, errors=wc.errors, seed=int(wc.seed), cut=wc.cut,
                 sky_origin=vis.attrs.get("sky_origin", ""))
log.info("%d baselines / %d groups used; iterations max %d; converged %d of %d channels",
         cal.attrs["n_bl_used"], cal.attrs["n_group_used"], int(cal["n_iter"].max()),
         int(cal["converged"].sum()), cal.sizes["freq"])
write_dataset(cal, snakemake.output[0], config_hash=config_hash)
