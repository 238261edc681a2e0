"""hasim: the Hybrid Airspace SIMulator.

Level-k pilots (tabular JSJ in 2D, NFQ in 3D) share the sky with UAS flying
waypoint plans under SAA1/SAA2 sense-and-avoid. All quantities are SI inside;
see :mod:`hasim.units` for the conversions used at the edges.
"""

__version__ = "0.1.0"
