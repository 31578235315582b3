"""Analysis: delay power spectra, the delay filter, the 21 cm signal, the window metrics."""
