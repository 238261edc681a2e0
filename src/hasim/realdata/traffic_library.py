"""ADS-B states from the ``traffic`` package (X. Olive): its objects and bundled samples.

``traffic`` (``pip install traffic``) holds trajectories as a pandas DataFrame in its own
column convention (timestamp, icao24, callsign, latitude, longitude, altitude [ft],
groundspeed [kt], track [deg], vertical_rate [ft/min]), the one :mod:`hasim.realdata.adsb`
reads. :func:`load_traffic` takes a ``traffic.core.Traffic`` or ``Flight`` (anything with a
``data`` DataFrame) and applies :func:`hasim.realdata.adsb.load_states`'s cleaning, filters and
``window``.
"""

from __future__ import annotations

__all__ = ["load_traffic", "load_traffic_sample", "traffic_available"]


def traffic_available() -> bool:
    """True when the optional ``traffic`` package can be imported."""
    try:
        import traffic  # noqa: F401
    except ImportError:
        return False
    return True


def load_traffic(obj, *, source: str | None = None, **kw):
    """``load_states`` semantics on a ``traffic`` object (or a pandas DataFrame) in memory."""
    import pyarrow as pa

    from . import adsb

    data = getattr(obj, "data", obj)
    if not hasattr(data, "columns"):
        raise TypeError(
            f"load_traffic needs a traffic Traffic/Flight or a pandas DataFrame; got "
            f"{type(obj).__name__}"
        )
    table = pa.Table.from_pandas(data, preserve_index=False)
    src = source or f"<{type(obj).__name__}>"
    altitude = kw.pop("altitude", "baro")
    cols, names, lines = adsb._read_arrow(table, src, altitude)
    opts = {
        "strict": True,
        "speed_band": adsb.EN_ROUTE_BAND,
        "min_altitude": adsb.EN_ROUTE_FLOOR,
        "ref": None,
        "destination_distance": 200e3,
        "window": None,
        **kw,
    }
    return adsb._finish(cols, names, lines, src, **opts)


def load_traffic_sample(name: str = "switzerland", **kw):
    """:func:`load_traffic` on ``traffic.data.samples.<name>`` (needs ``traffic``).

    A collection holds many states per aircraft over hours: give ``window`` for a snapshot.
    """
    if not traffic_available():
        raise ImportError("load_traffic_sample needs the optional 'traffic' package")
    from traffic.data import samples

    return load_traffic(getattr(samples, name), source=f"traffic.data.samples.{name}", **kw)
