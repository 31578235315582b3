"""Rule `smooth`: one calibration's gain solutions smoothed over frequency (nonred.workflow.smoothing.smooth_cal)."""

from nonred.io import read_dataset, write_dataset
from nonred.settings import Band, Smoother
from nonred.workflow.rules import start
from nonred.workflow.smoothing import smooth_cal

log, config_hash = start(snakemake)
cal = read_dataset(snakemake.input.cal)
Band.from_params(snakemake.params.band).check_grid(cal["freq"].values, what=f"cal file {snakemake.input.cal}")
smoothed = smooth_cal(cal, Smoother.from_params(snakemake.params.smoother))
smoothed.attrs.update(smoothing=snakemake.wildcards.smoothing)
log.info(
    "smoother %s: %d DPSS modes; removed delays %.3g to %.3g ns",
    smoothed.attrs["smoothing"],
    smoothed.attrs["smooth_n_modes"],
    1e9 * float(smoothed["smooth_delay_s"].min()),
    1e9 * float(smoothed["smooth_delay_s"].max()),
)
write_dataset(smoothed, snakemake.output[0], config_hash=config_hash)
