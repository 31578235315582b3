# Overlay: replace the real GLEAM list by a synthetic GLEAM-like sky drawn
# offline from GLEAM's published source counts and spectral indices
# (nonred.sky.synthetic_catalog). It is a different field from the paper's:
# see the README section "A synthetic sky" for how its results differ.
#   .venv/bin/snakemake -c2 --configfile config/config.yaml config/sky_synthetic.yaml
sky:
  source: synthetic
  synthetic_seed: 0          # seed of the synthetic catalogue
