import os
import sys

import pytest

sys.path.insert(0, os.path.dirname(__file__))
os.environ["ARMBT_CONFIG"] = os.path.join(os.path.dirname(__file__), "armbt-config.yaml")
import toys  # noqa: E402,F401  (registers the toy skills)


@pytest.fixture(autouse=True)
def clear_log():
    toys.LOG.clear()
    yield
