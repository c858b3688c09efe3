"""The project's import graph read from the source (imports inside functions included), and its layer check.

Run ``python tools/import_graph.py`` for the summary the note quotes: modules, edges, the
edge counts between layers, upward imports and cycles.
"""

from __future__ import annotations

import ast
import collections
import dataclasses
import sys
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

__all__ = ["ROOT", "PACKAGES", "LAYERS", "Import", "project_modules", "import_graph",
           "component_of", "layer_index", "violations", "cycles", "layer_edge_counts",
           "external_imports"]

ROOT = Path(__file__).resolve().parents[1]
#: Folder -> the dotted name it is installed as (setup.py's package_dir).
PACKAGES = {"scara_cosim": "scara_cosim", "analysis": "scara_cosim.analysis"}

#: The layers, top first. Each layer holds one or more components (a package, or one
#: module by exact name); a module may import its own component and any lower layer,
#: never a higher layer or another component of its own layer.
LAYERS: tuple[tuple[str, ...], ...] = (
    # The root package re-exports a few model names; no module of the project imports it.
    ("=scara_cosim",),
    ("scara_cosim.app",),
    ("scara_cosim.tune",),
    ("scara_cosim.analysis",),
    ("scara_cosim.report",),
    ("scara_cosim.sweep",),
    ("scara_cosim.study",),
    ("scara_cosim.engine",),
    ("scara_cosim.sim",),
    ("scara_cosim.control", "scara_cosim.fmi"),
    ("scara_cosim.model",),
)


@dataclasses.dataclass(frozen=True)
class Import:
    """One import statement's edge between two project modules."""

    source: str
    target: str
    line: int


def _module_name(path: Path, folder: Path, package: str) -> str:
    parts = list(path.relative_to(folder).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join([package, *parts])


def project_modules(root: Path = ROOT, packages: Mapping[str, str] = PACKAGES
                    ) -> dict[str, Path]:
    """Every module of ``packages`` (folder -> dotted name) under ``root``, by dotted name."""
    out = {}
    for folder, package in packages.items():
        for path in sorted((root / folder).rglob("*.py")):
            out[_module_name(path, root / folder, package)] = path
    return out


def _resolve(module: str, is_package: bool, level: int, name: str | None) -> str:
    if level == 0:
        return name or ""
    base = module.split(".") if is_package else module.split(".")[:-1]
    base = base[:len(base) - (level - 1)]
    return ".".join(base + ([name] if name else []))


def _raw_imports(path: Path, module: str) -> Iterable[tuple[str, list[str], int]]:
    """(imported module, names taken from it, line) for every import in the file."""
    is_package = path.name == "__init__.py"
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name, [], node.lineno
        elif isinstance(node, ast.ImportFrom):
            target = _resolve(module, is_package, node.level, node.module)
            yield target, [a.name for a in node.names], node.lineno


def import_graph(modules: Mapping[str, Path]) -> list[Import]:
    """Edges between project modules; ``from pkg import mod`` points at ``pkg.mod``.

    Raises
    ------
    ImportError
        For an import of a project module that does not exist.
    """
    edges = []
    for module, path in modules.items():
        for target, names, line in _raw_imports(path, module):
            if target.split(".")[0] not in {m.split(".")[0] for m in modules}:
                continue
            subs = [f"{target}.{n}" for n in names if f"{target}.{n}" in modules]
            if target not in modules and not subs:
                raise ImportError(f"{path}:{line} imports {target!r}, which is not a module")
            rest = [n for n in names if f"{target}.{n}" not in modules]
            targets = subs + ([target] if rest or not names else [])
            edges += [Import(module, t, line) for t in targets if t != module]
    return edges


def external_imports(modules: Mapping[str, Path], top: str) -> list[tuple[str, int]]:
    """(module, line) of every import of the outside package ``top`` (e.g. "fmpy")."""
    return [(module, line) for module, path in modules.items()
            for target, _, line in _raw_imports(path, module)
            if target.split(".")[0] == top]


def component_of(module: str, layers: Sequence[Sequence[str]] = LAYERS) -> str | None:
    """The component a module belongs to (longest match), or None."""
    best = None
    for layer in layers:
        for comp in layer:
            exact = comp.startswith("=")
            name = comp.lstrip("=")
            hit = module == name or (not exact and module.startswith(name + "."))
            if hit and (best is None or len(name) > len(best.lstrip("="))):
                best = comp
    return best


def layer_index(component: str, layers: Sequence[Sequence[str]] = LAYERS) -> int:
    """Position of the component's layer, 0 at the top."""
    return next(i for i, layer in enumerate(layers) if component in layer)


def violations(edges: Iterable[Import], modules: Mapping[str, Path],
               layers: Sequence[Sequence[str]] = LAYERS) -> list[str]:
    """Every module outside the layers and every import that does not point down."""
    out = [f"{m} ({p}) belongs to no layer" for m, p in modules.items()
           if component_of(m, layers) is None]
    for e in edges:
        src, dst = component_of(e.source, layers), component_of(e.target, layers)
        if src is None or dst is None or src == dst:
            continue
        i, j = layer_index(src, layers), layer_index(dst, layers)
        if j < i:
            out.append(f"{modules[e.source]}:{e.line}: {e.source} imports {e.target}, "
                       f"a higher layer ({dst.lstrip('=')} above {src.lstrip('=')})")
        elif j == i:
            out.append(f"{modules[e.source]}:{e.line}: {e.source} imports {e.target}, "
                       f"a sibling of the same layer ({dst.lstrip('=')} beside "
                       f"{src.lstrip('=')})")
    return out


def cycles(edges: Iterable[Import]) -> list[list[str]]:
    """Strongly connected groups of modules that import each other (Tarjan), sorted."""
    graph: dict[str, set[str]] = collections.defaultdict(set)
    for e in edges:
        graph[e.source].add(e.target)
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            group = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                group.append(w)
                if w == v:
                    break
            if len(group) > 1:
                found.append(sorted(group))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return sorted(found)


def layer_edge_counts(edges: Iterable[Import], layers: Sequence[Sequence[str]] = LAYERS
                      ) -> collections.Counter:
    """Import statements per (source component, target component), own component excluded."""
    counts: collections.Counter = collections.Counter()
    for e in edges:
        src, dst = component_of(e.source, layers), component_of(e.target, layers)
        if src != dst:
            counts[(str(src).lstrip("="), str(dst).lstrip("="))] += 1
    return counts


def _report(root: Path = ROOT) -> str:
    modules = project_modules(root)
    edges = import_graph(modules)
    lines = [f"{len(modules)} modules, {len(edges)} import edges between them"]
    for (src, dst), n in sorted(layer_edge_counts(edges).items()):
        lines.append(f"  {src:22s} -> {dst:22s} {n:3d}")
    bad = violations(edges, modules)
    lines.append(f"upward or sideways imports: {len(bad)}")
    lines += [f"  {v}" for v in bad]
    lines.append(f"cycles: {cycles(edges) or 'none'}")
    return "\n".join(lines)


if __name__ == "__main__":
    print(_report(Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT))
