# The diffuse Galactic sky beyond the paper (issue 19): Figs. 6 and 11 on GLEAM plus the diffuse sky
# (`snakemake -c2 diffuse`, not in the default target), their window metrics and report captions.
DIFFUSE_SCENARIOS = diffuse_scenarios(config)


rule diffuse_metrics:
    input:
        code=code_of("metrics.py"),
        signal=R("signal/eor21.nc"),
        pspec=[R(f"pspec/{sc.stem}.nc") for sc in DIFFUSE_SCENARIOS],
    output:
        R("metrics/window_diffuse.csv"),
    params:
        scenarios=[sc.as_dict() for sc in DIFFUSE_SCENARIOS],
        metrics=config["metrics"],
    log:
        R("logs/metrics/window_diffuse.log"),
    benchmark:
        R("benchmarks/metrics/window_diffuse.tsv")
    resources:
        mem_mb=2000,
        runtime=5,
    conda:
        "../envs/nonred.yaml"
    script:
        "../scripts/metrics.py"


rule diffuse_captions:
    input:
        code=code_of("diffuse_captions.py"),
        window=R("metrics/window_diffuse.csv"),
    output:
        [R(f"report/captions/{name}.rst") for name in DIFFUSE_FIGURE_NAMES],
    params:
        seed=config["figure_seed"],
    log:
        R("logs/report/diffuse_captions.log"),
    benchmark:
        R("benchmarks/report/diffuse_captions.tsv")
    resources:
        mem_mb=500,
        runtime=2,
    conda:
        "../envs/nonred.yaml"
    script:
        "../scripts/diffuse_captions.py"


rule diffuse:
    input:
        [R(f"figures/{name}.{ext}") for name in DIFFUSE_FIGURE_NAMES for ext in ("pdf", "png")],
        rules.diffuse_metrics.output,
        rules.diffuse_captions.output,
