"""YAML read as a user means it: the YAML 1.2 core schema, no repeated keys, bounded aliases.

PyYAML implements YAML 1.1, where `010` is 8, `1:30` is 90, `yes` is true and a repeated key
silently keeps its last value. `load` reads scalars by the YAML 1.2 core schema instead (`010` is
10; `1:30`, `yes` and dates are strings), refuses a mapping that gives a key twice, and refuses a
document whose aliases would expand past `MAX_NODES` nodes (a "billion laughs" file), each with a
`YAMLError` whose message is one line and names the line of the file.
"""

from __future__ import annotations

import re
from typing import Any, ClassVar

import yaml

MAX_NODES = 100_000
"""Largest document, counted with every alias expanded (a config has a few hundred nodes)."""


class YAMLError(ValueError):
    """A YAML text that cannot be read; the message is one line."""


_INT = re.compile(r"^(?:[-+]?[0-9]+|0o[0-7]+|0x[0-9a-fA-F]+)$")
_FLOAT = re.compile(
    r"^(?:[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?"
    r"|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$"
)
_BOOL = re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$")
_NULL = re.compile(r"^(?:~|null|Null|NULL|)$")


def _int(loader: yaml.SafeLoader, node: yaml.ScalarNode) -> int:
    """A YAML 1.2 integer: decimal (leading zeros allowed), 0o octal or 0x hexadecimal."""
    text = loader.construct_scalar(node)
    base = {"0o": 8, "0x": 16}.get(text[:2], 10)
    return int(text[2:] if base != 10 else text, base)


def _float(loader: yaml.SafeLoader, node: yaml.ScalarNode) -> float:
    """A YAML 1.2 float, including .inf and .nan."""
    text = loader.construct_scalar(node).lower().replace(".inf", "inf").replace(".nan", "nan")
    return float(text)


def _bool(loader: yaml.SafeLoader, node: yaml.ScalarNode) -> bool:
    return loader.construct_scalar(node).lower() == "true"


def _mapping(loader: yaml.SafeLoader, node: yaml.MappingNode) -> dict[Any, Any]:
    """A mapping that gives no key twice."""
    out: dict[Any, Any] = {}
    for key_node, value_node in node.value:
        key = loader.construct_object(key_node, deep=True)
        try:
            repeated = key in out
        except TypeError:  # an unhashable key (a list or mapping)
            raise yaml.constructor.ConstructorError(
                None, None, "a key must be a scalar", key_node.start_mark
            ) from None
        if repeated:
            raise yaml.constructor.ConstructorError(
                None, None, f"key {key!r} is given more than once", key_node.start_mark
            )
        out[key] = loader.construct_object(value_node, deep=True)
    return out


class _Loader(yaml.SafeLoader):
    """SafeLoader with the YAML 1.2 core schema's implicit types and no repeated keys."""

    yaml_implicit_resolvers: ClassVar[dict] = {}


for _tag, _pattern, _first, _build in (
    ("bool", _BOOL, "tTfF", _bool),
    ("int", _INT, "-+0123456789", _int),
    ("float", _FLOAT, "-+0123456789.", _float),
    ("null", _NULL, ["~", "n", "N", ""], None),
):
    _Loader.add_implicit_resolver(f"tag:yaml.org,2002:{_tag}", _pattern, list(_first))
    if _build is not None:
        _Loader.add_constructor(f"tag:yaml.org,2002:{_tag}", _build)
_Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _mapping)


def _size(node: yaml.Node, limit: int) -> int:
    """Number of nodes with every alias expanded, capped at `limit` + 1 (linear time)."""
    sizes: dict[int, int] = {}
    open_nodes: set[int] = set()  # begun, not finished: met again below itself, it is a cycle
    stack: list[tuple[yaml.Node, bool]] = [(node, False)]
    while stack:
        n, children_done = stack.pop()
        if id(n) in sizes:
            continue
        if not children_done and id(n) in open_nodes:
            return limit + 1  # a recursive alias expands without end
        open_nodes.add(id(n))
        if isinstance(n, yaml.ScalarNode):
            sizes[id(n)] = 1
            continue
        kids = [k for pair in n.value for k in pair] if isinstance(n, yaml.MappingNode) else n.value
        if children_done:
            sizes[id(n)] = min(limit + 1, 1 + sum(sizes.get(id(k), limit + 1) for k in kids))
        else:
            stack.append((n, True))
            stack.extend((k, False) for k in kids if id(k) not in sizes)
    return sizes[id(node)]


def load(text: str) -> Any:
    """Parse one YAML document (see the module docstring); raises YAMLError (one line)."""
    loader = None
    try:
        loader = _Loader(text)  # reads the text's first characters: may raise already
        node = loader.get_single_node()
        if node is None:
            return None
        if _size(node, MAX_NODES) > MAX_NODES:
            raise YAMLError(
                f"its aliases expand to more than {MAX_NODES} values "
                f"(line {node.start_mark.line + 1})"
            )
        return loader.construct_document(node)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" (line {mark.line + 1})" if mark is not None else ""
        problem = getattr(e, "problem", None) or str(e).split("\n")[0]
        raise YAMLError(f"{problem}{where}") from None
    except RecursionError:
        raise YAMLError("it is nested too deeply") from None
    finally:
        if loader is not None:
            loader.dispose()
