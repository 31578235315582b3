"""Point-source sky model and the geometry of the simulated field.

The sky of Orosz et al. (2019, Sec. 2.1) is a set of GLEAM point sources
brighter than 15 Jy at 151 MHz, each with a power-law spectrum
``S(nu) = S151 (nu / 151 MHz)**alpha``. The field is observed at zenith by a
drift-scan array at HERA's latitude when the local sidereal time equals
RA = 10 h; only sources above the horizon contribute to the visibilities.

The package is split along these seams:

* :mod:`~nonred.sky.readers` -- the catalogue tables a user may have (the
  project CSV layout of ``resources/gleam_bright.csv``, VizieR's GLEAM
  extragalactic catalogue VIII/100/gleamegc and the G4Jy catalogue VIII/105,
  as CSV, VOTable or FITS), all behind :func:`read_catalog`;
* :mod:`~nonred.sky.vizier` -- an optional VizieR download
  (:func:`fetch_vizier_gleam`, needs astroquery);
* :mod:`~nonred.sky.synthetic` -- an offline default,
  :func:`synthetic_catalog`, drawn from published GLEAM statistics;
* :mod:`~nonred.sky.geometry` -- per-channel fluxes (:func:`spectral_flux`),
  direction cosines for a zenith pointing (:func:`source_lmn`, exact
  spherical trigonometry), the horizon cut (:func:`above_horizon`) and both
  together (:func:`field_sources`); :mod:`~nonred.sky.astrometry` does the
  same through astropy.coordinates (:func:`source_lmn_astropy`,
  :func:`lst_time`) as a cross-check;
* :mod:`~nonred.sky.catalog` -- the catalogue Dataset and its plain-words
  description (:func:`sky_label`).

Catalogues are :class:`xarray.Dataset` objects with dimension ``source`` and
variables ``ra``, ``dec`` (deg, J2000), ``flux`` (Jy at the reference
frequency), ``spectral_index`` and ``name``; attributes ``ref_freq`` (Hz),
``ref_freq_units``, ``origin`` (the technical provenance: file layout,
columns, selection) and ``label`` (what the sky is, in words a reader
understands, e.g. "GLEAM, 126 sources > 15 Jy at 151 MHz").

Direction cosines are ``(l, m, n)`` = (east, north, up) components of the unit
vector towards the source in the local horizon frame.

Each name is imported from the module that defines it (``from nonred.sky.geometry import field_sources``):
this file imports nothing, so that importing one module of the package (the diffuse sky's, say) does not
load astropy.coordinates for the others.
"""
