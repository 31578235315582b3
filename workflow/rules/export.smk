# Export to pyuvdata formats for hera_cal / hera_pspec (not part of `all`):
#   snakemake -c2 export
# Needs the optional extra nonred[uvdata] (pyuvdata); see README "Export".

EXPORT_VIS = sorted({sc.vis_stem for sc in SCENARIOS})
EXPORT_CAL = sorted({sc.cal_stem for sc in SCENARIOS})



rule export:
    input:
        expand(R("export/{stem}.uvh5"), stem=EXPORT_VIS),
        expand(R("export/{stem}_true.calfits"), stem=EXPORT_VIS),
        expand(R("export/{stem}.calfits"), stem=EXPORT_CAL),


rule export_vis:
    input:
        code=code_of("export_vis.py"),
        layout=R("layout/{array}.nc"),
        vis=R("vis/{array}_{beam}_{errors}_s{seed}{axes}.nc"),
    output:
        uvh5=R("export/{array}_{beam}_{errors}_s{seed}{axes}.uvh5"),
        true=R("export/{array}_{beam}_{errors}_s{seed}{axes}_true.calfits"),
    params:
        field=export_field,
    log:
        R("logs/export/{array}_{beam}_{errors}_s{seed}{axes}.log"),
    benchmark:
        R("benchmarks/export/{array}_{beam}_{errors}_s{seed}{axes}.tsv")
    resources:
        mem_mb=3000,
        runtime=10,
    conda:
        "../envs/nonred.yaml"
    script:
        "../scripts/export_vis.py"


rule export_cal:
    input:
        code=code_of("export_cal.py"),
        layout=R("layout/{array}.nc"),
        cal=R("cal/{array}_{beam}_{errors}_s{seed}{axes}_{cut}{calaxes}.nc"),
    output:
        R("export/{array}_{beam}_{errors}_s{seed}{axes}_{cut}{calaxes}.calfits"),
    params:
        field=export_field,
    log:
        R("logs/export/{array}_{beam}_{errors}_s{seed}{axes}_{cut}{calaxes}.log"),
    benchmark:
        R("benchmarks/export/{array}_{beam}_{errors}_s{seed}{axes}_{cut}{calaxes}.tsv")
    resources:
        mem_mb=1000,
        runtime=5,
    conda:
        "../envs/nonred.yaml"
    script:
        "../scripts/export_cal.py"
