import json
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
