"""``c_unit``: a C file with its own headers in place of the lines that include them, which
compiles alone (``blocks.jung_hsia.compiled.nn.NN_C``, which the tanh test builds with a wrapper)."""
from __future__ import annotations

import shutil
import subprocess

import pytest

from blocks.codegen.build import CFLAGS, compiler
from blocks.codegen.csource import c_file, c_unit

PACKAGE = "blocks.jung_hsia.compiled"
# c_unit is the toolkit's, its one user the study's NN C: the tests read that file
pytestmark = pytest.mark.study


def test_the_header_s_text_stands_where_the_file_includes_it():
    header, text = c_file("nn_lanes.h", PACKAGE), c_file("nn_batch.c", PACKAGE)
    unit = c_unit("nn_batch.c", ("nn_lanes.h",), PACKAGE)
    includes = text.count('#include "nn_lanes.h"\n')
    assert includes == 2  # one lane and the lockstep lanes
    assert '#include "nn_lanes.h"' not in unit
    assert unit.count(header.rstrip("\n")) == includes
    # the rest as it was: taking the header's text out again gives the file back
    assert unit.replace(header.rstrip("\n"), '#include "nn_lanes.h"') == text


def test_a_header_the_file_does_not_include_is_an_error():
    with pytest.raises(ValueError, match=r'nn_batch.c does not include "puma_lanes.h"'):
        c_unit("nn_batch.c", ("puma_lanes.h",), PACKAGE)


def test_the_unit_compiles_alone(tmp_path):
    """In a folder that holds no header of the package."""
    cc = compiler()
    if shutil.which(cc[0]) is None:
        pytest.skip(f"no C compiler '{cc[0]}' on PATH")
    from blocks.jung_hsia.compiled.nn import NN_HEADERS

    (tmp_path / "unit.c").write_text(c_unit("nn_batch.c", NN_HEADERS, PACKAGE))
    flags = [f for f in CFLAGS if f not in ("-shared", "-fPIC")] + ["-Wpedantic"]
    proc = subprocess.run([*cc, *flags, "-c", "unit.c", "-o", "unit.o"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
