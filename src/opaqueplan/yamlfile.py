"""Plain YAML, read as ``yaml.safe_load`` does, with the traps closed.

The loader is PyYAML's ``SafeLoader`` (no tags run code) with four
refusals, each a one-line :class:`~opaqueplan.errors.ScenarioError`:

- a key given twice in one mapping (the last one would silently win);
- an integer beyond 64 bits (no count, size or coordinate is that large);
- aliases expanding to more than :data:`MAX_VALUES` values, or an alias
  that contains itself (a "billion laughs" file is small but expands to
  gigabytes);
- nesting deeper than the parser's stack.

Examples
--------
>>> load_yaml("robots: {r1: s1}", "scenario")
{'robots': {'r1': 's1'}}
>>> load_yaml("robots: {r1: s1, r1: s16}", "scenario")
Traceback (most recent call last):
...
opaqueplan.errors.ScenarioError: scenario: line 1: duplicate key 'r1' in robots
"""

from __future__ import annotations

import yaml

from .errors import ScenarioError
from .files import shorten

#: Aliases may expand a document to at most this many values (scalars, lists and mappings).
MAX_VALUES = 10_000_000
_MAX_INT = 2**63


class _Loader(yaml.SafeLoader):
    """SafeLoader refusing duplicate keys and integers beyond 64 bits."""

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            seen: dict[object, None] = {}
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":  # '<<: *base' may be overridden on purpose
                    continue
                key = self.construct_object(key_node, deep=True)
                try:
                    dup = key in seen
                except TypeError:  # an unhashable key; the base class reports it
                    continue
                if dup:
                    raise _Refusal(key_node, f"duplicate key {shorten(key)}{_where(self, node)}")
                seen[key] = None
        return super().construct_mapping(node, deep=deep)

    def construct_yaml_int(self, node):
        text = str(node.value)
        if len(text.replace("_", "").lstrip("+-")) > 40:  # before int(): thousands of digits are slow to parse
            raise _Refusal(node, f"an integer of {len(text)} digits is out of range")
        value = super().construct_yaml_int(node)
        if abs(value) >= _MAX_INT:
            raise _Refusal(node, f"the integer {shorten(value)} is out of range (at most 2**63 - 1)")
        return value


_Loader.add_constructor("tag:yaml.org,2002:int", _Loader.construct_yaml_int)


def _where(loader: _Loader, node) -> str:
    """' in robots' when the mapping is the value of a top-level key (best effort, for the message)."""
    root = getattr(loader, "_root", None)
    if root is None or not isinstance(root, yaml.MappingNode):
        return ""
    for k, v in root.value:
        if v is node and isinstance(k, yaml.ScalarNode):
            return f" in {k.value}"
    return ""


class _Refusal(yaml.YAMLError):
    def __init__(self, node, message: str) -> None:
        super().__init__(message)
        self.problem_mark = node.start_mark
        self.problem = message


def load_yaml(text: str, source: str) -> object:
    """The YAML document in ``text``; errors are one line starting with ``source``."""
    try:
        loader = _Loader(text)
        try:
            node = loader.get_single_node()
            if node is None:
                return None
            loader._root = node  # type: ignore[attr-defined]
            data = loader.construct_document(node)
        finally:
            loader.dispose()
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line = f"line {mark.line + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        if isinstance(exc, _Refusal):
            raise ScenarioError(f"{source}: {line}: {problem}" if line else f"{source}: {problem}") from None
        where = f" ({line})" if line else ""
        raise ScenarioError(f"{source}: not valid plain YAML{where}: {shorten(problem, 200)[1:-1]}") from None
    except RecursionError:
        raise ScenarioError(f"{source}: the YAML is nested too deeply") from None
    check_expansion(data, source)
    return data


def check_expansion(data: object, source: str, limit: int = MAX_VALUES) -> None:
    """Refuse a value whose aliases expand it past ``limit`` values or make it contain itself.

    Shared lists and mappings are counted once per place they appear, as
    every later step (validation, messages) would see them; the count itself
    visits each distinct object once.
    """
    size: dict[int, int] = {}
    on_path: set[int] = set()
    stack: list[tuple[object, bool]] = [(data, False)]
    while stack:
        obj, done = stack.pop()
        if not isinstance(obj, (list, dict)):
            continue
        key = id(obj)
        children = list(obj.keys()) + list(obj.values()) if isinstance(obj, dict) else obj
        if done:
            on_path.discard(key)
            size[key] = 1 + sum(size.get(id(c), 1) for c in children)
            if size[key] > limit:
                raise ScenarioError(
                    f"{source}: the YAML's aliases expand it to more than {limit:,} values; write the values out"
                )
            continue
        if key in size:
            continue
        if key in on_path:
            raise ScenarioError(f"{source}: a YAML alias refers to the list or mapping that contains it")
        on_path.add(key)
        stack.append((obj, True))
        stack.extend((c, False) for c in children if isinstance(c, (list, dict)) and id(c) not in size)
