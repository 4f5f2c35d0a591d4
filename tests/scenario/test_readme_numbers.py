"""The README's *Results in brief* is the report's: generated from a `reproduce` run's results.json
(flyfish_mj/studies/brief.py), the numbers it quotes recorded in docs/report_numbers.json, and that
record held to the code — a fast re-run of its guard runs, and (slow) a whole `reproduce`. After a
change that moves a number: `flyfish-mj reproduce --out results && python scripts/update_readme_numbers.py
results/results.json`."""

import copy
import json
from pathlib import Path

import pytest

from flyfish_mj.params import Params
from flyfish_mj.studies import brief
from flyfish_mj.studies import experiments as ex

from scripts_path import _load

ROOT = Path(__file__).resolve().parents[2]
README = ROOT / "README.md"
RECORD = ROOT / "docs" / "report_numbers.json"
REGENERATE = ("regenerate: flyfish-mj reproduce --out results && "
              "python scripts/update_readme_numbers.py results/results.json")


def _record():
    return json.loads(RECORD.read_text())


def test_readme_brief_is_the_recorded_runs_paragraph():
    assert brief.block(README.read_text()) == brief.brief(_record()), REGENERATE


def test_the_recorded_run_finished_every_run_on_this_version():
    import flyfish_mj
    import mujoco

    meta = _record()["meta"]
    assert meta["failed_runs"] == [] and meta["flyfish_mj"] == flyfish_mj.__version__
    assert meta["mujoco"] == mujoco.__version__


def test_the_guard_runs_give_the_recorded_numbers():
    """A change to the physics, a scenario or a metric moves at least one of these (E1's 35° glide,
    E2's folded glide, E3's fold at the apex, E4's 10° glide with and without ground effect)."""
    rec = _record()["runs"]
    base = Params()
    specs = {s.run_id: s for s in ex.paper_runs() + ex.e3_fold_runs(base)}
    runs = ex.run_all([specs[k] for k in brief.GUARD_RUNS], base, workers=1)
    for run_id in brief.GUARD_RUNS:
        now = runs[run_id].summary
        for key, value in rec[run_id].items():
            if isinstance(value, float):
                assert now[key] == pytest.approx(value, rel=1e-6, abs=1e-6), f"{run_id} {key}: {REGENERATE}"
            else:
                assert now[key] == value, f"{run_id} {key}: {REGENERATE}"


def test_the_guard_runs_carry_the_numbers_the_paragraph_quotes():
    """The E1/E2/E4 numbers the paragraph quotes are those guard runs' metrics (or refined from
    them: E1's best distance is the optimum near 35°), so the fast guard covers them."""
    rec = _record()
    runs = rec["runs"]
    assert rec["E2"]["distance_m"][0] == pytest.approx(runs["E2_0"]["glide_distance_m"])
    assert rec["E4"]["10"]["without_m"] == pytest.approx(runs["E4_10_off"]["glide_distance_m"])
    assert rec["E3"]["post_apex_fold_m"] == pytest.approx(runs["E3_fold"]["post_apex_distance_m"])
    assert rec["E1"]["best_distance_m"] >= runs["E1_35"]["glide_distance_m"] - 1e-6


def test_record_holds_every_number_and_update_rewrites_only_the_block(tmp_path):
    up = _load("update_readme_numbers", "update_readme_numbers.py")
    rec = _record()
    moved = copy.deepcopy(rec)
    moved["E1"]["best_distance_m"] = 12.3456
    moved["mission"]["exit_speed_mps"] = 8.7654
    assert brief.brief(brief.record(moved)) == brief.brief(moved)
    readme, record = tmp_path / "README.md", tmp_path / "record.json"
    text = README.read_text()
    readme.write_text(text)
    up.update(moved, readme, record)
    new = readme.read_text()
    words = " ".join(brief.block(new).split())
    assert "12.35 m vs 11 m" in words and "8.77 m/s at the exit" in words
    head, tail = text.split(brief.START)[0], text.split(brief.END)[1]
    assert new.startswith(head) and new.endswith(tail)
    assert json.loads(record.read_text())["E1"]["best_distance_m"] == 12.3456
    with pytest.raises(ValueError, match="exactly one"):
        brief.replace_block(text.replace(brief.END, ""), "x")
    moved["meta"]["failed_runs"] = ["E1_35"]
    with pytest.raises(SystemExit, match="failed runs"):
        up.update(moved, readme, record)


def test_a_number_the_record_lacks_is_an_error_not_a_default():
    rec = _record()
    del rec["E3"]["vx_at_apex_mps"]
    with pytest.raises(KeyError):
        brief.brief(rec)


@pytest.mark.slow
def test_a_fresh_reproduce_gives_the_readme_paragraph(tmp_path):
    """The whole study (minutes): its results.json gives the README's paragraph word for word."""
    import io

    from flyfish_mj.studies.reproduce import run_reproduce

    results = run_reproduce(tmp_path, workers=None, mcap=False, stream=io.StringIO())
    assert brief.brief(json.loads((tmp_path / "results.json").read_text())) == brief.block(README.read_text()), \
        REGENERATE
    assert brief.brief(results) == brief.block(README.read_text())


def test_the_readmes_finished_line_is_the_recorded_35_degree_glide():
    from flyfish_mj.mcap.events import finished_line

    line = finished_line(_record()["runs"]["E1_35"], "glide")
    assert line.startswith("finished: ok, glide ")
    assert line in " ".join(README.read_text().split()), line
