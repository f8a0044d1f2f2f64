"""Every block type shipped with blocks, registered by importing its package.

Diagram files may only name types found here (or registered by the user's own Python code):
YAML never imports modules.
"""
from __future__ import annotations

import importlib

from .core.block import REGISTRY, Registry

# Packages whose import registers block types; order is irrelevant.
BLOCK_PACKAGES = ("blocks.library", "blocks.arm", "blocks.nn.block", "blocks.fmu.block")


def registry() -> Registry:
    """The registry with every shipped block type loaded."""
    for name in BLOCK_PACKAGES:
        importlib.import_module(name)
    return REGISTRY
