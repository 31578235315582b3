"""Reporting: figures, tables, claims, captions, the manuscript's numbers, generated docs, export."""
