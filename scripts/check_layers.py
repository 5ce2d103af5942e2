#!/usr/bin/env python3
"""The core's architecture, checked: its import graph has no cycle and every import goes down the layers.

    python scripts/check_layers.py [PACKAGE_DIR]        (default: aerotri_core beside this script)

Every ``import``/``from … import`` of the package's own modules is an edge, at module level
or inside a function (a lazy import still couples the two modules). The layers, from the top:
a module may import modules of its own subpackage and of any layer below its own, never one
above or beside it. Exit 0 when clean; 1 with one line per violation or cycle.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

# top first; a layer is a set of top-level names (subpackages or modules) of the package
LAYERS: list[set[str]] = [
    {"__main__"},
    {"cli"},
    {"formats", "simulation"},
    {"__init__"},  # the public API (run, solve, read_project, write_outputs)
    {"dem", "georef"},  # dem: the DEM (uses measure's matching backend); georef: control from a reference
    {"pipeline", "ortho", "measure"},
    {"results"},
    {"report"},
    {"bundle", "elassal"},
    {"imaging"},
    {"project"},
    {"geometry", "raster"},
    {"atomic", "options"},
    {"errors", "records", "solution", "_version", "_proj_env"},
]


def module_name(package_dir: Path, path: Path) -> str:
    rel = path.relative_to(package_dir).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join([package_dir.name, *parts])


def _resolve(current: str, is_package: bool, level: int, module: str | None) -> str:
    base = current.split(".")
    if not is_package:
        base = base[:-1]
    if level > 1:
        base = base[: len(base) - (level - 1)]
    return ".".join(base + ([module] if module else []))


def import_graph(package_dir: Path) -> dict[str, set[str]]:
    """module → the package's modules it imports (names resolved to modules where they are submodules)."""
    pkg = package_dir.name
    files = {module_name(package_dir, p): p for p in package_dir.rglob("*.py")}
    graph: dict[str, set[str]] = {m: set() for m in files}
    for mod, path in files.items():
        is_package = path.name == "__init__.py"
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        for node in ast.walk(tree):
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names if a.name == pkg or a.name.startswith(pkg + ".")]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = _resolve(mod, is_package, node.level, node.module)
                elif node.module and (node.module == pkg or node.module.startswith(pkg + ".")):
                    base = node.module
                else:
                    continue
                targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in files else base for a in node.names]
            for t in targets:
                while t not in files and "." in t:
                    t = t.rsplit(".", 1)[0]
                if t in files and t != mod:
                    graph[mod].add(t)
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []
    counter = [0]

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    sys.setrecursionlimit(10_000)
    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def layer_of(module: str) -> tuple[int, str]:
    parts = module.split(".")
    top = parts[1] if len(parts) > 1 else "__init__"
    for i, layer in enumerate(LAYERS):
        if top in layer:
            return i, top
    return -1, top


def violations(graph: dict[str, set[str]]) -> list[str]:
    out = []
    for mod in sorted(graph):
        li, top = layer_of(mod)
        if li < 0:
            out.append(f"{mod}: not in any layer of scripts/check_layers.py (add {top!r} to LAYERS)")
            continue
        for dep in sorted(graph[mod]):
            lj, dep_top = layer_of(dep)
            if dep_top == top and top != "__init__":
                continue  # inside one subpackage
            if lj < 0:
                continue  # reported for the module itself
            if lj <= li:
                where = "beside" if lj == li else "above"
                out.append(f"{mod} imports {dep}: {dep_top!r} is {where} {top!r} in the layers")
    return out


def check(package_dir: Path) -> list[str]:
    graph = import_graph(package_dir)
    problems = [f"import cycle: {' -> '.join(c)}" for c in cycles(graph)]
    return problems + violations(graph)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    package_dir = Path(argv[0]) if argv else Path(__file__).resolve().parents[1] / "aerotri_core"
    problems = check(package_dir)
    for p in problems:
        print(p, file=sys.stderr)
    if not problems:
        n = len(import_graph(package_dir))
        print(f"{package_dir.name}: {n} modules, no import cycle, every import goes down the layers")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
