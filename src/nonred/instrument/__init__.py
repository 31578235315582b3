"""Instruments: the array, the antennas' beams and errors, thermal noise."""
