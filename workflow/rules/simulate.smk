# Non-redundant antennas, beams, gains and visibilities (paper Sec. 2.1, Eq. 3-5, Table 1).


rule simulate:
    wildcard_constraints:
        axes=SNAPSHOT_AXES_PATTERN,  # a time track has no vis file (rule study_rows simulates it in memory)
    input:
        code=code_of("simulate.py"),
        layout=R("layout/{array}.nc"),
        catalog=R("sky/catalog.nc"),
        diffuse=diffuse_input,
        beam_file=uvbeam_input,
    output:
        R("vis/{array}_{beam}_{errors}_s{seed}{axes}.nc"),
    params:
        band=BAND,
        instrument=instrument_params,
        axes=axis_params,
    log:
        R("logs/vis/{array}_{beam}_{errors}_s{seed}{axes}.log"),
    benchmark:
        R("benchmarks/vis/{array}_{beam}_{errors}_s{seed}{axes}.tsv")
    resources:
        mem_mb=RULE_MEM_MB["simulate"],
        runtime=10,
    conda:
        "../envs/nonred.yaml"
    script:
        "../scripts/simulate.py"
