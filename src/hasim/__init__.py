"""hasim: the Hybrid Airspace SIMulator.

Level-k pilots (tabular JSJ in 2D, NFQ in 3D) share the sky with UAS flying
waypoint plans under SAA1/SAA2 sense-and-avoid. All quantities are SI inside;
see :mod:`hasim.units` for the conversions used at the edges.

Entry points (imported on first use, so ``import hasim`` stays light):
:func:`hasim.run_scenario` (a scenario file, like ``hasim run``) and
:func:`hasim.encounter` (a single encounter, like ``hasim encounter``); both return a
:class:`hasim.result.RunResult`.
"""

__version__ = "0.1.0"
__all__ = ["encounter", "run_scenario"]


def __getattr__(name: str):
    if name in __all__:
        from . import api

        return getattr(api, name)
    raise AttributeError(f"module 'hasim' has no attribute {name!r}")
