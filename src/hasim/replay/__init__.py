"""Browser replay of recorded trajectories: one self-contained HTML file.

The page holds the trajectories (display units, see :mod:`hasim.replay.frames`), a small
player (play / pause, time slider, speed) and plotly.js inlined from the ``plotly`` package
(extra ``view``: ``pip install "hasim[view]"``), so it opens without a network. Plan view
(east/north [nm]) and, in 3D, the altitude profile (east [nm] vs altitude [ft]); aircraft are
coloured by pilot level, UAS are cyan triangles, losses of separation are ringed; hovering an
aircraft shows its name, altitude [ft] and speed [kt].
"""

from __future__ import annotations

import html
import json
from importlib.resources import files
from pathlib import Path

from .frames import replay_data

__all__ = ["load_table", "replay_data", "replay_html", "write_replay"]


def _plotly_js() -> str:
    from ..extras import require

    return require("plotly.offline", "view", "the browser replay").get_plotlyjs()


def replay_html(table, *, title: str | None = None, **kw) -> str:
    """The replay page of ``table`` (a hasim trajectory table) as HTML text."""
    data = replay_data(table, **kw)
    if title:
        data["title"] = title
    blob = json.dumps(data, separators=(",", ":"), allow_nan=False).replace("</", "<\\/")
    page = files("hasim.replay").joinpath("template.html").read_text(encoding="utf-8")
    page = page.replace("__TITLE__", html.escape(data["title"]))
    page = page.replace("__DATA__", blob)
    return page.replace("/*PLOTLY_JS*/", _plotly_js())


def write_replay(table, path, **kw) -> Path:
    """Write the replay page to ``path`` (``.html``)."""
    path = Path(path)
    if path.suffix.lower() != ".html":
        raise ValueError(f"{path}: the replay is an HTML page; the name must end in .html")
    text = replay_html(table, source=kw.pop("source", str(path)), **kw)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(path)
    return path


def load_table(path):
    """A trajectory table from Parquet, with a one-line error naming the file."""
    import pyarrow.parquet as pq

    try:
        return pq.read_table(path)
    except FileNotFoundError:
        raise FileNotFoundError(f"{path}: no such file") from None
    except (OSError, ValueError) as exc:
        raise ValueError(f"{path}: not a readable Parquet file ({exc})") from None
