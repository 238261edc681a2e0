"""Validation of the simulator against recorded or validated models (thesis 2.3.2)."""
