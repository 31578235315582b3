"""Constants of the simulated field and of the GLEAM source counts."""

from __future__ import annotations

#: Reference frequency of the catalogue fluxes, Hz.
REF_FREQ = 151.0e6
#: Latitude of the simulated field centre (HERA), deg (Orosz et al. 2019).
HERA_LAT_DEG = -30.722
#: HERA's geodetic longitude (east), deg, used by the astropy check.
HERA_LON_DEG = 21.4283
#: HERA's height above the ellipsoid, m, used by the astropy check.
HERA_HEIGHT_M = 1051.0
#: RA of the zenith at the simulated time (LST = 10 h), deg.
FIELD_RA_DEG = 150.0
#: Number of GLEAM components above 15 Jy at 151 MHz (G4Jy/GLEAM EGC;
#: 126 of them have a fitted spectral index).
GLEAM_N_ABOVE_15JY = 157
#: Survey area quoted for these counts, sr.
GLEAM_AREA_SR = 7.56
