"""Rule `layout`: build an array's nominal layout and redundant groups."""

from nonred.instrument.layout import build_layout, hex_sectors, layout_to_dataset
from nonred.io import write_dataset
from nonred.workflow.rules import start

log, config_hash = start(snakemake)
spec = snakemake.params.spec
split = bool(spec.get("split", True))
layout = build_layout(int(spec["hex_num"]), float(spec["sep"]), split=split)
ds = layout_to_dataset(layout, sector=hex_sectors(int(spec["hex_num"]), split=split))
ds.attrs.update(array=snakemake.wildcards.array, hex_num=int(spec["hex_num"]), split=int(split))
log.info("%d antennas, %d baselines, %d unique", layout.n_ant, layout.n_bl, layout.n_group)
write_dataset(ds, snakemake.output[0], config_hash=config_hash)
