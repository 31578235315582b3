# nonred: the configuration of Orosz et al. (2019).
# Every value here is the paper's unless its comment says otherwise.
# Override any part with an overlay: snakemake -c2 --configfile my_overlay.yaml
# (dicts are merged key by key, lists are replaced).

arrays:            # name -> split hexagonal core (Fig. 1 and Fig. 3/8)
  hera:   {hex_num: 11, sep: 14.6, split: true}   # the 320-antenna HERA core
  half:   {hex_num: 11, sep: 7.3,  split: true}   # unphysical half-size core
  double: {hex_num: 11, sep: 29.2, split: true}   # double-size core

frequency:         # Hz; the grid is numpy.linspace(start, stop, n_chan)
  start: 140.0e+6
  stop: 160.0e+6
  n_chan: 100

sky:
  source: file               # file (default: the shipped GLEAM list) | synthetic (config/sky_synthetic.yaml)
  path: resources/gleam_bright.csv   # 126 GLEAM sources > 15 Jy at 151 MHz (resources/README.md); CSV or VizieR VIII/100, VIII/105
  min_flux: 15.0             # Jy at 151 MHz
  synthetic_seed: 0          # seed of the synthetic GLEAM-like catalogue
  ra0_deg: 150.0             # field centre RA (= LST of the zenith), deg: RA 10 h
  lat_deg: -30.722           # HERA's latitude, deg (Dec of the zenith)

beam:
  aperture: 6.0              # nominal Airy aperture radius a, m (FWHM 9.8 deg at 150 MHz)
  ref_freq: 150.0e+6         # frequency at which beam-size errors perturb the FWHM, Hz
  baseline: sqrt_power       # sqrt_power: B_ij = sqrt(B_i B_j) (paper) | voltage: signed A_i A_j

errors:                      # Table 1: standard deviations per antenna and per axis
  position: {low: 0.004, fiducial: 0.02, high: 0.1}   # m
  beamsize: {low: 0.02,  fiducial: 0.1,  high: 0.5}   # deg of FWHM at ref_freq
  pointing: {low: 0.04,  fiducial: 0.2,  high: 1.0}   # deg

gains:
  amp_sigma: 0.2             # std of gamma in g = exp(gamma + 2 pi i tau nu)
  delay_sigma: 0.5e-9        # std of tau, s

seeds: [1]                   # antenna errors and gains; every seed runs the whole study
figure_seed: 1               # the seed whose results are drawn in the figures

calibration:
  tol: 1.0e-10               # lincal convergence (relative chi^2 change and largest update)
  max_iter: 100
  cutoffs: [3, 6, 9, 12, 15] # multiples of the array's separation; "nocut" always runs too

tables:
  cutoffs: [3, 6, 9, 12, 15] # Table 2 rows besides "minimum" and "none"

pspec:
  taper: blackmanharris
  cosmology: Planck18        # astropy.cosmology realisation

signal:
  source: table              # table (committed 21cmFAST output) | 21cmfast (regenerate; needs nonred[signal])
  path: resources/eor21cmfast_z8.5.csv
  redshift: 8.5
  box_len: 256.0             # Mpc (21cmFAST units)
  hii_dim: 128
  seed: 20190101
  zeta: 20.0
  r_mfp: 15.0                # Mpc
  tvir: 2.0e+4               # K

metrics:
  lowk_kperp: 0.05           # h/Mpc: the "bottom-left corner" of the window
  lowk_kpar: 0.5             # h/Mpc

# Extra scenarios for window.csv (besides those the figures need): the
# cartesian product of each entry's lists, for every seed in `seeds`.
sweeps: []
#  - {arrays: [hera], beams: [airy], errors: [fiducial, position-high], cuts: [nocut, cut4, cut5]}
