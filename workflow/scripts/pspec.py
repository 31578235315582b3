"""Rule `pspec`: cylindrical delay power spectrum of the calibrated visibilities (nonred.workflow.power.pspec_of)."""

from nonred.instrument.layout import layout_from_dataset
from nonred.io import read_dataset, write_dataset
from nonred.settings import Band, DelayFilter, PowerSpectrum
from nonred.workflow.jobs import read_vis_for, scenario_attrs
from nonred.workflow.power import pspec_of
from nonred.workflow.rules import start

log, config_hash = start(snakemake)
p, wc = snakemake.params, snakemake.wildcards
layout = layout_from_dataset(read_dataset(snakemake.input.layout))
band = Band.from_params(p.band)
vis = read_vis_for(snakemake.input.vis, "pspec", band=band)
cal = read_dataset(snakemake.input.cal)
band.check_grid(cal["freq"].values, what=f"cal file {snakemake.input.cal}")
pspec = PowerSpectrum.from_params(p.pspec)
ps = pspec_of(
    vis,
    cal,
    layout,
    beam=wc.beam,
    aperture=float(p.aperture),
    taper=pspec.taper,
    cosmology=pspec.cosmology,
    delay_filter=DelayFilter.from_params(p.post["filter"]),
)
ps.attrs.update(**scenario_attrs(wc, p.axes))
log.info("%d k_perp bins x %d k_par bins; Omega_pp %.4g sr", ps.sizes["kperp"], ps.sizes["kpar"], ps.attrs["Omega_pp"])
write_dataset(ps, snakemake.output[0], config_hash=config_hash)
