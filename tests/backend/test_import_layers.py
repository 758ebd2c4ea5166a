"""The package's import graph (parsed with ``ast``): no cycles, and no edge across the layers
the wrong way.

Module-level imports make the graph Python runs; imports inside functions are how the project
keeps heavy dependencies out of ``import estune``, so the core's "no service stack" rule counts
only module-level ones, while cycles and the forbidden layer edges count lazy ones too (a lazy
import still couples the two modules). ``if TYPE_CHECKING:`` blocks never run and never count."""

from __future__ import annotations

import ast
from pathlib import Path

import estune

ROOT = Path(estune.__file__).resolve().parent

#: (importer prefix, imported prefix): edges that must not exist (ARCHITECTURE "Layers")
FORBIDDEN = [
    ("estune.execution", "estune.api"),  # neutral serialisation lives in estune.serialize
    ("estune.export", "estune.store"),  # stored sources are resolved by api/
    ("estune.export", "sqlalchemy"),
    ("estune.tuning", "estune.api"),
    ("estune.analysis", "estune.experiments"),
]
#: the estimation core never imports the service's stack (`import estune` in a notebook)
CORE = ("estune.models", "estune.estimators", "estune.control", "estune.analysis",
        "estune.data", "estune.experiments", "estune.tuning", "estune.export")
SERVICE_STACK = ("fastapi", "sqlalchemy", "distributed", "estune.api", "estune.store",
                 "estune.execution")


def _module_name(path: Path) -> str:
    rel = path.relative_to(ROOT.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _imports(node: ast.AST, lazy: bool):
    """Import statements that run: at module level, and with ``lazy`` inside functions too;
    never those of an ``if TYPE_CHECKING:`` block."""
    for child in ast.iter_child_nodes(node):
        if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)) and not lazy:
            continue
        if isinstance(child, ast.If) and "TYPE_CHECKING" in ast.unparse(child.test):
            for c in child.orelse:
                yield from _imports(ast.Module(body=[c], type_ignores=[]), lazy)
            continue
        if isinstance(child, (ast.Import, ast.ImportFrom)):
            yield child
        else:
            yield from _imports(child, lazy)


def _graph(lazy: bool = False) -> dict[str, set[str]]:
    modules = {_module_name(p): p for p in ROOT.rglob("*.py") if "migrations" not in p.parts}
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        deps: set[str] = set()
        for node in _imports(ast.parse(path.read_text(encoding="utf-8")), lazy):
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            else:
                base = node.module or ""
                if node.level:
                    pkg = package.split(".")
                    pkg = pkg[: len(pkg) - node.level + 1]
                    base = ".".join(pkg + ([base] if base else []))
                # `from pkg import mod` imports the submodule when there is one
                targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base
                           for a in node.names]
            for t in targets:
                deps.add(t)
        graph[name] = deps
    return graph


def _internal(graph: dict[str, set[str]]) -> dict[str, set[str]]:
    out: dict[str, set[str]] = {}
    for name, deps in graph.items():
        mine = set()
        for d in deps:
            # an import of a.b.c also runs a and a.b: the edge goes to the module itself
            while d and d not in graph:
                d = d.rpartition(".")[0]
            if d and d != name:
                mine.add(d)
        out[name] = mine
    return out


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    found: list[list[str]] = []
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
                found.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def _package_of(graph: dict[str, set[str]], name: str) -> bool:
    return name in graph and (ROOT.parent / name.replace(".", "/") / "__init__.py").exists()


def _edges(lazy: bool) -> dict[str, set[str]]:
    graph = _internal(_graph(lazy))
    # a package's __init__ importing its submodules is not a cycle of the submodules
    return {v: {w for w in ws if not (_package_of(graph, v) and w.startswith(v + "."))}
            for v, ws in graph.items()}


def test_no_import_cycles() -> None:
    assert _cycles(_edges(lazy=False)) == []


def test_no_cycles_hidden_by_lazy_imports() -> None:
    """A lazy import keeps a heavy dependency out of ``import estune``; it must not hide two
    modules that need each other (importer/loaders, mhe/mhe_gn, c_export/targets, control_job
    /its scenarios were such pairs: each now has one registry or dispatcher below them)."""
    assert _cycles(_edges(lazy=True)) == []


def test_no_forbidden_layer_edges() -> None:
    bad = [f"{mod} imports {dep}" for mod, deps in _graph(lazy=True).items() for dep in deps
           for src, dst in FORBIDDEN
           if (mod == src or mod.startswith(src + "."))
           and (dep == dst or dep.startswith(dst + "."))]
    assert bad == []


def test_core_never_imports_the_service_stack_at_module_level() -> None:
    bad = [f"{mod} imports {dep}" for mod, deps in _graph().items() for dep in deps
           if mod.startswith(CORE) and dep.startswith(SERVICE_STACK)
           and not mod.endswith(".cli")]
    assert bad == []


def test_the_cycle_finder_finds_a_cycle() -> None:
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
