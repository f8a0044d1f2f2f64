"""Fixtures shared by the toolkit's and the study's tests."""
from __future__ import annotations

import subprocess
import sys

import pytest

_PROBE = ("import sys; from blocks.cli import _parser; _parser(['--help']); "
          "print(' '.join(m for m in sys.modules if m.startswith('blocks')))")


@pytest.fixture(scope="session")
def modules_blocks_help_imports() -> set[str]:
    """The blocks.* modules a fresh process has imported once it built `blocks --help`'s parser
    (what every command pays at start-up, before it does anything)."""
    proc = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return set(proc.stdout.split())
