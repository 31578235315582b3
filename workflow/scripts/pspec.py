"""Rule `pspec`: cylindrical delay power spectrum of the calibrated visibilities."""

import numpy as np

from nonred.beams import omega_pp
from nonred.io import read_dataset, write_dataset
from nonred.layout import layout_from_dataset
from nonred.pspec import cylindrical_power
from nonred.redcal import calibrated_visibilities
from nonred.workflow import start

log, config_hash = start(snakemake)
p, wc = snakemake.params, snakemake.wildcards
layout = layout_from_dataset(read_dataset(snakemake.input.layout))
vis = read_dataset(snakemake.input.vis)
cal = read_dataset(snakemake.input.cal)
freqs = vis["freq"].values
calibrated = calibrated_visibilities(vis["vis_obs"].values, cal["gain"].values, layout.ant1, layout.ant2)
# Omega_pp of the nominal beam at the band centre (the normalisation of Eq. 14)
nu0 = float(np.mean(freqs))
opp = float(omega_pp(wc.beam, np.array([nu0]), aperture=float(p.aperture))[0])
ps = cylindrical_power(calibrated, freqs, layout.bl_length, omega_pp=opp, taper=p.pspec["taper"],
                       cosmology=p.pspec["cosmology"])
ps.attrs.update(array=wc.array, beam=wc.beam, errors=wc.errors, seed=int(wc.seed), cut=wc.cut,
                sky_origin=vis.attrs.get("sky_origin", ""))
log.info("%d k_perp bins x %d k_par bins; Omega_pp %.4g sr", ps.sizes["kperp"], ps.sizes["kpar"], opp)
write_dataset(ps, snakemake.output[0], config_hash=config_hash)
