"""Rule `eor_signal`: the 21 cm power spectrum (committed 21cmFAST table, or a fresh run)."""

from nonred.analyse.signal import read_signal_table, run_21cmfast, signal_dataset
from nonred.io import write_dataset
from nonred.workflow.rules import start

log, config_hash = start(snakemake)
s = snakemake.params.signal
if s["source"] == "table":
    ds = read_signal_table(s["path"])
else:
    keys = ("redshift", "box_len", "hii_dim", "seed", "zeta", "r_mfp", "tvir")
    run = run_21cmfast(**{k: s[k] for k in keys if k in s})
    skip = ("k", "delta2", "n_modes", "runtime_s", "box")
    ds = signal_dataset(
        run["k"], run["delta2"], attrs={k: v for k, v in run.items() if k not in skip}, n_modes=run["n_modes"]
    )
log.info("%d k values, %s", ds.sizes["k"], ds.attrs)
write_dataset(ds, snakemake.output[0], config_hash=config_hash)
