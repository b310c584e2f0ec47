"""The packages import one way: each only from packages in a layer below its own, and no
module of the product imports itself back through others (docs/architecture.md).

The imports are read from the sources with ``ast`` (those inside functions too: a lazy import
is still a dependency), so the rule holds for what the code does, not for what it declares.
"""

from __future__ import annotations

import ast
import functools
from collections.abc import Iterator
from pathlib import Path

import pytest

from gnc_testkit import REPO

# bottom to top; a package imports only packages of lower layers
LAYERS: list[set[str]] = [
    {"ship_gnc_common"},                                               # frames, units, stamps, YAML, ROS glue
    {"ship_gnc_model"},                                                # the vessel model (issue 20 item 1)
    {"ship_plant", "ship_navigation", "ship_mpc", "ship_guidance"},   # the four blocks: step objects + nodes
    {"ship_gnc_run"},                                                  # a run's parameters, input checks, outcome
    {"ship_gnc_bag"},                                                  # recorder, reader, recovery, replay, report
    {"ship_gnc_sim"},                                                  # the loop without ROS processes, sweeps
    {"ship_gnc_bringup"},                                              # ship-gnc, harness, monitor, launch
]

SRC = REPO / "src"


def packages() -> list[str]:
    return sorted(p.parent.name for p in SRC.glob("*/package.xml"))


def layer_of(package: str) -> int:
    for rank, members in enumerate(LAYERS):
        if package in members:
            return rank
    raise AssertionError(f"package {package!r} is in no layer: add it to LAYERS here and to docs/architecture.md")


def product_sources(package: str) -> Iterator[Path]:
    """The installed modules of ``package`` and its launch files (not its tests)."""
    yield from sorted((SRC / package / package).rglob("*.py"))
    yield from sorted((SRC / package / "launch").glob("*.py"))


def imported_names(path: Path) -> set[str]:
    """Every absolute import in ``path`` as dotted names, ``from a.b import c`` as both
    ``a.b`` and ``a.b.c`` (c may be a module)."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module)
            names.update(f"{node.module}.{alias.name}" for alias in node.names)
    return names


@functools.cache
def package_imports() -> dict[str, dict[str, str]]:
    """{package: {imported first-party package: the first source that imports it}} (read once)."""
    ours = set(packages())
    out: dict[str, dict[str, str]] = {}
    for package in ours:
        found = out.setdefault(package, {})
        for source in product_sources(package):
            for name in imported_names(source):
                top = name.split(".")[0]
                if top in ours and top != package:
                    found.setdefault(top, source.relative_to(REPO).as_posix())
    return out


def module_imports() -> dict[str, set[str]]:
    """{module: modules of the product it imports} over every package."""
    modules = {}
    for package in packages():
        for source in (SRC / package / package).rglob("*.py"):
            parts = source.relative_to(SRC / package).with_suffix("").parts
            name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
            modules[name] = source
    return {name: {n for n in imported_names(source) if n in modules and n != name}
            for name, source in modules.items()}


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one node (Tarjan, iteratively)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []
    for root in sorted(graph):
        if root in index:
            continue
        work = [(root, iter(sorted(graph.get(root, ()))))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            node, edges = work[-1]
            for nxt in edges:
                if nxt not in index:
                    index[nxt] = low[nxt] = len(index)
                    stack.append(nxt)
                    on_stack.add(nxt)
                    work.append((nxt, iter(sorted(graph.get(nxt, ())))))
                    break
                if nxt in on_stack:
                    low[node] = min(low[node], index[nxt])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[node])
                if low[node] == index[node]:
                    component = []
                    while True:
                        member = stack.pop()
                        on_stack.discard(member)
                        component.append(member)
                        if member == node:
                            break
                    if len(component) > 1:
                        found.append(sorted(component))
    return found


def test_every_package_has_a_layer():
    for package in packages():
        layer_of(package)


@pytest.mark.parametrize("package", packages())
def test_a_package_imports_only_packages_below_it(package):
    wrong = {}
    for target, source in package_imports()[package].items():
        if not layer_of(target) < layer_of(package):
            wrong[target] = source
    assert not wrong, f"{package} imports packages not below it: {wrong} (docs/architecture.md: one way only)"


def test_no_import_cycles_between_packages_or_modules():
    by_package = {p: set(targets) for p, targets in package_imports().items()}
    assert cycles(by_package) == []
    assert cycles(module_imports()) == []


def test_the_scan_sees_lazy_imports_and_finds_cycles(tmp_path):
    source = tmp_path / "m.py"
    source.write_text("import os.path\nfrom ship_gnc_common import frames\nfrom . import sibling\n"
                      "def f():\n    from ship_gnc_sim.direct import run_direct\n")
    assert imported_names(source) == {"os.path", "ship_gnc_common", "ship_gnc_common.frames", "ship_gnc_sim.direct",
                                      "ship_gnc_sim.direct.run_direct"}
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": set()}) == []
    with pytest.raises(AssertionError, match="in no layer"):
        layer_of("ship_gnc_new")
