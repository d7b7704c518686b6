"""The Rust crate's modules import one way (issue 13, item 2).

A static scan of ``rust/core/src/**/*.rs``: with comments, string and char literals and the
``#[cfg(test)]`` items removed, every ``crate::``, ``$crate::``, ``super::`` and ``self::`` path
(``use`` trees with ``{...}`` groups included) and, in a ``mod.rs``/``lib.rs``, every path through
one of its own child modules, is a reference from the file's module to the module it names.
Names re-exported by a ``mod.rs``/``lib.rs`` (``pub use child::Name``) resolve to the child that
defines them, and a parent's re-exports of its children are its façade, not an edge.

Two graphs come out of it:

- the **top-level** modules (``crate::batch``, ``crate::control``, ...), each file counted in
  the module it belongs to;
- inside each folder module (``control/``, ``policy/``, ...), its **files**: the folder's own
  ``mod.rs`` items are one node, each child file another.

Both must be acyclic, and every top-level edge must point down :data:`LAYERS`.

Test code (``#[cfg(test)]`` items and files declared by ``#[cfg(test)] mod x;``) may reach
across layers to build its fixtures and does not count; doc links (``[`crate::batch`]``) are
comments and do not count either.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass, field
from graphlib import CycleError, TopologicalSorter
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "rust" / "core" / "src"

#: The crate's layers, bottom first: a module may import only modules of a lower layer. A new
#: top-level module must be placed here (the test names it until it is).
LAYERS: tuple[frozenset[str], ...] = (
    # leaves: math, random streams, errors, instruction sets, interrupt polling
    frozenset({"error", "rng", "simd", "fastmath", "interrupt"}),
    # near-leaves: they need only the error type
    frozenset({"alloc", "parallel"}),
    # the physics: the vehicle model and the references
    frozenset({"dynamics", "trajectories"}),
    # what acts on the physics: disturbance processes and the control laws
    frozenset({"disturbances", "control"}),
    # the tracking task: observation, reward, termination, initial states
    frozenset({"task"}),
    # the observation-to-law adaptor, above control and task
    frozenset({"policy"}),
    # the batched env composes everything
    frozenset({"batch"}),
)

_IDENT = r"[A-Za-z_][A-Za-z0-9_]*"
_TEST_CFG = re.compile(r"#\s*\[\s*cfg\s*\(\s*(?:test|all\s*\([^()]*\btest\b[^()]*\))\s*\)\s*\]")


def strip_code(text: str) -> str:
    """``text`` with comments removed and string/char literals emptied (lifetimes kept)."""
    out: list[str] = []
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if text.startswith("//", i):
            j = text.find("\n", i)
            i = n if j < 0 else j
        elif text.startswith("/*", i):
            depth, i = 1, i + 2
            while i < n and depth:
                if text.startswith("/*", i):
                    depth, i = depth + 1, i + 2
                elif text.startswith("*/", i):
                    depth, i = depth - 1, i + 2
                else:
                    i += 1
            out.append(" ")
        elif (m := re.compile(r'b?r(#*)"').match(text, i)) and (i == 0 or not text[i - 1].isalnum()):
            end = text.find('"' + m.group(1), m.end())
            i = n if end < 0 else end + 1 + len(m.group(1))
            out.append('""')
        elif c == '"':
            i += 1
            while i < n and text[i] != '"':
                i += 2 if text[i] == "\\" else 1
            i += 1
            out.append('""')
        elif c == "'":
            # a char literal ('x', '\n', '\u{1F600}') or a lifetime ('a)
            m = re.compile(r"'(?:\\(?:u\{[0-9A-Fa-f]+\}|x[0-9A-Fa-f]{2}|.)|[^\\'])'").match(text, i)
            if m:
                out.append("' '")
                i = m.end()
            else:
                out.append(c)
                i += 1
        else:
            out.append(c)
            i += 1
    return "".join(out)


def _item_end(code: str, i: int) -> int:
    """End of the item that starts at ``i`` (after its attributes): its ``;`` or closing ``}``."""
    depth = 0
    n = len(code)
    while i < n:
        c = code[i]
        if c in "([":
            depth += 1
        elif c in ")]":
            depth -= 1
        elif c == ";" and depth == 0:
            return i + 1
        elif c == "{" and depth == 0:
            braces = 0
            while i < n:
                if code[i] == "{":
                    braces += 1
                elif code[i] == "}":
                    braces -= 1
                    if braces == 0:
                        return i + 1
                i += 1
            return n
        i += 1
    return n


def strip_tests(code: str) -> tuple[str, set[str]]:
    """``code`` (already :func:`strip_code`'d) without its ``#[cfg(test)]`` items, and the names
    of the child modules declared test-only (``#[cfg(test)] mod tests;``)."""
    test_mods: set[str] = set()
    while m := _TEST_CFG.search(code):
        end = _item_end(code, m.end())
        item = code[m.end() : end]
        if d := re.fullmatch(rf"\s*(?:#\s*\[[^\]]*\]\s*)*(?:pub(?:\([^)]*\))?\s+)?mod\s+({_IDENT})\s*;", item):
            test_mods.add(d.group(1))
        code = code[: m.start()] + " " + code[end:]
    return code, test_mods


def _use_tree(code: str, i: int, prefix: list[str], out: list[list[str]]) -> int:
    """Parses the path or ``use`` tree at ``i`` (after ``prefix::``); appends its leaf paths."""
    path = list(prefix)
    while True:
        while i < len(code) and code[i].isspace():
            i += 1
        if code.startswith("{", i):
            i += 1
            while True:
                while i < len(code) and code[i] in " \t\r\n,":
                    i += 1
                if i >= len(code) or code[i] == "}":
                    break
                i = _use_tree(code, i, path, out)
            out.append(path)  # the group's parent (also what `self` in it names)
            return i + 1
        m = re.compile(rf"{_IDENT}|\*").match(code, i)
        if not m:
            out.append(path)
            return i
        seg = m.group()
        i = m.end()
        if seg not in ("self", "*"):
            path.append(seg)
        rest = re.compile(r"\s*::\s*").match(code, i)
        if not rest:
            out.append(path)
            alias = re.compile(rf"\s+as\s+{_IDENT}").match(code, i)
            return alias.end() if alias else i
        i = rest.end()


def _paths(code: str, anchor: str, base: Callable[[re.Match[str]], list[str]], out: list[list[str]]) -> None:
    """Appends to ``out`` every path of ``code`` that starts with the regex ``anchor``
    (``base(match)``: the module it names), ``super::super::`` chains included."""
    pat, sup = re.compile(anchor), re.compile(r"super\s*::\s*")
    at = 0
    while m := pat.search(code, at):
        prefix, at = base(m), m.end()
        while s := sup.match(code, at):
            prefix, at = prefix[:-1], s.end()
        at = _use_tree(code, at, prefix, out)


@dataclass
class Crate:
    """The scanned crate: per module (a tuple of segments; ``()`` is the root), its child
    modules, its re-exports (name -> child) and the paths its non-test code names."""

    children: dict[tuple[str, ...], set[str]] = field(default_factory=dict)
    reexports: dict[tuple[str, ...], dict[str, str]] = field(default_factory=dict)
    refs: dict[tuple[str, ...], list[list[str]]] = field(default_factory=dict)


def _module_of(root: Path, path: Path) -> tuple[str, ...]:
    """The module path of a source file (``lib.rs``: the root ``()``; ``x/mod.rs``: ``x``)."""
    parts = list(path.relative_to(root).with_suffix("").parts)
    if parts == ["lib"]:
        return ()
    return tuple(parts[:-1] if parts[-1] == "mod" else parts)


def _alternatives(names: set[str]) -> str:
    """A regex matching exactly one of ``names`` (nothing when there are none)."""
    return "|".join(sorted(names)) or "(?!)"


def _scan_file(mod: tuple[str, ...], code: str, kids: set[str]) -> tuple[list[list[str]], dict[str, str]]:
    """The paths that the (stripped) ``code`` of module ``mod`` names, and its re-exports."""
    reexports: dict[str, str] = {}
    # `pub use child::...`: a facade (not an edge), remembered to resolve the names
    facade = rf"\bpub(?:\([^)]*\))?\s+use\s+(?:self\s*::\s*)?({_alternatives(kids)})\s*::\s*"
    for m in re.finditer(facade, code):
        leaves: list[list[str]] = []
        _use_tree(code, m.end(), [m.group(1)], leaves)
        reexports.update((leaf[-1], m.group(1)) for leaf in leaves if len(leaf) > 1)
    code = re.sub(facade + "[^;]*;", " ", code)
    refs: list[list[str]] = []
    anchors = {"crate": [], "self": list(mod), "super": list(mod[:-1])}
    crate_like = r"(?<![A-Za-z0-9_:])(\$?crate|super|self)\s*::\s*"
    _paths(code, crate_like, lambda m: anchors[m.group(1).lstrip("$")], refs)
    # a path through one of its own child modules (`nftsm::control_with` in a mod.rs)
    child = rf"(?<![A-Za-z0-9_:$])({_alternatives(kids)})\s*::\s*"
    _paths(code, child, lambda m: [*mod, m.group(1)], refs)
    return refs, reexports


def scan(root: Path) -> Crate:
    """Reads every ``.rs`` file under ``root`` (a crate's ``src``)."""
    crate = Crate()
    excluded: set[tuple[str, ...]] = set()
    parsed: dict[tuple[str, ...], str] = {}
    for p in sorted(root.rglob("*.rs")):
        mod = _module_of(root, p)
        code, test_mods = strip_tests(strip_code(p.read_text(encoding="utf-8")))
        excluded.update((*mod, t) for t in test_mods)
        parsed[mod] = code
    for mod, code in parsed.items():
        if any(mod[: len(e)] == e for e in excluded):
            continue
        kids = set(re.findall(rf"\bmod\s+({_IDENT})\s*;", code)) - {m[-1] for m in excluded if m[:-1] == mod}
        crate.children[mod] = kids
        crate.refs[mod], crate.reexports[mod] = _scan_file(mod, code, kids)
    return crate


def resolve(crate: Crate, path: list[str]) -> tuple[str, ...]:
    """The module (file) that defines what ``path`` names: the longest module prefix, then
    through the re-exports of that module's ``mod.rs``."""
    mod: tuple[str, ...] = ()
    for seg in path:
        if seg in crate.children.get(mod, set()):
            mod = (*mod, seg)
        else:
            target = crate.reexports.get(mod, {}).get(seg)
            if target is not None:
                mod = (*mod, target)
            break
    return mod


def top_graph(crate: Crate) -> dict[str, set[str]]:
    """Top-level module -> the top-level modules its files name (the root excluded)."""
    g: dict[str, set[str]] = {m[0]: set() for m in crate.refs if m}
    for mod, refs in crate.refs.items():
        if not mod:
            continue
        for r in refs:
            target = resolve(crate, r)
            if target and target[0] != mod[0]:
                g[mod[0]].add(target[0])
    return g


def package_graph(crate: Crate, pkg: str) -> dict[str, set[str]]:
    """Inside the folder module ``pkg``: file -> the files it names (``pkg`` is its ``mod.rs``)."""

    def node(m: tuple[str, ...]) -> str:
        return "::".join(m[:2])

    g: dict[str, set[str]] = {node(m): set() for m in crate.refs if m and m[0] == pkg}
    for mod, refs in crate.refs.items():
        if not mod or mod[0] != pkg:
            continue
        for r in refs:
            target = resolve(crate, r)
            if target and target[0] == pkg and node(target) != node(mod):
                g[node(mod)].add(node(target))
    return g


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle of ``graph`` (its nodes, first repeated last), or None when it is acyclic."""
    try:
        TopologicalSorter(graph).prepare()
    except CycleError as e:
        return list(e.args[1])
    return None


def layering_violations(graph: dict[str, set[str]], layers: tuple[frozenset[str], ...]) -> list[str]:
    """Every edge that does not point to a strictly lower layer, and every unplaced module."""
    rank = {m: k for k, layer in enumerate(layers) for m in layer}
    bad = [f"{m} is in no layer: place it in LAYERS" for m in sorted(graph) if m not in rank]
    for m, deps in sorted(graph.items()):
        for d in sorted(deps):
            if m in rank and d in rank and rank[d] >= rank[m]:
                bad.append(f"{m} (layer {rank[m]}) imports {d} (layer {rank[d]})")
    return bad


@pytest.fixture(scope="module")
def crate() -> Crate:
    assert (SRC / "lib.rs").is_file(), SRC
    return scan(SRC)


def test_the_scan_sees_the_imports_it_should(crate: Crate) -> None:
    g = top_graph(crate)
    assert {"batch", "control", "policy", "task", "dynamics", "simd"} <= set(g)
    assert {"control", "policy", "task", "simd", "parallel"} <= g["batch"]
    assert {"control", "task", "simd"} <= g["policy"]
    # `use super::input::ControllerInput`, `use super::{abs_pow_with, ...}` (mod.rs items)
    c = package_graph(crate, "control")
    assert "control::input" in c["control::dvter"] and "control::input" in c["control::nftsm"]
    assert "control" in c["control::nftsm"]
    # `crate::control::ControllerMemory` resolves through the re-export to nftsm.rs
    assert resolve(crate, ["control", "ControllerMemory"]) == ("control", "nftsm")
    assert "policy::baseline" in package_graph(crate, "policy")["policy::rows"]
    # test code is left out: fastmath's tests use `crate::rng`, policy's tests `crate::trajectories`
    assert g["fastmath"] == set()
    assert ("policy", "tests") not in crate.refs


def test_no_cycle_among_the_top_level_modules(crate: Crate) -> None:
    assert find_cycle(top_graph(crate)) is None


def test_no_cycle_among_the_files_of_a_folder_module(crate: Crate) -> None:
    folders = sorted({m[0] for m in crate.children if len(m) == 1 and crate.children[m]})
    assert {"control", "policy", "dynamics", "trajectories", "disturbances"} <= set(folders)
    for pkg in folders:
        assert find_cycle(package_graph(crate, pkg)) is None, pkg


def test_every_import_points_down_the_layers(crate: Crate) -> None:
    assert layering_violations(top_graph(crate), LAYERS) == []


def test_the_named_rules_of_issue_13(crate: Crate) -> None:
    g = top_graph(crate)
    for leaf in ("error", "rng", "simd", "fastmath", "interrupt"):
        assert g[leaf] == set(), leaf
    assert g["alloc"] <= {"error"} and g["parallel"] <= {"error"}
    assert g["control"].isdisjoint({"task", "batch", "policy"}), g["control"]
    assert "batch" not in g["policy"]
    # the files of control/ do not import each other both ways: dvter and nftsm share input.rs
    c = package_graph(crate, "control")
    assert "control::nftsm" not in c["control::dvter"]


def _write(root: Path, files: dict[str, str]) -> Path:
    for name, text in files.items():
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        (root / name).write_text(text)
    return root


def test_the_checker_finds_cycles_and_layer_violations(tmp_path: Path) -> None:
    src = _write(
        tmp_path / "src",
        {
            "lib.rs": "pub mod a;\npub mod b;\npub mod c;\npub use a::Thing;\n",
            "a.rs": "use crate::{b::{self, Other}, c};\n/// [`crate::c`] in a comment\npub struct Thing;\n",
            "b/mod.rs": "pub mod x;\npub mod y;\npub use x::X;\nfn f() { y::g(); }\n",
            "b/x.rs": 'pub struct X;\nconst S: &str = "crate::a::Thing";\nfn f() { super::y::g(); }\n',
            "b/y.rs": "pub fn g() {}\n#[cfg(test)]\nmod tests {\n    use crate::a::Thing;\n}\n",
            "c.rs": "fn f() -> char { let _ = '{'; crate::Thing }\n",
        },
    )
    crate = scan(src)
    g = top_graph(crate)
    # a -> b (group), a -> c (group), c -> a through the root re-export; b's test, comment and
    # string do not count
    assert g == {"a": {"b", "c"}, "b": set(), "c": {"a"}}
    cycle = find_cycle(g)
    assert cycle is not None and set(cycle) == {"a", "c"}
    assert package_graph(crate, "b") == {"b": {"b::y"}, "b::x": {"b::y"}, "b::y": set()}
    layers = (frozenset({"b"}), frozenset({"c"}), frozenset({"a"}))
    assert layering_violations(g, layers) == ["c (layer 1) imports a (layer 2)"]
    assert layering_violations(g, layers[:2]) == ["a is in no layer: place it in LAYERS"]
    # a cycle inside a folder: y -> x -> y, through `use super::x::X` and `super::y::g`
    (src / "b" / "y.rs").write_text("use super::X;\npub fn g() {}\n")
    cycle = find_cycle(package_graph(scan(src), "b"))
    assert cycle is not None and set(cycle) == {"b::x", "b::y"}
    # the cycle closes only in test code: none
    (src / "c.rs").write_text("#[cfg(test)]\nmod tests;\n")
    (src / "c" / "tests.rs").parent.mkdir()
    (src / "c" / "tests.rs").write_text("use crate::a::Thing;\n")
    assert find_cycle(top_graph(scan(src))) is None


def test_strip_code_keeps_lifetimes_and_drops_literals() -> None:
    code = strip_code("fn f<'a>(x: &'a str) { let c = '\"'; let s = r#\"crate::x\"#; } // crate::y\n/* crate::z */")
    assert "crate" not in code and "'a" in code
