"""Rule `study_vis`: every study task of one snapshot scenario (weighting, smoothing, filter), to its window metrics.

The snapshot is simulated in memory, exactly as rule `simulate` would write it
(nonred.workflow.jobs.snapshot_simulator);
no vis file is written or read (`snakemake results/vis/<name>.nc` still writes one on request).
"""

import pandas as pd

from nonred.instrument.noise import noise_rng
from nonred.io import read_dataset, write_csv
from nonred.workflow.jobs import scenario_attrs, snapshot_simulator, study_settings
from nonred.workflow.pipeline import study_rows
from nonred.workflow.rules import start

log, config_hash = start(snakemake)
p, wc = snakemake.params, snakemake.wildcards
layout, simulate = snapshot_simulator(snakemake, log)
vis = simulate(field=p.axes["field"], rng=noise_rng(int(wc.seed)) if p.axes["noise"] else None)
signal = read_dataset(snakemake.input.signal)
rows = study_rows(vis, layout, signal, p.study["tasks"], beam=wc.beam, log=log, **study_settings(p.study))
attrs = scenario_attrs(wc, p.axes)
table = pd.DataFrame([{**attrs, **row} for row in rows])
table["config_sha256"] = config_hash
write_csv(table, snakemake.output[0], float_format="%.6g", config_hash=config_hash)
