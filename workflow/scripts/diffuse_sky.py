"""Rule `diffuse_sky`: a HEALPix diffuse sky (statistical synchrotron or a user's FITS map) on the channels."""

from nonred.io import write_dataset
from nonred.settings import Band, DiffuseSky
from nonred.sky.diffuse import diffuse_sky
from nonred.workflow.rules import start

log, config_hash = start(snakemake)
p = snakemake.params
freqs = Band.from_params(p.band).freqs
sky = DiffuseSky.from_params(p.sky)
if sky.varies_with_seed != (p.seed is not None):
    raise ValueError(
        f"diffuse sky {sky.name!r}: its file is diffuse-{sky.name}_s<seed>.nc when drawn from the scenario's seed, "
        f"diffuse-{sky.name}.nc when fixed; asked for {snakemake.output[0]}"
    )
ds = diffuse_sky(sky, freqs, seed=p.seed)
ds.attrs["diffuse"] = snakemake.wildcards.diffuse
log.info(
    "diffuse %s: model %s, nside %d, %d pixels, mean %.1f K at %.1f MHz",
    snakemake.wildcards.diffuse,
    ds.attrs["model"],
    ds.attrs["nside"],
    ds.sizes["pixel"],
    float(ds["temperature_k"].isel(freq=freqs.size // 2).mean()),
    freqs[freqs.size // 2] / 1e6,
)
write_dataset(ds, snakemake.output[0], config_hash=config_hash)
