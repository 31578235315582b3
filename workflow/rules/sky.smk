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


# The diffuse Galactic sky of one config `diffuse` entry, on the configured channels: `diffuse-{name}_s{seed}.nc`
# for a statistical sky drawn from each scenario's seed, `diffuse-{name}.nc` for a fixed one (a file map, or a
# synchrotron entry with a fixed `seed`; nonred.settings.DiffuseSky.varies_with_seed).
rule diffuse_sky:
    wildcard_constraints:
        dseed=r"(_s[0-9]+)?",
    input:
        diffuse_sky_inputs,
    output:
        R("sky/diffuse-{diffuse}{dseed}.nc"),
    params:
        sky=lambda wc: as_params(SETTINGS.diffuse_sky(wc.diffuse)),
        seed=lambda wc: int(wc.dseed[2:]) if wc.dseed else None,
        band=BAND,
    log:
        R("logs/sky/diffuse-{diffuse}{dseed}.log"),
    benchmark:
        R("benchmarks/sky/diffuse-{diffuse}{dseed}.tsv")
    resources:
        mem_mb=RULE_MEM_MB["diffuse_sky"],
        runtime=10,
    conda:
        "../envs/nonred.yaml"
    script:
        "../scripts/diffuse_sky.py"
