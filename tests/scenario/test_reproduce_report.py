"""`flyfish-mj reproduce` end to end (slow: ~30 s on two cores): every section is there and its
explanations follow the parameters, not numbers written into the code."""

import json

import pytest

from flyfish_mj.params import Params
from flyfish_mj.studies.reproduce import run_reproduce


@pytest.mark.slow
def test_report_follows_the_parameters(tmp_path):
    p = Params().replace(**{"scenario.speed": 9.0, "propulsion.efficiency": 0.45, "actuator.max_flow": 5.0})
    res = run_reproduce(tmp_path, workers=2, mcap=False, params=p, stream=open("/dev/null", "w"))
    text = (tmp_path / "report.md").read_text()
    for title in ("E1 —", "E2 —", "E3 —", "E3 with the fold time", "E4 —", "What moved", "Virtual tow tank",
                  "Ideal flow", "Float: natural periods", "Time-step convergence", "Waves — exits from a crest",
                  "Waves — ground-effect gain", "Waves — float response", "Waves — the mission in a sea state"):
        assert f"### {title}" in text, title
    # computed, not written in: ballistic range at 9 m/s, the motor's efficiency, the syringe time
    assert "v² sin 2θ / g = 4.13 m" in text and "5.10 m" not in text
    assert "efficiency 0.45" in text and "0.41" not in text.split("### Full mission")[1].split("###")[0]
    assert "take 0.4 s (syringe rate)" in text
    assert res["tow_tank"]["within_2pct"] and res["float_periods"]["worst_error"] < 0.05
    assert not res["convergence"]["not_within"]
    data = json.loads((tmp_path / "results.json").read_text())
    assert data["meta"]["failed_runs"] == []
    waves = res["waves"]
    assert all(all(c.values()) for c in waves["exit_checks"].values())  # crest / trough as physics predicts
    # (the floating hull's entering strips carry MLM's share kappa of the entry load: 5.04 % at 0.6 s,
    # 4.99 % with Wagner's load; validate's rao_bem grades the same RAOs at 10 %)
    assert max(abs(r["heave_error"]) for r in waves["rao"]["simulated"]) < 0.055
    assert all(r["failed"] == 0 for r in waves["sea_state"])
    for name in ("convergence.png", "tow_tank.png", "float_decay.png", "e3_fold_time.png", "waves_exits.png",
                 "waves_rao.png", "waves_ground_effect.png", "waves_sea_state.png", "controller_glide.png",
                 "controller_escape.png", "e4_ground_effect.png"):
        assert (tmp_path / name).stat().st_size > 10_000
