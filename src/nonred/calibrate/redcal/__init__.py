"""Redundant-baseline calibration: logcal, lincal, degeneracies, cutoffs.

Data model
----------
``vis_obs`` has shape ``(n_freq, n_bl)``. Baseline ``b`` joins antennas
``i = ant1[b]`` and ``j = ant2[b]`` and belongs to redundant group
``g = bl_group[b]`` with orientation ``s = bl_sign[b]``; its model is

    ``g_i conj(g_j) V_g``          if ``s = +1``,
    ``g_i conj(g_j) conj(V_g)``    if ``s = -1``.

Internally a baseline with ``s = -1`` is turned into an ``s = +1`` one by
conjugating its data and swapping its two antennas (``conj(V_obs_ij)``
is the visibility of the pair ``(j, i)``, whose vector is the group's
canonical one). Gains have shape ``(n_freq, n_ant)`` and unique (group)
visibilities ``(n_freq, n_group)``; every channel is an independent
problem and all solvers are vectorised over channels, in chunks that
bound the memory.

The four degeneracies
---------------------
The model is unchanged by ``g_i -> g_i exp(eta + i (phi0 + k . x_i))``
together with ``V_g -> V_g exp(-2 eta + i k . b_g)``, where ``x_i`` are the
*nominal* antenna positions and ``b_g`` the group's canonical vector
(``x_j - x_i`` of an ``s = +1`` member). [Proof: the product
``g_i conj(g_j)`` picks up ``exp(2 eta + i k . (x_i - x_j)) =
exp(2 eta - i k . b_g)``, which the change of ``V_g`` cancels; for an
``s = -1`` member the conjugated factor cancels in the same way.] For a
planar array this is four real directions (amplitude, overall phase, two
phase gradients); for an array with height variation the gradient along
``up`` is a fifth one and is handled in the same way.

Noise convention (for the thermal-noise checks)
-----------------------------------------------
"Noise N" means the rms of *each real component* of the complex noise
(``n = N (a + i b)`` with ``a, b`` standard normal, so ``E|n|^2 = 2 N^2``).
With that convention ``ln|V_obs|`` has variance ``(N/S)^2`` to first order,
so the logcal amplitude covariance is ``(A^T A)^-1 (N/S)^2`` and
:func:`nonred.instrument.layout.thermal_gain_error` (the Table 2 numbers of Orosz et
al. 2019) is the expected scatter of ``ln|g_i|`` in units of ``N/S``.

Plans
-----
What depends only on the layout and the weighting (which baselines have
non-zero weight, the cutoff) is built once in a :class:`RedcalPlan`
(:func:`calibration_plan` for :func:`calibrate`) and passed to
:func:`lincal`, :func:`logcal` and :func:`calibrate` for every data set of
a track (see :mod:`nonred.calibrate.redcal.plan`).

Each name is imported from the module that defines it (``from nonred.calibrate.redcal.calibration import
calibrate``, ``...lincal import lincal``): this file imports nothing, so that a job that runs only the
solver does not load the diagnostics' scipy.signal.
"""
