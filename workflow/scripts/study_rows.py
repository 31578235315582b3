"""Rule `study_rows`: every study task of one scenario (weighting, smoothing, filter), to its window metrics.

A scenario is a single snapshot at its field or a time track (`_track-{name}`): a snapshot is a track of one
(nonred.workflow.study_rows.study_rows). The snapshots are simulated in memory, each exactly as rule `simulate`
would write it (nonred.workflow.simulation.snapshot_simulator at the snapshot's field, the noise of integration
nonred.study.tracks.track_integration_s from nonred.study.tracks.snapshot_noise_rng on a track, the noise level's
from nonred.instrument.noise.noise_rng on a snapshot, which is snapshot 0's); no vis file is written or read
(`snakemake results/vis/<name>.nc` still writes one on request).
"""

import numpy as np
import pandas as pd

from nonred.io import read_dataset, write_csv
from nonred.settings import Track
from nonred.study.tracks import snapshot_noise_rng, track_integration_s
from nonred.workflow.jobs import scenario_attrs
from nonred.workflow.rules import start
from nonred.workflow.simulation import snapshot_simulator
from nonred.workflow.study_rows import study_rows, study_settings

log, config_hash = start(snakemake)
p, wc = snakemake.params, snakemake.wildcards
seed = int(wc.seed)
track = Track.from_params(p.axes.get("track"))
noise = p.axes["noise"]
if track is None:  # a single snapshot: a track of one, at the field, with the noise level's integration
    fields, times, integration = [p.axes["field"]], np.zeros(1), None
else:
    fields, times = track.fields, track.times_s
    integration = track_integration_s(track.step_min, noise["integration_s"]) if noise else None
    log.info(
        "track %s: %d snapshots at LST %s h; noise integration per snapshot %s s",
        track.name,
        len(fields),
        ", ".join(f"{h:g}" for h in track.lsts),
        "none" if integration is None else f"{integration:g}",
    )
layout, simulate = snapshot_simulator(snakemake, log)
signal = read_dataset(snakemake.input.signal)


def snapshot(k):
    """Snapshot ``k`` of the scenario, simulated in memory (the same each call)."""
    return simulate(
        field=fields[k], noise_integration_s=integration, rng=snapshot_noise_rng(seed, k) if noise else None
    )


rows = study_rows(snapshot, times, layout, signal, p.study["tasks"], beam=wc.beam, log=log, **study_settings(p.study))
attrs = scenario_attrs(wc, p.axes)
if track is None:  # a snapshot's rows are as before tracks existed
    table = pd.DataFrame([{**attrs, **{k: v for k, v in row.items() if k != "n_snapshots"}} for row in rows])
else:
    table = pd.DataFrame([{**attrs, **row, "snapshot_integration_s": integration or 0.0} for row in rows])
table["config_sha256"] = config_hash
write_csv(table, snakemake.output[0], float_format="%.6g", config_hash=config_hash)
