# Redundant calibration with and without baseline-length cutoffs (paper Sec. 2.2-2.3, 3.1).


rule calibrate:
    input:
        code=code("layout.py", "redcal"),
        layout="results/layout/{array}.nc",
        vis="results/vis/{array}_{beam}_{errors}_s{seed}.nc",
    output:
        "results/cal/{array}_{beam}_{errors}_s{seed}_{cut}.nc",
    params:
        calibration={k: config["calibration"][k] for k in ("tol", "max_iter")},
    log:
        "results/logs/cal/{array}_{beam}_{errors}_s{seed}_{cut}.log",
    benchmark:
        "results/benchmarks/cal/{array}_{beam}_{errors}_s{seed}_{cut}.tsv"
    resources:
        mem_mb=3000,
        runtime=20,
    conda:
        "../envs/nonred.yaml"
    script:
        "../scripts/calibrate.py"
