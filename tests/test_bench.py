from voronav.bench import run_bench
from voronav.settings import load_settings


def test_bench_reports_every_stage():
    settings = load_settings(None, ["env.camera.width=64", "env.camera.height=48"])
    result = run_bench(settings, houses="generated:3:0", repeats=2, max_steps=20, pin=False)
    for key in ("render_ms", "render_small_ms", "map_ms", "map_full_ms", "rvg_ms", "fmm_ms", "step_ms"):
        assert result[key] > 0, key
    assert result["frame"] == "64x48" and result["episode_steps"] >= 1
