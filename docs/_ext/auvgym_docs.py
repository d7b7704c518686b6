"""Sphinx extension of the auv-gym docs: tables generated from the code at build time.

Directives (reStructuredText; in a MyST page wrap them in an ``{eval-rst}`` block):

- ``.. auvgym-env-table::``: the registered ids (``auv_gym.ENV_IDS`` and ``gymnasium.registry``)
  with their keyword arguments, spaces and horizons, from environments built at build time;
- ``.. auvgym-docstring:: dotted.name``: an object's docstring, rendered like autodoc renders it;
- ``.. auvgym-keywords::``: the environments' keyword arguments, with type, default, range, unit;
- ``.. auvgym-config-fields:: section``: the fields of one configuration section
  (``reward``, ``envelope``, ``params``, ``init``, ``trajectory``, ``random_family``,
  ``random_circle_family``,
  ``disturbance``, ``accel``, ``current``, ``obs_noise``, ``actuator``, ``scale``);
- ``.. auvgym-module-map:: python`` (or a Rust source folder such as ``rust/core/src``);
- ``.. auvgym-suite:: v0``: the scenarios of a benchmark suite;
- ``.. auvgym-presets:: name``: a dict of presets as JSON (``trajectory``, ``disturbance``,
  ``init``, ``params``, ``randomization``, ``task_versions``, ``env_ids``).

The env docstrings follow Gymnasium's layout (Markdown ``## Section`` headings and pipe tables,
with reStructuredText inline markup); :func:`markdown_docstring_to_rst` turns those two
constructs into a rubric and a list-table, for these directives and for autodoc alike.
"""

from __future__ import annotations

import importlib
import inspect
import json
import re
from typing import Any

import auvgym_schema as schema
from docutils import nodes
from docutils.statemachine import StringList
from sphinx.application import Sphinx
from sphinx.util.docutils import SphinxDirective
from sphinx.util.nodes import nested_parse_with_titles

# --- Markdown-flavoured docstrings --------------------------------------------------------------

_HEADING = re.compile(r"^(\s*)#{2,4}\s+(\S.*?)\s*$")
_TABLE_ROW = re.compile(r"^\s*\|.*\|\s*$")
_TABLE_RULE = re.compile(r"^\s*\|(\s*:?-{3,}:?\s*\|)+\s*$")


def _split_row(line: str) -> list[str]:
    """The cells of a pipe-table row; a ``|`` inside ``code`` does not split."""
    body = line.strip()[1:-1]
    cells: list[str] = []
    cur: list[str] = []
    in_code = False
    i = 0
    while i < len(body):
        if body.startswith("``", i):
            in_code = not in_code
            cur.append("``")
            i += 2
            continue
        c = body[i]
        if c == "|" and not in_code:
            cells.append("".join(cur).strip())
            cur = []
        else:
            cur.append(c)
        i += 1
    cells.append("".join(cur).strip())
    return cells


def _cell(text: str) -> str:
    # a lone "-" would start a bullet list in reST
    return "\\-" if text == "-" else text


def is_markdown_docstring(lines: list[str]) -> bool:
    return any(_HEADING.match(line) for line in lines) or any(_TABLE_RULE.match(line) for line in lines)


def markdown_docstring_to_rst(lines: list[str]) -> list[str]:
    """``## Heading`` -> ``.. rubric::``; a pipe table -> ``.. list-table::``. The rest is
    reStructuredText already."""
    out: list[str] = []
    i = 0
    while i < len(lines):
        line = lines[i]
        m = _HEADING.match(line)
        if m:
            out += [f"{m.group(1)}.. rubric:: {m.group(2)}", ""]
            i += 1
            continue
        if _TABLE_ROW.match(line) and i + 1 < len(lines) and _TABLE_RULE.match(lines[i + 1]):
            indent = line[: len(line) - len(line.lstrip())]
            rows = [_split_row(line)]
            i += 2
            while i < len(lines) and _TABLE_ROW.match(lines[i]):
                rows.append(_split_row(lines[i]))
                i += 1
            out += list_table(rows, indent)
            continue
        out.append(line)
        i += 1
    return out


def list_table(rows: list[list[str]], indent: str = "", header: bool = True) -> list[str]:
    width = len(rows[0])
    out = [f"{indent}.. list-table::"]
    if header:
        out.append(f"{indent}   :header-rows: 1")
    out.append("")
    for row in rows:
        row = [*row, *[""] * (width - len(row))][:width]
        out.append(f"{indent}   * - {_cell(row[0])}")
        out += [f"{indent}     - {_cell(c)}" for c in row[1:]]
    out.append("")
    return out


def _process_docstring(app: Sphinx, what: str, name: str, obj: Any, options: Any, lines: list[str]) -> None:
    if is_markdown_docstring(lines):
        lines[:] = markdown_docstring_to_rst(lines)


# --- directives -----------------------------------------------------------------------------------


class _Generated(SphinxDirective):
    """Parses generated reStructuredText lines in place of the directive."""

    def render(self, lines: list[str]) -> list[nodes.Node]:
        container = nodes.container()
        nested_parse_with_titles(self.state, StringList(lines, source=f"<{self.name}>"), container)
        return list(container.children)


def _literal(v: Any) -> str:
    return f"``{json.dumps(v)}``"


def _registered() -> list[tuple[str, dict[str, Any], Any]]:
    import gymnasium as gym

    import auv_gym
    from auv_gym.envs.tracking import TrackingEnv

    out = []
    for env_id in auv_gym.ENV_IDS:
        spec = gym.spec(env_id)
        env = TrackingEnv(**spec.kwargs)
        out.append((env_id, dict(spec.kwargs), (spec, env)))
    return out


class EnvTable(_Generated):
    """The registered environments, each built at build time."""

    def run(self) -> list[nodes.Node]:
        rows = [["id", "keyword arguments (over ``Tracking-v0``'s defaults)", "observation", "action",
                 "horizon", "``max_episode_steps``"]]
        for env_id, kwargs, (spec, env) in _registered():
            kw = ", ".join(f"``{k}={v!r}``" for k, v in kwargs.items()) or "(defaults)"
            obs, act = env.observation_space, env.action_space
            horizon = f"{env.max_episode_steps} steps × {env.dt_s:g} s = {env.max_episode_steps * env.dt_s:g} s"
            rows.append([f"``{env_id}``", kw, f"``Box{obs.shape}`` {obs.dtype}",
                         f"``Box({act.low[0]:g}, {act.high[0]:g}, {act.shape})`` {act.dtype}", horizon,
                         str(spec.max_episode_steps)])
        return self.render(list_table(rows))


class Docstring(_Generated):
    required_arguments = 1

    def run(self) -> list[nodes.Node]:
        mod_name, _, attr = self.arguments[0].rpartition(".")
        obj = getattr(importlib.import_module(mod_name), attr)
        doc = inspect.getdoc(obj)
        if not doc:
            raise self.error(f"{self.arguments[0]} has no docstring")
        lines = doc.splitlines()
        if is_markdown_docstring(lines):
            lines = markdown_docstring_to_rst(lines)
        return self.render(lines)


def _field_rows(fields: list[schema.Field], typed: dict[str, str] | None = None) -> list[list[str]]:
    rows = [["field", "type", "default", "range", "unit"]]
    for f in fields:
        py = typed.get(f.name) if typed is not None else None
        t = f.type if py is None or py == f.type else f"{f.type} (Python: ``{py}``)"
        default = f"``{f.default}``" if f.type == "str" else f.default
        rows.append([f"``{f.name}``", t, default, f.range, f.unit])
    return rows


class Keywords(_Generated):
    """The keyword arguments of the envs (``build_config``), checked against the kernel's
    configuration: a configuration key without a keyword, or a keyword build_config refuses, fails
    the build."""

    def run(self) -> list[nodes.Node]:
        from auv_gym import config

        cfg = schema.base_config()
        keys = {k for k in cfg if k != "limits"} | {f"limits.{k}" for k in cfg["limits"]}
        documented = {path for path, _ in schema.KEYWORDS.values() if path}
        if keys != documented:
            raise self.error(f"configuration keys {sorted(keys ^ documented)} are not documented as keywords "
                             "(docs/_ext/auvgym_schema.py KEYWORDS)")
        rows = [["keyword", "type", "default", "range", "unit", "meaning"]]
        for kw, (path, meaning) in schema.KEYWORDS.items():
            parts = tuple(path.split(".")) if path else ()
            value: Any = 0 if not parts else schema._get(cfg, parts)
            config.build_config(**{kw: value if kw != "trajectory" else "circle"})  # accepted as documented
            if isinstance(value, dict):
                typ, default, rng, unit = "str or dict", "see below", "see below", "see below"
                if kw == "trajectory":
                    default = "``\"circle\"``"
                elif kw in ("disturbance", "init"):
                    default = f"``{json.dumps(value.get('kind'))}``"
                elif kw == "params":
                    default = "``\"paper\"``"
                elif kw == "randomization":
                    default = "off"
                elif kw in ("reward", "envelope"):
                    typ = "dict"
            elif kw == "task_version":
                typ, default, rng, unit = "int", "0", f"one of {sorted(config.TASK_VERSIONS)}", "-"
            else:
                f = schema.Field(parts[-1], schema._type_of(value), schema._fmt(value), schema._range(cfg, parts),
                                 schema.unit_of(parts[-1]))
                typ, default, rng, unit = f.type, f.default, f.range, f.unit
                if kw == "observation":
                    default, rng = f"``{f.default}``", "``base`` or ``extended``"
            rows.append([f"``{kw}``", typ, default, rng, unit, meaning])
        return self.render(list_table(rows))


#: section -> (path in the configuration, how to build a configuration with each kind, default source)
def _section(name: str) -> list[tuple[str | None, dict[str, Any], tuple[str, ...], str]]:
    """(kind, valid configuration, path of the section, defaults_from) for each kind of a section."""
    from auv_gym import config

    out: list[tuple[str | None, dict[str, Any], tuple[str, ...], str]] = []
    if name in ("reward", "envelope", "params"):
        out.append((None, schema.base_config(), (name,), "value"))
    elif name in ("obs_noise", "actuator"):
        out.append((None, schema.base_config(), ("randomization", name), "kernel"))
    elif name == "trajectory":
        for kind, spec in schema.kinds_of("trajectory").items():
            out.append((kind, schema.with_at(("trajectory",), {"source": "fixed", "trajectory": spec}),
                        ("trajectory", "trajectory"), "value"))
    elif name == "random_family":
        out.append((None, schema.with_at(("trajectory",), {"source": "random", "family": config.default_family()}),
                    ("trajectory", "family"), "value"))
    elif name == "random_circle_family":
        # the kernel fills the fields left out
        out.append((None, schema.with_at(("trajectory",), {"source": "random_circle", "family": {}}),
                    ("trajectory", "family"), "value"))
    elif name in ("disturbance", "init"):
        for kind, spec in schema.kinds_of(name).items():
            out.append((kind, schema.with_at((name,), spec), (name,), "value"))
    elif name in ("accel", "current"):
        for kind, spec in schema.kinds_of(name).items():
            out.append((kind, schema.with_at(("randomization", name), spec), ("randomization", name), "kernel"))
    elif name == "scale":
        for kind, spec in schema.kinds_of("scale").items():
            path = ("randomization", "params", "m_kg")
            out.append((kind, schema.with_at(path, spec), path, "kernel"))
    else:
        raise ValueError(f"unknown configuration section {name!r}")
    return out


_TYPED: dict[str, Any] = {
    "accel": "DisturbanceSpec", "current": "CurrentSpec", "obs_noise": "NoiseSpec", "actuator": "ActuatorSpec",
    "scale": "ScaleDist",
}


class ConfigFields(_Generated):
    required_arguments = 1

    def run(self) -> list[nodes.Node]:
        name = self.arguments[0]
        typed = None
        if name in _TYPED:
            td = getattr(schema.rndmod, _TYPED[name])
            typed = schema.typed_dict_fields(td)
        lines: list[str] = []
        for kind, cfg, path, defaults_from in _section(name):
            fields = schema.fields_of(cfg, path, defaults_from)
            if typed is not None:
                missing = [f.name for f in fields if f.name not in typed]
                if missing:
                    raise self.error(f"{'.'.join(path)} ({kind}): fields {missing} are not in the TypedDict "
                                     f"auv_gym.randomization.{_TYPED[name]}")
            if kind is not None:
                lines += [f"**kind** ``{json.dumps(kind)}``" + ("" if fields else ": no fields"), ""]
            if fields:
                lines += list_table(_field_rows(fields, typed))
        return self.render(lines)


def _presets(name: str) -> Any:
    import auv_gym
    from auv_gym import config, randomization

    return {
        "trajectory": config.TRAJECTORY_PRESETS,
        "disturbance": config.DISTURBANCE_PRESETS,
        "init": config.INIT_PRESETS,
        "params": config.PARAMS_PRESETS,
        "randomization": randomization.PRESETS,
        "task_versions": config.TASK_VERSIONS,
        "env_ids": auv_gym.PRESETS,
        "random_family": config.default_family(),
    }[name]


class Presets(_Generated):
    required_arguments = 1

    def run(self) -> list[nodes.Node]:
        text = json.dumps(_presets(self.arguments[0]), indent=2)
        return self.render([".. code-block:: json", "", *("   " + line for line in text.splitlines()), ""])


class SuiteTable(_Generated):
    """The scenarios of a benchmark suite (``auv_gym.benchmark.SUITES``)."""

    required_arguments = 1

    def run(self) -> list[nodes.Node]:
        from auv_gym.benchmark import get_suite

        rows = [["scenario", "split", "what", "episodes", "seeds", "horizon"]]
        for sc in get_suite(self.arguments[0]):
            horizon = sc.env_kwargs.get("horizon_s", "")
            rows.append([f"``{sc.name}``", sc.split, sc.description, str(sc.episodes),
                         f"{sc.seed_base}-{sc.seed_base + sc.episodes - 1}" if sc.episodes > 1 else str(sc.seed_base),
                         f"{horizon:g} s" if horizon != "" else ""])
        return self.render(list_table(rows))


def _first_sentence(text: str) -> str:
    text = " ".join(text.split())
    # a sentence ends at "." or ":" before a capital (not at "eqs. 1-6" or "e.g. a")
    m = re.match(r"(.+?[.:])(\s+[A-Z(`]|$)", text)
    return (m.group(1) if m else text).rstrip(":")


def _rst_text(markdown: str) -> str:
    """A line of Rust doc (Markdown) as reStructuredText: `code` -> ``code``, [`link`] -> ``link``,
    markup characters outside code escaped."""
    markdown = re.sub(r"\[(`[^`]*`)\](\([^)]*\))?", r"\1", markdown)
    out = []
    parts = re.split(r"(`[^`]*`)", markdown)
    for k, part in enumerate(parts):
        if k % 2:
            # an inline literal needs a non-word character on both sides ("\ " is an empty one)
            before = "\\ " if parts[k - 1][-1:].isalnum() else ""
            after = "\\ " if parts[k + 1][:1].isalnum() else ""
            out.append(f"{before}``{part.strip('`')}``{after}")
        else:
            # *emphasis* is the same in both; a lone "*", "|" or "_" is escaped
            escaped = re.sub(r"([|\\_])", r"\\\1", part)
            out.append(escaped if escaped.count("*") % 2 == 0 else escaped.replace("*", "\\*"))
    return "".join(out)


class ModuleMap(_Generated):
    """The Python modules of ``auv_gym`` (first sentence of each docstring) or the Rust source
    files of a crate (first ``//!`` sentence, line count), as the code stands at build time."""

    required_arguments = 1

    def run(self) -> list[nodes.Node]:
        from pathlib import Path

        what = self.arguments[0]
        rows: list[list[str]]
        if what == "python":
            import pkgutil

            import auv_gym

            rows = [["module", "what it holds"]]
            names = ["auv_gym", *sorted(m.name for m in pkgutil.walk_packages(auv_gym.__path__, "auv_gym."))]
            for name in names:
                if name.rsplit(".", 1)[-1].startswith("__"):
                    continue
                mod = importlib.import_module(name)
                doc = inspect.getdoc(mod) or ""
                # cross-references become literals: the map names modules the API pages leave out
                text = re.sub(r":[a-z]+:`~?([^`]+)`", r"``\1``", _first_sentence(doc)) if doc else ""
                if name == "auv_gym._core" and not text:
                    text = "the compiled Rust extension (PyO3 bindings of ``auv_core``; typed by ``_core.pyi``)"
                rows.append([f"``{name}``", text])
        else:
            root = Path(self.env.srcdir).parent / what
            if not root.is_dir():
                raise self.error(f"no folder {root}")
            rows = [["file", "lines", "what it holds"]]
            for f in sorted(root.rglob("*.rs")):
                lines = f.read_text(encoding="utf-8").splitlines()
                para: list[str] = []  # the first paragraph of the file's //! docs
                for line in lines:
                    if not line.startswith("//!"):
                        break
                    if not line[3:].strip() and para:
                        break
                    para.append(line[3:].strip())
                doc = " ".join(para).replace("\\[", "[").replace("\\]", "]")
                rows.append([f"``{f.relative_to(root).as_posix()}``", str(len(lines)), _rst_text(_first_sentence(doc))])
        return self.render(list_table(rows))


def setup(app: Sphinx) -> dict[str, Any]:
    app.add_directive("auvgym-module-map", ModuleMap)
    app.add_directive("auvgym-suite", SuiteTable)
    app.connect("autodoc-process-docstring", _process_docstring, priority=400)
    app.add_directive("auvgym-env-table", EnvTable)
    app.add_directive("auvgym-docstring", Docstring)
    app.add_directive("auvgym-keywords", Keywords)
    app.add_directive("auvgym-config-fields", ConfigFields)
    app.add_directive("auvgym-presets", Presets)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
