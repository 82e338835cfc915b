"""`sweep --cost-from ROOT` (lab/sweep/cost.py): a sweep's core-hours from the wall times of runs already made, at
the fastest and the median interval's rate, warm-up apart, never priced from runs of other sizes."""
import json

import pytest

from ha3c_teach.config import make_config
from ha3c_teach.lab.cli import main
from ha3c_teach.lab.sweep import cost
from ha3c_teach.lab.sweep.grid import RunSpec, SweepError


def fake_run(folder, algo, env, seconds_per_interval, warm_intervals=5, config=None, cpu="AMD EPYC", **info):
    """A run folder: `warm_intervals` warm-up intervals of 5,000 steps at 2 s each, then one training interval per
    value of `seconds_per_interval`; wall_s is cumulative, as evaluations.csv keeps it."""
    folder.mkdir(parents=True)
    cfg = make_config(algo, env_id=env).to_dict() if config is None else config
    (folder / "run.json").write_text(json.dumps({"env_id": env, "preset": algo, "config": cfg,
                                                 "segments": [{"cpu": cpu}], **info}))
    (folder / "sweep_run.json").write_text(json.dumps({"algo": algo}))
    rows, wall, trained = ["step,return_mean,training_steps,wall_s", "0,1,0,0.0"], 0.0, 0
    for i in range(warm_intervals):
        wall += 2.0
        rows.append(f"{(i + 1) * 5000},1,0,{wall}")
    for j, sec in enumerate(seconds_per_interval):
        wall, trained = wall + sec, trained + 5000
        rows.append(f"{(warm_intervals + j + 1) * 5000},1,{trained},{wall}")
    (folder / "evaluations.csv").write_text("\n".join(rows) + "\n")


def spec(algo, env, steps=300_000, **overrides):
    return RunSpec(algo, env, 0, steps, False, (), tuple(sorted(overrides.items())))


def test_the_rates_are_the_fastest_and_the_median_interval_and_a_paused_one_moves_neither(tmp_path):
    fake_run(tmp_path / "a", "td7", "Hopper-v4", [100, 120, 5000])          # 5000 s: a run paused for an interval
    fake_run(tmp_path / "b", "td7", "Hopper-v4", [110, 130])
    (rate,) = cost.measured_rates([tmp_path]).values()
    assert rate.train_fast == pytest.approx(100 / 5000) and rate.train_s == pytest.approx(120 / 5000)
    assert rate.warmup_s == pytest.approx(2 / 5000) and rate.intervals == 5 and rate.runs == 2
    (row,) = cost.estimate([spec("td7", "Hopper-v4")] * 3, cost.measured_rates([tmp_path]))
    warm = make_config("td7", env_id="Hopper-v4").start_steps                 # 25,000: the warm-up is priced apart
    assert row["runs"] == 3 and row["measured_on"] == "Hopper-v4"
    assert row["hours"] == pytest.approx((warm * 2 / 5000 + (300_000 - warm) * 120 / 5000) / 3600)
    assert row["fast"] == pytest.approx((warm * 2 / 5000 + (300_000 - warm) * 100 / 5000) / 3600)


def test_a_run_of_other_sizes_never_prices_one_and_another_env_does_and_says_so(tmp_path):
    fake_run(tmp_path / "small", "ha3c", "Hopper-v4", [50], config=make_config("ha3c", env_id="Hopper-v4",
                                                                                batch_size=256).to_dict())
    fake_run(tmp_path / "paper", "td7", "Hopper-v4", [100])
    rates = cost.measured_rates([tmp_path])
    ha3c, td7, peer = cost.estimate([spec("ha3c", "Hopper-v4"), spec("td7", "Walker2d-v4"), spec("sb3:sac", "Hopper-v4")],
                                    rates)
    assert ha3c["hours"] is None and "other settings" in ha3c["why"]          # batch 256 measured, 512 planned
    assert td7["hours"] is not None and td7["measured_on"] == "Hopper-v4"
    assert peer["hours"] is None and peer["why"] in ("not measured", "its settings unknown here (the peer's library "
                                                                      "is not installed)")
    text = cost.format_estimate("t", [ha3c, td7, peer], [tmp_path], 2)
    assert "measured only with other settings" in text and "on Hopper-v4 (this env not measured)" in text
    assert "not in the total (no run of that algo trained at its settings): ha3c on Hopper-v4; sb3:sac on Hopper-v4" in text
    (cheaper,) = cost.estimate([spec("ha3c", "Hopper-v4", batch_size=256)], rates)
    assert cheaper["hours"] is not None                                        # the same sizes: priced


def test_a_peer_is_priced_by_its_own_runs_with_its_own_warm_up(tmp_path):
    """A peer's run.json as PeerRun writes it: the loop's evaluations in config, the library's values apart."""
    from ha3c_teach.lab import peers
    pytest.importorskip("stable_baselines3")
    hp = peers.hyperparameters("sb3:sac", env_id="Hopper-v4")
    fake_run(tmp_path / "sac", "sb3:sac", "Hopper-v4", [300, 200], config=peers.loop_settings(),
             peer={"library": "stable_baselines3"}, hyperparameters=hp)
    (row,) = cost.estimate([spec("sb3:sac", "Hopper-v4")], cost.measured_rates([tmp_path]))
    assert row["rate"].train_fast == pytest.approx(200 / 5000) and row["measured_on"] == "Hopper-v4"
    warm = hp["learning_starts"]                                               # the zoo's 10,000
    assert row["fast"] == pytest.approx((warm * 2 / 5000 + (300_000 - warm) * 200 / 5000) / 3600)
    (other,) = cost.estimate([spec("sb3:sac", "Hopper-v4", batch_size=64)], cost.measured_rates([tmp_path]))
    assert other["hours"] is None and "other settings" in other["why"]


def test_the_warm_up_is_the_planned_runs_own(tmp_path):
    """--small and --start-steps change the warm-up priced, not only the settings matched."""
    fake_run(tmp_path / "small", "td7", "Hopper-v4", [40, 40], config=make_config("td7", env_id="Hopper-v4",
                                                                               small=True).to_dict())
    (row,) = cost.estimate([RunSpec("td7", "Hopper-v4", 0, 20_000, True, (), ())], cost.measured_rates([tmp_path]))
    warm = make_config("td7", env_id="Hopper-v4", small=True).start_steps      # 1,000, not the paper's 25,000
    assert warm < 20_000 and row["hours"] == pytest.approx((warm * 2 / 5000 + (20_000 - warm) * 40 / 5000) / 3600)
    fake_run(tmp_path / "s5k", "td7", "Hopper-v4", [50], config=make_config("td7", env_id="Hopper-v4",
                                                                         start_steps=5000).to_dict())
    (row,) = cost.estimate([spec("td7", "Hopper-v4", steps=25_000, start_steps=5000)], cost.measured_rates([tmp_path]))
    assert row["hours"] == pytest.approx((5000 * 2 / 5000 + 20_000 * 50 / 5000) / 3600)
    assert "h per run" in cost.format_estimate("t", [row], [tmp_path], 2) and " 0-0 " not in cost.format_estimate(
        "t", [row], [tmp_path], 2)                                             # 0.11-0.11 h, not rounded to 0


def test_a_run_still_in_its_warm_up_prices_nothing_and_hides_nothing(tmp_path):
    fake_run(tmp_path / "hopper", "td7", "Hopper-v4", [100])
    fake_run(tmp_path / "walker", "td7", "Walker2d-v4", [])                    # warm-up intervals only
    (row,) = cost.estimate([spec("td7", "Walker2d-v4")], cost.measured_rates([tmp_path]))
    assert row["measured_on"] == "Hopper-v4" and row["hours"] is not None


def test_a_dmc_short_name_finds_its_runs(tmp_path):
    fake_run(tmp_path / "w", "td7", "dm_control/walker-run-v0", [90],
             config=make_config("td7", env_id="dm_control/walker-run-v0").to_dict())
    fake_run(tmp_path / "h", "td7", "Hopper-v4", [300])
    (row,) = cost.estimate([spec("td7", "dmc:walker-run")], cost.measured_rates([tmp_path]))
    assert row["measured_on"] == "dm_control/walker-run-v0" and row["rate"].train_fast == pytest.approx(90 / 5000)


def test_unreadable_run_files_are_passed_over(tmp_path):
    fake_run(tmp_path / "good", "td7", "Hopper-v4", [100])
    for name, text in (("null", "null"), ("list", "[]"), ("cfg", '{"env_id": "Hopper-v4", "config": "x"}'),
                       ("segs", '{"env_id": "Hopper-v4", "preset": "td7", "segments": [null]}')):
        (tmp_path / name).mkdir()
        (tmp_path / name / "run.json").write_text(text)
        (tmp_path / name / "evaluations.csv").write_text((tmp_path / "good" / "evaluations.csv").read_text())
    rates = cost.measured_rates([tmp_path])
    good = [r for (a, e, _), r in rates.items() if a == "td7" and e == "Hopper-v4" and r.train_s]
    assert good and sum(r.runs for r in good) <= 2                            # the good run (and segs, readable)


def test_the_totals_are_never_less_than_the_longest_run():
    rate = cost.Rate(None, 1.0, 1.0, intervals=1, runs=1, cpus={"x"})
    rows = [{"algo": "td7", "env": "Hopper-v4", "runs": 2, "steps": 10, "measured_on": "Hopper-v4", "rate": rate,
             "fast": 5.0, "hours": 8.0, "why": None}]
    text = cost.format_estimate("t", rows, ["r"], 2)
    assert "total: 10-16 core-hours; on 2 core(s) here at least 5-8 h" in text
    assert "of 100 cores 5-8 h" in text                                        # 16 core-h over 100 cores: still 8 h


def test_the_command_prints_the_estimate_and_changes_nothing(tmp_path, capsys):
    fake_run(tmp_path / "runs" / "Hopper-v4" / "td7" / "seed0", "td7", "Hopper-v4", [100, 120])
    args = ["sweep", "--algos", "td7", "--envs", "Hopper-v4", "--seeds", "0-2", "--steps", "300000"]
    assert main([*args, "--cost-from", str(tmp_path / "runs")]) == 0          # no --out: nothing is written
    out = capsys.readouterr().out
    assert "cost of sweep (3 runs)" in out and "td7" in out and "core-hours" in out
    assert main([*args, "--out", str(tmp_path / "new"), "--cost-from", str(tmp_path / "runs")]) == 0
    assert not (tmp_path / "new").exists()
    assert main(["sweep", "--algos", "ha3c", "--envs", "Hopper-v4", "--seeds", "0", "--steps", "1000",
                 "--cost-from", str(tmp_path / "runs")]) == 0
    assert "total: nothing priced" in capsys.readouterr().out
    assert main([*args, "--cost-from", str(tmp_path / "nothing")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"error: --cost-from {tmp_path / 'nothing'}: no such folder"]
    (tmp_path / "empty").mkdir()
    assert main([*args, "--cost-from", str(tmp_path / "empty")]) == 2
    assert "no run folder with evaluations and wall times" in capsys.readouterr().err


def test_no_rates_is_an_error():
    with pytest.raises(SweepError):
        cost.measured_rates([])


def test_a_sweep_that_goes_on_says_the_time_left_from_its_own_runs(tmp_path):
    """A resumed run is priced from its steps done; a finished one costs nothing more; a new one all its steps."""
    root = tmp_path / "root"
    fake_run(root / "Hopper-v4" / "td7" / "seed0", "td7", "Hopper-v4", [100, 100, 100])     # at step 40,000
    info = json.loads((root / "Hopper-v4" / "td7" / "seed0" / "run.json").read_text())
    (root / "Hopper-v4" / "td7" / "seed0" / "run.json").write_text(json.dumps({**info, "steps_done": 40_000}))
    specs = [RunSpec("td7", "Hopper-v4", s, 100_000, False, (), ()) for s in (0, 1)]
    line = cost.time_left(specs, root, jobs=1)
    warm = make_config("td7", env_id="Hopper-v4").start_steps                 # 25,000
    seed0 = 60_000 * 100 / 5000 / 3600                                        # its warm-up is behind it
    seed1 = (warm * 2 / 5000 + (100_000 - warm) * 100 / 5000) / 3600
    assert line.startswith("time left") and f"{seed0 + seed1:.2g}-{seed0 + seed1:.2g} core-hours" in line
    assert cost.time_left(specs, tmp_path / "empty_root_absent", jobs=1) is None
