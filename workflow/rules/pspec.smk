# Delay power spectra of the calibrated visibilities (paper Sec. 2.4, Eq. 14-15).


rule pspec:
    input:
        code=code("layout.py", "beams.py", "redcal", "pspec.py"),
        layout="results/layout/{array}.nc",
        vis="results/vis/{array}_{beam}_{errors}_s{seed}.nc",
        cal="results/cal/{array}_{beam}_{errors}_s{seed}_{cut}.nc",
    output:
        "results/pspec/{array}_{beam}_{errors}_s{seed}_{cut}.nc",
    params:
        pspec=config["pspec"],
        aperture=config["beam"]["aperture"],
    log:
        "results/logs/pspec/{array}_{beam}_{errors}_s{seed}_{cut}.log",
    benchmark:
        "results/benchmarks/pspec/{array}_{beam}_{errors}_s{seed}_{cut}.tsv"
    resources:
        mem_mb=2000,
        runtime=10,
    conda:
        "../envs/nonred.yaml"
    script:
        "../scripts/pspec.py"
