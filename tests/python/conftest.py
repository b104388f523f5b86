"""Shared fixtures for the Python interop checks (run by scripts/test.sh)."""
import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def m2v_bin() -> Path:
    """The m2v binary built by `cargo build` (scripts/test.sh exports M2V_BIN)."""
    path = os.environ.get("M2V_BIN")
    if not path:
        pytest.fail("M2V_BIN is not set: run the suite through scripts/test.sh")
    return Path(path)


@pytest.fixture(scope="session")
def m2v():
    def run(*args, **kw):
        return subprocess.run([str(m2v_bin()), *args], check=True, capture_output=True,
                              text=True, **kw).stdout
    return run
