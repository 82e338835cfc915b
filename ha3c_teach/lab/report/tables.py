"""What `report` prints and draws: the table of a summary and its rliable figures."""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from .statistics import SMALL_N


def format_table(summary: dict) -> str:
    """`summarize`'s result as the table `report` prints, with its methods and warnings."""
    pct = f"{summary['level'] * 100:.0f}%"
    s = summary["score"]
    head = ["env", "algorithm", "seeds", "step", "avg highest return", f"{s}: mean [{pct} t CI]",
            f"{s}: IQM [{pct} bootstrap CI]"]
    rows = []
    paper = any("paper" in g for g in summary["groups"])
    if paper:
        head.insert(5, "paper's avg highest")
    for g in summary["groups"]:
        ahr = g["average_highest_return"]
        rows.append([g["env"], g["algorithm"], str(len(g["seeds"])), str(g["step"]), f"{ahr['mean']:.1f} ± {ahr['std']:.1f}",
                     _est(g["mean_t"]), _est(g["iqm"])])
        if paper:
            p = g.get("paper")
            rows[-1].insert(5, f"{p['mean']:.0f} ± {p['std']:.0f} (Table {p['table']}, {p['step']})" if p else "none")
    widths = [max(len(r[i]) for r in rows + [head]) for i in range(len(head))]
    lines = ["  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in [head] + rows]
    lines.insert(1, "  ".join("-" * w for w in widths))
    lines.append(f"avg highest return: mean ± std over seeds of each seed's highest evaluation mean up to the step "
                 f"(docs/decisions.md D18); mean: Student's t interval over seeds; IQM: rliable, stratified "
                 f"percentile bootstrap, {summary['reps']} resamples; scores = {summary['score_definition']}")
    few = min((len(g["seeds"]) for g in summary["groups"]), default=SMALL_N)
    if few < SMALL_N:
        lines.append(f"warning: {few} seed(s) in the smallest group; below {SMALL_N} seeds a percentile bootstrap "
                     f"interval covers less than {pct} (bootstrap_coverage: about 74% at 3 seeds, 83% at 5), so "
                     "read the t interval of the mean, and the IQM's interval as too narrow")
    if summary["probability_of_improvement"]:
        lines.append(f"probability of improvement and difference of mean {s} scores ({pct} CIs):")
        for p in summary["probability_of_improvement"]:
            d = p["welch_difference"]
            lines.append(f"  {p['env']}: P({p['x']} > {p['y']}) = {_est(p, 2)}; mean difference {_est(d)} (Welch)")
            if "detectable" in p:
                lines.append("    " + _detectable(p["detectable"], pct))
    if summary.get("normalised_scores"):
        n0 = summary["normalised_scores"][0]
        lines.append(f"normalised {s} score, 100 (agent - {n0['memoryless']}) / ({n0['full']} - {n0['memoryless']}) "
                     f"({pct} Fieller CI):")
        for n in summary["normalised_scores"]:
            ci = (f"[{n['low']:.1f}, {n['high']:.1f}]" if n["bounded"] else f"[{n['method']}]" if
                  n["method"].startswith("no interval") else "[unbounded: the full-state run is not clearly above "
                  "the memoryless one]")
            lines.append(f"  {n['env']} {n['algorithm']}: {n['point']:.1f} {ci}")
    for g in summary["groups"]:
        if g["excluded_short_runs"]:
            lines.append(f"note: {g['env']} {g['algorithm']}: {len(g['excluded_short_runs'])} run(s) stop before step "
                         f"{g['step']} and are left out")
        later = max(h.get("reach", 0) for h in summary["groups"] if h["env"] == g["env"])
        if g.get("reach") == g["step"] < later:
            lines.append(f"note: {g['env']} is scored at step {g['step']}, where {g['algorithm']} ends; other runs of it "
                         f"reach step {later} (give --step to score them there)")
    return "\n".join(lines)


def _detectable(d: dict, pct: str) -> str:
    """The `--power` line of a pair: what its seeds detect, and the seeds the paper's gap would need."""
    if d["difference"] is None:
        return "what these seeds can detect: nothing to simulate from (one seed, or no spread, in a group)"
    text = (f"{d['power']:.0%} power at {d['n'][0]} and {d['n'][1]} seeds (sd {d['sd'][0]:.1f} and {d['sd'][1]:.1f}): "
            f"a true difference of {d['difference']:.1f} or more is found by Welch's test (its {pct} interval "
            "leaves out 0)")
    if d["paper_gap"] is not None:
        need = d["paper_gap_seeds_needed"]
        text += (f"; the paper's gap, {d['paper_gap']:.0f}, needs "
                 + (f"{need} seeds per agent" if need else f"more than {d['max_seeds']} seeds per agent")
                 + " at these spreads")
    return text


def _est(e: dict, digits: int = 1) -> str:
    if np.isnan(e["low"]):
        return f"{e['point']:.{digits}f} [no interval: 1 seed]"
    return f"{e['point']:.{digits}f} [{e['low']:.{digits}f}, {e['high']:.{digits}f}]"


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.=-]+", "-", name)


def write_figures(summary: dict, out_dir: Path) -> list[str]:
    """Per env: IQM and mean with CIs, the performance profile, P(X > Y); PNG files."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from rliable import plot_utils
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    s = summary["score"]
    for env in sorted({g["env"] for g in summary["groups"]}):
        gs = [g for g in summary["groups"] if g["env"] == env]
        algos = [g["algorithm"] for g in gs]
        point = {g["algorithm"]: np.array([g["iqm"]["point"], g["mean"]["point"]]) for g in gs}
        ci = {g["algorithm"]: np.array([[g["iqm"]["low"], g["mean"]["low"]], [g["iqm"]["high"], g["mean"]["high"]]])
              for g in gs}
        fig, _ = plot_utils.plot_interval_estimates(point, ci, metric_names=["IQM", "Mean"], algorithms=algos,
                                                    xlabel=f"{s} return", subfigure_width=4.0, row_height=0.5,
                                                    xlabel_y_coordinate=-0.5 / max(len(algos), 1) - 0.15)
        fig.suptitle(f"{env}: {s} return, {summary['level'] * 100:.0f}% stratified bootstrap CIs", fontsize=10,
                     y=1.0 + 0.6 / max(len(algos), 1))
        written.append(_save(fig, out_dir / f"interval_estimates_{_safe(env)}.png", plt))
        prof = summary["profiles"][env]
        fig, ax = plt.subplots(figsize=(6, 4))
        taus = np.asarray(prof["taus"])
        plot_utils.plot_performance_profiles({a: np.asarray(v) for a, v in prof["profiles"].items()}, taus,
                                             performance_profile_cis={a: (np.asarray(prof["low"][a]), np.asarray(prof["high"][a]))
                                                                      for a in prof["profiles"]},
                                             ax=ax, xlabel=f"{s} return (τ)", ylabel="fraction of runs with score > τ")
        ax.legend(fontsize=7)
        ax.set_title(f"{env}: performance profile", fontsize=9)
        written.append(_save(fig, out_dir / f"performance_profile_{_safe(env)}.png", plt))
        pois = [p for p in summary["probability_of_improvement"] if p["env"] == env]
        if pois:
            fig = plot_utils.plot_probability_of_improvement(
                {f"{p['x']},{p['y']}": p["point"] for p in pois},
                {f"{p['x']},{p['y']}": np.array([p["low"], p["high"]]) for p in pois},
                figsize=(4.5, 0.6 + 0.45 * len(pois)))
            fig = getattr(fig, "figure", fig)
            written.append(_save(fig, out_dir / f"probability_of_improvement_{_safe(env)}.png", plt))
    return written


def _save(fig, path: Path, plt) -> str:
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return str(path)
