"""Safe YAML loading that remembers where every key and value came from.

Mappings load as :class:`LocatedDict`, sequences as :class:`LocatedList`; both carry the
:class:`SourceLocation` of themselves and of each entry, so later checks can point at the exact
line and column. Only YAML's plain types are constructed (``yaml.SafeLoader``): a diagram can
never import or run code. Plain scalars are typed by the YAML 1.2 core schema. Duplicate keys are an error rather than silently overwritten.
"""
from __future__ import annotations

import re
from pathlib import Path

import yaml

from ..core.errors import DiagramError, SourceLocation


class LocatedDict(dict):
    location: SourceLocation | None = None

    def __init__(self, *args, **kw):
        super().__init__(*args, **kw)
        self.key_locations: dict = {}
        self.value_locations: dict = {}

    def loc(self, key) -> SourceLocation | None:
        """Where the value of ``key`` is (or the mapping itself, if the key is absent)."""
        return self.value_locations.get(key, self.key_locations.get(key, self.location))

    def key_loc(self, key) -> SourceLocation | None:
        return self.key_locations.get(key, self.location)


class LocatedList(list):
    location: SourceLocation | None = None

    def __init__(self, *args):
        super().__init__(*args)
        self.item_locations: list = []

    def loc(self, index: int) -> SourceLocation | None:
        return self.item_locations[index] if index < len(self.item_locations) else self.location


def _mark(file: str, mark, within: tuple[str, ...] = ()) -> SourceLocation:
    return SourceLocation(file, mark.line + 1, mark.column + 1, within)


# Plain scalars are typed by the YAML 1.2 core schema (https://yaml.org/spec/1.2.2/#103-core-schema),
# not PyYAML's YAML 1.1 rules: 1e-3 is a number, 017 is 17, while 1:30, on, no, yes, 1_000 and
# 2024-01-01 stay strings. Only '<<' merge keys are kept from 1.1 (an extension 1.2 parsers share).
_CORE_12 = {
    "tag:yaml.org,2002:null": (r"^(?:~|null|Null|NULL|)$", ["~", "n", "N", ""]),
    "tag:yaml.org,2002:bool": (r"^(?:true|True|TRUE|false|False|FALSE)$", list("tTfF")),
    "tag:yaml.org,2002:int": (r"^(?:[-+]?[0-9]+|0o[0-7]+|0x[0-9a-fA-F]+)$", list("-+0123456789")),
    "tag:yaml.org,2002:float": (r"^(?:[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?"
                                r"|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$",
                                list("-+0123456789.")),
    "tag:yaml.org,2002:merge": (r"^(?:<<)$", ["<"]),
}


def _construct_int_12(loader, node):
    text = loader.construct_scalar(node)
    if text.startswith("0o"):
        return int(text[2:], 8)
    if text.startswith("0x"):
        return int(text[2:], 16)
    return int(text, 10)  # 017 is 17: no octal without 0o


def _construct_float_12(loader, node):
    text = loader.construct_scalar(node).lower()
    if text.endswith(".inf"):
        return float("-inf") if text.startswith("-") else float("inf")
    if text == ".nan":
        return float("nan")
    return float(text)


def _make_loader(file: str, within: tuple[str, ...] = ()):
    class Loader(yaml.SafeLoader):
        pass

    Loader.yaml_implicit_resolvers = {}
    for tag, (pattern, first) in _CORE_12.items():
        Loader.add_implicit_resolver(tag, re.compile(pattern), first)
    Loader.add_constructor("tag:yaml.org,2002:int", _construct_int_12)
    Loader.add_constructor("tag:yaml.org,2002:float", _construct_float_12)
    # '<<' as a key is merged by flatten_mapping before construction; as a value it is text
    Loader.add_constructor("tag:yaml.org,2002:merge", lambda loader, node: loader.construct_scalar(node))

    def construct_mapping(loader, node):
        loader.flatten_mapping(node)
        out = LocatedDict()
        out.location = _mark(file, node.start_mark, within)
        for key_node, value_node in node.value:
            key = loader.construct_object(key_node, deep=True)
            where = _mark(file, key_node.start_mark, within)
            try:
                hash(key)
            except TypeError:
                raise DiagramError("a mapping key must be a plain value", location=where) from None
            if key in out:
                raise DiagramError(f"duplicate key '{key}' (first at line "
                                   f"{out.key_locations[key].line})", location=where)
            out[key] = loader.construct_object(value_node, deep=True)
            out.key_locations[key] = where
            out.value_locations[key] = _mark(file, value_node.start_mark, within)
        return out

    def construct_sequence(loader, node):
        out = LocatedList(loader.construct_object(child, deep=True) for child in node.value)
        out.location = _mark(file, node.start_mark, within)
        out.item_locations = [_mark(file, child.start_mark, within) for child in node.value]
        return out

    Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, construct_mapping)
    Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_SEQUENCE_TAG, construct_sequence)
    return Loader


def load_located(text: str, file: str = "<string>", within: tuple[str, ...] = ()):
    """Parse YAML text into Located containers; syntax errors become located DiagramErrors.
    ``within``: where the file is included as a subsystem (:class:`SourceLocation`)."""
    try:
        return yaml.load(text, Loader=_make_loader(file, within))  # noqa: S506 - SafeLoader subclass
    except DiagramError:
        raise
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = _mark(file, mark, within) if mark is not None else SourceLocation(file, within=within)
        problem = exc.problem or exc.context or "invalid YAML"
        if "could not determine a constructor" in str(exc):
            problem = "tags such as '!!python/...' are not allowed in diagram files"
        raise DiagramError(f"YAML syntax: {problem}", location=where) from None
    except yaml.reader.ReaderError as exc:  # a character YAML does not allow, e.g. NUL
        pos = max(int(exc.position), 0)
        line = text.count("\n", 0, pos) + 1
        column = pos - (text.rfind("\n", 0, pos) + 1) + 1
        char = f"#x{exc.character:04x}" if isinstance(exc.character, int) else repr(exc.character)
        raise DiagramError(f"YAML: unacceptable character {char}: {exc.reason}",
                           location=SourceLocation(file, line, column, within)) from None
    except yaml.YAMLError as exc:
        message = " ".join(str(exc).split())  # one line, as every DiagramError
        raise DiagramError(f"YAML: {message}", location=SourceLocation(file, within=within)) from None
    except RecursionError:
        raise DiagramError("YAML nesting too deep", location=SourceLocation(file, within=within)) from None


def load_located_file(path: str | Path, within: tuple[str, ...] = ()):
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise DiagramError(f"no such diagram file: {path}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise DiagramError(f"cannot read diagram file {path}: {exc}") from None
    return load_located(text, str(path), within), text
