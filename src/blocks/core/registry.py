"""The registry of block types: the only names a diagram file may give as a block's ``type``
(YAML never imports code; :mod:`blocks.catalog` fills it with the toolkit's and plugins' types)."""
from __future__ import annotations

from dataclasses import dataclass, field

from .block import Block

@dataclass
class Registry:
    """Block types a diagram file may name. YAML never imports code: it only looks here."""

    types: dict[str, type[Block]] = field(default_factory=dict)

    def register(self, cls: type[Block]) -> type[Block]:
        name = cls.type_label()
        if name in self.types and self.types[name] is not cls:
            raise ValueError(f"block type '{name}' is registered twice")
        self.types[name] = cls
        return cls

    def get(self, name: str) -> type[Block]:
        return self.types[name]

    def __contains__(self, name: object) -> bool:
        return name in self.types

    def __iter__(self):
        return iter(sorted(self.types))


REGISTRY = Registry()


def register(cls: type[Block]) -> type[Block]:
    """Class decorator: make a block type available to diagram files under its ``type_name``."""
    return REGISTRY.register(cls)


__all__ = ["REGISTRY", "Registry", "register"]
