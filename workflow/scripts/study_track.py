"""Rule `study_track`: a time track's study tasks, to their window metrics (nonred.workflow.pipeline.track_rows).

The snapshots are simulated in memory (nonred.workflow.pipeline.simulate_snapshot at each snapshot's field, noise of
integration nonred.study.tracks.track_integration_s
from nonred.study.tracks.snapshot_noise_rng); no vis file is written.
"""

import pandas as pd

from nonred.io import read_dataset, write_csv
from nonred.settings import Track
from nonred.study.tracks import snapshot_noise_rng, track_integration_s
from nonred.workflow.jobs import scenario_attrs, snapshot_simulator, study_settings
from nonred.workflow.pipeline import track_rows
from nonred.workflow.rules import start

log, config_hash = start(snakemake)
p, wc = snakemake.params, snakemake.wildcards
seed = int(wc.seed)
track = Track.from_params(p.axes["track"])
fields = track.fields
layout, simulate = snapshot_simulator(snakemake, log)
signal = read_dataset(snakemake.input.signal)
noise = p.axes["noise"]
integration = track_integration_s(track.step_min, noise["integration_s"]) if noise else None
log.info(
    "track %s: %d snapshots at LST %s h; noise integration per snapshot %s s",
    track.name,
    len(fields),
    ", ".join(f"{h:g}" for h in track.lsts),
    "none" if integration is None else f"{integration:g}",
)


def snapshot(k):
    """Snapshot ``k`` of the track, simulated in memory (the same each call)."""
    return simulate(
        field=fields[k],
        noise_integration_s=integration,
        rng=snapshot_noise_rng(seed, k) if noise else None,
    )


rows = track_rows(
    snapshot, track.times_s, layout, signal, p.study["tasks"], beam=wc.beam, log=log, **study_settings(p.study)
)
attrs = scenario_attrs(wc, p.axes)
table = pd.DataFrame([{**attrs, **row, "snapshot_integration_s": integration or 0.0} for row in rows])
table["config_sha256"] = config_hash
write_csv(table, snakemake.output[0], float_format="%.6g", config_hash=config_hash)
