# The point-source sky (paper Sec. 2.1: GLEAM sources above 15 Jy at 151 MHz).


rule sky:
    input:
        sky_inputs,
    output:
        R("sky/catalog.nc"),
    params:
        sky=config["sky"],
    log:
        R("logs/sky/catalog.log"),
    benchmark:
        R("benchmarks/sky/catalog.tsv")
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
        R("sky/diffuse-{diffuse}.nc"),
    params:
        sky=lambda wc: as_params(SETTINGS.diffuse_sky(wc.diffuse)),
        band=BAND,
    log:
        R("logs/sky/diffuse-{diffuse}.log"),
    benchmark:
        R("benchmarks/sky/diffuse-{diffuse}.tsv")
    resources:
        mem_mb=RULE_MEM_MB["diffuse_sky"],
        runtime=10,
    conda:
        "../envs/nonred.yaml"
    script:
        "../scripts/diffuse_sky.py"
