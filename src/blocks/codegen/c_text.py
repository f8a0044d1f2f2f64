"""C text from Python values: identifiers, comments, string and number literals, macros, the
C types of numpy arrays (for the generated programs of :mod:`blocks.codegen.export_c`)."""
from __future__ import annotations

import ctypes
import math
import re

import numpy as np

_KEYWORDS = frozenset(
    "auto break case char const continue default do double else enum extern float for goto if "
    "inline int long register restrict return short signed sizeof static struct switch typedef "
    "union unsigned void volatile while _Bool _Complex _Imaginary NULL m".split())


def identifier(text: str) -> str:
    """A C identifier for ``text`` (a block or field name): other characters become '_', and a
    keyword (or the model's own ``m``) gets a trailing '_'."""
    name = re.sub(r"\W", "_", text)
    name = name if name and not name[0].isdigit() else "_" + name
    return name + "_" if name in _KEYWORDS else name


def comment(text: str) -> str:
    """``text`` safe inside a C comment (a parameter such as Product's ops ``'*/'`` would end it)."""
    return str(text).replace("*/", "* /").replace("/*", "/ *")


def c_string(text: str) -> str:
    """A C string literal of ``text``."""
    return '"' + str(text).replace("\\", "\\\\").replace('"', '\\"') + '"'


def c_double(x: float) -> str:
    """A C double literal that reads back as ``x`` exactly (NAN and HUGE_VAL for the others)."""
    if math.isnan(x):
        return "NAN"
    if math.isinf(x):
        return "HUGE_VAL" if x > 0 else "-HUGE_VAL"
    text = repr(float(x))
    return text if any(c in text for c in ".en") else text + ".0"


def literal(value, c_type: str) -> str:
    """``value`` as a literal of ``c_type``."""
    return c_double(float(value)) if c_type in ("double", "float") else str(int(value))


def numbers(values, c_type: str, per_line: int = 6, indent: str = "    ") -> str:
    """``values`` as an initialiser list of ``c_type`` literals, ``per_line`` to a line."""
    items = [literal(v, c_type) for v in values]
    return (",\n" + indent).join(", ".join(items[i:i + per_line])
                                 for i in range(0, len(items), per_line))


def dtype_c(dtype: np.dtype) -> str | None:
    """The C type of a numpy array's elements, or None."""
    if dtype == np.float64:
        return "double"
    if dtype.kind in "iu":
        for c_type, ct in (("long", ctypes.c_long), ("int", ctypes.c_int),
                           ("long long", ctypes.c_longlong), ("short", ctypes.c_short),
                           ("signed char", ctypes.c_byte)):
            if ctypes.sizeof(ct) == dtype.itemsize:
                return ("unsigned " + c_type.replace("signed ", "")) if dtype.kind == "u" else c_type
    return None


def signal_macro(prefix: str, signal: str) -> str:
    """The macro of ``signal``'s first column in the program ``prefix`` (``PI_LOOP_CTL_I_Y``)."""
    return f"{prefix.upper()}_{identifier(signal).upper()}"
