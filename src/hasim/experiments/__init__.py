"""Experiments of the thesis, one module each (:mod:`.violation_rates`: 3D Fig. 3.5)."""
