"""Rule `sky`: the point-source catalogue (synthetic default or a GLEAM file)."""

import numpy as np

from nonred.io import write_dataset
from nonred.sky.catalog import sky_label
from nonred.sky.readers import read_catalog
from nonred.sky.synthetic import synthetic_catalog
from nonred.workflow.rules import start

log, config_hash = start(snakemake)
sky = snakemake.params.sky
if sky["source"] == "file":
    catalog = read_catalog(sky["path"], min_flux=float(sky["min_flux"]), bad_flux=sky.get("bad_flux", "error"))
else:
    seed = int(sky.get("synthetic_seed", 0))
    catalog = synthetic_catalog(rng=np.random.default_rng(seed), min_flux=float(sky["min_flux"]), seed_label=seed)
log.info("sky: %s", sky_label(catalog))
log.info("provenance: %s", catalog.attrs.get("origin"))
write_dataset(catalog, snakemake.output[0], config_hash=config_hash)
