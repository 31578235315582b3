$schema: "https://json-schema.org/draft/2020-12/schema"
description: >-
  Configuration of the nonred pipeline. config/config.yaml holds the values of Orosz et al. (2019);
  overlays passed with --configfile change some of them (dicts merge key by key, lists are replaced).
  docs/config.md is generated from the descriptions below (python -m nonred.report.docs).
type: object
additionalProperties: false
definitions:
  positive: {type: number, exclusiveMinimum: 0}
  scenario_axes:  # the axes of an ablation slice's scenario and of each of its ablations (nonred.study.plan.SCENARIO_AXES)
    type: object
    additionalProperties: false
    properties:
      errors: {type: array, minItems: 1, items: {type: string}, description: "{errors} names (an ablation changing the beam keeps them: each beam reads its own fiducial set)."}
      beams: {type: array, minItems: 1, uniqueItems: true, items: {enum: [airy, gaussian, poly, uvbeam]}, description: "Beams (default study.beam)."}
      noise: {type: array, minItems: 1, items: {type: string}, description: "Noise levels (none or keys of noise.levels)."}
      fields: {type: array, minItems: 1, items: {type: string, pattern: "^lst[0-9]+(\\.[0-9]+)?h$"}, description: "Fields, lstHh."}
      gains: {type: array, minItems: 1, items: {type: string}, description: "Gain structures (smooth or keys of gain_structures)."}
      smoothing: {type: array, minItems: 1, items: {type: string}, description: "Smoothers of the gain solutions (none or names of `smoothing`)."}
      filters: {type: array, minItems: 1, items: {type: string}, description: "Delay filters before the power spectrum (none or names of `filters`)."}
      diffuse: {type: array, minItems: 1, items: {type: string}, description: "Diffuse skies added to the point sources (none or keys of `diffuse`)."}
      tracks: {type: array, minItems: 1, items: {type: string}, description: "Time tracks (none: a single snapshot at the field; or keys of `tracks`), instead of fields."}
  nonneg: {type: number, minimum: 0}
  levels:
    type: object
    additionalProperties: false
    required: [low, fiducial, high]
    properties:
      low: {$ref: "#/definitions/nonneg", description: "Standard deviation at the low level (Table 1)."}
      fiducial: {$ref: "#/definitions/nonneg", description: "Standard deviation at the fiducial level (Table 1)."}
      high: {$ref: "#/definitions/nonneg", description: "Standard deviation at the high level (Table 1)."}
  polylevel:
    oneOf:
      - {$ref: "#/definitions/nonneg"}
      - {const: uniform}
    description: "A standard deviation, or uniform (rotation only: uniform in [0, 360) deg)."
  polylevels:
    type: object
    additionalProperties: false
    required: [low, fiducial, high]
    properties:
      low: {$ref: "#/definitions/polylevel", description: "The low level."}
      fiducial: {$ref: "#/definitions/polylevel", description: "The fiducial level."}
      high: {$ref: "#/definitions/polylevel", description: "The high level."}
  cutlist:
    type: array
    items: {$ref: "#/definitions/positive"}
    uniqueItems: true
required: [arrays, frequency, sky, beam, errors, gains, gain_structures, noise, error_sets, seeds, figure_seed, calibration, tables, pspec, signal, metrics, claims, sweeps]
properties:
  run:
    description: "Name of this run: everything it writes goes under results/runs/<run>/ (logs and benchmarks included); empty or absent: the default run, in results/."
    type: string
    pattern: "^(|[A-Za-z0-9][A-Za-z0-9_.-]*)$"
  arrays:
    description: >-
      The arrays, by name (the {array} wildcard). Each is a split hexagonal core (Fig. 1); the paper uses
      hera (14.6 m), half (7.3 m) and double (29.2 m).
    type: object
    minProperties: 1
    propertyNames: {pattern: "^[A-Za-z][A-Za-z0-9]*$"}
    required: [hera]
    additionalProperties:
      type: object
      additionalProperties: false
      required: [hex_num, sep]
      properties:
        hex_num: {type: integer, minimum: 3, description: "Antennas along a side of the hexagon (11: the 320-antenna HERA core)."}
        sep: {$ref: "#/definitions/positive", description: "Shortest antenna separation, m; cutoffs and Gaussian widths are in units of it."}
        split: {type: boolean, default: true, description: "Split the hexagon into three shifted sectors with one row removed, as HERA's core."}
  frequency:
    description: "The frequency grid, numpy.linspace(start, stop, n_chan) (band edges included)."
    type: object
    additionalProperties: false
    required: [start, stop, n_chan]
    properties:
      start: {$ref: "#/definitions/positive", description: "First channel, Hz (paper: 140 MHz)."}
      stop: {$ref: "#/definitions/positive", description: "Last channel, Hz (paper: 160 MHz)."}
      n_chan: {type: integer, minimum: 8, description: "Number of channels (paper: 100)."}
  sky:
    description: "The point-source sky and the field."
    type: object
    additionalProperties: false
    required: [source, min_flux, ra0_deg, lat_deg]
    properties:
      source: {enum: [synthetic, file], description: "file: read the catalogue at `path`; synthetic: draw a GLEAM-like catalogue from `synthetic_seed`."}
      path: {type: string, description: "Catalogue file (CSV, or VizieR VIII/100 or VIII/105), relative to the repository root; default the shipped GLEAM list."}
      min_flux: {$ref: "#/definitions/nonneg", description: "Keep sources brighter than this at 151 MHz, Jy (paper: 15)."}
      bad_flux: {enum: [error, drop], default: error, description: "What to do with a catalogue row whose flux is missing or not positive: error (stop, naming the rows) or drop it."}
      synthetic_seed: {type: integer, minimum: 0, default: 0, description: "Seed of the synthetic catalogue (source synthetic only)."}
      ra0_deg: {type: number, minimum: 0, exclusiveMaximum: 360, description: "RA of the zenith (= LST) of the default field, deg (150: LST 10 h); the {field} axis overrides it per scenario."}
      lat_deg: {type: number, minimum: -90, maximum: 90, description: "Array latitude = Dec of the zenith, deg (HERA: -30.722)."}
  beam:
    description: "The nominal primary beam (Eq. 4-5)."
    type: object
    additionalProperties: false
    required: [aperture, ref_freq]
    properties:
      aperture: {$ref: "#/definitions/positive", description: "Airy aperture radius a, m (6: FWHM 9.8 deg at 150 MHz); the Gaussian beam has the same FWHM."}
      ref_freq: {$ref: "#/definitions/positive", description: "Frequency at which beam-size errors perturb the FWHM, Hz."}
      baseline: {enum: [sqrt_power, voltage], default: sqrt_power, description: "Baseline beam: sqrt_power, B_ij = sqrt(B_i B_j) (paper); voltage, the signed product A_i A_j of the amplitude patterns."}
      uvbeam_file: {type: string, minLength: 1, description: "Beam uvbeam only: path (from the working directory) of a beam file that pyuvdata's UVBeam reads (e.g. beamfits), az-za pixels covering the horizon and the full circle, E-field or power, with an X (east) feed and channels covering frequency; checked when the config is read. Not set: no uvbeam scenarios."}
  errors:
    description: "Table 1: standard deviations of the antenna errors, per antenna and per axis, at the levels low, fiducial, high."
    type: object
    additionalProperties: false
    required: [position, beamsize, pointing]
    properties:
      position: {$ref: "#/definitions/levels", description: "Position errors dx, dy, m."}
      beamsize: {$ref: "#/definitions/levels", description: "Beam-size errors: deg of FWHM at beam.ref_freq, along x and along y."}
      pointing: {$ref: "#/definitions/levels", description: "Pointing errors, deg (l, m offsets of the beam centre)."}
  poly_errors:
    description: "Levels of the poly beam's per-antenna perturbations (hera_sim PerturbedPolyBeam; Choudhuri, Bull & Garsden 2021), a table like Table 1 for beam poly."
    type: object
    additionalProperties: false
    required: [mainlobe, stretch, rotation, sidelobe]
    properties:
      mainlobe: {$ref: "#/definitions/polylevels", description: "Standard deviation of mainlobe_scale about 1."}
      stretch: {$ref: "#/definitions/polylevels", description: "Standard deviation of xstretch and of ystretch about 1 (independent)."}
      rotation: {$ref: "#/definitions/polylevels", description: "Standard deviation of the rotation of the stretched axes, deg, or uniform in [0, 360) deg."}
      sidelobe: {$ref: "#/definitions/polylevels", description: "perturb_scale of the sidelobe modulation (coefficients standard normal), in [0, 1)."}
  poly_outlier:
    description: "The outlier antenna of an error set with outlier true (beams poly and uvbeam): its xstretch and ystretch are both set to stretch, a circular widening, as Choudhuri et al. 2021's pipeline (philbull/non-redundant-pipeline, generate_sims.py: ystretch = xstretch)."
    type: object
    additionalProperties: false
    properties:
      antenna: {type: integer, minimum: 0, default: 0, description: "Index of the outlier antenna."}
      stretch: {$ref: "#/definitions/positive", default: 1.1, description: "Its stretch, the same along both axes (1.1: Choudhuri et al. 2021, outlier_xstretch with ystretch = xstretch)."}
  gains:
    description: "The true antenna gains g = exp(gamma + 2 pi i tau nu)."
    type: object
    additionalProperties: false
    required: [amp_sigma, delay_sigma]
    properties:
      amp_sigma: {$ref: "#/definitions/nonneg", description: "Standard deviation of gamma (log-amplitude; paper: 0.2)."}
      delay_sigma: {$ref: "#/definitions/nonneg", description: "Standard deviation of tau, s (paper: 0.5 ns)."}
  seeds:
    description: "Seeds of the antenna errors, gains and noise; every seed runs every scenario."
    type: array
    minItems: 1
    uniqueItems: true
    items: {type: integer, minimum: 0}
  figure_seed: {type: integer, minimum: 0, description: "The seed whose results the figures draw."}
  calibration:
    description: "Redundant calibration (lincal, Sec. 2.2-2.3)."
    type: object
    additionalProperties: false
    required: [tol, max_iter, cutoffs]
    properties:
      tol: {$ref: "#/definitions/positive", description: "Convergence of lincal: relative change of chi^2 and largest update."}
      max_iter: {type: integer, minimum: 1, description: "Most lincal iterations per channel."}
      cutoffs: {$ref: "#/definitions/cutlist", description: "Baseline-length cutoffs of the paper's scenarios, in multiples of the array's separation (nocut always runs too)."}
  tables:
    description: "Table 2."
    type: object
    additionalProperties: false
    required: [cutoffs]
    properties:
      cutoffs: {$ref: "#/definitions/cutlist", description: "Rows of Table 2 besides minimum and none, in multiples of the separation."}
  pspec:
    description: "Delay power spectra (Sec. 2.4)."
    type: object
    additionalProperties: false
    required: [taper, cosmology]
    properties:
      taper: {type: string, description: "Frequency taper: a scipy.signal window name (paper: blackmanharris), blackmanharris2 (its square) or none."}
      cosmology: {enum: [Planck13, Planck15, Planck18, WMAP9], description: "astropy.cosmology realisation for the k and power conversions."}
  signal:
    description: "The 21 cm signal the window is compared with (Fig. 5)."
    type: object
    additionalProperties: false
    required: [source, path]
    properties:
      source: {enum: [table, 21cmfast], description: "table: read the committed 21cmFAST spectrum at `path`; 21cmfast: regenerate it (needs the signal extra)."}
      path: {type: string, description: "The spectrum table (CSV), relative to the repository root."}
      redshift: {$ref: "#/definitions/positive", description: "Redshift of the signal (8.5)."}
      box_len: {$ref: "#/definitions/positive", description: "21cmFAST box side, Mpc."}
      hii_dim: {type: integer, minimum: 16, description: "21cmFAST cells along a side of the box."}
      seed: {type: integer, minimum: 0, description: "21cmFAST random seed."}
      zeta: {$ref: "#/definitions/positive", description: "21cmFAST ionising efficiency."}
      r_mfp: {$ref: "#/definitions/positive", description: "21cmFAST mean free path of ionising photons, Mpc."}
      tvir: {$ref: "#/definitions/positive", description: "21cmFAST minimum virial temperature of ionising haloes, K."}
  metrics:
    description: "The window metrics of window.csv."
    type: object
    additionalProperties: false
    required: [lowk_kperp, lowk_kpar]
    properties:
      lowk_kperp: {$ref: "#/definitions/positive", description: "The low-k corner: k_perp below this, h/Mpc."}
      lowk_kpar: {$ref: "#/definitions/positive", description: "The low-k corner: k_par below this, h/Mpc."}
  gain_structures:
    description: "Spectral structure on the true gains, by name (the {gains} axis, _gains-NAME; paper: smooth)."
    type: object
    propertyNames: {pattern: "^[a-z][a-z0-9]*$"}
    additionalProperties:
      type: object
      additionalProperties: false
      properties:
        ripple: {$ref: "#/definitions/nonneg", description: "rms of |r| in g -> g (1 + r), r complex white noise over frequency."}
        reflection_delay_s: {$ref: "#/definitions/nonneg", description: "Delay of a cable reflection, s."}
        reflection_amplitude: {$ref: "#/definitions/nonneg", description: "Amplitude of the reflection (random phase per antenna)."}
        tracked: {type: boolean, default: false, description: "true: calibration follows the structure channel by channel; false: only the smooth part is solved for, so the structure stays in the calibrated data."}
  smoothing:
    description: "Smoothers of the gain solutions (the `_smooth-<name>` axis of cal and pspec names): name -> DPSS least-squares fit over frequency and/or Gaussian running average over time, as hera_cal smooth_cal does them (on a track: time first, then frequency; on a single snapshot the time part is the identity)."
    type: object
    propertyNames: {pattern: "^[a-z][a-z0-9]*$", not: {const: none}}
    additionalProperties:
      type: object
      additionalProperties: false
      anyOf:
        - {required: [freq_scale_mhz, eigenval_cutoff]}
        - {required: [time_fwhm_s]}
      dependentRequired: {freq_scale_mhz: [eigenval_cutoff], eigenval_cutoff: [freq_scale_mhz]}
      properties:
        freq_scale_mhz: {$ref: "#/definitions/positive", description: "Frequency scale, MHz: the kept delays are |tau| < 1 / freq_scale."}
        eigenval_cutoff: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1, description: "DPSS modes with concentration eigenvalue above this are kept."}
        time_fwhm_s: {$ref: "#/definitions/positive", description: "FWHM of the Gaussian running average over a track's snapshots, s (hera_cal time_filter's filter_scale, 1800 s there by default); the identity on a single snapshot."}
  tracks:
    description: "Time tracks by name (the `_track-<name>` axis of a study stem, in place of the field `_lst<H>h`): snapshots at the zenith LSTs start_h, start_h + step, ... up to stop_h, each with the noise of step x nights of integration."
    type: object
    propertyNames: {pattern: "^[a-z][a-z0-9]*$", not: {const: none}}
    additionalProperties:
      type: object
      additionalProperties: false
      required: [start_h, stop_h, step_min]
      properties:
        start_h: {type: number, minimum: 0, exclusiveMaximum: 24, description: "LST of the zenith of the first snapshot, hours."}
        stop_h: {type: number, description: "LST of the last snapshot, hours (after start_h, at most 24 h later; included when the steps reach it)."}
        step_min: {$ref: "#/definitions/positive", description: "Time between snapshots, minutes (at most 48 snapshots)."}
  filters:
    description: "Foreground delay filters applied before the power spectrum (the `_filt-<name>` axis of pspec names): name -> DAYENU parameters."
    type: object
    propertyNames: {pattern: "^[a-z][a-z0-9]*$", not: {const: none}}
    additionalProperties:
      type: object
      additionalProperties: false
      required: [horizon, standoff_ns, tol]
      properties:
        horizon: {$ref: "#/definitions/nonneg", description: "Multiple of the baseline's horizon delay |b|/c that is filtered."}
        standoff_ns: {$ref: "#/definitions/nonneg", description: "Delay added to the horizon, ns."}
        tol: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1, description: "Depth of the filter: power in the filtered delays is suppressed to about this level."}
  noise:
    description: "Thermal noise on vis_obs (the {noise} axis, _noise-NAME; paper: none)."
    type: object
    additionalProperties: false
    required: [sefd_jy, levels]
    properties:
      sefd_jy: {$ref: "#/definitions/positive", description: "System equivalent flux density, Jy; per real component N = SEFD / sqrt(2 dnu t)."}
      levels:
        description: "Noise levels by name: integration time t, s (the name none is reserved for no noise)."
        type: object
        propertyNames: {pattern: "^[a-z][a-z0-9]*$", not: {const: none}}
        additionalProperties: {$ref: "#/definitions/positive"}
  diffuse:
    description: "Diffuse skies by name (the {diffuse} axis, _diffuse-NAME in the vis stem; paper: none, point sources only): a statistical Galactic synchrotron model or a user's HEALPix FITS map."
    type: object
    propertyNames: {pattern: "^[a-z][a-z0-9]*$", not: {const: none}}
    additionalProperties:
      type: object
      additionalProperties: false
      required: [model]
      properties:
        model: {enum: [synchrotron, file], description: "synchrotron: the seeded statistical model of nonred.sky.diffuse; file: a HEALPix FITS map or cube (e.g. written by pygdsm)."}
        nside: {type: integer, minimum: 1, description: "synchrotron: HEALPix resolution (a power of two; pixels ~ 12 nside^2, about half above the horizon)."}
        seed: {type: integer, minimum: 0, description: "synchrotron: seed of the random fields (stream 'diffuse'); the same sky for every scenario seed."}
        lmax: {type: integer, minimum: 2, description: "synchrotron: largest multipole drawn (default 3 nside - 1)."}
        t_mean_k: {type: number, description: "synchrotron: mean 150 MHz brightness temperature, K (Rogers & Bowman 2008: 237)."}
        beta_mean: {type: number, description: "synchrotron: mean spectral index (Rogers & Bowman 2008: -2.5)."}
        beta_sigma: {$ref: "#/definitions/nonneg", description: "synchrotron: rms of the spectral index over the sky (0.1)."}
        cl_amplitude_k2: {$ref: "#/definitions/nonneg", description: "synchrotron: C_l at l = cl_ell_ref and cl_freq_ref_hz, K^2 (Santos, Cooray & Knox 2005: 700 mK^2)."}
        cl_slope: {type: number, description: "synchrotron: C_l proportional to l^-cl_slope (2.4)."}
        cl_ell_ref: {$ref: "#/definitions/positive", description: "synchrotron: reference multipole of the amplitude (1000)."}
        cl_freq_ref_hz: {$ref: "#/definitions/positive", description: "synchrotron: reference frequency of the amplitude, Hz (130 MHz)."}
        cl_alpha: {type: number, description: "synchrotron: frequency scaling of the C_l amplitude, (nu/nu_ref)^(2 alpha) (2.8)."}
        ref_freq_hz: {$ref: "#/definitions/positive", description: "synchrotron: frequency of t_mean_k and of the spectral index, Hz (150 MHz)."}
        path: {type: string, description: "file: the HEALPix FITS map (RING or NESTED; one column per frequency)."}
        frame: {enum: [galactic, icrs], description: "file: frame of the map (default: the header's COORDSYS)."}
        unit: {type: string, description: "file: K, mK, Jy/sr or MJy/sr (default: the header's TUNIT1)."}
        freq_hz:
          description: "file: frequency of each map column, Hz (default: the configured channels, one column each)."
          oneOf: [{$ref: "#/definitions/positive"}, {type: array, minItems: 1, items: {$ref: "#/definitions/positive"}}]
        beta: {type: number, description: "file: spectral index extending a single map to the channels (default -2.5)."}
  figure_diffuse: {type: string, pattern: "^[a-z][a-z0-9]*$", description: "The diffuse sky (a key of diffuse) of the figures fig06d and fig11d (default: the first key of diffuse)."}
  error_sets:
    description: "Extra {errors} names, each with its own standard deviations (a type left out is 0)."
    type: object
    propertyNames: {pattern: "^[a-z][a-z0-9]*$"}
    additionalProperties:
      type: object
      additionalProperties: false
      properties:
        position: {$ref: "#/definitions/nonneg", description: "Position errors, m."}
        beamsize: {$ref: "#/definitions/nonneg", description: "Beam-size errors, deg of FWHM."}
        pointing: {$ref: "#/definitions/nonneg", description: "Pointing errors, deg."}
        mainlobe: {$ref: "#/definitions/nonneg", description: "Poly beam: standard deviation of mainlobe_scale."}
        stretch: {$ref: "#/definitions/nonneg", description: "Poly beam: standard deviation of each stretch."}
        rotation: {$ref: "#/definitions/nonneg", description: "Poly beam: standard deviation of the rotation, deg."}
        sidelobe: {$ref: "#/definitions/nonneg", description: "Poly beam: perturb_scale of the sidelobes."}
        outlier: {type: boolean, description: "Poly beam: the outlier antenna of poly_outlier (default false)."}
  study:
    description: "The study (snakemake study, not in the default target): which weighting is best, over slices of the axes."
    type: object
    additionalProperties: false
    required: [array, beam, seeds, weightings, slices]
    properties:
      array: {type: string, description: "The array of every study scenario (a key of arrays)."}
      beam: {enum: [airy, gaussian, poly, uvbeam], description: "The beam of every study scenario (a slice may set beams)."}
      seeds: {type: array, minItems: 1, uniqueItems: true, items: {type: integer, minimum: 0}, description: "Seeds of a slice that sets none."}
      weightings: {type: array, minItems: 1, items: {type: string, pattern: "^(?:nocut|(?:gauss|cut)(?:[1-9][0-9]{0,5}(?:\\.[0-9]{0,5}[1-9])?|0\\.[0-9]{0,5}[1-9]))$"}, description: "Weightings of a slice that sets none (nocut, cutX, gaussX)."}
      select: {type: array, minItems: 1, uniqueItems: true, items: {type: string}, description: "The slices to run, by name (default: every slice of study.slices); set it in an overlay."}
      slices:
        description: "Slices by name: the axes varied together (an axis left out takes the paper's value)."
        type: object
        minProperties: 1
        propertyNames: {pattern: "^[a-z][a-z0-9]*$"}
        additionalProperties:
          type: object
          additionalProperties: false
          properties:
            errors: {type: array, minItems: 1, items: {type: string}, description: "{errors} names."}
            beams: {type: array, minItems: 1, uniqueItems: true, items: {enum: [airy, gaussian, poly, uvbeam]}, description: "Beams (default study.beam); crossed with errors, keeping the names whose error types apply to the beam."}
            noise: {type: array, minItems: 1, items: {type: string}, description: "Noise levels (none or keys of noise.levels)."}
            fields: {type: array, minItems: 1, items: {type: string, pattern: "^lst[0-9]+(\\.[0-9]+)?h$"}, description: "Fields, lstHh."}
            gains: {type: array, minItems: 1, items: {type: string}, description: "Gain structures (smooth or keys of gain_structures)."}
            smoothing: {type: array, minItems: 1, items: {type: string}, description: "Smoothers of the gain solutions (none or names of `smoothing`)."}
            filters: {type: array, minItems: 1, items: {type: string}, description: "Delay filters before the power spectrum (none or names of `filters`)."}
            diffuse: {type: array, minItems: 1, items: {type: string}, description: "Diffuse skies added to the point sources (none or keys of `diffuse`)."}
            tracks: {type: array, minItems: 1, items: {type: string, pattern: "^[a-z][a-z0-9]*$"}, description: "Time tracks (none: the single snapshot at the paper's field, or keys of `tracks`); a slice sets fields or tracks, not both."}
            weightings: {type: array, minItems: 1, items: {type: string, pattern: "^(?:nocut|(?:gauss|cut)(?:[1-9][0-9]{0,5}(?:\\.[0-9]{0,5}[1-9])?|0\\.[0-9]{0,5}[1-9]))$"}, description: "Weightings of this slice (default study.weightings)."}
            seeds: {type: array, minItems: 1, uniqueItems: true, items: {type: integer, minimum: 0}, description: "Seeds of this slice (default study.seeds)."}
            scenario: {$ref: "#/definitions/scenario_axes", description: "An ablation slice (with ablations, instead of the axes above): the one scenario with every axis on, one value per axis (omitted: the paper's); rows scenario full."}
            ablations:
              description: "An ablation slice's ablations: name -> the axes it changes from the scenario (usually back to the paper's choice), every other axis kept; rows scenario <name>; null leaves one out (an overlay drops one of the base config's so)."
              type: object
              propertyNames: {pattern: "^[a-z][a-z0-9_-]*$"}
              additionalProperties:
                anyOf: [{type: "null"}, {$ref: "#/definitions/scenario_axes", minProperties: 1}]
  claims:
    description: "The paper's statements that rule claims tests (results/claims.csv); the thresholds are this project's."
    type: object
    additionalProperties: false
    required: [table2, gain_error_decimals, fig2_levels, fig2_tolerance_dex, fig2_comparable_factor, window_drop,
               lowk_empty, recover, low_like_none, gaussian_clean, gain_delay, gain_rms_range, ripple_gains,
               ripple_collapse]
    properties:
      table2:
        description: "Table 2 of the paper (HERA core), to be reproduced exactly."
        type: array
        items:
          type: object
          additionalProperties: false
          required: [cutoff, n_bl, n_group, median_gain_error]
          properties:
            cutoff: {anyOf: [{enum: [minimum, none]}, {$ref: "#/definitions/positive"}], description: "The row: minimum, none or a cutoff in separations."}
            n_bl: {type: integer, minimum: 0, description: "Baselines kept."}
            n_group: {type: integer, minimum: 0, description: "Redundant groups kept."}
            median_gain_error: {$ref: "#/definitions/positive", description: "Median thermal gain error, units of N/S."}
      gain_error_decimals: {type: integer, minimum: 0, maximum: 12, description: "Decimals to which the gain-error column must agree (the paper prints 3)."}
      fig2_levels:
        description: "Fig. 2: the visibility scatter stated for each level (~1 %, ~10 %, ~100 %)."
        type: object
        additionalProperties: {$ref: "#/definitions/positive"}
      fig2_tolerance_dex: {$ref: "#/definitions/positive", description: "Fig. 2: the largest per-type scatter within this many decades of the stated level."}
      fig2_comparable_factor: {type: number, minimum: 1, description: "Fig. 2: comparable error types are within this factor of each other."}
      window_drop: {type: number, minimum: 0, maximum: 1, description: "Fiducial errors, no cutoff: at least this fraction of window cells lost."}
      lowk_empty: {type: number, minimum: 0, maximum: 1, description: "... and at most this fraction of the no-error low-k clean fraction left."}
      recover: {type: number, minimum: 0, maximum: 1, description: "3x and 6x cutoffs win back at least this fraction of the low-k loss."}
      low_like_none: {type: number, minimum: 0, maximum: 1, description: "Low error levels within this of no errors (whole window and low-k corner)."}
      gaussian_clean: {type: number, minimum: 0, maximum: 1, description: "Gaussian beam, perfect calibration: at least this fraction of the window clean."}
      gain_delay: {$ref: "#/definitions/positive", description: "Gain-error power above this delay (s) counts as fine spectral structure (Figs. 3, 10)."}
      gain_rms_range: {type: array, minItems: 2, maxItems: 2, items: {$ref: "#/definitions/nonneg"}, description: "The range of gain-error rms called inaccurate at the 1-10 % level (Sec. 4)."}
      ripple_gains: {type: array, items: {type: string, pattern: "^[a-z][a-z0-9]*$"}, description: "Gain structures run without antenna errors for the 0.1 % remark (Sec. 2.3)."}
      ripple_collapse: {type: number, minimum: 0, maximum: 1, description: "With the ripple, the low-k clean fraction at most this fraction of that with smooth gains."}
  sweeps:
    description: "Extra scenarios for window.csv: each entry's lists are crossed (cartesian product), for every seed."
    type: array
    items:
      type: object
      additionalProperties: false
      required: [arrays, beams, errors, cuts]
      properties:
        arrays: {type: array, minItems: 1, items: {type: string}, description: "Keys of arrays."}
        beams: {type: array, minItems: 1, items: {enum: [airy, gaussian, poly, uvbeam]}, description: "Beams (uvbeam needs beam.uvbeam_file)."}
        errors: {type: array, minItems: 1, items: {type: string, pattern: "^[a-z][a-z0-9.-]*$"}, description: "{errors} names."}
        cuts: {type: array, minItems: 1, items: {type: string, pattern: "^(?:nocut|(?:gauss|cut)(?:[1-9][0-9]{0,5}(?:\\.[0-9]{0,5}[1-9])?|0\\.[0-9]{0,5}[1-9]))$"}, description: "Weightings: nocut, cutX, gaussX."}
        seeds: {type: array, minItems: 1, uniqueItems: true, items: {type: integer, minimum: 0}, description: "Seeds of this entry (default: seeds)."}
        noise: {type: array, minItems: 1, items: {type: string, pattern: "^[a-z][a-z0-9]*$"}, description: "Noise levels (none or keys of noise.levels)."}
        fields: {type: array, minItems: 1, items: {type: string, pattern: "^lst[0-9]+(\\.[0-9]+)?h$"}, description: "Fields, lstHh."}
        gains: {type: array, minItems: 1, items: {type: string, pattern: "^[a-z][a-z0-9]*$"}, description: "Gain structures (smooth or keys of gain_structures)."}
        smoothing: {type: array, minItems: 1, items: {type: string, pattern: "^[a-z][a-z0-9]*$"}, description: "Smoothers of the gain solutions (none or keys of smoothing)."}
        filters: {type: array, minItems: 1, items: {type: string, pattern: "^[a-z][a-z0-9]*$"}, description: "Delay filters before the power spectrum (none or keys of filters)."}
        diffuse: {type: array, minItems: 1, items: {type: string, pattern: "^[a-z][a-z0-9]*$"}, description: "Diffuse skies added to the point sources (none or keys of diffuse)."}
