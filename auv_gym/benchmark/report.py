"""Scoreboard tables (Markdown, CSV), JSON and plots of a benchmark result."""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from numpy.typing import NDArray

    from auv_gym.benchmark import BenchmarkResult

__all__ = ["scoreboard_markdown", "write_report"]

_COLUMNS = [
    ("score_error_m", "mean", "RMS err [m]"),
    ("rms_error_settled_m", "mean", "RMS err settled [m]"),
    ("max_error_m", "mean", "max err [m]"),
    ("convergence_time_s", "median", "conv. time [s]"),
    ("effort_u_n2s", "mean", "∫τu² [N²s]"),
    ("chattering_u_n", "mean", "TV τu [N]"),
    ("chattering_r_nm", "mean", "TV τr [N m]"),
    ("saturated_fraction", "mean", "saturated"),
    ("success", "mean", "success"),
]


def _fmt(x: Any, digits: int = 3) -> str:
    if isinstance(x, str):
        return x
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "—"
    if abs(x) >= 1000:
        return f"{x:.0f}"
    return f"{x:.{digits}g}" if abs(x) < 0.01 and x != 0 else f"{x:.{digits}f}"


def scoreboard_markdown(res: BenchmarkResult) -> str:
    """The scoreboard: suite scores with CIs, per-split scores, success rates, then a
    per-scenario table of the main metrics."""
    splits: dict[str, list[str]] = {}
    for s in res.scenarios:
        splits.setdefault(s["split"], []).append(s["name"])
    lines = [f"### Scoreboard (suite {res.suite}; score = RMS error of tuned NFTSM / RMS error of the policy, "
             "IQM over scenarios, 95% bootstrap CI)", ""]
    head = ["policy", "suite score", "95% CI"] + [f"{k} (IQM)" for k in splits] + ["success"]
    lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    from auv_gym.benchmark.metrics import iqm

    order = sorted(res.policies, key=lambda p: -res.scores[p]["suite_score"])
    for p in order:
        sc = res.scores[p]
        split_scores = [_fmt(iqm([sc["scenarios"][n]["score"] for n in names])) for names in splits.values()]
        succ = np.mean([res.summary[p][s["name"]]["success"]["mean"] for s in res.scenarios])
        lines.append("| " + " | ".join([p, _fmt(sc["suite_score"]), f"[{_fmt(sc['ci_low'])}, {_fmt(sc['ci_high'])}]",
                                        *split_scores, f"{succ:.0%}"]) + " |")
    lines += ["", "### Per scenario", ""]
    head = ["scenario", "policy", "score"] + [c[2] for c in _COLUMNS]
    lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for s in res.scenarios:
        for p in order:
            summ = res.summary[p][s["name"]]
            cells = [s["name"], p, _fmt(res.scores[p]["scenarios"][s["name"]]["score"])]
            for key, stat, _ in _COLUMNS:
                v = summ[key].get(stat, math.nan)
                cells.append(f"{v:.0%}" if key in ("success", "saturated_fraction") and math.isfinite(v) else _fmt(v))
            lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _write_csv(res: BenchmarkResult, path: Path) -> None:
    keys = list(next(iter(next(iter(res.summary.values())).values())).keys())
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["policy", "scenario", "split", "score", "score_ci_low", "score_ci_high"]
                   + [f"{k}_mean" for k in keys] + [f"{k}_ci_low" for k in keys] + [f"{k}_ci_high" for k in keys])
        split = {s["name"]: s["split"] for s in res.scenarios}
        for p in res.policies:
            for s, summ in res.summary[p].items():
                sc = res.scores[p]["scenarios"][s]
                w.writerow([p, s, split[s], sc["score"], sc["ci_low"], sc["ci_high"]]
                           + [summ[k].get("mean", "") for k in keys] + [summ[k].get("ci_low", "") for k in keys]
                           + [summ[k].get("ci_high", "") for k in keys])


def _nanquantile_columns(e: NDArray[np.float64], q: float) -> NDArray[np.float64]:
    """``np.nanquantile(e, q, axis=0)``, the same bits, for the error curves (episodes × steps,
    NaN after an episode ends). NumPy computes a NaN-holding 2-D nanquantile column by column in
    Python (``apply_along_axis``): 600 and more calls per curve, most of ``auv-gym bench``'s
    plotting time. A column's quantile depends only on its number of values and its sorted
    values, so the columns are sorted once (NaNs last) and those with the same number of values
    go through one ``np.quantile`` (the same interpolation, column by column)."""
    n_valid = np.count_nonzero(~np.isnan(e), axis=0)
    out = np.full(e.shape[1], np.nan)
    srt = np.sort(e, axis=0)
    for n in np.unique(n_valid):
        if n > 0:
            cols = np.flatnonzero(n_valid == n)
            out[cols] = np.quantile(srt[:n, cols], q, axis=0)
    return out


def _plots(res: BenchmarkResult, out: Path) -> list[Path]:
    from auv_gym.plotting import _plt

    plt = _plt()
    files = []
    names = [s["name"] for s in res.scenarios]
    cols = min(4, len(names))
    rows = math.ceil(len(names) / cols)
    # trajectory overlays
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.8 * rows), squeeze=False)
    for ax, s in zip(axes.ravel(), names, strict=False):
        first = True
        for j, p in enumerate(res.policies):
            path = res.runs[(p, s)].path
            if first:
                ax.plot(path[:, 2], path[:, 3], "--", color="0.3", lw=1.2, label="reference")
                first = False
            ax.plot(path[:, 0], path[:, 1], color=f"C{j}", lw=1.0, label=p)
        ax.set_title(s, fontsize=9)
        ax.set_aspect("equal", adjustable="datalim")
        ax.tick_params(labelsize=7)
    for ax in axes.ravel()[len(names):]:
        ax.set_axis_off()
    axes.ravel()[0].legend(fontsize=7)
    fig.suptitle("Trajectories (first evaluation episode)")
    fig.tight_layout()
    files.append(out / "trajectories.png")
    fig.savefig(files[-1], dpi=80)
    plt.close(fig)
    # error over time: median and interquartile band over episodes
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.0 * rows), squeeze=False)
    for ax, s in zip(axes.ravel(), names, strict=False):
        for j, p in enumerate(res.policies):
            run = res.runs[(p, s)]
            e = run.errors
            t = np.arange(e.shape[1]) * run.dt_s
            # columns after every episode ended are all-NaN: leave them out of the curve
            seen = np.isfinite(e).any(axis=0)
            e, t = e[:, seen], t[seen]
            med = np.nanmedian(e, axis=0)
            q1, q3 = _nanquantile_columns(e, 0.25), _nanquantile_columns(e, 0.75)
            ax.semilogy(t, np.maximum(med, 1e-4), color=f"C{j}", lw=1.0, label=p)
            ax.fill_between(t, np.maximum(q1, 1e-4), np.maximum(q3, 1e-4), color=f"C{j}", alpha=0.2)
        ax.set_title(s, fontsize=9)
        ax.set_xlabel("t [s]", fontsize=7)
        ax.set_ylabel("|p - p_d| [m]", fontsize=7)
        ax.tick_params(labelsize=7)
    for ax in axes.ravel()[len(names):]:
        ax.set_axis_off()
    axes.ravel()[0].legend(fontsize=7)
    fig.suptitle("Position error (median, interquartile band)")
    fig.tight_layout()
    files.append(out / "errors.png")
    fig.savefig(files[-1], dpi=80)
    plt.close(fig)
    # scores with CIs
    order = sorted(res.policies, key=lambda p: -res.scores[p]["suite_score"])
    fig, ax = plt.subplots(figsize=(1.2 + 1.1 * len(order), 3.6))
    sc = [res.scores[p]["suite_score"] for p in order]
    lo = [res.scores[p]["suite_score"] - res.scores[p]["ci_low"] for p in order]
    hi = [res.scores[p]["ci_high"] - res.scores[p]["suite_score"] for p in order]
    ax.bar(range(len(order)), sc, yerr=[lo, hi], capsize=4, color=[f"C{res.policies.index(p)}" for p in order])
    ax.axhline(1.0, color="0.3", lw=0.8, ls="--")
    ax.set_xticks(range(len(order)))
    ax.set_xticklabels(order, rotation=20, ha="right", fontsize=8)
    ax.set_ylabel("suite score (IQM, 95% CI)")
    ax.set_title(f"Suite {res.suite}: 1.0 = tuned NFTSM, higher is better", fontsize=9)
    fig.tight_layout()
    files.append(out / "scores.png")
    fig.savefig(files[-1], dpi=100)
    plt.close(fig)
    return files


def write_report(res: BenchmarkResult, out: Path, plots: bool = True) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    files = [out / "results.json", out / "scoreboard.csv", out / "scoreboard.md"]
    files[0].write_text(res.to_json() + "\n")
    _write_csv(res, files[1])
    files[2].write_text(scoreboard_markdown(res))
    if plots:
        files += _plots(res, out)
    return files
