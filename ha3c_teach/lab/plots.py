"""Learning curves from run folders, with confidence intervals and the paper's numbers.

Reads only what `train` writes (results.py); never trains.
"""
from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from ..results import group_by_config, load_runs
from .. import shipped

COLORS = {"ha3c": "tab:red", "no_aug": "tab:blue", "copy_aug": "tab:purple", "concat_aug": "tab:brown",
          "td7": "tab:green", "td3": "tab:gray"}


def __getattr__(name: str):
    """`plots.DATA_DIR`: the shipped run folders (the clone's data/, or the copy inside an installed
    wheel; shipped.py), found when first read, so that importing this module (every command does)
    never fails on an install without them.  The paper's tables are package data, there in any install."""
    if name == "DATA_DIR":
        return shipped.data_dir()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def figure_dir() -> Path:
    """Where notebooks save figures: $HA3C_FIGURES, else ./figures."""
    d = Path(os.environ.get("HA3C_FIGURES", "figures"))
    d.mkdir(parents=True, exist_ok=True)
    return d


def group_runs(runs: list[dict], env_id: str | None = None) -> dict:
    """{label: {"steps": (E,), "returns": (seeds, E), "seeds": [...], "info": [...]}}, keeping the evaluation
    steps that every seed of a group reached.  The groups are report's (`results.group_by_config` with
    `report.run_label`): the preset, unless its runs differ in configuration (ha3c_k=4, ha3c_k=6); a seed that
    two folders hold with one configuration is refused."""
    from .report.reading import run_label
    groups = {label: rs for (env, label), rs in group_by_config(runs, run_label).items()
              if env_id is None or env == env_id}
    out = {}
    for preset, rs in groups.items():
        n = min(len(r["evaluations"]["step"]) for r in rs)
        out[preset] = {"steps": np.asarray(rs[0]["evaluations"]["step"][:n]),
                       "returns": np.asarray([r["evaluations"]["return_mean"][:n] for r in rs]),
                       "seeds": [r["info"]["seed"] for r in rs], "info": [r["info"] for r in rs]}
    return out


# Every confidence interval comes from report.py (docs/decisions.md D30); these names stay for callers of plots.
from .report.statistics import difference_ci, mean_ci  # noqa: E402,F401
# The paper's tables are read in report/paper.py; these names stay for callers of plots.
from .report.paper import PAPER_METRIC, PAPER_NAMES, paper_label, paper_numbers, paper_reference, paper_results  # noqa: E402,F401


def plot_learning_curves(groups: dict, ax=None, title: str | None = None, paper_env: str | None = None,
                         level: float = 0.95, paper_table: str = "1", paper_step: str = "300K", band: bool = True):
    """Mean evaluation return per preset with a `level` CI band; the paper's numbers for
    `paper_env` (Table `paper_table` at `paper_step`; by default Table 1 at 300K) as dashed
    marks at the right edge, labelled with the table, metric and time step.  band=False: each
    seed's curve (thin) under the mean instead of the band, for groups of very few seeds, whose
    t band is wide enough to hide what the curves do."""
    import matplotlib.pyplot as plt
    ax = ax or plt.subplots(figsize=(7, 4))[1]
    for preset, g in sorted(groups.items()):
        mean, half = mean_ci(g["returns"], level)
        c = COLORS.get(preset)
        ax.plot(g["steps"], mean, color=c, lw=2 if not band else 1.5,
                label=f"{preset} (n={len(g['seeds'])} seeds{'' if band else ': mean, and each seed'})")
        if band:
            ax.fill_between(g["steps"], mean - half, mean + half, color=c, alpha=0.2)
        else:
            for row in g["returns"]:
                ax.plot(g["steps"], row, color=c, lw=0.7, alpha=0.6)
    if paper_env:
        ref = paper_numbers(paper_env, step=paper_step, table=paper_table)
        for preset in groups:
            if PAPER_NAMES.get(preset) in ref:
                m, _ = ref[PAPER_NAMES[preset]]
                label = paper_label(PAPER_NAMES[preset], {"table": paper_table}, paper_step)
                ax.axhline(m, color=COLORS.get(preset), ls="--", lw=1)
                ax.annotate(f"{label}: {m:.0f}", (1.0, m), xycoords=("axes fraction", "data"),
                            ha="right", va="bottom", fontsize=7, color=COLORS.get(preset))
    ax.set_xlabel("environment steps")
    ax.set_ylabel("evaluation return")
    ax.set_title(title or "learning curves")
    ax.legend(fontsize=8, loc="upper left")
    return ax


def plot_runs_to_file(paths, out: Path) -> Path:
    """`plot`: the learning curves of the runs under `paths`, per env, saved to `out` (a folder: in it, as
    learning_curves.png; no suffix: out.png) and the path written returned."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    out = Path(out)
    out = out / "learning_curves.png" if out.is_dir() else out if out.suffix else out.with_name(out.name + ".png")
    runs = load_runs(paths)
    envs = sorted({r["info"]["env_id"] for r in runs})
    fig, axes = plt.subplots(1, len(envs), figsize=(7 * len(envs), 4), squeeze=False)
    for ax, env in zip(axes[0], envs):
        groups = group_runs(runs, env)
        steps = max(int(g["steps"][-1]) for g in groups.values())
        ref = paper_reference(env)
        title = f"{env}, {steps // 1000}K steps (95% CI over seeds)"
        if ref is not None:
            title += f"\npaper: Table {ref['table']}, {ref['env']} ({ref['version']})"
        plot_learning_curves(groups, ax, title=title, paper_env=ref and ref["env"],
                             paper_table=ref["table"] if ref else "1", paper_step=ref["steps"][0] if ref else "300K")
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out

