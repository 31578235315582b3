"""Rule `pspec`: cylindrical delay power spectrum of the calibrated visibilities.

With thermal noise, the gains come from calibrating the noisy data, but the
spectrum is formed from the noise-free ``vis_obs`` (``g g* vis_true``)
calibrated with them: it shows the foreground bias the noisy calibration
leaves, which does not average down with integration time. The expected
power of the noise itself is recorded as the attribute ``noise_power``.
"""

import numpy as np

from nonred.beams import omega_pp
from nonred.io import read_dataset, write_dataset
from nonred.layout import layout_from_dataset
from nonred.pspec import cylindrical_power, noise_power
from nonred.redcal import calibrated_visibilities
from nonred.simulate import apply_gains
from nonred.workflow import scenario_attrs, start

log, config_hash = start(snakemake)
p, wc = snakemake.params, snakemake.wildcards
layout = layout_from_dataset(read_dataset(snakemake.input.layout))
vis = read_dataset(snakemake.input.vis)
cal = read_dataset(snakemake.input.cal)
freqs = vis["freq"].values
std = float(vis.attrs.get("noise_std", 0.0))
gain = cal["gain"].values
observed = vis["vis_obs"].values
if std > 0:
    observed = apply_gains(vis["vis_true"].values, vis["gain_true"].values, layout.ant1, layout.ant2)
calibrated = calibrated_visibilities(observed, gain, layout.ant1, layout.ant2)
# Omega_pp of the nominal beam at the band centre (the normalisation of Eq. 14)
nu0 = float(np.mean(freqs))
opp = float(omega_pp(wc.beam, np.array([nu0]), aperture=float(p.aperture))[0])
ps = cylindrical_power(calibrated, freqs, layout.bl_length, omega_pp=opp, taper=p.pspec["taper"],
                       cosmology=p.pspec["cosmology"])
ps.attrs.update(**scenario_attrs(wc, p.axes), sky_origin=vis.attrs.get("sky_origin", ""),
                sky_label=vis.attrs.get("sky_label", ""))
if std > 0:
    # calibrated noise: N / |g_i g_j| per baseline and channel, averaged in power over baselines
    amp = np.abs(gain[:, layout.ant1] * gain[:, layout.ant2])
    std_cal = std * np.sqrt(np.mean(amp**-2.0, axis=1))
    ps.attrs.update(noise_std=std, noise_power=noise_power(std_cal, freqs=freqs, omega_pp=opp,
                                                           taper=p.pspec["taper"], cosmology=p.pspec["cosmology"]),
                    noise_power_units="mK^2 (Mpc/h)^3",
                    noise_note="power formed from noise-free vis_obs calibrated with the noisy-data gains")
log.info("%d k_perp bins x %d k_par bins; Omega_pp %.4g sr", ps.sizes["kperp"], ps.sizes["kpar"], opp)
write_dataset(ps, snakemake.output[0], config_hash=config_hash)
