# Delay power spectra of the calibrated visibilities (paper Sec. 2.4, Eq. 14-15).


rule pspec:
    input:
        code=code_of("pspec.py"),
        layout=R("layout/{array}.nc"),
        vis=R("vis/{array}_{beam}_{errors}_s{seed}{axes}.nc"),
        cal=R("cal/{array}_{beam}_{errors}_s{seed}{axes}_{cut}{calaxes}.nc"),
    output:
        R("pspec/{array}_{beam}_{errors}_s{seed}{axes}_{cut}{calaxes}{psaxes}.nc"),
    params:
        pspec=as_params(SETTINGS.pspec),
        aperture=SETTINGS.beam.aperture,
        band=BAND,
        axes=axis_params,
        post=post_params,
    log:
        R("logs/pspec/{array}_{beam}_{errors}_s{seed}{axes}_{cut}{calaxes}{psaxes}.log"),
    benchmark:
        R("benchmarks/pspec/{array}_{beam}_{errors}_s{seed}{axes}_{cut}{calaxes}{psaxes}.tsv")
    resources:
        mem_mb=2000,
        runtime=10,
    conda:
        "../envs/nonred.yaml"
    script:
        "../scripts/pspec.py"
