# Example overlay, continuous error levels: the fiducial set scaled (fiducialx<F>), one type
# alone scaled (<type>-fiducialx<F>), and a named set of your own (error_sets).
#   .venv/bin/snakemake -c2 --configfile config/config.yaml config/sweep_levels.yaml
error_sets:
  tight: {position: 0.01, beamsize: 0.05, pointing: 0.1}   # m, deg, deg
sweeps:
  - {arrays: [hera], beams: [airy], errors: [fiducialx0.25, fiducialx0.5, fiducialx2, pointing-fiducialx2, tight],
     cuts: [cut3, cut6, nocut]}
