"""Rule `export_vis`: one vis file as uvh5 (observed visibilities) and calfits (true gains)."""

from nonred.io import read_dataset
from nonred.report.export import (
    export_context,
    gain_to_uvcal,
    provenance_history,
    vis_to_uvdata,
    write_calfits,
    write_uvh5,
)
from nonred.workflow.rules import start

log, config_hash = start(snakemake)
field = snakemake.params.field
context = export_context(ra0_deg=float(field["ra0_deg"]), lat_deg=float(field["lat_deg"]))
antpos = read_dataset(snakemake.input.layout)["antpos"].values
vis = read_dataset(snakemake.input.vis)
attrs = {**vis.attrs, "export_config_sha256": config_hash}
log.info(
    "JD %.8f, LST %.9f rad, %d baselines, %d channels", context.jd, context.lst, vis.sizes["bl"], vis.sizes["freq"]
)
uvd = vis_to_uvdata(vis, antpos, context, history=provenance_history("observed visibilities vis_obs", attrs))
write_uvh5(uvd, snakemake.output.uvh5)
uvc = gain_to_uvcal(
    vis["gain_true"].values,
    vis["freq"].values,
    antpos,
    context,
    history=provenance_history("true gains gain_true", attrs),
)
write_calfits(uvc, snakemake.output.true)
