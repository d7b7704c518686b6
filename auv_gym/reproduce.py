"""``auv-gym reproduce``: the paper's three cases (Wang & Du 2024, §4) in continuous-time mode
(the SPEC §6 protocol) with NFTSM and NTSMC; writes Tables 1-2 next to the paper's values
(Markdown and JSON) and figures like the paper's Figs. 2-16 plus the control inputs (PNG).

Protocol (SPEC §6): the controller is evaluated at every RK4 step of ``--dt`` (default
2e-4 s), horizon 20 s, start at rest at the origin with heading 0, no actuator limits, the
paper's gains (case 1 for lines and case 3, case 2 for the circle; ``k = l = 10``), NTSMC read
as ``alpha1 = alpha2 = 0`` (SPEC §5). Convergence time of ``e``: the first ``t`` after which
``|e| < eps`` for the rest of the run (eps 0.05 and 0.01).
"""

from __future__ import annotations

import argparse
import json
import math
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from auv_gym.cli import UsageError, check_out_dir, float_in

__all__ = ["CASES", "PAPER_TABLES", "Case", "add_arguments", "run", "run_cases", "tables", "tables_markdown",
           "write_figures"]


@dataclass(frozen=True)
class Case:
    """One of the paper's simulation cases (SPEC §6 table)."""

    number: int
    title: str
    trajectory: str
    gains: str
    disturbance: tuple[float, float, float]
    fig_errors: str
    fig_trajectory: str


CASES: tuple[Case, ...] = (
    Case(1, "line", "paper_line", "paper_case1", (0.0, 0.0, 0.0), "Figs. 2-5", "Fig. 6"),
    Case(2, "circle", "paper_circle", "paper_case2", (0.0, 0.0, 0.0), "Figs. 7-10", "Fig. 11"),
    Case(3, "line, d_u = 0.7, d_r = 0.45", "paper_line", "paper_case1", (0.7, 0.0, 0.45), "Figs. 12-15", "Fig. 16"),
)
CONTROLLERS: tuple[str, ...] = ("NFTSM", "NTSMC")
#: The paper's Table 1 (case 1) and Table 2 (case 2), convergence times [s].
PAPER_TABLES: dict[int, dict[str, dict[str, float]]] = {
    1: {"NFTSM": {"u_e": 0.25, "v_e": 3.6}, "NTSMC": {"u_e": 1.5, "v_e": 4.5}},
    2: {"NFTSM": {"u_e": 0.4, "v_e": 2.5}, "NTSMC": {"u_e": 1.58, "v_e": 3.3}},
}
EPS: tuple[float, ...] = (0.05, 0.01)
HORIZON_S = 20.0
TAIL_FROM_S = 15.0
POS_EPS_M = 0.01

Traces = dict[tuple[int, str], dict[str, Any]]


def run_cases(dt_s: float = 2e-4, cases: tuple[Case, ...] = CASES) -> Traces:
    """Closed-loop traces of every case and controller (SPEC §6 protocol), keyed ``(case,
    controller)``."""
    from auv_gym.controllers import simulate

    out: Traces = {}
    for c in cases:
        for name in CONTROLLERS:
            out[(c.number, name)] = simulate(name.lower(), c.gains, c.trajectory, disturbance=c.disturbance,
                                             dt_s=dt_s, horizon_s=HORIZON_S)
    return out


def _t(x: float | None) -> float | None:
    """Times rounded to the millisecond (fixed formatting: regenerating gives equal files)."""
    return None if x is None else round(x, 3)


def _sig(x: float) -> float:
    return float(f"{x:.3g}")


def tables(traces: Traces, dt_s: float) -> dict[str, Any]:
    """The convergence-time tables as a JSON-ready dict (deterministic rounding)."""
    from auv_gym.controllers import convergence_time

    cases: dict[str, Any] = {}
    for c in CASES:
        entry: dict[str, Any] = {"title": c.title, "gains": c.gains, "disturbance": list(c.disturbance)}
        for name in CONTROLLERS:
            tr = traces.get((c.number, name))
            if tr is None:
                continue
            t = tr["t"]
            row: dict[str, Any] = {}
            for sig in ("u_e", "v_e"):
                row[sig] = {f"{e}": _t(convergence_time(t, tr[sig], e)) for e in EPS}
            for sig in ("x_e", "y_e"):
                row[sig] = {f"{POS_EPS_M}": _t(convergence_time(t, tr[sig], POS_EPS_M))}
            tail = [max(abs(x), abs(y)) for tt, x, y in zip(t, tr["x_e"], tr["y_e"], strict=True) if tt >= TAIL_FROM_S]
            row["max_abs_pos_error_m_from_15s"] = _sig(max(tail)) if tail else None
            row["guard_steps"] = int(tr["guard_count"])
            row["max_abs_tau_u_n"] = _sig(float(max(abs(tr["tau_u"].min()), abs(tr["tau_u"].max()))))
            row["max_abs_tau_r_nm"] = _sig(float(max(abs(tr["tau_r"].min()), abs(tr["tau_r"].max()))))
            row["paper"] = PAPER_TABLES.get(c.number, {}).get(name)
            entry[name] = row
        cases[str(c.number)] = entry
    return {
        "protocol": {
            "dt_s": dt_s, "horizon_s": HORIZON_S, "integrator": "RK4, controller evaluated at every step",
            "init": "rest at the origin, heading 0", "actuator_limits": "none",
            "ntsmc": "alpha1 = alpha2 = 0, all other gains shared (SPEC §5 reading)",
            "convergence_time": "first t after which |e| < eps for the rest of the run, interpolated",
        },
        "eps": list(EPS),
        "cases": cases,
    }


def _fmt(x: float | None) -> str:
    return "never" if x is None else f"{x:.3f}"


def tables_markdown(tab: Mapping[str, Any]) -> str:
    """Tables 1-2 side by side with the paper's values, case 3, and the position errors."""
    cs = tab["cases"]
    dt = tab["protocol"]["dt_s"]
    lines = [
        f"Convergence times [s] (SPEC §6 protocol: RK4 with the controller at every step, dt = {dt:g} s, "
        f"{tab['protocol']['horizon_s']:g} s, rest start, no actuator limits). "
        "NTSMC = NFTSM with alpha1 = alpha2 = 0 (SPEC §5). The paper gives one value per entry (no eps).",
        "",
        "Table 1 (case 1, line) and Table 2 (case 2, circle):",
        "",
        "| error | eps | case 1 NFTSM | paper | case 1 NTSMC | paper | case 2 NFTSM | paper | case 2 NTSMC | paper |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for sig in ("u_e", "v_e"):
        for e in tab["eps"]:
            cells = [sig, f"{e:g}"]
            for k in ("1", "2"):
                for name in CONTROLLERS:
                    row = cs[k][name]
                    cells += [_fmt(row[sig][f"{e}"]), f"{row['paper'][sig]:g}"]
            lines.append("| " + " | ".join(cells) + " |")
    lines += [
        "",
        "Case 3 (line with d_u = 0.7 m/s², d_r = 0.45 rad/s², case-1 gains; no table in the paper):",
        "",
        "| error | eps | case 3 NFTSM | case 3 NTSMC | case 1 NFTSM |",
        "|---|---|---|---|---|",
    ]
    for sig in ("u_e", "v_e"):
        for e in tab["eps"]:
            k = f"{e}"
            lines.append(f"| {sig} | {e:g} | {_fmt(cs['3']['NFTSM'][sig][k])} | {_fmt(cs['3']['NTSMC'][sig][k])} | "
                         f"{_fmt(cs['1']['NFTSM'][sig][k])} |")
    lines += [
        "",
        f"Position errors: settling time of x_e and y_e (eps {POS_EPS_M} m), largest max(|x_e|, |y_e|) from "
        f"{TAIL_FROM_S:g} s on, steps with the tau_r denominator guard engaged, peak inputs:",
        "",
        "| case | controller | x_e settles [s] | y_e settles [s] | max error from 15 s [m] | guard steps "
        "| max abs tau_u [N] | max abs tau_r [N m] |",
        "|---|---|---|---|---|---|---|---|",
    ]
    pk = f"{POS_EPS_M}"
    for k in ("1", "2", "3"):
        for name in CONTROLLERS:
            r = cs[k][name]
            lines.append(f"| {k} | {name} | {_fmt(r['x_e'][pk])} | {_fmt(r['y_e'][pk])} | "
                         f"{r['max_abs_pos_error_m_from_15s']:.2e} | {r['guard_steps']} | "
                         f"{r['max_abs_tau_u_n']:g} | {r['max_abs_tau_r_nm']:g} |")
    return "\n".join(lines) + "\n"


_COLORS = {"NFTSM": "C3", "NTSMC": "C0"}
_STYLES = {"NFTSM": "-", "NTSMC": "--"}


def _decimate(n: int, max_points: int = 4000) -> slice:
    return slice(None, None, max(1, math.ceil(n / max_points)))


def _save(fig: Any, path: Path) -> None:
    fig.savefig(path, dpi=100, metadata={"Software": None})


def write_figures(traces: Traces, out: Path) -> list[Path]:
    """Per case: ``case{k}_errors.png`` (u_e, v_e, x_e, y_e over time, as the paper's Figs.
    2-5, 7-10, 12-15), ``case{k}_trajectory.png`` (Figs. 6, 11, 16) and ``case{k}_inputs.png``
    (tau_u, tau_r; not in the paper), NFTSM against NTSMC."""
    from auv_gym.plotting import _plt

    plt = _plt()
    from matplotlib.ticker import SymmetricalLogLocator

    files: list[Path] = []
    for c in CASES:
        runs = {name: traces[(c.number, name)] for name in CONTROLLERS if (c.number, name) in traces}
        if not runs:
            continue
        head = f"Case {c.number} ({c.title})"
        # errors
        fig, axes = plt.subplots(2, 2, figsize=(10, 6.4), sharex=True)
        labels = {"u_e": "u_e [m/s]", "v_e": "v_e [m/s]", "x_e": "x_e [m]", "y_e": "y_e [m]"}
        for ax, (sig, lab) in zip(axes.flat, labels.items(), strict=True):
            for name, tr in runs.items():
                s = _decimate(len(tr["t"]))
                ax.plot(tr["t"][s], tr[sig][s], _STYLES[name], color=_COLORS[name], lw=1.3, label=name)
            ax.axhline(0.0, color="0.6", lw=0.6)
            ax.set_ylabel(lab)
            ax.grid(True, alpha=0.3)
            if sig in ("u_e", "v_e"):
                # inset: the first seconds, where the convergence times are decided
                ins = ax.inset_axes((0.45, 0.35, 0.5, 0.55))
                for name, tr in runs.items():
                    m = tr["t"] <= (1.0 if sig == "u_e" else 6.0)
                    s = _decimate(int(m.sum()), 1500)
                    ins.plot(tr["t"][m][s], tr[sig][m][s], _STYLES[name], color=_COLORS[name], lw=1.0)
                for e in (0.05, -0.05):
                    ins.axhline(e, color="0.5", lw=0.6, ls=":")
                ins.tick_params(labelsize=7)
                ins.grid(True, alpha=0.3)
        for ax in axes[1]:
            ax.set_xlabel("t [s]")
        axes[0, 0].legend(loc="lower right", fontsize=8)
        fig.suptitle(f"{head}: velocity and position errors (paper {c.fig_errors}); "
                     "insets: first seconds, dotted ±0.05", fontsize=10)
        fig.tight_layout()
        p = out / f"case{c.number}_errors.png"
        _save(fig, p)
        plt.close(fig)
        files.append(p)
        # trajectory
        first = next(iter(runs.values()))
        xr = float(first["x_d"].max() - min(first["x_d"].min(), 0.0))
        yr = float(first["y_d"].max() - min(first["y_d"].min(), 0.0))
        fig, ax = plt.subplots(figsize=(7, min(max(7 * yr / xr, 3.2), 6.5) + 0.9))
        s = _decimate(len(first["t"]))
        ax.plot(first["x_d"][s], first["y_d"][s], ":", color="0.2", lw=1.5, label="reference")
        for name, tr in runs.items():
            s = _decimate(len(tr["t"]))
            ax.plot(tr["x"][s], tr["y"][s], _STYLES[name], color=_COLORS[name], lw=1.3, label=name)
        ax.plot([first["x"][0]], [first["y"][0]], "ko", ms=4, label="start")
        ax.plot([first["x_d"][0]], [first["y_d"][0]], "k^", ms=5, label="reference at t = 0")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True, alpha=0.3)
        if c.trajectory == "paper_line":
            # zoom on the approach, where the two controllers differ
            ins = ax.inset_axes((0.58, 0.1, 0.4, 0.4))
            for name, tr in runs.items():
                m = tr["t"] <= 5.0
                ins.plot(tr["x"][m], tr["y"][m], _STYLES[name], color=_COLORS[name], lw=1.1)
            m = first["t"] <= 5.0
            ins.plot(first["x_d"][m], first["y_d"][m], ":", color="0.2", lw=1.2)
            ins.set_title("first 5 s", fontsize=7)
            ins.tick_params(labelsize=7)
            ins.set_aspect("equal", adjustable="datalim")
            ins.grid(True, alpha=0.3)
            ax.legend(fontsize=8, loc="upper left")
        else:
            ax.legend(fontsize=8, loc="center")
        ax.set_title(f"{head}: trajectory (paper {c.fig_trajectory})", fontsize=10)
        fig.tight_layout()
        p = out / f"case{c.number}_trajectory.png"
        _save(fig, p)
        plt.close(fig)
        files.append(p)
        # inputs
        fig, axes = plt.subplots(2, 1, figsize=(9, 5.6), sharex=True)
        for ax, (sig, lab) in zip(axes, (("tau_u", "tau_u [N]"), ("tau_r", "tau_r [N m]")), strict=True):
            for name, tr in runs.items():
                # every sample: decimating would alias the step-to-step oscillation of tau_r
                ax.plot(tr["t"], tr[sig], _STYLES[name], color=_COLORS[name], lw=1.0, label=name)
            ax.set_ylabel(lab + " (symlog)")
            ax.grid(True, alpha=0.3)
            ax.set_xscale("symlog", linthresh=1.0, linscale=2.0)
            ax.set_yscale("symlog", linthresh=10.0)
            subs = (1.0, 2.0, 5.0) if sig == "tau_u" else (1.0,)
            ax.yaxis.set_major_locator(SymmetricalLogLocator(base=10.0, linthresh=10.0, subs=subs))
        axes[1].set_xlabel("t [s] (linear to 1 s, logarithmic after)")
        axes[0].legend(fontsize=8)
        fig.suptitle(f"{head}: control inputs (no actuator limits; not shown in the paper)", fontsize=10)
        fig.tight_layout()
        p = out / f"case{c.number}_inputs.png"
        _save(fig, p)
        plt.close(fig)
        files.append(p)
    return files


DT_MIN_S = 2e-5
"""Smallest ``--dt``: 10^6 steps per run, about 1 GB of traces for the six runs."""
DT_MAX_S = 1e-2

DESCRIPTION = """\
Reproduce the paper's three simulation cases (Wang & Du 2024, section 4) with
NFTSM and NTSMC, and write Tables 1-2 next to the paper's values (Markdown and
JSON) and figures like the paper's Figs. 2-16, plus the control inputs (PNG).

Protocol: the controller is evaluated at every RK4 step of --dt, horizon 20 s,
start at rest at the origin with heading 0, no actuator limits, the paper's
gains; NTSMC is read as alpha1 = alpha2 = 0. Convergence time of an error e:
the first t after which |e| < eps for the rest of the run (eps 0.05 and 0.01).

The default --dt 2e-4 is the step of the published tables, which a run at that
step regenerates byte for byte; a smaller step takes longer and more memory."""

EPILOG = """\
examples:
  auv-gym reproduce --out out/paper
  auv-gym reproduce --out out/paper_1ms --dt 1e-3 --no-figures"""


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", default="docs/reproduce", metavar="DIR", help="output folder (default: docs/reproduce)")
    p.add_argument("--dt", type=float_in(DT_MIN_S, DT_MAX_S), default=2e-4, metavar="SECONDS",
                   help=f"RK4 step = control period [s], in [{DT_MIN_S:g}, {DT_MAX_S:g}] (default: 2e-4)")
    p.add_argument("--no-figures", action="store_true", help="write the tables only")


def run(args: argparse.Namespace) -> int:
    """Runs the cases and writes ``tables.md``, ``tables.json`` and the PNG figures."""
    t0 = time.perf_counter()
    dt = float(args.dt)
    if not (math.isfinite(dt) and DT_MIN_S <= dt <= DT_MAX_S):  # run() called without the parser
        raise UsageError(f"--dt must be in [{DT_MIN_S:g}, {DT_MAX_S:g}] s, got {args.dt}")
    out = check_out_dir(args.out)
    traces = run_cases(dt)
    out.mkdir(parents=True, exist_ok=True)
    tab = tables(traces, dt)
    md = tables_markdown(tab)
    (out / "tables.json").write_text(json.dumps(tab, indent=2, sort_keys=True) + "\n", encoding="utf-8")
    (out / "tables.md").write_text(md, encoding="utf-8")
    files = [out / "tables.json", out / "tables.md"]
    if not args.no_figures:
        files += write_figures(traces, out)
    print(md)
    print(f"wrote {len(files)} files to {out} in {time.perf_counter() - t0:.1f} s")
    return 0
