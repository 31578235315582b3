# Example overlay, the field axis: the same calibration at three LSTs (zenith RA = 15 x H deg;
# the paper's field, lst10h, keeps its file names).
#   .venv/bin/snakemake -c2 --configfile config/config.yaml config/sweep_fields.yaml
sweeps:
  - {arrays: [hera], beams: [airy], errors: [none, fiducial], cuts: [cut6, nocut], fields: [lst4h, lst10h, lst16h]}
