import os
import sys

import pytest

sys.path.insert(0, os.path.dirname(__file__))


@pytest.fixture(autouse=True)
def own_config(tmp_path_factory, monkeypatch):
    """Every test starts without a user config (no trusted folders, no include path) and with a fresh look
    at installed entry points; ``config(text)`` writes one."""
    from armbt.bt.trust import forget_installed

    path = tmp_path_factory.mktemp("config") / "config.yaml"
    monkeypatch.setenv("ARMBT_CONFIG", str(path))
    forget_installed()
    yield path
    forget_installed()
