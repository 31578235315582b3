# Redundant calibration with and without baseline-length cutoffs (paper Sec. 2.2-2.3, 3.1).


rule calibrate:
    input:
        code=code_of("calibrate.py"),
        layout=R("layout/{array}.nc"),
        vis=R("vis/{array}_{beam}_{errors}_s{seed}{axes}.nc"),
    output:
        R("cal/{array}_{beam}_{errors}_s{seed}{axes}_{cut}.nc"),
    params:
        calibration=as_params(SETTINGS.calibration),
        band=BAND,
        axes=axis_params,
    log:
        R("logs/cal/{array}_{beam}_{errors}_s{seed}{axes}_{cut}.log"),
    benchmark:
        R("benchmarks/cal/{array}_{beam}_{errors}_s{seed}{axes}_{cut}.tsv")
    resources:
        mem_mb=3000,
        runtime=20,
    conda:
        "../envs/nonred.yaml"
    script:
        "../scripts/calibrate.py"


# HERA's smoothing of the gain solutions over frequency (hera_cal smooth_cal, dpss_leastsq; paper Sec. 5's
# "low-pass filtering" of the solutions): results/cal/{stem}_{cut}_smooth-{name}.nc, name a key of `smoothing`.
rule smooth:
    input:
        code=code_of("smooth.py"),
        cal=R("cal/{array}_{beam}_{errors}_s{seed}{axes}_{cut}.nc"),
    output:
        R("cal/{array}_{beam}_{errors}_s{seed}{axes}_{cut}_smooth-{smoothing}.nc"),
    params:
        smoother=lambda wc: as_params(SETTINGS.smoother(wc.smoothing)),
        band=BAND,
    log:
        R("logs/cal/{array}_{beam}_{errors}_s{seed}{axes}_{cut}_smooth-{smoothing}.log"),
    benchmark:
        R("benchmarks/cal/{array}_{beam}_{errors}_s{seed}{axes}_{cut}_smooth-{smoothing}.tsv")
    resources:
        mem_mb=1000,
        runtime=5,
    conda:
        "../envs/nonred.yaml"
    script:
        "../scripts/smooth.py"
