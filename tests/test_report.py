"""The report (lab/report/): rliable's aggregates on synthetic scores with known answers, the paper's average
highest return on synthetic run folders, the report command, and the import of the stats extra."""
import json

import numpy as np
import pytest

from ha3c_teach import results
from ha3c_teach.lab import plots, report
from ha3c_teach.lab.report import reading, statistics, tables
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
    est = statistics.interval_estimates(scores, reps=500)
    assert est["ramp"]["iqm"]["point"] == pytest.approx(49.5)               # mean of 25..74
    assert est["ramp"]["mean"]["point"] == pytest.approx(49.5)
    assert 42 < est["ramp"]["mean"]["low"] < 49.5 < est["ramp"]["mean"]["high"] < 57   # ~ ±1.96·28.9/10
    assert est["ramp"]["iqm"]["low"] < 49.5 < est["ramp"]["iqm"]["high"]
    assert est["flat"]["iqm"] == {"point": 5.0, "low": 5.0, "high": 5.0}
    assert est["two_tasks"]["iqm"]["point"] == pytest.approx(3.5)             # runs x tasks: trimmed over all 16
    skewed = statistics.interval_estimates({"x": [0, 0, 1, 1, 1, 1, 100, 100]}, reps=200)["x"]
    assert skewed["iqm"]["point"] == pytest.approx(1.0) and skewed["mean"]["point"] == pytest.approx(25.5)
    assert statistics.interval_estimates(scores, reps=500) == est                   # seeded: repeatable


def test_probability_of_improvement_known_answers():
    assert statistics.probability_of_improvement([5, 6, 7], [1, 2, 3], reps=200) == {"point": 1.0, "low": 1.0, "high": 1.0}
    assert statistics.probability_of_improvement([1, 2, 3], [1, 2, 3], reps=200)["point"] == 0.5
    # pairs x > y: (1,0) (2,0) (3,0) (3,2.5) of 6
    p = statistics.probability_of_improvement([1, 2, 3], [0, 2.5], reps=500)
    assert p["point"] == pytest.approx(4 / 6) and 0 <= p["low"] <= 4 / 6 <= p["high"] <= 1
    # a tie counts one half: of the 4 pairs, x = y = 1 once and x > y three times
    assert statistics.probability_of_improvement([1, 2], [1, 0], reps=100)["point"] == pytest.approx(3.5 / 4)


def test_performance_profile_known_answers():
    prof = statistics.performance_profiles({"ramp": np.arange(100.0)}, taus=[-1, 49.5, 99, 100], reps=200)
    assert prof["profiles"]["ramp"] == pytest.approx([1.0, 0.5, 0.0, 0.0])
    assert prof["low"]["ramp"][0] == 1.0 and prof["low"]["ramp"][1] < 0.5 < prof["high"]["ramp"][1]


def test_plots_take_their_intervals_from_report():
    assert plots.mean_ci is statistics.mean_ci and plots.difference_ci is statistics.difference_ci
    m, h = statistics.mean_ci(np.array([[1.0], [3.0]]))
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
    cov = {n: statistics.bootstrap_coverage(n, sims=2000) for n in (3, 5)}
    assert 0.72 < cov[3] < 0.80 and 0.80 < cov[5] < 0.88 and statistics.bootstrap_coverage(40, sims=400) > 0.9
    rng = np.random.default_rng(1)
    for a in ("x", "y"):
        for s, v in enumerate(rng.normal(100, 30, 3)):
            _fake_run(tmp_path, f"{a}{s}", a, s, [0.0, float(v)])
    runs = results.find_runs(tmp_path)
    summary = report.summarize(runs, reps=200)
    text = tables.format_table(summary)
    assert "mean [95% t CI]" in text and "IQM [95% bootstrap CI]" in text and "Student's t" in text
    warn = next(line for line in text.splitlines() if line.startswith("warning:"))
    stated = [int(v) for v in re.findall(r"about (\d+)% at 3 seeds, (\d+)% at 5", warn)[0]]
    assert abs(stated[0] - 100 * cov[3]) < 2.5 and abs(stated[1] - 100 * cov[5]) < 2.5
    g = next(g for g in summary["groups"] if g["algorithm"] == "x")
    from scipy import stats
    x = np.array([r["evaluations"]["return_mean"][-1] for r in runs if r["info"]["preset"] == "x"])
    lo, hi = stats.t.interval(0.95, len(x) - 1, loc=x.mean(), scale=stats.sem(x))      # scipy's, not mean_ci
    assert g["mean_t"]["low"] == pytest.approx(lo) and g["mean_t"]["high"] == pytest.approx(hi)
    assert g["mean_t"]["method"] == "Student t"


def _fieller_by_grid(agent, memoryless, full, level=0.95):
    """The plain reference, apart from normalised_score's algebra: theta_hat = a / b; Var(a - theta b) summed
    over the groups from their seeds' scores scaled by their coefficient in mA - theta mF - (1 - theta) mM;
    Satterthwaite's degrees of freedom from those parts, each with its own group's n - 1 (where a - theta_hat b
    has no variance, taken just beside theta_hat: the limit); every theta of a grid with
    (a - theta b)^2 <= t^2 Var, its edges refined by root finding.  Returns (low, high, dof) in percent."""
    from scipy import optimize, stats
    x = {"A": np.asarray(agent, float), "M": np.asarray(memoryless, float), "F": np.asarray(full, float)}
    a, b = x["A"].mean() - x["M"].mean(), x["F"].mean() - x["M"].mean()

    def parts(theta):                                              # each group's share of Var(a - theta b)
        coef = {"A": 1.0, "F": -theta, "M": -(1.0 - theta)}
        return [(np.var(coef[g] * v, ddof=1) / len(v), len(v)) for g, v in x.items()]

    def dof(theta):
        u = parts(theta)
        return sum(p for p, _ in u) ** 2 / sum(p**2 / (n - 1) for p, n in u)

    th = a / b
    df = dof(th) if sum(p for p, _ in parts(th)) > 0 else dof(th + 1e-6)
    t2 = stats.t.ppf(0.5 + level / 2, df) ** 2

    def f(theta):                                                  # <= 0 inside the set
        return (a - theta * b) ** 2 - t2 * sum(p for p, _ in parts(theta))

    grid = np.linspace(-5, 5, 20_001)
    inside = np.flatnonzero([f(v) <= 0 for v in grid])
    i, j = inside.min(), inside.max()
    assert i > 0 and j < len(grid) - 1 and len(inside) == j - i + 1, "not a bounded interval on the grid"
    lo, hi = optimize.brentq(f, grid[i - 1], grid[i], xtol=1e-12), optimize.brentq(f, grid[j], grid[j + 1], xtol=1e-12)
    return 100 * lo, 100 * hi, df


def test_normalised_score_is_fieller_and_holds_its_level_at_five_seeds():
    """The point is 100 (agent - memoryless) / (full - memoryless); the interval equals the set a grid
    finds; over 3,000 simulated experiments of 5 seeds each it holds the true score about 95% of the
    time, where the delta method's normal interval on the same draws holds it under 92%."""
    agent, memoryless, full = [-300, -150, -700, -420, -210], [-1200, -1010, -1350, -1150, -1240], [-150, -210, -130, -90, -170]
    s = statistics.normalised_score(agent, memoryless, full)
    mA, mM, mF = np.mean(agent), np.mean(memoryless), np.mean(full)
    assert s["point"] == pytest.approx(100 * (mA - mM) / (mF - mM)) and s["bounded"]
    lo, hi, df = _fieller_by_grid(agent, memoryless, full)
    assert s["low"] == pytest.approx(lo, abs=1e-6) and s["high"] == pytest.approx(hi, abs=1e-6)
    assert s["dof"] == pytest.approx(df)
    # unequal seeds per group, so that each group's n - 1 must go with its own variance
    for agent, memoryless, full in (([-300, -150, -700], [-1200, -1010, -1350, -1150, -1240, -900, -1500], [-150, -90]),
                                    ([-300, -150, -700, -420, -210, -380], [-1200, -1010], [-150, -210, -130, -90])):
        s = statistics.normalised_score(agent, memoryless, full)
        lo, hi, df = _fieller_by_grid(agent, memoryless, full)
        assert s["dof"] == pytest.approx(df) and s["bounded"]
        assert s["low"] == pytest.approx(lo, abs=1e-6) and s["high"] == pytest.approx(hi, abs=1e-6)
    rng = np.random.default_rng(0)
    true, hits, delta_hits, sims = 100 * 900 / 1050, 0, 0, 3000
    for _ in range(sims):
        A, M, F = rng.normal(-300, 300, 5), rng.normal(-1200, 150, 5), rng.normal(-150, 60, 5)
        r = statistics.normalised_score(A, M, F)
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
    s = statistics.normalised_score([300, 500, 400], [250, 450, 300], [400, 200, 500])
    assert not s["bounded"] and np.isnan(s["low"]) and np.isnan(s["high"])
    same = statistics.normalised_score([1.0, 1.0], [0.0, 0.0], [2.0, 2.0])        # no spread at all: the point itself
    assert same["point"] == same["low"] == same["high"] == 50.0 and same["bounded"]
    one = statistics.normalised_score([1.0], [0.0, 1.0], [2.0, 3.0])      # one seed: the point, and no interval
    assert one["point"] == pytest.approx(25.0) and np.isnan(one["low"]) and one["method"] == "no interval: 1 seed"
    root = tmp_path / "runs"
    for seed, (x, m, f) in enumerate([(-300, -1200, -150), (-200, -1100, -140), (-500, -1300, -170)]):
        _fake_run(root, f"h{seed}", "ha3c", seed, [-1500, x], env="Pendulum-v1-P")
        _fake_run(root, f"m{seed}", "no_aug", seed, [-1500, m], env="Pendulum-v1-P")
        _fake_run(root, f"f{seed}", "no_aug", seed, [-1500, f], env="Pendulum-v1")
    assert main(["report", str(root), "--no-figures", "--normalise", "Pendulum-v1-P/no_aug,Pendulum-v1/no_aug"]) == 0
    out = capsys.readouterr().out
    want = statistics.normalised_score([-300, -200, -500], [-1200, -1100, -1300], [-150, -140, -170])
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
    row = next(line for line in tables.format_table(summary).splitlines() if " ha3c " in line)
    assert row.count("[no interval: 1 seed]") == 2 and "[5.0, 5.0]" not in row
    # the comparison of a one-seed group: P(X > Y) resampled from one seed, and Welch's difference, no interval
    (p,) = summary["probability_of_improvement"]
    assert np.isnan(p["low"]) and np.isnan(p["welch_difference"]["low"])
    line = next(line for line in tables.format_table(summary).splitlines() if "P(" in line)
    assert line.count("[no interval: 1 seed]") == 2 and "nan" not in line and "[1.00, 1.00]" not in line


def test_fieller_without_variance_uses_the_limiting_degrees_of_freedom(tmp_path, capsys):
    """Agent and full state at 1000 on every seed: a - theta_hat b has no variance, Satterthwaite's degrees of
    freedom are 0/0, and their limit is the one noisy group's n - 1.  The score is then exactly 100, bounded;
    unbounded is said only where the set really is (the memoryless noise swamps the denominator)."""
    from scipy import stats
    memoryless = [-100.0, 300.0, 50.0, -250.0]
    s = statistics.normalised_score([1000.0] * 3, memoryless, [1000.0] * 5)
    assert s["bounded"] and s["point"] == s["low"] == s["high"] == pytest.approx(100.0) and s["dof"] == 3
    t = statistics.normalised_score([-500.0] * 3, [-500.0] * 2, [200.0, -100.0, 400.0, 0.0, 600.0])   # agent = memoryless
    assert t["bounded"] and t["point"] == t["low"] == t["high"] == 0.0 and t["dof"] == 4
    noisy = [-3000.0, 2500.0, -2800.0, 3100.0]                       # sd about 3200: b = 1000 is within its noise
    u = statistics.normalised_score([1000.0] * 3, noisy, [1000.0] * 5)
    assert not u["bounded"] and u["dof"] == 3
    t2 = stats.t.ppf(0.975, 3) ** 2                                  # every theta satisfies Fieller's inequality
    b, vm = 1000 - np.mean(noisy), np.var(noisy, ddof=1) / 4
    assert all((b - th * b) ** 2 <= t2 * (1 - th) ** 2 * vm for th in np.linspace(-50, 50, 101))
    for seed, m in enumerate(memoryless):
        _fake_run(tmp_path, f"h{seed}", "ha3c", seed, [0, 1000], env="Pendulum-v1-P")
        _fake_run(tmp_path, f"m{seed}", "no_aug", seed, [0, m], env="Pendulum-v1-P")
        _fake_run(tmp_path, f"f{seed}", "no_aug", seed, [0, 1000], env="Pendulum-v1")
    assert main(["report", str(tmp_path), "--no-figures", "--normalise", "Pendulum-v1-P/no_aug,Pendulum-v1/no_aug"]) == 0
    out = capsys.readouterr().out
    assert "Pendulum-v1-P ha3c: 100.0 [100.0, 100.0]" in out and "unbounded" not in out


def test_normalise_with_a_one_seed_group_says_so_and_goes_on(tmp_path, capsys):
    for seed, (x, m, f) in enumerate([(-300, -1200, -150), (-200, -1100, -140), (-500, -1300, -170)]):
        _fake_run(tmp_path, f"h{seed}", "ha3c", seed, [-1500, x], env="Pendulum-v1-P")
        _fake_run(tmp_path, f"m{seed}", "no_aug", seed, [-1500, m], env="Pendulum-v1-P")
        _fake_run(tmp_path, f"f{seed}", "no_aug", seed, [-1500, f], env="Pendulum-v1")
    _fake_run(tmp_path, "c0", "copy_aug", 0, [-1500, -650], env="Pendulum-v1-P")
    assert main(["report", str(tmp_path), "--no-figures", "--normalise", "Pendulum-v1-P/no_aug,Pendulum-v1/no_aug"]) == 0
    out = capsys.readouterr().out
    want = 100 * (-650 + 1200) / (np.mean([-150, -140, -170]) + 1200)
    assert f"Pendulum-v1-P copy_aug: {want:.1f} [no interval: 1 seed]" in out
    ha3c = statistics.normalised_score([-300, -200, -500], [-1200, -1100, -1300], [-150, -140, -170])
    assert f"Pendulum-v1-P ha3c: {ha3c['point']:.1f} [{ha3c['low']:.1f}, {ha3c['high']:.1f}]" in out


def test_each_seed_counts_once(tmp_path, capsys):
    """Overlapping arguments count a folder once; a copied run folder is refused, naming both; runs that
    differ in a config value (k) are two groups, labelled by it, not one group of twice the seeds."""
    import shutil

    def cfg(run, **values):
        info = json.loads((run / "run.json").read_text())
        results.write_run_json(run, {**info, "config": {"k": 6, "N": 8, **values}})

    root = tmp_path / "runs"
    for s, v in enumerate([10.0, 20.0, 30.0]):
        cfg(_fake_run(root, f"a{s}", "ha3c", s, [0.0, v]))
    assert main(["report", str(root), str(root / "a0"), "--json", "--no-figures", "--reps", "50"]) == 0
    (g,) = json.loads(capsys.readouterr().out)["groups"]
    assert sorted(g["seeds"]) == [0, 1, 2]
    cfg(_fake_run(root, "k4", "ha3c", 0, [0.0, 90.0]), k=4)
    assert main(["report", str(root), "--json", "--no-figures", "--reps", "50"]) == 0
    groups = {g["algorithm"]: g["seeds"] for g in json.loads(capsys.readouterr().out)["groups"]}
    assert groups == {"ha3c_k=6": [0, 1, 2], "ha3c_k=4": [0]}
    assert set(plots.group_runs(results.find_runs(root))) == {"ha3c_k=6", "ha3c_k=4"}
    shutil.copytree(root / "a1", root / "copy_of_a1")
    for argv in (["report", str(root), "--no-figures"], ["plot", str(root), "--out", str(tmp_path / "c.png")]):
        assert main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "a1 and" in err[0] and "copy_of_a1" in err[0] and "seed 1 of ha3c" in err[0], err


def test_a_short_run_does_not_move_the_scoring_step(tmp_path, capsys):
    """One 2-evaluation run among 3-evaluation ones of its group is left out with a note, not the reason the
    env is scored at an earlier step; an algorithm whose runs all end early sets the step, and the table says so."""
    for s in range(3):
        _fake_run(tmp_path, f"a{s}", "ha3c", s, [0.0, 10.0, 20.0 + s])
        _fake_run(tmp_path, f"b{s}", "td3", s, [0.0, 5.0, 6.0 + s])
    _fake_run(tmp_path, "short", "td3", 3, [0.0])
    summary = report.summarize(results.find_runs(tmp_path), reps=50)
    assert {g["algorithm"]: (g["step"], len(g["seeds"])) for g in summary["groups"]} == {"ha3c": (2000, 3), "td3": (2000, 3)}
    assert any("td3: 1 run(s) stop before step 2000" in ln for ln in tables.format_table(summary).splitlines())
    _fake_run(tmp_path, "sac0", "sac", 0, [0.0, 1.0])
    text = tables.format_table(report.summarize(results.find_runs(tmp_path), reps=50))
    assert "note: Hopper-v4 is scored at step 1000, where sac ends; other runs of it reach step 2000" in text


def test_unreadable_evaluations_are_named_and_left_out(tmp_path, capsys):
    """A NaN in evaluations.csv or a header-only file: one line naming the file, and the other seeds counted
    as they are (a 2-seed group reads 2 seeds, not a nan)."""
    for s in range(3):
        _fake_run(tmp_path, f"a{s}", "ha3c", s, [0.0, 10.0 + s])
    bad = tmp_path / "a2" / "evaluations.csv"
    bad.write_text(bad.read_text().replace("1000,12,", "1000,nan,"))
    _fake_run(tmp_path, "empty", "ha3c", 5, [])
    assert main(["report", str(tmp_path), "--json", "--no-figures", "--reps", "50"]) == 0
    out, err = capsys.readouterr()
    (g,) = json.loads(out)["groups"]
    assert g["seeds"] == [0, 1] and g["mean_t"]["point"] == pytest.approx(10.5)
    lines = err.strip().splitlines()
    assert len(lines) == 2 and any(str(bad) in ln and "return_mean" in ln and "row 2" in ln for ln in lines), lines
    assert any(str(tmp_path / "empty" / "evaluations.csv") in ln and "no evaluation rows" in ln for ln in lines)


@pytest.mark.parametrize("args,message", [
    (["RUNS", "--step", "99000"], "--step 99000 is beyond every run: the last evaluations are at steps 1000"),
    (["RUNS", "--compare", "ha3c,ha3c"], "two different algorithms"),
    (["RUNS", "--normalise", "Hopper-v4/ha3c,Hopper-v4/ha3c"], "two different ones"),
])
def test_report_refuses_what_would_print_nothing_or_compare_a_run_with_itself(args, message, tmp_path, capsys):
    test_report_bad_input_is_one_line(args, message, tmp_path, capsys)


def test_report_figures_onto_a_file_and_plot_out_a_folder(tmp_path, capsys):
    _fake_run(tmp_path / "runs", "a", "ha3c", 0, [0, 1])
    (tmp_path / "fig").write_text("keep")
    assert main(["report", str(tmp_path / "runs"), "--figures", str(tmp_path / "fig")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--figures" in err[0] and "is a file" in err[0] and (tmp_path / "fig").read_text() == "keep"
    (tmp_path / "pics").mkdir()
    for out, written in (("pics", "pics/learning_curves.png"), ("curves", "curves.png"), ("c.png", "c.png")):
        assert main(["plot", str(tmp_path / "runs"), "--out", str(tmp_path / out)]) == 0
        assert capsys.readouterr().out.strip() == f"wrote {tmp_path / written}" and (tmp_path / written).stat().st_size


def test_report_sets_the_papers_number_beside_a_group_and_says_what_its_seeds_detect(tmp_path, capsys):
    """`report --paper --power`: Table 1's Hopper row beside runs scored at 300K (and none beside a preset the paper
    has no row for), and for the pair, the smallest difference its seeds detect and the seeds the paper's gap needs,
    both power.py's numbers at the runs' own spreads; the JSON carries the same."""
    import json
    from ha3c_teach.lab.cli import main
    from ha3c_teach.lab.report import power
    best = {"ha3c": [3500.0, 3700.0, 3620.0], "td7": [3300.0, 3260.0, 3380.0], "no_aug": [3000.0, 3100.0, 2900.0]}
    for algo, values in best.items():
        for s, v in enumerate(values):
            _fake_run(tmp_path, f"{algo}{s}", algo, s, [0.0, v, v - 50], step=150_000)      # evaluations at 0, 150K, 300K
    args = ["report", str(tmp_path), "--no-figures", "--paper", "--power", "--score", "best", "--reps", "50",
            "--compare", "ha3c,td7"]
    assert main(args) == 0
    out = capsys.readouterr().out
    row = {a: next(line for line in out.splitlines() if f" {a} " in line) for a in best}
    assert "3607 ± 106 (Table 1, 300K)" in row["ha3c"] and "3323 ± 60 (Table 1, 300K)" in row["td7"]
    assert " none " in row["no_aug"] + " "
    want = power.what_seeds_detect(best["ha3c"], best["td7"], 0.05, paper_gap=3607 - 3323)
    assert want["difference"] is not None and want["paper_gap_seeds_needed"] is not None
    assert f"a true difference of {want['difference']:.1f} or more" in out
    assert f"the paper's gap, 284, needs {want['paper_gap_seeds_needed']} seeds per agent" in out
    assert main(args + ["--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    g = {x["algorithm"]: x for x in summary["groups"]}
    assert g["ha3c"]["paper"]["mean"] == 3607 and g["no_aug"]["paper"] is None
    assert summary["probability_of_improvement"][0]["detectable"] == want
    # scored at 150K, no row of Table 1 is the paper's number there; the final score says nothing of the paper's gap
    assert main(args[:-2] + ["--step", "150000"]) == 0
    assert "(Table 1" not in capsys.readouterr().out
    assert main(["report", str(tmp_path), "--no-figures", "--paper", "--power", "--reps", "50", "--compare", "ha3c,td7"]) == 0
    out = capsys.readouterr().out
    assert "3607 ± 106" in out and "a true difference of" in out and "paper's gap" not in out
    # without --paper, no paper's number and no paper's gap, whatever the score
    assert main(["report", str(tmp_path), "--no-figures", "--power", "--score", "best", "--reps", "50",
                 "--compare", "ha3c,td7"]) == 0
    out = capsys.readouterr().out
    assert "3607" not in out and "a true difference of" in out and "paper's gap" not in out


def test_what_seeds_detect_is_power_py_at_the_sample_spreads():
    from ha3c_teach.lab.report import power
    x, y = [3500.0, 3700.0, 3620.0, 3580.0], [3300.0, 3260.0, 3380.0]
    d = power.what_seeds_detect(x, y, 0.05, paper_gap=-284)
    sx, sy = np.std(x, ddof=1), np.std(y, ddof=1)
    assert d["sd"] == [sx, sy] and d["n"] == [4, 3]
    assert d["difference"] == power.detectable_difference(sx, sy, 4, 3)
    assert d["paper_gap"] == -284 and d["paper_gap_seeds_needed"] == power.seeds_needed(284, sx, sy, max_seeds=30)
    assert power.what_seeds_detect([1.0], y)["difference"] is None                      # one seed: no spread
    assert power.what_seeds_detect([1.0, 1.0], [2.0, 2.0])["difference"] is None        # no spread at all
    far = power.what_seeds_detect([0.0, 1000.0], [0.0, 1000.0], paper_gap=1.0)
    assert far["paper_gap_seeds_needed"] is None                                        # more than MAX_SEEDS
