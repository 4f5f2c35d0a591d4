"""The command line: JSON contract, bad input (exit 2, one line, nothing written), bench."""

import json
import subprocess
import sys

import pytest

from flyfish_mj.cli import main
from flyfish_mj.params import Params

KEYS = ("status", "glide_distance_m", "apex_height_m", "flight_time_s", "touchdown_distance_m",
        "post_apex_distance_m", "max_aoa_deg", "exit_speed_mps")


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "flyfish_mj.cli", *args], capture_output=True, text=True,
                          timeout=300)


def test_simulate_json_contract(capsys):
    rc = main(["simulate", "--discharge-angle", "20", "--speed", "8", "--wing-angle", "60", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0 and out["status"] == "ok"
    for k in KEYS:
        assert k in out
    assert out["exit_speed_mps"] == 8.0 and out["glide_distance_m"] > 0


def test_float_json_has_hydrostatics(capsys):
    rc = main(["simulate", "--scenario", "float", "--duration", "1", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0
    for k in ("buoyancy_n", "weight_n", "draft_m"):
        assert out[k] > 0
    # the README names every key the float adds to the glide's
    from pathlib import Path

    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    added = sorted(set(out) - set(KEYS) - {"events", "simulated_time_s", "steps", "wall_time_s"})
    assert f"(the float scenario adds {', '.join(f'`{k}`' for k in added)})" in " ".join(readme.split())


@pytest.mark.parametrize("args,match", [
    (["simulate", "--discharge-angle", "95"], "out of range"),
    (["simulate", "--speed", "nan"], "finite"),
    (["simulate", "--set", "robot.mas=1"], "robot.mass"),
    (["simulate", "--set", "robot.mass"], "section.key=value"),
    (["simulate", "--scenario", "swim"], "invalid choice"),
    (["simulate", "--config", "/nonexistent/x.toml"], "not found"),
    (["simulate", "--wing-angle", "abc"], "invalid float"),
    (["simulate", "--mcap", "/nonexistent/dir/run.mcap"], "does not exist"),
    (["params", "--set", "nosuch.key=1"], "valid sections"),
    (["reproduce", "--workers", "0"], "--workers"),
    (["reproduce", "--out", "/proc/flyfish_results"], "cannot create output folder"),
    # a value with no effect where it is set
    (["simulate", "--set", "waves.height=0.3"], "waves.height = 0.3 has no effect: waves.kind is 'none'"),
    (["simulate", "--scenario", "float", "--discharge-angle", "30"], "scenario.kind is 'float'"),
    (["simulate", "--set", "scenario.hops=3"], "scenario.hops = 3 has no effect: scenario.kind is 'glide'"),
    (["sweep", "--out", "/tmp/flyfish_never", "--grid", "waves.period=2,3"], "waves.period = 2.0 has no effect"),
    (["baselines", "--tasks", "swim"], "--tasks takes a comma list of glide, escape, mission"),
    (["baselines", "--methods", "sac"], "--methods takes a comma list of random, reference, cmaes, ppo"),
    (["baselines", "--ppo-steps", "3"], "--ppo-steps must be >= 64"),
    # what would otherwise surprise: an MP4 under another name, an option with nothing to act on, a rate
    # the ticks cannot give, a folder no file can be made in (root passes access() on /proc)
    (["simulate", "--video", "x.avi"], "give a name ending in .mp4 (got '.avi')"),
    (["simulate", "--video", "x.gif"], "give a name ending in .mp4 (got '.gif')"),
    (["simulate", "--video", "x"], "give a name ending in .mp4 (got no extension)"),
    (["render", "run.mcap", "--out", "x.avi"], "give a name ending in .mp4"),
    (["simulate", "--wave-phase", "crest"], "has no effect: waves.kind is 'none' (still water"),
    (["simulate", "--scenario", "mission", "--set", "scenario.exit_on_crest=true"], "waves.kind is 'none'"),
    (["simulate", "--mcap", "run.mcap", "--log-rate", "200"], "nearest: 250 or 125 Hz"),
    (["simulate", "--mcap", "run.mcap", "--log-rate", "500"], "above the control rate"),
    (["simulate", "--mcap", "/proc/x.mcap"], "cannot write files in output folder /proc"),
    (["sweep", "--out", "/tmp/flyfish_never", "--lhs", "10", "--grid", "scenario.discharge_angle=10:50:10"],
     "gives only 5 distinct points"),
])
def test_bad_input_is_one_line_and_exit_2(args, match):
    p = run_cli(*args)
    assert p.returncode == 2, p.stderr
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and match in lines[0], p.stderr
    assert "Traceback" not in p.stderr


def test_version_and_help_say_what_wins():
    import flyfish_mj

    p = run_cli("--version")
    assert p.returncode == 0 and p.stdout.strip() == f"flyfish-mj {flyfish_mj.__version__}"
    text = " ".join(run_cli("simulate", "--help").stdout.split())
    assert "the shortcut flags and --set win over it" in text and "wins over --config and the shortcut flags" in text
    assert "track (follows the CG; the default)" in text and "params --toml > my.toml" in text


def test_bad_input_leaves_no_output_file(tmp_path):
    out = tmp_path / "run.mcap"
    p = run_cli("simulate", "--discharge-angle", "-5", "--mcap", str(out))
    assert p.returncode == 2 and not out.exists() and list(tmp_path.iterdir()) == []


def test_malformed_config_is_exit_2(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text("[robot]\nmass = 'heavy'\n")
    p = run_cli("simulate", "--config", str(cfg))
    assert p.returncode == 2 and "robot.mass" in p.stderr


def test_params_lists_every_key_with_unit_and_source(capsys):
    from flyfish_mj.params import all_keys

    assert main(["params"]) == 0
    out = capsys.readouterr().out
    for key in all_keys():
        assert key in out
    assert "kg/m^3" in out and "paper" in out


def test_params_toml_round_trips(tmp_path, capsys):
    from flyfish_mj.params import Params, load_params

    assert main(["params", "--toml", "--set", "robot.mass=0.31"]) == 0
    f = tmp_path / "p.toml"
    f.write_text(capsys.readouterr().out)
    assert load_params(f) == Params().replace(**{"robot.mass": 0.31})


def test_diverging_run_exits_3(capsys):
    # Euler at 10 ms: the explicit gyroscopic loads of the tumbling robot blow up
    rc = main(["simulate", "--set", "sim.timestep=0.01", "--set", "sim.air_timestep=0.01", "--set", "sim.control_period=0.01",
               "--set", "sim.integrator=euler", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 3 and out["status"] == "diverged" and out["message"]


@pytest.mark.slow
def test_bench_reports_every_figure(capsys):
    # the whole benchmark (glides, MCAP, rendering, sweep pools, a cold compile): ~35 s, `pytest -m slow`
    assert main(["bench", "--json", "--steps", "300"]) == 0
    out = json.loads(capsys.readouterr().out)
    for k in ("bare_step_us", "callback_step_us", "callback_overhead_ratio", "python_callback_overhead_ratio",
              "glide_realtime_factor", "glides_per_s_1_worker", "glides_per_s_2_workers", "compile_s_cold",
              "compile_s_cached", "mcap_log_overhead", "sweep_speedup_2_vs_1", "callback_overhead_ratio_submerged",
              "waves_step_cost_ratio", "waves_mission_wall_ratio"):
        assert out[k] > 0
    assert out["compile_s_cached"] < out["compile_s_cold"]


def test_bench_times_the_callback():
    # the cheap part of `flyfish-mj bench`: CPU time per step bare, with the compiled kernel and
    # with the plain-Python one; each kernel costs something (a ratio of 1 would mean the hook was
    # not installed) and the Python one several bare steps (RK4 calls the hook four times a step)
    from flyfish_mj.studies.benchmark import step_costs

    res = step_costs(Params(), steps=200)
    assert 0.0 < res["bare_step_us"] < res["callback_step_us"] < res["python_callback_step_us"]
    assert res["python_callback_overhead_ratio"] > 3.0 * res["callback_overhead_ratio"]


def test_bench_measures_the_cost_of_waves():
    # the waves figures of `flyfish-mj bench`, still water and the sea timed in the same rounds: the
    # float samples the sea at every strip and fin, so a 20-component sea costs more than still water
    from flyfish_mj.studies.benchmark import WAVES_SEA_STATE, waves_cost

    res = waves_cost(Params(), steps=200)
    assert res["waves_sea_state"] == WAVES_SEA_STATE == "douglas2"
    assert 0.0 < res["waves_float_step_us_still"] < res["waves_float_step_us_sea"]
    assert res["waves_step_cost_ratio"] == pytest.approx(res["waves_float_step_us_sea"]
                                                         / res["waves_float_step_us_still"], rel=1e-2)
    assert res["waves_step_cost_ratio"] > 1.2 and res["waves_mission_wall_ratio"] > 0.0


def test_bench_rejects_too_few_steps():
    p = run_cli("bench", "--steps", "50")
    assert p.returncode == 2 and "--steps must be >= 100" in p.stderr


@pytest.mark.slow
def test_callback_overhead_ratio_within_budget(capsys):
    # a timing check, run with `pytest -m slow` on a quiet machine (issue 11's goals): the compiled
    # kernel within 1.5x a bare step over the glide's first 0.4 s (1.27-1.28 measured on the
    # 2-core dev box), a glide simulated at least 100x faster than real time (113 measured)
    assert main(["bench", "--json", "--steps", "2000", "--no-cold-compile"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["callback_overhead_ratio"] <= 1.5
    assert out["glide_realtime_factor"] >= 100.0
