"""Rule `simulate`: non-redundant antennas, gains and visibilities of one scenario."""

import numpy as np

from nonred.antennas import draw_antennas, draw_gains, parse_errors
from nonred.io import read_dataset, write_dataset
from nonred.layout import layout_from_dataset
from nonred.simulate import simulate_scenario
from nonred.sky import field_sources
from nonred.workflow import start

log, config_hash = start(snakemake)
p, wc = snakemake.params, snakemake.wildcards
freqs = np.linspace(float(p.frequency["start"]), float(p.frequency["stop"]), int(p.frequency["n_chan"]))
layout = layout_from_dataset(read_dataset(snakemake.input.layout))
catalog = read_dataset(snakemake.input.catalog)
lmn, flux, names = field_sources(catalog, freqs=freqs, ra0_deg=p.field["ra0_deg"], lat_deg=p.field["lat_deg"])
log.info("%d of %d sources above the horizon", lmn.shape[0], catalog.sizes["source"])
antennas = draw_antennas(
    layout.n_ant,
    sigmas=parse_errors(wc.errors, p.levels),
    seed=int(wc.seed),
    nominal_aperture=float(p.beam["aperture"]),
    ref_freq=float(p.beam["ref_freq"]),
)
gains = draw_gains(freqs, layout.n_ant, seed=int(wc.seed), amp_sigma=p.gains["amp_sigma"],
                   delay_sigma=p.gains["delay_sigma"])
ds = simulate_scenario(layout, freqs=freqs, lmn=lmn, flux=flux, beam=wc.beam, antennas=antennas, gains=gains,
                       nominal_aperture=float(p.beam["aperture"]), baseline_beam=p.beam.get("baseline", "sqrt_power"))
ds.attrs.update(array=wc.array, beam=wc.beam, errors=wc.errors, seed=int(wc.seed),
                sky_origin=str(catalog.attrs.get("origin", "")))
write_dataset(ds, snakemake.output[0], config_hash=config_hash)
