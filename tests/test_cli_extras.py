"""The first-run compile notice and the one-line errors for missing optional packages."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest


def _hasim(args, env_extra, code=None):
    import os

    env = {**os.environ, **env_extra}
    cmd = [sys.executable, "-c", code] if code else [sys.executable, "-m", "hasim", *args]
    return subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600)


def test_compile_notice_on_the_first_run_only(tmp_path):
    env = {"NUMBA_CACHE_DIR": str(tmp_path / "numba")}
    first = _hasim(["encounter", "--angle", "90", "--json"], env)
    assert first.returncode == 0, first.stderr
    assert first.stderr.count("compiling kernels (first run only)") == 1
    second = _hasim(["encounter", "--angle", "90", "--json"], env)
    assert second.returncode == 0 and "compiling" not in second.stderr
    assert json.loads(first.stdout)["metrics_si"] == json.loads(second.stdout)["metrics_si"]


def test_3d_training_without_torch_names_the_extra(tmp_path):
    code = (
        "import sys; sys.modules['torch'] = None\n"
        "from hasim.cli import main\n"
        f"sys.exit(main(['train', '--framework', '3d', '--level', '1', '--quick', "
        f"'--out', {str(tmp_path)!r}]))"
    )
    res = _hasim([], {}, code)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert lines == [
        'hasim train: error: 3D training needs PyTorch: pip install "hasim[nfq]" (it trains '
        "the NFQ networks; simulating with trained pilots never needs it)"
    ]


def test_replay_without_plotly_names_the_extra(tmp_path):
    code = (
        "import sys; sys.modules['plotly'] = None; sys.modules['plotly.offline'] = None\n"
        "from hasim.cli import main\n"
        f"sys.exit(main(['encounter', '--angle', '90', '--view', {str(tmp_path / 'r.html')!r}]))"
    )
    res = _hasim([], {}, code)
    assert res.returncode == 2
    assert 'pip install "hasim[view]"' in res.stderr and "Traceback" not in res.stderr


class _Flown(Exception):
    pass


def test_the_warm_up_flies_only_when_the_cache_lacks_the_kernels(monkeypatch, capsys):
    """A warm cache: nothing is loaded up front (a pool's parent never needs the kernels);
    an empty or unreadable cache: the tiny episode compiles them, the notice says so."""
    import types

    import hasim.cli._common as common
    import hasim.engine.kernel as kernel
    import hasim.simulation as sim

    def fly(*a, **k):
        raise _Flown

    # kernels not yet loaded in this process, whatever ran before in it
    monkeypatch.setattr(kernel, "advance_kernel", types.SimpleNamespace(signatures=[]))
    monkeypatch.setattr(sim, "run_episode", fly)
    monkeypatch.setattr(common, "_kernels_cached", lambda kernels: True)
    common.warm_up_kernels()
    assert "compiling" not in capsys.readouterr().err
    monkeypatch.setattr(common, "_kernels_cached", lambda kernels: False)
    with pytest.raises(_Flown):
        common.warm_up_kernels()
    assert "compiling kernels (first run only)" in capsys.readouterr().err
    monkeypatch.setattr(common, "_kernels_cached", lambda kernels: None)
    with pytest.raises(_Flown):
        common.warm_up_kernels(delay=60.0)
    assert "compiling" not in capsys.readouterr().err
