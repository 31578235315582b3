"""Rule `calibrate`: redundant calibration of one scenario with one weighting."""

from pathlib import Path


from nonred.io import read_dataset, write_dataset
from nonred.layout import layout_from_dataset
from nonred.redcal import calibrate
from nonred.weighting import solve_weights
from nonred.workflow import scenario_attrs, start

log, config_hash = start(snakemake)
p, wc = snakemake.params, snakemake.wildcards
layout = layout_from_dataset(read_dataset(snakemake.input.layout))
vis = read_dataset(snakemake.input.vis)
cutoff, weights = solve_weights(layout, wc.cut, noise_std=float(vis.attrs.get("noise_std", 0.0)))
cal = calibrate(
    vis["vis_obs"].values,
    layout,
    cutoff=cutoff,
    weights=weights,
    gain0=vis["gain_true"].values,
    vis0=vis["vis_redundant"].values,
    gain_ref=vis["gain_true"].values,
    tol=float(p.calibration["tol"]),
    max_iter=int(p.calibration["max_iter"]),
)
cal = cal.assign_coords(freq=vis["freq"])
cal["bl_weight"] = ("bl", weights, {"units": "Jy-2" if vis.attrs.get("noise_std", 0.0) else "1",
                                    "long_name": "baseline weight of the gain solve"})
if "gain_structure" in vis and not int(vis.attrs.get("gain_structure_tracked", 0)):
    # the calibration solves only for the smooth part: the structure stays in the calibrated data
    cal["gain"] = cal["gain"] / vis["gain_structure"].transpose("freq", "ant").values
    cal["gain"].attrs.update(units="1", long_name="gain solution (smooth part), degeneracies fixed to gain_ref")
cal.attrs.update(**scenario_attrs(wc, p.axes), vis_file=Path(snakemake.input.vis).name,
                 sky_origin=vis.attrs.get("sky_origin", ""), sky_label=vis.attrs.get("sky_label", ""))
log.info("%d baselines / %d groups used; iterations max %d; converged %d of %d channels",
         cal.attrs["n_bl_used"], cal.attrs["n_group_used"], int(cal["n_iter"].max()),
         int(cal["converged"].sum()), cal.sizes["freq"])
write_dataset(cal, snakemake.output[0], config_hash=config_hash)
