"""The import rules, read from the source with ``ast`` (nothing is imported).

* every import of arreg's code names it ``arreg....`` (an installed arreg owns no top-level
  ``app``, ``calib`` or ``tracking``), and none is relative;
* imports flow app -> tracking -> calib: calib imports nothing of tracking or app, tracking
  nothing of app;
* the graph of imports between arreg modules, imports inside functions included, has no
  cycle. An import under ``if TYPE_CHECKING:`` never runs and is not an edge; importing
  ``arreg.a.b`` is an edge to ``arreg.a.b`` only, not to the package ``arreg.a`` that Python
  also initialises (a package's ``__init__`` re-exporting its modules is not a cycle).
"""
from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CODE = ("app", "calib", "tracking")
LAYER = {"calib": 0, "tracking": 1, "app": 2}  # a module may import its own layer and those below


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(["arreg", *parts])


def _sources() -> dict[str, Path]:
    return {_module_name(p): p for top in CODE for p in sorted((ROOT / top).rglob("*.py"))}


MODULES = _sources()


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _imports(tree: ast.AST):
    """Every import statement that can run, with its line (``if TYPE_CHECKING:`` bodies skipped)."""
    for node in ast.iter_child_nodes(tree):
        if isinstance(node, ast.If) and _is_type_checking(node.test):
            yield from (n for child in node.orelse for n in _imports_in(child))
            continue
        yield from _imports_in(node)


def _imports_in(node: ast.AST):
    if isinstance(node, (ast.Import, ast.ImportFrom)):
        yield node
    else:
        yield from _imports(node)


def _imported_names(path: Path) -> list[tuple[int, str, list[str]]]:
    """``(line, module, names)`` per import; ``module`` is ``.x`` style for relative imports."""
    out = []
    for node in _imports(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name, []) for a in node.names]
        else:
            out.append((node.lineno, "." * node.level + (node.module or ""), [a.name for a in node.names]))
    return out


def _targets(module: str, names: list[str]) -> list[str]:
    """The arreg modules an import reaches: ``from arreg.a import b`` is ``arreg.a.b`` when that is a
    module, else ``arreg.a``."""
    subs = [f"{module}.{n}" for n in names if f"{module}.{n}" in MODULES]
    return subs + ([module] if len(subs) < len(names) or not names else [])


def _graph() -> dict[str, set[str]]:
    graph = {m: set() for m in MODULES}
    for name, path in MODULES.items():
        for _, module, names in _imported_names(path):
            if module.startswith("arreg."):
                graph[name] |= {t for t in _targets(module, names) if t in MODULES and t != name}
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[frozenset[str]]:
    """The strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on_stack, out = {}, {}, [], set(), []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = set()
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.add(w)
                if w == v:
                    break
            if len(component) > 1:
                out.append(frozenset(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_the_sources_are_found():
    assert {"arreg.app.cli", "arreg.calib.rotations", "arreg.tracking.fob.parser"} <= set(MODULES)


def test_every_import_of_our_code_is_an_arreg_name():
    bad = [f"{path.relative_to(ROOT)}:{line}: {module or '.'}"
           for path in MODULES.values() for line, module, _ in _imported_names(path)
           if module.startswith(".") or module.split(".")[0] in CODE]
    assert bad == []


def test_imports_flow_app_to_tracking_to_calib():
    bad = []
    for name, path in MODULES.items():
        layer = LAYER[name.split(".")[1]]
        for line, module, _ in _imported_names(path):
            parts = module.split(".")
            if parts[0] == "arreg" and len(parts) > 1 and parts[1] in LAYER and LAYER[parts[1]] > layer:
                bad.append(f"{path.relative_to(ROOT)}:{line}: imports {module}")
    assert bad == []


def test_no_import_cycles():
    assert [sorted(c) for c in _cycles(_graph())] == []


def test_the_cycle_finder_finds_a_cycle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [frozenset("abc")]
