# Example overlay, the gain-structure axis: white-noise ripples and a cable reflection
# (gain_structures in config.yaml), with and without antenna errors.
#   .venv/bin/snakemake -c2 --configfile config/config.yaml config/sweep_gains.yaml
sweeps:
  - {arrays: [hera], beams: [airy], errors: [none, fiducial], cuts: [cut6, nocut],
     gains: [ripple4, ripple3, reflection]}
