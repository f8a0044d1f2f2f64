"""The package's C files, read as the libraries and FMUs are built from them.

Every C source of blocks is a real ``.c`` or ``.h`` file next to the Python that loads it,
shipped as package data (``pyproject.toml``), so that editors, formatters and compilers see
it (``tests/codegen/test_c_files.py`` compiles each with ``-Wall -Wextra -Werror``).  What
must be generated from a model (the PUMA's coefficient tables, an LTI system's matrices) is
written as data into a small generated header the real files include.  The few numbers
Python needs from the C (the lockstep lane count, the NN's size limits, the sine's
coefficients) are read from the C by :func:`c_define` and :func:`c_doubles`, so each has one
home.
"""
from __future__ import annotations

import functools
import re
from importlib import resources

__all__ = ["c_file", "c_unit", "c_define", "c_doubles"]


@functools.lru_cache(maxsize=None)
def c_file(name: str, package: str = "blocks.codegen") -> str:
    """The text of C file ``name`` of ``package`` (works from an installed wheel).  Read once
    per process: a library is keyed by its sources' text, so an edited file builds anew in
    the next process."""
    return resources.files(package).joinpath(name).read_text(encoding="utf-8")


def c_unit(name: str, headers: tuple[str, ...], package: str = "blocks.codegen") -> str:
    """C file ``name`` of ``package`` as one translation unit: each line ``#include "<h>"`` of
    a header ``h`` in ``headers`` (files of the same package) replaced by that header's text,
    so that the text compiles alone, in a folder without the headers (a test that appends a
    wrapper to it).  ValueError if a header is included nowhere, so a file that stops
    including it is noticed.  Libraries are built from the real files instead."""
    text = c_file(name, package)
    for header in headers:
        include = re.compile(rf'^#include "{re.escape(header)}"[ \t]*$', re.MULTILINE)
        if not include.search(text):
            raise ValueError(f"{name} does not include \"{header}\"")
        body = c_file(header, package)
        text = include.sub(lambda _: body.rstrip("\n"), text)
    return text


def c_define(text: str, name: str) -> int:
    """The integer of ``#define <name> <integer>`` in C text ``text``; ValueError if absent."""
    found = re.search(rf"^#define {re.escape(name)} (\d+)\b", text, re.MULTILINE)
    if not found:
        raise ValueError(f"no '#define {name} <integer>' in the C text")
    return int(found.group(1))


def c_doubles(text: str, name: str) -> tuple[float, ...]:
    """The values of the C array ``name`` in C text ``text``: ``static const double
    <name>[N] = {…};`` (decimal literals, as Python's repr writes them); ValueError if
    absent."""
    found = re.search(rf"static const double {re.escape(name)}\[\w*\] = \{{([^}}]*)\}};", text)
    if not found:
        raise ValueError(f"no 'static const double {name}[] = {{...}};' in the C text")
    body = re.sub(r"/\*.*?\*/", " ", found.group(1), flags=re.DOTALL)
    return tuple(float(v) for v in body.replace(",", " ").split())
