"""The ``study`` marks are honest where collection can tell: without the study
(``BLOCKS_WITHOUT_STUDY=1``, tests/conftest.py) the suite collects without an error exactly the
tests this session has not marked ``study``. A toolkit module that imports the study at its top
is a collection error there, and an unmarked test is never dropped. Whether an unmarked test
also *runs* without the study is what the suite's second run in ``.ci/run`` shows."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_without_the_study_the_suite_collects_exactly_the_tests_not_marked_study(request):
    proc = subprocess.run([sys.executable, "-m", "pytest", "--collect-only", "-q", "-p", "no:cacheprovider",
                           str(ROOT / "tests")], cwd=ROOT, capture_output=True, text=True, timeout=600,
                          env={**os.environ, "BLOCKS_WITHOUT_STUDY": "1"})
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-2000:]
    collected = {line for line in proc.stdout.splitlines() if "::" in line}
    here = request.session.items  # this session's tests, the study's marked by the conftest
    marked = {item.nodeid for item in here if item.get_closest_marker("study") is not None}
    unmarked = {item.nodeid for item in here} - marked
    assert request.node.nodeid in collected  # the listing is of node ids as this session's
    assert not unmarked - collected, sorted(unmarked - collected)[:20]
    assert not marked & collected, sorted(marked & collected)[:20]
