$schema: "https://json-schema.org/draft/2020-12/schema"
description: Configuration of the nonred pipeline (see config/config.yaml for the meaning of each key)
type: object
additionalProperties: false
definitions:
  positive: {type: number, exclusiveMinimum: 0}
  nonneg: {type: number, minimum: 0}
  levels:
    type: object
    additionalProperties: false
    required: [low, fiducial, high]
    properties:
      low: {$ref: "#/definitions/nonneg"}
      fiducial: {$ref: "#/definitions/nonneg"}
      high: {$ref: "#/definitions/nonneg"}
  cutlist:
    type: array
    items: {$ref: "#/definitions/positive"}
    uniqueItems: true
required: [arrays, frequency, sky, beam, errors, gains, gain_structures, noise, error_sets, seeds, figure_seed, calibration, tables, pspec, signal, metrics, claims, sweeps]
properties:
  arrays:
    type: object
    minProperties: 1
    propertyNames: {pattern: "^[A-Za-z][A-Za-z0-9]*$"}
    required: [hera]
    additionalProperties:
      type: object
      additionalProperties: false
      required: [hex_num, sep]
      properties:
        hex_num: {type: integer, minimum: 3}
        sep: {$ref: "#/definitions/positive"}
        split: {type: boolean, default: true}
  frequency:
    type: object
    additionalProperties: false
    required: [start, stop, n_chan]
    properties:
      start: {$ref: "#/definitions/positive"}
      stop: {$ref: "#/definitions/positive"}
      n_chan: {type: integer, minimum: 8}
  sky:
    type: object
    additionalProperties: false
    required: [source, min_flux, ra0_deg, lat_deg]
    properties:
      source: {enum: [synthetic, file]}
      path: {type: string}
      min_flux: {$ref: "#/definitions/nonneg"}
      bad_flux: {enum: [error, drop], default: error}
      synthetic_seed: {type: integer, minimum: 0, default: 0}
      ra0_deg: {type: number, minimum: 0, exclusiveMaximum: 360}
      lat_deg: {type: number, minimum: -90, maximum: 90}
  beam:
    type: object
    additionalProperties: false
    required: [aperture, ref_freq]
    properties:
      aperture: {$ref: "#/definitions/positive"}
      ref_freq: {$ref: "#/definitions/positive"}
      baseline: {enum: [sqrt_power, voltage], default: sqrt_power}
  errors:
    type: object
    additionalProperties: false
    required: [position, beamsize, pointing]
    properties:
      position: {$ref: "#/definitions/levels"}
      beamsize: {$ref: "#/definitions/levels"}
      pointing: {$ref: "#/definitions/levels"}
  gains:
    type: object
    additionalProperties: false
    required: [amp_sigma, delay_sigma]
    properties:
      amp_sigma: {$ref: "#/definitions/nonneg"}
      delay_sigma: {$ref: "#/definitions/nonneg"}
  seeds:
    type: array
    minItems: 1
    uniqueItems: true
    items: {type: integer, minimum: 0}
  figure_seed: {type: integer, minimum: 0}
  calibration:
    type: object
    additionalProperties: false
    required: [tol, max_iter, cutoffs]
    properties:
      tol: {$ref: "#/definitions/positive"}
      max_iter: {type: integer, minimum: 1}
      cutoffs: {$ref: "#/definitions/cutlist"}
  tables:
    type: object
    additionalProperties: false
    required: [cutoffs]
    properties:
      cutoffs: {$ref: "#/definitions/cutlist"}
  pspec:
    type: object
    additionalProperties: false
    required: [taper, cosmology]
    properties:
      taper: {type: string}
      cosmology: {enum: [Planck13, Planck15, Planck18, WMAP9]}
  signal:
    type: object
    additionalProperties: false
    required: [source, path]
    properties:
      source: {enum: [table, 21cmfast]}
      path: {type: string}
      redshift: {$ref: "#/definitions/positive"}
      box_len: {$ref: "#/definitions/positive"}
      hii_dim: {type: integer, minimum: 16}
      seed: {type: integer, minimum: 0}
      zeta: {$ref: "#/definitions/positive"}
      r_mfp: {$ref: "#/definitions/positive"}
      tvir: {$ref: "#/definitions/positive"}
  metrics:
    type: object
    additionalProperties: false
    required: [lowk_kperp, lowk_kpar]
    properties:
      lowk_kperp: {$ref: "#/definitions/positive"}
      lowk_kpar: {$ref: "#/definitions/positive"}
  gain_structures:
    type: object
    propertyNames: {pattern: "^[a-z][a-z0-9]*$"}
    additionalProperties:
      type: object
      additionalProperties: false
      properties:
        ripple: {$ref: "#/definitions/nonneg"}
        reflection_delay_s: {$ref: "#/definitions/nonneg"}
        reflection_amplitude: {$ref: "#/definitions/nonneg"}
        tracked: {type: boolean, default: false}
  smoothing:
    description: "Frequency smoothers of the gain solutions (the `_smooth-<name>` axis of cal and pspec names): name -> DPSS least-squares fit as hera_cal smooth_cal does it."
    type: object
    propertyNames: {pattern: "^[a-z][a-z0-9]*$", not: {const: none}}
    additionalProperties:
      type: object
      additionalProperties: false
      required: [freq_scale_mhz, eigenval_cutoff]
      properties:
        freq_scale_mhz: {$ref: "#/definitions/positive", description: "Frequency scale, MHz: the kept delays are |tau| < 1 / freq_scale."}
        eigenval_cutoff: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1, description: "DPSS modes with concentration eigenvalue above this are kept."}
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
    type: object
    additionalProperties: false
    required: [sefd_jy, levels]
    properties:
      sefd_jy: {$ref: "#/definitions/positive"}
      levels:
        type: object
        propertyNames: {pattern: "^[a-z][a-z0-9]*$", not: {const: none}}
        additionalProperties: {$ref: "#/definitions/positive"}
  error_sets:
    type: object
    propertyNames: {pattern: "^[a-z][a-z0-9]*$"}
    additionalProperties:
      type: object
      additionalProperties: false
      properties:
        position: {$ref: "#/definitions/nonneg"}
        beamsize: {$ref: "#/definitions/nonneg"}
        pointing: {$ref: "#/definitions/nonneg"}
  study:
    type: object
    additionalProperties: false
    required: [array, beam, seeds, weightings, slices]
    properties:
      array: {type: string}
      beam: {enum: [airy, gaussian]}
      seeds: {type: array, minItems: 1, uniqueItems: true, items: {type: integer, minimum: 0}}
      weightings: {type: array, minItems: 1, items: {type: string, pattern: "^(?:nocut|(?:gauss|cut)(?:[1-9][0-9]{0,5}(?:\\.[0-9]{0,5}[1-9])?|0\\.[0-9]{0,5}[1-9]))$"}}
      slices:
        type: object
        minProperties: 1
        propertyNames: {pattern: "^[a-z][a-z0-9]*$"}
        additionalProperties:
          type: object
          additionalProperties: false
          properties:
            errors: {type: array, minItems: 1, items: {type: string}}
            noise: {type: array, minItems: 1, items: {type: string}}
            fields: {type: array, minItems: 1, items: {type: string, pattern: "^lst[0-9]+(\\.[0-9]+)?h$"}}
            gains: {type: array, minItems: 1, items: {type: string}}
            smoothing: {type: array, minItems: 1, items: {type: string}, description: "Smoothers of the gain solutions (none or names of `smoothing`)."}
            filters: {type: array, minItems: 1, items: {type: string}, description: "Delay filters before the power spectrum (none or names of `filters`)."}
            weightings: {type: array, minItems: 1, items: {type: string, pattern: "^(?:nocut|(?:gauss|cut)(?:[1-9][0-9]{0,5}(?:\\.[0-9]{0,5}[1-9])?|0\\.[0-9]{0,5}[1-9]))$"}}
            seeds: {type: array, minItems: 1, uniqueItems: true, items: {type: integer, minimum: 0}}
  claims:
    type: object
    additionalProperties: false
    required: [table2, gain_error_decimals, fig2_levels, fig2_tolerance_dex, fig2_comparable_factor, window_drop,
               lowk_empty, recover, low_like_none, gaussian_clean, gain_delay, gain_rms_range, ripple_gains,
               ripple_collapse]
    properties:
      table2:
        type: array
        items:
          type: object
          additionalProperties: false
          required: [cutoff, n_bl, n_group, median_gain_error]
          properties:
            cutoff: {anyOf: [{enum: [minimum, none]}, {$ref: "#/definitions/positive"}]}
            n_bl: {type: integer, minimum: 0}
            n_group: {type: integer, minimum: 0}
            median_gain_error: {$ref: "#/definitions/positive"}
      gain_error_decimals: {type: integer, minimum: 0, maximum: 12}
      fig2_levels:
        type: object
        additionalProperties: {$ref: "#/definitions/positive"}
      fig2_tolerance_dex: {$ref: "#/definitions/positive"}
      fig2_comparable_factor: {type: number, minimum: 1}
      window_drop: {type: number, minimum: 0, maximum: 1}
      lowk_empty: {type: number, minimum: 0, maximum: 1}
      recover: {type: number, minimum: 0, maximum: 1}
      low_like_none: {type: number, minimum: 0, maximum: 1}
      gaussian_clean: {type: number, minimum: 0, maximum: 1}
      gain_delay: {$ref: "#/definitions/positive"}
      gain_rms_range: {type: array, minItems: 2, maxItems: 2, items: {$ref: "#/definitions/nonneg"}}
      ripple_gains: {type: array, items: {type: string, pattern: "^[a-z][a-z0-9]*$"}}
      ripple_collapse: {type: number, minimum: 0, maximum: 1}
  sweeps:
    type: array
    items:
      type: object
      additionalProperties: false
      required: [arrays, beams, errors, cuts]
      properties:
        arrays: {type: array, minItems: 1, items: {type: string}}
        beams: {type: array, minItems: 1, items: {enum: [airy, gaussian]}}
        errors: {type: array, minItems: 1, items: {type: string, pattern: "^[a-z][a-z0-9.-]*$"}}
        cuts: {type: array, minItems: 1, items: {type: string, pattern: "^(?:nocut|(?:gauss|cut)(?:[1-9][0-9]{0,5}(?:\\.[0-9]{0,5}[1-9])?|0\\.[0-9]{0,5}[1-9]))$"}}
        seeds: {type: array, minItems: 1, uniqueItems: true, items: {type: integer, minimum: 0}}
        noise: {type: array, minItems: 1, items: {type: string, pattern: "^[a-z][a-z0-9]*$"}}
        fields: {type: array, minItems: 1, items: {type: string, pattern: "^lst[0-9]+(\\.[0-9]+)?h$"}}
        gains: {type: array, minItems: 1, items: {type: string, pattern: "^[a-z][a-z0-9]*$"}}
        smoothing: {type: array, minItems: 1, items: {type: string, pattern: "^[a-z][a-z0-9]*$"}}
        filters: {type: array, minItems: 1, items: {type: string, pattern: "^[a-z][a-z0-9]*$"}}
