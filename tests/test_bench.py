import json
import pytest
import subprocess
import sys


def test_bench_json_has_the_documented_keys():
    p = subprocess.run([sys.executable, "-m", "ha3c_teach", "bench", "--json", "--repeats", "1", "--presets", "td3"],
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr[-2000:]
    res = json.loads(p.stdout)
    for key in ("peak_gflops", "updates", "replay_bytes_per_transition", "act_ms_per_step",
                "sample_share_of_update", "device", "torch", "threads"):
        assert key in res
    u = res["updates"][0]
    assert {"preset", "batch", "updates_per_s", "gflop_per_update", "peak_fraction"} <= set(u)
    assert u["gflop_per_update"] > 0


def test_bench_baseline_times_both_codes_and_reports_the_speed_up():
    """`--baseline HEAD`: the committed package is imported beside the working one and both are timed."""
    p = subprocess.run([sys.executable, "-m", "ha3c_teach", "bench", "--json", "--repeats", "1", "--presets", "td3",
                        "--baseline", "HEAD"], capture_output=True, text=True, timeout=600)
    if p.returncode == 2 and "cannot read the package" in p.stderr:
        import pytest
        pytest.skip("not a git checkout")
    assert p.returncode == 0, p.stderr[-2000:]
    res = json.loads(p.stdout)
    assert res["baseline"] == "HEAD"
    for u in res["updates"]:
        assert u["speedup"] > 0 and u["baseline_updates_per_s"] > 0 and u["baseline_gflop_per_update"] > 0


def test_bench_baseline_with_an_unknown_revision_fails_in_one_line():
    p = subprocess.run([sys.executable, "-m", "ha3c_teach", "bench", "--presets", "td3", "--baseline", "no-such-ref-x"],
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 2
    assert len(p.stderr.strip().splitlines()) == 1 and "no-such-ref-x" in p.stderr


def test_running_time_sum_by_hand():
    from ha3c_teach.lab.bench.running_time import hours
    # 1000 steps, 100 warm-up: 900 updates of 1 s; 1000 env steps of (0.5 + 0.25) s;
    # evaluations at 0, 500, 1000: 3 * 2 episodes * 10 steps of (0.5 + 0.125) s.
    expected = (900 * 1.0 + 1000 * 0.75 + 60 * 0.625) / 3600
    assert hours(1.0, 0.25, 0.125, 0.5, start_steps=100, eval_freq=500, eval_episodes=2, T=10, steps=1000) == \
        pytest.approx(expected)


def test_running_time_measures_every_part_and_skips_a_missing_peer(monkeypatch):
    from ha3c_teach.lab.bench import running_time
    res = running_time.measure(presets=("td3",), peers=(), env_id="InvertedPendulum-v4", repeats=1, progress=None)
    (row,) = res["rows"]
    assert row["algo"] == "td3" and row["hours_per_1M"] > 0 and res["time_limit"] == 1000
    assert all(row[k] > 0 for k in ("t_update", "t_act", "t_eval")) and res["t_env"] > 0
    import ha3c_teach.lab.peers as peers

    def missing(algo):
        raise RuntimeError(f"--algo {algo} needs stable-baselines3, which is not installed")
    monkeypatch.setattr(peers, "require", missing)
    res = running_time.measure(presets=(), peers=("sb3:sac",), env_id="InvertedPendulum-v4", repeats=1, progress=None)
    assert res["rows"] == [] and res["skipped"][0].startswith("sb3:sac: --algo sb3:sac needs")
