"""Rule `export_cal`: one calibration solution as calfits (degeneracies as fixed by the pipeline)."""

from nonred.io import read_dataset
from nonred.report.export import export_context, gain_to_uvcal, provenance_history, write_calfits
from nonred.workflow.rules import start

log, config_hash = start(snakemake)
field = snakemake.params.field
context = export_context(ra0_deg=float(field["ra0_deg"]), lat_deg=float(field["lat_deg"]))
antpos = read_dataset(snakemake.input.layout)["antpos"].values
cal = read_dataset(snakemake.input.cal)
attrs = {**cal.attrs, "export_config_sha256": config_hash}
log.info(
    "JD %.8f, %d antennas, %d channels, cut %s", context.jd, cal.sizes["ant"], cal.sizes["freq"], cal.attrs.get("cut")
)
uvc = gain_to_uvcal(
    cal["gain"].values,
    cal["freq"].values,
    antpos,
    context,
    chisq=cal["chisq"].values,
    history=provenance_history(f"redundant-calibration gains, cut {cal.attrs.get('cut')}", attrs),
)
write_calfits(uvc, snakemake.output[0])
