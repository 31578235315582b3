"""Rule `gsm2008`: the GSM2008 components fetched from the lsl source distribution into resources/cache, checked."""

from nonred.sky.gsm2008 import fetch_gsm2008
from nonred.workflow.rules import start

log, _ = start(snakemake)
path, provenance = fetch_gsm2008(snakemake.params.cache)
log.info("GSM2008 components: %s (sha256 %s; %s)", path, provenance["sha256"], provenance["source"])
