"""Interoperability with other air-traffic tools (BlueSky scenario files)."""
