"""Hostile YAML that is valid YAML: nested aliases must not expand exponentially."""
import time

import pytest

from blocks import DiagramError
from blocks.io import diagram_from_text


def nested_aliases(levels: int) -> str:
    """A list whose last item has 10**levels leaves if every alias were copied."""
    items = ["&a0 [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]"]
    for i in range(1, levels + 1):
        items.append(f"&a{i} [" + ", ".join([f"*a{i - 1}"] * 10) + "]")
    return "[" + ", ".join(items) + "]"


def test_aliases_inside_params_are_shared_not_copied():
    text = "\n".join(["T: 0.01", "blocks:", "  c:", "    type: Constant", "    params:",
                      f"      value: {nested_aliases(8)}"])
    start = time.perf_counter()
    with pytest.raises(DiagramError) as info:
        diagram_from_text(text)
    assert "parameter 'value'" in str(info.value)
    assert len(str(info.value)) < 2000  # the message shows a short form, not 10**9 numbers
    assert time.perf_counter() - start < 5.0
