# The fraction of the EoR window each calibration keeps clean (contours of Fig. 6-12 as numbers).


rule metrics:
    input:
        code=code_of("metrics.py"),
        signal=R("signal/eor21.nc"),
        pspec=[R(f"pspec/{sc.stem}.nc") for sc in SCENARIOS],
    output:
        report(R("metrics/window.csv"), caption="../report/window.rst", category="Tables"),
    params:
        scenarios=[sc.as_dict() for sc in SCENARIOS],
        metrics=config["metrics"],
    log:
        R("logs/metrics/window.log"),
    benchmark:
        R("benchmarks/metrics/window.tsv")
    resources:
        mem_mb=2000,
        runtime=5,
    conda:
        "../envs/nonred.yaml"
    script:
        "../scripts/metrics.py"
