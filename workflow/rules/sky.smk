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


# The diffuse Galactic sky of one config `diffuse` entry, on the configured channels (issue 19).
rule diffuse_sky:
    input:
        diffuse_sky_inputs,
    output:
        "results/sky/diffuse-{diffuse}.nc",
    params:
        spec=lambda wc: diffuse_params(config, wc.diffuse),
        frequency=config["frequency"],
    log:
        "results/logs/sky/diffuse-{diffuse}.log",
    benchmark:
        "results/benchmarks/sky/diffuse-{diffuse}.tsv"
    resources:
        mem_mb=2000,
        runtime=10,
    conda:
        "../envs/nonred.yaml"
    script:
        "../scripts/diffuse_sky.py"
