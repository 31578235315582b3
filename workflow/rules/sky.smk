# The point-source sky (paper Sec. 2.1: GLEAM sources above 15 Jy at 151 MHz).


rule sky:
    input:
        sky_inputs,
    output:
        "results/sky/catalog.nc",
    params:
        sky=config["sky"],
    log:
        "results/logs/sky/catalog.log",
    benchmark:
        "results/benchmarks/sky/catalog.tsv"
    resources:
        mem_mb=1000,
        runtime=5,
    conda:
        "../envs/nonred.yaml"
    script:
        "../scripts/sky.py"
