# Example overlay, the noise axis: fiducial errors calibrated with thermal noise of one
# season's LST bin (noise.levels in config.yaml), for three weightings.
#   .venv/bin/snakemake -c2 --configfile config/config.yaml config/sweep_noise.yaml
sweeps:
  - {arrays: [hera], beams: [airy], errors: [fiducial], cuts: [cut3, cut6, nocut], noise: [season, deep]}
