"""The study beyond the paper: its plan and rows, time tracks, the answer for HERA."""
