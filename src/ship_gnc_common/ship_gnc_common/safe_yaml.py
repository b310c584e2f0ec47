"""Safe, bounded YAML loading (no code is ever evaluated) that reads ``6e6`` as a number.

PyYAML follows YAML 1.1, where ``6e6`` or ``3.6e3`` (no sign in the exponent) are
strings; YAML 1.2, ROS 2 parameter files and most humans read them as floats.  This
loader adds the YAML 1.2 float pattern to ``yaml.SafeLoader``.

It is also bounded, so that a hostile or broken file fails fast instead of exhausting
the machine: a file larger than ``max_bytes`` is refused before it is read (so is one
that is not UTF-8 text), a key given twice in a mapping is refused, at most
:data:`MAX_ALIASES` aliases are allowed, and the document, with every alias expanded,
may hold at most :data:`MAX_NODES` nodes (a 769-byte "billion laughs" alias bomb expands
to ~10^9 nodes; it is refused while it is composed, in milliseconds).  Every error is one
line naming the file.
"""

from __future__ import annotations

import re
from pathlib import Path

import yaml
from yaml.nodes import MappingNode, Node, SequenceNode

from ship_gnc_common.errors import ConfigError

MAX_YAML_BYTES = 1 << 20  # 1 MiB: a scenario, vessel, study or stack file is a few kB
MAX_ALIASES = 32  # a hand-written file may reuse a block a few times; more is an attack
MAX_NODES = 100_000  # scalars, sequences and mappings, aliases expanded
MAX_DEPTH = 64  # nesting of sequences and mappings


class _Loader(yaml.SafeLoader):
    """SafeLoader with YAML 1.2 floats and budgets on aliases, expanded size and depth."""

    def __init__(self, stream: str) -> None:
        super().__init__(stream)
        self._aliases = 0
        self._expanded: dict[int, int] = {}  # id(node) -> its size with aliases expanded

    def compose_node(self, parent: Node | None, index: object) -> Node:  # noqa: D102 - PyYAML hook
        if self.check_event(yaml.AliasEvent):
            self._aliases += 1
            if self._aliases > MAX_ALIASES:
                mark = self.peek_event().start_mark
                raise yaml.YAMLError(f"more than {MAX_ALIASES} aliases (line {mark.line + 1}); "
                                     "write the values out instead of referencing anchors")
        node = super().compose_node(parent, index)
        self._count(node)
        return node

    def construct_mapping(self, node: Node, deep: bool = False) -> dict:  # noqa: D102 - PyYAML hook
        # a key given twice is a mistake (PyYAML would silently keep the last one)
        if isinstance(node, MappingNode):
            seen: set = set()
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":
                    continue
                key = self.construct_object(key_node, deep=deep)
                try:
                    duplicate = key in seen
                except TypeError:
                    continue  # unhashable: the base class refuses it with its own message
                if duplicate:
                    raise yaml.constructor.ConstructorError(
                        "while constructing a mapping", node.start_mark,
                        f"found the key {key!r:.40} twice", key_node.start_mark)
                seen.add(key)
        return super().construct_mapping(node, deep=deep)

    def _count(self, node: Node) -> None:
        """Expanded size of ``node`` (children are complete when it is), refused over budget."""
        if id(node) in self._expanded:
            return
        if isinstance(node, SequenceNode):
            children = node.value
        elif isinstance(node, MappingNode):
            children = [item for pair in node.value for item in pair]
        else:
            children = []
        size = 1 + sum(self._expanded.get(id(child), 1) for child in children)
        self._expanded[id(node)] = size
        if size > MAX_NODES:
            raise yaml.YAMLError(f"more than {MAX_NODES} values once aliases are expanded "
                                 f"(line {node.start_mark.line + 1})")
        if len(self._expanded) > MAX_NODES:
            raise yaml.YAMLError(f"more than {MAX_NODES} values")


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(
        r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
        |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
        |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
        |[-+]?\.(?:inf|Inf|INF)
        |\.(?:nan|NaN|NAN))$""",
        re.X,
    ),
    list("-+0123456789."),
)


def _one_line(exc: yaml.YAMLError) -> str:
    """A PyYAML error (several lines with a caret drawing) as one line with its position."""
    if isinstance(exc, yaml.MarkedYAMLError):
        mark = exc.problem_mark or exc.context_mark
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        what = " ".join(p for p in (exc.context, exc.problem) if p)
        return f"{what}{where}"
    return " ".join(str(exc).split())


def _depth_ok(value: object, limit: int = MAX_DEPTH) -> bool:
    """True when ``value`` nests at most ``limit`` containers deep (iterative: no recursion)."""
    stack = [(value, 0)]
    seen: set[int] = set()
    while stack:
        item, depth = stack.pop()
        if depth > limit:
            return False
        if isinstance(item, (dict, list)) and id(item) not in seen:
            seen.add(id(item))
            children = list(item.keys()) + list(item.values()) if isinstance(item, dict) else item
            stack.extend((child, depth + 1) for child in children)
    return True


def _flow_depth_ok(text: str, limit: int = MAX_DEPTH) -> bool:
    """False when flow collections (``[``/``{``) nest deeper than ``limit`` outside quotes and
    comments: PyYAML's scanner takes quadratic time on such nesting (2 s for 2000 ``[``)."""
    if text.count("[") + text.count("{") <= limit:
        return True
    depth, quote, comment, previous = 0, "", False, "\n"
    for char in text:
        if comment:
            comment = char != "\n"
        elif quote:
            quote = "" if char == quote else quote
        elif char in "'\"":
            quote = char
        elif char == "#" and previous in " \t\n":
            comment = True
        elif char in "[{":
            depth += 1
            if depth > limit:
                return False
        elif char in "]}":
            depth = max(depth - 1, 0)
        previous = char
    return True


def load_yaml_text(text: str, source: str) -> object:
    """Parse YAML text; a syntax error or an exceeded budget is a :class:`ConfigError`."""
    if not _flow_depth_ok(text):
        raise ConfigError(source, "", f"not valid YAML: nested deeper than {MAX_DEPTH} levels")
    try:  # the reader refuses special characters (a NUL from a damaged bag) as it is made
        loader = _Loader(text)
    except yaml.YAMLError as exc:
        raise ConfigError(source, "", f"not valid YAML: {_one_line(exc)}") from None
    try:
        value = loader.get_single_data()
    except yaml.YAMLError as exc:
        raise ConfigError(source, "", f"not valid YAML: {_one_line(exc)}") from None
    except RecursionError:
        raise ConfigError(source, "", "not valid YAML: nested too deeply") from None
    except (ValueError, TypeError, OverflowError) as exc:
        # e.g. a mapping used as a key, a date out of range, nesting too deep for PyYAML
        raise ConfigError(source, "", f"not valid YAML: {type(exc).__name__}: {exc}") from None
    finally:
        loader.dispose()
    if not _depth_ok(value):
        raise ConfigError(source, "", f"not valid YAML: nested deeper than {MAX_DEPTH} levels")
    return value


def read_text_bounded(path: str | Path, max_bytes: int, kind: str = "file") -> str:
    """The text of a regular file of at most ``max_bytes``, as UTF-8; errors name the file."""
    path = Path(path)
    try:
        if not path.exists():
            raise ConfigError(str(path), "", f"{kind} does not exist")
        if not path.is_file():
            raise ConfigError(str(path), "", f"{kind} is not a regular file")
        size = path.stat().st_size
        if size > max_bytes:
            raise ConfigError(str(path), "", f"{kind} is {size} bytes, more than the limit of {max_bytes} bytes")
        with open(path, "rb") as stream:
            data = stream.read(max_bytes + 1)
    except OSError as exc:
        raise ConfigError(str(path), "", f"cannot read the {kind}: {exc.strerror or exc}") from None
    if len(data) > max_bytes:
        raise ConfigError(str(path), "", f"{kind} is more than the limit of {max_bytes} bytes")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(str(path), "", f"{kind} is not UTF-8 text (byte {exc.start})") from None
    if "\x00" in text:
        raise ConfigError(str(path), "", f"{kind} is binary, not text (a NUL byte at {text.index(chr(0))})")
    return text


def load_yaml_file(path: str | Path, max_bytes: int = MAX_YAML_BYTES) -> object:
    """Read and parse a YAML file, naming the file in any error (size-limited, see the module)."""
    return load_yaml_text(read_text_bounded(path, max_bytes), str(path))
