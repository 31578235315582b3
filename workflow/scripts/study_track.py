"""Rule `study_track`: a time track's study tasks, to their window metrics (nonred.workflow.pipeline.track_rows).

The snapshots are simulated in memory (nonred.workflow.pipeline.simulate_snapshot at each snapshot's field, noise of
integration nonred.study.tracks.track_integration_s
from nonred.study.tracks.snapshot_noise_rng); no vis file is written.
"""

import numpy as np
import pandas as pd

from nonred.io import read_dataset, write_csv
from nonred.study.tracks import snapshot_noise_rng, track_integration_s
from nonred.workflow.jobs import scenario_attrs, snapshot_simulator
from nonred.workflow.pipeline import track_rows
from nonred.workflow.rules import start

log, config_hash = start(snakemake)
p, wc = snakemake.params, snakemake.wildcards
seed = int(wc.seed)
track = p.axes["track"]
layout, simulate = snapshot_simulator(snakemake, log)
signal = read_dataset(snakemake.input.signal)
noise = p.axes["noise"]
integration = track_integration_s(track["step_min"], noise["integration_s"]) if noise else None
log.info(
    "track %s: %d snapshots at LST %s h; noise integration per snapshot %s s",
    track["name"],
    len(track["fields"]),
    ", ".join(f"{h:g}" for h in track["lst_h"]),
    "none" if integration is None else f"{integration:g}",
)


def snapshot(k):
    """Snapshot ``k`` of the track, simulated in memory (the same each call)."""
    return simulate(
        field=track["fields"][k],
        noise_integration_s=integration,
        rng=snapshot_noise_rng(seed, k) if noise else None,
    )


rows = track_rows(
    snapshot,
    np.asarray(track["times_s"]),
    layout,
    signal,
    p.tasks,
    beam=wc.beam,
    aperture=float(p.aperture),
    calibration=p.calibration,
    pspec=p.pspec,
    metrics=p.metrics,
    smoothing=p.smoothing,
    filters=p.filters,
    log=log,
)
attrs = scenario_attrs(wc, p.axes)
table = pd.DataFrame([{**attrs, **row, "snapshot_integration_s": integration or 0.0} for row in rows])
table["config_sha256"] = config_hash
write_csv(table, snakemake.output[0], float_format="%.6g", config_hash=config_hash)
