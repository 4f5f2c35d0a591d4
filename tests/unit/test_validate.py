"""The validation cases (issue 15): each test fails when a graded error leaves its tolerance.

Fast cases run in the default suite; the wedge drops and the whole report are marked slow
(`pytest -m slow`). The default ground-effect model (Wieselsberger since this validation) is
graded like every other case; Phillips-Hunsaker's misfit is reported, not graded.
"""

from __future__ import annotations

import ast
import json
import math
from pathlib import Path

import numpy as np
import pytest

from flyfish_mj.params import Params
from flyfish_mj.physics import geometry as geo
from flyfish_mj.physics import layout as L
from flyfish_mj.physics.constants import build_constants
from flyfish_mj.physics.hull import hull_wetted_area, make_hull_strips
from flyfish_mj.physics.loads import RobotConstants
from flyfish_mj.studies import bodies
from flyfish_mj.studies import validate as v

PKG = Path(v.__file__).resolve().parents[1]
REPO = PKG.parent


def _graded(case):
    return [c for c in case["checks"] if c["graded"]]


def _assert_within(check):
    assert check["max_rel_error"] <= check["tolerance"], (
        f"{check['check']}: {100 * check['max_rel_error']:.3f} % > {100 * check['tolerance']:.3g} %")


# ---- data and where they may be read -----------------------------------------------------------
def test_data_files_carry_their_source_line():
    files = sorted(v.DATA_DIR.glob("*.csv"))
    assert len(files) == 6
    for f in files:
        first = f.read_text(encoding="utf-8").splitlines()[0]
        assert first.startswith("# ") and len(first) > 80, f.name  # the source / provenance line
        assert v.read_data(f.name)["rows"], f.name
    assert (v.DATA_DIR / "README.md").is_file()


def test_data_copies_are_identical_to_shared_when_present():
    shared = REPO.parent / "shared" / "validation"
    if not shared.is_dir():
        pytest.skip("no ../shared checkout beside the repository")
    for f in shared.glob("*.csv"):
        assert (v.DATA_DIR / f.name).read_bytes() == f.read_bytes(), f.name


def test_the_package_never_reads_shared():
    for f in PKG.rglob("*.py"):
        text = f.read_text(encoding="utf-8")
        assert "../shared" not in text and "shared/validation" not in text, f


def _strings_and_imports(path: Path):
    tree = ast.parse(path.read_text(encoding="utf-8"))
    strings = [n.value for n in ast.walk(tree) if isinstance(n, ast.Constant) and isinstance(n.value, str)]
    mods = [a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names]
    mods += [n.module or "" for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)]
    return strings, mods


@pytest.mark.parametrize("path", sorted((PKG / "physics").glob("*.py")), ids=lambda p: p.name)
def test_physics_never_reads_validation_data(path):
    """The validation data must stay out of the fitted parameters: no physics module names the
    validation folder or its files, or imports the studies that read them."""
    names = {f.name for f in v.DATA_DIR.iterdir()} | {f.stem for f in v.DATA_DIR.glob("*.csv")}
    strings, mods = _strings_and_imports(path)
    for s in strings:
        assert "data/validation" not in s and "validation" not in s.split("/"), (path.name, s)
        assert not any(n in s for n in names), (path.name, s)
    assert not any("studies" in m for m in mods), path.name


# ---- the bodies put in the hull's place --------------------------------------------------------
def test_body_strips_is_make_hull_strips_construction():
    a, b = bodies.robot_strips_by_quadrature(40), make_hull_strips(40)
    for f in ("x", "dx", "g", "a", "b", "strip_volume", "wetted_area"):
        np.testing.assert_allclose(getattr(a, f), getattr(b, f), rtol=1e-9, atol=1e-12, err_msg=f)
    assert a.hull_volume == pytest.approx(b.hull_volume, rel=1e-12)
    assert a.fineness == b.fineness and a.k2 == b.k2


def test_body_constants_reproduce_build_constants_bit_for_bit():
    p = Params()
    C = build_constants(p, RobotConstants(p.robot.mass, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)))
    C2 = bodies.body_constants(C, make_hull_strips(40), geo.HULL_LENGTH, rho=p.environment.water_density,
                               crossflow_cd=p.hydro.crossflow_cd, bare=False, robot_hull=True)
    assert C2 == C


def test_body_constants_move_the_tables_for_another_strip_count():
    C = v.robot_constants()
    C2 = v.body(v.suboff_strips(64), bodies.SUBOFF_LENGTH, 999.0)
    assert len(C2) == len(C) + 24 * L.ST_COLS == int(C2[L.C_N_TOTAL])
    off, off2, n = int(C[L.C_WAGNER_OFF]), int(C2[L.C_WAGNER_OFF]), int(C[L.C_WAGNER_N])
    assert C2[off2:off2 + n] == C[off:off + n]
    a, a2 = int(C[L.C_AERO_OFF]), int(C2[L.C_AERO_OFF])
    assert C2[a2:a2 + 30] == C[a:a + 30]


def test_bare_body_has_no_fin_added_mass():
    M = v.added_mass_matrix(v.evaluate(v.body(make_hull_strips(40), geo.HULL_LENGTH, 1025.0), -v.DEEP))
    st = make_hull_strips(40)
    assert M[0, 0] == pytest.approx(st.k1 * 1025.0 * st.hull_volume, rel=1e-12)


def test_suboff_geometry_matches_published():
    vol, area = bodies.exact_volume_and_area(bodies.suboff_profile, bodies.SUBOFF_LENGTH, bodies.SUBOFF_RADIUS,
                                             bodies.SUBOFF_BREAKPOINTS)
    assert area == pytest.approx(5.989, rel=0.002)  # Groves et al.: 5.98-5.989 m^2
    assert hull_wetted_area(v.suboff_strips()) == pytest.approx(area, rel=0.005)
    assert v.suboff_strips().hull_volume == pytest.approx(vol, rel=1e-9)


# ---- suboff_aff1 ---------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def suboff():
    return v.case_suboff()


def test_suboff_resistance_within_10_percent(suboff):
    for c in _graded(suboff):
        _assert_within(c)
    assert all(abs(p["rel_error"]) <= 0.10 for p in suboff["points"]) and suboff["pass"]


def test_robot_hull_drag_against_the_retired_constant():
    """The retired C_D = 0.08 was Hoerner's formula at 10 m/s: the model gives it back there (5 %)
    and is higher at the robot's low Re, where C_F is larger."""
    t = {r["u"]: r for r in v.robot_hull_drag_table()}
    assert t[10.0]["ratio"] == pytest.approx(1.0, abs=0.05)
    assert t[1.0]["ratio"] > 1.3


# ---- wedge_slamming (constant speed; drops are slow) --------------------------------------------------
@pytest.fixture(scope="module")
def wedge():
    return v.case_wedge(drops=False)


def test_wedge_peak_pressure_within_1_percent_of_wagner_and_25_of_exact(wedge):
    for c in _graded(wedge):
        _assert_within(c)
    assert wedge["pass"]


def test_wedge_table_gives_wagner_closed_form():
    for beta in (10.0, 30.0):
        cp = v.wedge_cp_samples(beta, samples=50)
        wagner = math.pi ** 2 / (8.0 * math.tan(math.radians(beta)) ** 2)
        assert np.max(np.abs(cp / wagner - 1.0)) < 2e-3


# ---- ground_effect --------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def ground():
    return v.case_ground_effect()


def test_ground_effect_wieselsberger_within_12_percent(ground):
    c = next(c for c in ground["checks"] if c["check"].startswith("wieselsberger"))
    _assert_within(c)


def test_ground_effect_default_within_12_percent(ground):
    for c in _graded(ground):
        _assert_within(c)


def test_ground_effect_report_names_the_default_and_the_best_fit(ground):
    assert ground["default_model"] == Params().ground_effect.model
    assert ground["best_model_robot_range"] in ground["model_stats"]
    assert ground["pass"] == all(c["pass"] for c in _graded(ground))


# ---- added_mass -----------------------------------------------------------------------------------
def test_added_mass_within_2_percent():
    case = v.case_added_mass()
    for c in _graded(case):
        _assert_within(c)
    assert case["pass"]
    tow = case["tow_tank"]
    assert tow["status"] == "measured" and len(tow["rows"]) == 12  # 6 terms of the 3x3 block, wings 0 and 90
    assert tow["check"] in case["checks"] and tow["check"]["pass"]


def test_tow_tank_rows_are_the_rigs_measurement():
    from flyfish_mj import Params
    from flyfish_mj.studies import rigs

    t = v.tow_tank_check()
    heave = next(r for r in t["rows"] if r["term"] == "A_heave, wings 90 deg")
    res = rigs.tow_tank(Params(), wings_deg=90.0)
    assert heave["measured"] == float(res.measured[1, 1]) and heave["input"] == float(res.expected[1, 1])
    assert heave["input"] > 3.0  # kg: the open wings' plates, several times the folded hull's 0.72 kg
    assert t["check"]["max_rel_error"] == max(r["rel_error"] for r in t["rows"])


# ---- report --------------------------------------------------------------------------------------------
def test_unknown_case_or_bad_out_raise_before_anything_is_written(tmp_path):
    from flyfish_mj.errors import ConfigError

    with pytest.raises(ConfigError, match="unknown validation case"):
        v.run_validation(tmp_path / "a", cases=["nope"])
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(ConfigError, match="not a folder"):
        v.run_validation(f)
    assert not (tmp_path / "a").exists() and f.read_text() == "x"


def test_fast_cases_report_without_figures(tmp_path):
    res = v.run_validation(tmp_path, cases=["suboff_aff1", "ground_effect", "added_mass"], figures=False)
    data = json.loads((tmp_path / "validation.json").read_text())
    assert [o["case"] for o in data] == ["suboff_aff1", "ground_effect", "added_mass"]
    for o in data:
        assert {"case", "max_rel_error", "tolerance", "pass", "points"} <= set(o)
    md = (tmp_path / "validation.md").read_text()
    for c in res["cases"]:
        assert f"**Verdict: {'PASS' if c['pass'] else 'FAIL'}**" in md
    assert not list(tmp_path.glob("*.png"))
    sec = v.reproduce_section(res)
    assert "(validation/validation.md)" in sec and all(c["case"] in sec for c in res["cases"])


@pytest.mark.slow
def test_wedge_drops_follow_the_closed_form_mlm_drop():
    case = v.case_wedge(drops=True)
    for c in _graded(case):
        _assert_within(c)
    d = case["drop"]
    assert 1.0 < d["force_ratio_early"] < 1.4  # MLM, still above the 30 deg drop's force (ungraded, read by eye)
    assert [p["kappa"] for p in d["von_karman"]] == sorted((p["kappa"] for p in d["von_karman"]), reverse=True)


@pytest.mark.slow
def test_run_validation_writes_report_json_and_figures(tmp_path):
    res = v.run_validation(tmp_path)
    names = [c["case"] for c in res["cases"]]
    assert names == list(v.CASE_NAMES)
    data = json.loads((tmp_path / "validation.json").read_text())
    for o in data:
        assert {"case", "max_rel_error", "tolerance", "pass", "points"} <= set(o)
        assert (tmp_path / f"{o['case']}.png").stat().st_size > 10_000
    md = (tmp_path / "validation.md").read_text()
    for n in names:
        assert f"`{n}`" in md and f"({n}.png)" in md
    assert not list(tmp_path.glob(".*"))  # no temporary files left behind


# ---- ideal_flow_hinged (studies/validate_dynamics.py), wedge_drop ---------------------------------------
def test_ideal_flow_hinged_case_grades_conservation_of_a_flapping_robot():
    from flyfish_mj.studies import validate_dynamics as vd

    case = vd.case_ideal_flow_hinged()
    assert case["pass"] and case["tolerance"] == 1e-3
    main = next(iter(case["runs"].values()))
    assert case["max_rel_error"] == max(main["energy_max_abs"], main["linear"], main["angular"])
    assert main["wing_deg_max"] - main["wing_deg_min"] > 20.0  # it flaps
    half = list(case["runs"].values())[1]
    assert half["energy_max_abs"] < main["energy_max_abs"]  # the error falls with the step
    # the comparison runs lose energy (dampers; soft stops): the check would catch a loss
    assert all(not c["pass"] for c in case["checks"][3:])


def test_wedge_drop_case_is_the_kernels_drop_against_zhao():
    case = v.case_wedge_drop()
    assert case["case"] == "wedge_drop" and case["tolerance"] == 0.10
    errs = [p["rel_error"] for p in case["points"]]
    assert case["max_rel_error"] == max(abs(e) for e in errs)
    assert 2.5e-3 - 1e-12 <= case["points"][0]["t_s"] and case["points"][-1]["t_s"] == pytest.approx(0.025)
    # the wedge's tables: phi monotone to the deep value (the continued body), kappa the MLM share (> 1/2)
    c = case["tables"]
    assert all(b >= a for a, b in zip(c["phi"], c["phi"][1:])) and max(c["phi"]) == 1.0
    assert min(c["kappa"]) >= 0.5 and max(c["kappa"]) < 1.0
    # MLM is nearer the measured force than Wagner's 1.73x before the chine, still above it
    assert 1.0 < case["force_ratio_early"] < 1.4
    # the 3-D factor: r < 1, falling to DNV's C_A(L / B = 2) = 0.757 at the chine, held past it
    r = [p["r_3d"] for p in case["points"]]
    assert all(b <= a + 1e-12 for a, b in zip(r, r[1:])) and min(r) == pytest.approx(0.757, abs=1e-3)
    # the rig in 3-D loses less momentum than the section in 2-D: faster at every graded time
    assert all(p["v_model_m_s"] > p["v_2d_m_s"] for p in case["points"])
    assert {c["check"] for c in case["checks"] if c["graded"]} == {case["binding_check"]}
