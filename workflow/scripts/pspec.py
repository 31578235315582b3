"""Rule `pspec`: cylindrical delay power spectrum of the calibrated visibilities (nonred.workflow.pipeline.pspec_of)."""

from nonred.instrument.layout import layout_from_dataset
from nonred.io import read_dataset, write_dataset
from nonred.workflow.jobs import scenario_attrs
from nonred.workflow.pipeline import pspec_of, read_vis_for
from nonred.workflow.rules import start

log, config_hash = start(snakemake)
p, wc = snakemake.params, snakemake.wildcards
layout = layout_from_dataset(read_dataset(snakemake.input.layout))
vis = read_vis_for(snakemake.input.vis, "pspec")
cal = read_dataset(snakemake.input.cal)
ps = pspec_of(
    vis,
    cal,
    layout,
    beam=wc.beam,
    aperture=float(p.aperture),
    taper=p.pspec["taper"],
    cosmology=p.pspec["cosmology"],
    delay_filter=p.post["filter"],
)
ps.attrs.update(**scenario_attrs(wc, p.axes))
log.info("%d k_perp bins x %d k_par bins; Omega_pp %.4g sr", ps.sizes["kperp"], ps.sizes["kpar"], ps.attrs["Omega_pp"])
write_dataset(ps, snakemake.output[0], config_hash=config_hash)
