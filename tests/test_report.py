"""report.py: rliable's aggregates on synthetic scores with known answers, the paper's average
highest return on synthetic run folders, the report command, and the import of the stats extra."""
import json

import numpy as np
import pytest

from ha3c_teach import results
from ha3c_teach.lab import plots, report
from ha3c_teach.lab.cli import main


def test_the_stats_extra_imports():
    """rliable 1.2.0 needs arch < 8, and arch 7 does not import with pandas 3 (pyproject's stats extra)."""
    import arch
    import pandas
    import rliable.library  # noqa: F401
    import rliable.plot_utils  # noqa: F401
    assert int(pandas.__version__.split(".")[0]) < 3 and int(arch.__version__.split(".")[0]) < 8


def test_interval_estimates_known_answers():
    scores = {"ramp": np.arange(100.0), "flat": np.full(10, 5.0), "two_tasks": np.stack([np.arange(8.0)] * 2, 1)}
    est = report.interval_estimates(scores, reps=500)
    assert est["ramp"]["iqm"]["point"] == pytest.approx(49.5)               # mean of 25..74
    assert est["ramp"]["mean"]["point"] == pytest.approx(49.5)
    assert 42 < est["ramp"]["mean"]["low"] < 49.5 < est["ramp"]["mean"]["high"] < 57   # ~ ±1.96·28.9/10
    assert est["ramp"]["iqm"]["low"] < 49.5 < est["ramp"]["iqm"]["high"]
    assert est["flat"]["iqm"] == {"point": 5.0, "low": 5.0, "high": 5.0}
    assert est["two_tasks"]["iqm"]["point"] == pytest.approx(3.5)             # runs x tasks: trimmed over all 16
    skewed = report.interval_estimates({"x": [0, 0, 1, 1, 1, 1, 100, 100]}, reps=200)["x"]
    assert skewed["iqm"]["point"] == pytest.approx(1.0) and skewed["mean"]["point"] == pytest.approx(25.5)
    assert report.interval_estimates(scores, reps=500) == est                   # seeded: repeatable


def test_probability_of_improvement_known_answers():
    assert report.probability_of_improvement([5, 6, 7], [1, 2, 3], reps=200) == {"point": 1.0, "low": 1.0, "high": 1.0}
    assert report.probability_of_improvement([1, 2, 3], [1, 2, 3], reps=200)["point"] == 0.5
    # pairs x > y: (1,0) (2,0) (3,0) (3,2.5) of 6
    p = report.probability_of_improvement([1, 2, 3], [0, 2.5], reps=500)
    assert p["point"] == pytest.approx(4 / 6) and 0 <= p["low"] <= 4 / 6 <= p["high"] <= 1
    # a tie counts one half: of the 4 pairs, x = y = 1 once and x > y three times
    assert report.probability_of_improvement([1, 2], [1, 0], reps=100)["point"] == pytest.approx(3.5 / 4)


def test_performance_profile_known_answers():
    prof = report.performance_profiles({"ramp": np.arange(100.0)}, taus=[-1, 49.5, 99, 100], reps=200)
    assert prof["profiles"]["ramp"] == pytest.approx([1.0, 0.5, 0.0, 0.0])
    assert prof["low"]["ramp"][0] == 1.0 and prof["low"]["ramp"][1] < 0.5 < prof["high"]["ramp"][1]


def test_plots_take_their_intervals_from_report():
    assert plots.mean_ci is report.mean_ci and plots.difference_ci is report.difference_ci
    m, h = report.mean_ci(np.array([[1.0], [3.0]]))
    assert m[0] == 2.0 and h[0] == pytest.approx(12.7062 * 1.0, rel=1e-4)     # t_{0.975, 1} * s / sqrt(2)


def _fake_run(root, name, preset, seed, returns, env="Hopper-v4", step=1000):
    d = root / name
    d.mkdir(parents=True)
    rows, best = [], -np.inf
    for i, r in enumerate(returns):
        best = max(best, r)
        rows.append({"step": i * step, "return_mean": float(r), "return_std": 0.0, "return_min": float(r),
                     "return_max": float(r), "best_return_mean": float(best), "training_steps": i, "wall_s": 0.0})
    results.write_evaluations(d, rows)
    results.write_run_json(d, {"preset": preset, "env_id": env, "seed": seed, "finished": True})
    return d


def test_report_on_run_folders(tmp_path, capsys):
    root = tmp_path / "runs"
    a = {0: [0, 50, 30], 1: [0, 20, 40], 2: [0, 90, 60]}          # highest: 50, 40, 90 -> 60 ± 21.6; final 30, 40, 60
    b = {0: [0, 10, 5], 1: [0, 15, 12], 2: [0, 8, 9]}
    for s in range(3):
        _fake_run(root, f"a_s{s}", "ha3c", s, a[s])
        _fake_run(root, f"b_s{s}", "td3", s, b[s])
    _fake_run(root, "longer", "td3", 7, [0, 1, 2, 3])               # runs further: the env is scored at step 2000
    assert main(["report", str(root), "--json", "--reps", "300", "--figures", str(tmp_path / "fig")]) == 0
    out = json.loads(capsys.readouterr().out)
    groups = {g["algorithm"]: g for g in out["groups"]}
    assert groups["ha3c"]["step"] == groups["td3"]["step"] == 2000
    ahr = groups["ha3c"]["average_highest_return"]
    assert ahr["mean"] == pytest.approx(60.0) and ahr["std"] == pytest.approx(np.std([50, 40, 90])) and ahr["n"] == 3
    assert groups["ha3c"]["mean"]["point"] == pytest.approx(130 / 3)        # final scores 30, 40, 60
    assert groups["td3"]["final_return"]["mean"] == pytest.approx((5 + 12 + 9 + 2) / 4)
    (poi,) = out["probability_of_improvement"]
    assert (poi["x"], poi["y"], poi["point"]) == ("ha3c", "td3", 1.0)
    assert poi["welch_difference"]["point"] == pytest.approx(130 / 3 - 7)          # Welch: difference of the final means
    assert poi["welch_difference"]["low"] < 130 / 3 - 7 < poi["welch_difference"]["high"]
    assert len(out["figures"]) == 3 and all((tmp_path / "fig" / f.split("/")[-1]).exists() for f in out["figures"])
    # --step and --score best: the highest evaluation up to step 1000
    assert main(["report", str(root), "--json", "--reps", "100", "--no-figures", "--step", "1000", "--score", "best"]) == 0
    out = json.loads(capsys.readouterr().out)
    groups = {g["algorithm"]: g for g in out["groups"]}
    assert groups["ha3c"]["mean"]["point"] == pytest.approx((50 + 20 + 90) / 3) and "figures" not in out
    # the table
    assert main(["report", str(root), "--reps", "100", "--no-figures"]) == 0
    table = capsys.readouterr().out
    assert "avg highest return" in table and "60.0 ± 21.6" in table and "P(ha3c > td3) = 1.00" in table and "(Welch)" in table


@pytest.mark.parametrize("args,message", [
    (["EMPTY"], "no run folders"),
    (["RUNS", "--compare", "ha3c,nosuch"], "no runs labelled 'nosuch'"),
    (["RUNS", "--reps", "0"], "--reps 0"),
    (["RUNS", "--step", "-5"], "--step -5 must be >= 0"),
])
def test_report_bad_input_is_one_line(args, message, tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    _fake_run(tmp_path / "runs", "a", "ha3c", 0, [0, 1])
    argv = ["report", *[str(tmp_path / a.lower()) if a in ("EMPTY", "RUNS") else a for a in args], "--no-figures"]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0], err


def test_intervals_over_few_seeds_hold_their_level_and_the_table_says_which(tmp_path):
    """A percentile bootstrap over 3 or 5 seeds undercovers; the table's mean interval is Student's t,
    it names both methods, and warns below 10 seeds with the coverage bootstrap_coverage simulates."""
    import re
    from ha3c_teach.lab import report
    cov = {n: report.bootstrap_coverage(n, sims=2000) for n in (3, 5)}
    assert 0.72 < cov[3] < 0.80 and 0.80 < cov[5] < 0.88 and report.bootstrap_coverage(40, sims=400) > 0.9
    rng = np.random.default_rng(1)
    for a in ("x", "y"):
        for s, v in enumerate(rng.normal(100, 30, 3)):
            _fake_run(tmp_path, f"{a}{s}", a, s, [0.0, float(v)])
    runs = results.find_runs(tmp_path)
    summary = report.summarize(runs, reps=200)
    text = report.format_table(summary)
    assert "mean [95% t CI]" in text and "IQM [95% bootstrap CI]" in text and "Student's t" in text
    warn = next(line for line in text.splitlines() if line.startswith("warning:"))
    stated = [int(v) for v in re.findall(r"about (\d+)% at 3 seeds, (\d+)% at 5", warn)[0]]
    assert abs(stated[0] - 100 * cov[3]) < 2.5 and abs(stated[1] - 100 * cov[5]) < 2.5
    g = next(g for g in summary["groups"] if g["algorithm"] == "x")
    m, half = report.mean_ci(np.array([r["evaluations"]["return_mean"][-1] for r in runs if r["info"]["preset"] == "x"]))
    assert g["mean_t"]["low"] == pytest.approx(m - half) and g["mean_t"]["method"] == "Student t"


def _fieller_by_grid(agent, memoryless, full, level=0.95):
    """The plain reference: every theta on a fine grid with (a - theta b)^2 <= t^2 Var(a - theta b), at
    normalised_score's degrees of freedom."""
    from scipy import stats
    x = [np.asarray(v, float) for v in (agent, memoryless, full)]
    (mA, mM, mF), (vA, vM, vF) = [v.mean() for v in x], [v.var(ddof=1) / len(v) for v in x]
    dof = report.normalised_score(agent, memoryless, full, level)["dof"]
    t2 = stats.t.ppf(0.5 + level / 2, dof) ** 2
    theta = np.linspace(-5, 5, 2_000_001)
    var = vA + theta**2 * vF + (1 - theta) ** 2 * vM                      # Var(mA - theta mF - (1 - theta) mM)
    inside = theta[((mA - mM) - theta * (mF - mM)) ** 2 <= t2 * var]
    return 100 * inside.min(), 100 * inside.max()


def test_normalised_score_is_fieller_and_holds_its_level_at_five_seeds():
    """The point is 100 (agent - memoryless) / (full - memoryless); the interval equals the set a grid
    finds; over 3,000 simulated experiments of 5 seeds each it holds the true score about 95% of the
    time, where the delta method's normal interval on the same draws holds it under 92%."""
    agent, memoryless, full = [-300, -150, -700, -420, -210], [-1200, -1010, -1350, -1150, -1240], [-150, -210, -130, -90, -170]
    s = report.normalised_score(agent, memoryless, full)
    mA, mM, mF = np.mean(agent), np.mean(memoryless), np.mean(full)
    assert s["point"] == pytest.approx(100 * (mA - mM) / (mF - mM)) and s["bounded"]
    lo, hi = _fieller_by_grid(agent, memoryless, full)
    assert s["low"] == pytest.approx(lo, abs=1e-3) and s["high"] == pytest.approx(hi, abs=1e-3)
    rng = np.random.default_rng(0)
    true, hits, delta_hits, sims = 100 * 900 / 1050, 0, 0, 3000
    for _ in range(sims):
        A, M, F = rng.normal(-300, 300, 5), rng.normal(-1200, 150, 5), rng.normal(-150, 60, 5)
        r = report.normalised_score(A, M, F)
        hits += r["low"] <= true <= r["high"]
        a, b = A.mean() - M.mean(), F.mean() - M.mean()
        vA, vM, vF = A.var(ddof=1) / 5, M.var(ddof=1) / 5, F.var(ddof=1) / 5
        th = a / b
        half = 1.96 * np.sqrt(vA + vM - 2 * th * vM + th**2 * (vF + vM)) / abs(b)
        delta_hits += abs(100 * th - true) <= 100 * half
    assert 0.93 < hits / sims < 0.97 and delta_hits / sims < 0.92


def test_normalised_score_is_unbounded_when_the_full_state_is_not_clearly_better(tmp_path, capsys):
    """A full-state run within noise of the memoryless one leaves the ratio unbounded: no interval, and
    the report's table says why; a bad --normalise is one line."""
    s = report.normalised_score([300, 500, 400], [250, 450, 300], [400, 200, 500])
    assert not s["bounded"] and np.isnan(s["low"]) and np.isnan(s["high"])
    same = report.normalised_score([1.0, 1.0], [0.0, 0.0], [2.0, 2.0])        # no spread at all: the point itself
    assert same["point"] == same["low"] == same["high"] == 50.0 and same["bounded"]
    with pytest.raises(ValueError, match="at least 2 seeds"):
        report.normalised_score([1.0], [0.0, 1.0], [2.0, 3.0])
    root = tmp_path / "runs"
    for seed, (x, m, f) in enumerate([(-300, -1200, -150), (-200, -1100, -140), (-500, -1300, -170)]):
        _fake_run(root, f"h{seed}", "ha3c", seed, [-1500, x], env="Pendulum-v1-P")
        _fake_run(root, f"m{seed}", "no_aug", seed, [-1500, m], env="Pendulum-v1-P")
        _fake_run(root, f"f{seed}", "no_aug", seed, [-1500, f], env="Pendulum-v1")
    assert main(["report", str(root), "--no-figures", "--normalise", "Pendulum-v1-P/no_aug,Pendulum-v1/no_aug"]) == 0
    out = capsys.readouterr().out
    want = report.normalised_score([-300, -200, -500], [-1200, -1100, -1300], [-150, -140, -170])
    assert f"Pendulum-v1-P ha3c: {want['point']:.1f} [{want['low']:.1f}, {want['high']:.1f}]" in out
    assert main(["report", str(root), "--no-figures", "--normalise", "Pendulum-v1-P/nosuch,Pendulum-v1/no_aug"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no runs of nosuch on Pendulum-v1-P" in err[0]


def test_one_seed_gets_no_interval_rather_than_a_zero_width_one(tmp_path):
    """A group of one run has no spread to measure: the table says so instead of printing [x, x]."""
    _fake_run(tmp_path, "a", "ha3c", 0, [0.0, 5.0])
    for s, v in enumerate([1.0, 3.0]):
        _fake_run(tmp_path, f"b{s}", "td3", s, [0.0, v])
    summary = report.summarize(results.find_runs(tmp_path), reps=100)
    g = {g["algorithm"]: g for g in summary["groups"]}
    assert np.isnan(g["ha3c"]["mean_t"]["low"]) and np.isnan(g["ha3c"]["iqm"]["high"])
    assert g["td3"]["mean_t"]["low"] < 2 < g["td3"]["mean_t"]["high"]
    row = next(line for line in report.format_table(summary).splitlines() if " ha3c " in line)
    assert row.count("[no interval: 1 seed]") == 2 and "[5.0, 5.0]" not in row
