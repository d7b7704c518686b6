"""No import cycles among auv_gym's modules (issue 13, item 2).

A static scan: every ``import``/``from ... import`` statement of every module under
``auv_gym/`` is read with :mod:`ast` (relative imports resolved, ``from pkg import sub`` taken
as an import of the submodule ``pkg.sub`` when there is one, of ``pkg`` otherwise), giving a
directed graph of modules; its strongly connected components of more than one module are the
cycles.

What counts: every import outside a function body, so the module-level ones, those under
``if TYPE_CHECKING:`` and those in top-level ``try`` blocks. There must be no cycle among them.

Imports inside a function are taken as deliberate lazy imports (an optional extra such as SB3,
Ray or matplotlib, or a module that is only needed by one call) and do not count towards that
rule. They are not free either: a cycle that only closes through a function-level import must be
one of :data:`LAZY_CYCLES`, so a new one is a decision someone writes down here, not an accident
(the config <-> randomization cycle of issue 13 was one of those, and is gone).
"""

from __future__ import annotations

import ast
from pathlib import Path

import auv_gym

#: Cycles that close only through an import inside a function, each with why it is there.
LAZY_CYCLES: dict[frozenset[str], str] = {
    # the registry builds PolicySpecs on demand; policies resolves an agent name through it
    frozenset({"auv_gym.agents", "auv_gym.benchmark.policies"}): "agent registry <-> policy loader",
    # run_benchmark writes the report only when asked (matplotlib is the [plot] extra)
    frozenset({"auv_gym.benchmark", "auv_gym.benchmark.report"}): "report written on demand",
    # the Ray backend (the [ray] extra) is imported only when selected
    frozenset({"auv_gym.distributed", "auv_gym.distributed.ray_backend"}): "optional Ray backend",
}


def modules(root: Path) -> dict[str, tuple[Path | None, bool]]:
    """Dotted module name -> (file, is a package) for the ``.py`` files under ``root``."""
    out: dict[str, tuple[Path | None, bool]] = {}
    for p in sorted(root.rglob("*.py")):
        parts = list(p.relative_to(root.parent).with_suffix("").parts)
        is_pkg = parts[-1] == "__init__"
        if is_pkg:
            parts = parts[:-1]
        out[".".join(parts)] = (p, is_pkg)
    return out


def import_graph(root: Path, extra: tuple[str, ...] = (), lazy: bool = False) -> dict[str, set[str]]:
    """Module -> the package's modules it imports; with ``lazy``, imports inside functions too.
    ``extra``: compiled modules (no ``.py`` file) that count as nodes."""
    mods = modules(root)
    for name in extra:
        mods[name] = (None, False)
    graph: dict[str, set[str]] = {}
    for name, (path, is_pkg) in mods.items():
        if path is None:
            continue
        pkg = name if is_pkg else name.rpartition(".")[0]
        out: set[str] = set()

        def visit(nodes: list[ast.AST] | tuple[ast.AST, ...], out: set[str] = out, pkg: str = pkg) -> None:
            for node in nodes:
                if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda):
                    if lazy:
                        visit(list(ast.iter_child_nodes(node)))
                elif isinstance(node, ast.Import):
                    out.update(a.name for a in node.names if a.name in mods)
                elif isinstance(node, ast.ImportFrom):
                    base = node.module or ""
                    if node.level:
                        up = pkg.split(".")[: len(pkg.split(".")) - (node.level - 1)]
                        base = ".".join(up + ([node.module] if node.module else []))
                    for a in node.names:
                        if f"{base}.{a.name}" in mods:
                            out.add(f"{base}.{a.name}")
                        elif base in mods:
                            out.add(base)
                else:
                    visit(list(ast.iter_child_nodes(node)))

        visit(ast.parse(path.read_text(encoding="utf-8")).body)
        out.discard(name)
        graph[name] = out
    return graph


def cycles(graph: dict[str, set[str]]) -> list[frozenset[str]]:
    """The strongly connected components of more than one module (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[frozenset[str]] = []
    counter = 0
    for start in graph:
        if start in index:
            continue
        work: list[tuple[str, list[str]]] = [(start, sorted(graph.get(start, ())))]
        index[start] = low[start] = counter
        counter += 1
        stack.append(start)
        on_stack.add(start)
        while work:
            v, todo = work[-1]
            if todo:
                w = todo.pop()
                if w not in index:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, sorted(graph.get(w, ()))))
                elif w in on_stack:
                    low[v] = min(low[v], index[w])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                comp = set()
                while True:
                    w = stack.pop()
                    on_stack.discard(w)
                    comp.add(w)
                    if w == v:
                        break
                if len(comp) > 1:
                    found.append(frozenset(comp))
    return found


ROOT = Path(auv_gym.__file__).parent


def test_no_import_cycles_at_module_level() -> None:
    graph = import_graph(ROOT, extra=("auv_gym._core",))
    assert "auv_gym._checks" in graph["auv_gym.config"]  # the scan sees the imports it should
    assert "auv_gym.randomization" in graph["auv_gym.config"]
    assert cycles(graph) == [], "module-level import cycles"


def test_config_and_randomization_import_one_way_even_lazily() -> None:
    graph = import_graph(ROOT, extra=("auv_gym._core",), lazy=True)
    assert "auv_gym.config" not in graph["auv_gym.randomization"]
    assert graph["auv_gym._checks"] == set()  # the leaf imports nothing of auv_gym


def test_cycles_through_lazy_imports_are_the_documented_ones() -> None:
    found = set(cycles(import_graph(ROOT, extra=("auv_gym._core",), lazy=True)))
    assert found <= set(LAZY_CYCLES), f"undocumented lazy import cycles: {found - set(LAZY_CYCLES)}"


def test_the_scan_finds_a_cycle_when_there_is_one(tmp_path: Path) -> None:
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("from pkg.sub import b\n")
    (pkg / "sub" / "__init__.py").write_text("")
    (pkg / "sub" / "b.py").write_text("from .c import x\n")
    (pkg / "sub" / "c.py").write_text("def f():\n    from pkg import a\n")
    (pkg / "d.py").write_text("import pkg.a\n")
    assert cycles(import_graph(pkg)) == []  # the cycle closes only inside f
    assert cycles(import_graph(pkg, lazy=True)) == [frozenset({"pkg.a", "pkg.sub.b", "pkg.sub.c"})]
    (pkg / "sub" / "c.py").write_text("from .. import a\nx = 1\n")
    assert cycles(import_graph(pkg)) == [frozenset({"pkg.a", "pkg.sub.b", "pkg.sub.c"})]
