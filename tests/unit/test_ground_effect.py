"""Tests of flyfish_mj.ground_effect (docs/spec.md §4.2)."""

import math

import pytest

from flyfish_mj.errors import ConfigError
from flyfish_mj.params import Params
from flyfish_mj.physics.ground_effect import (
    MODEL_NAMES,
    X_MIN,
    factors,
    make_ground_effect,
)

AR = 4.5


@pytest.fixture(scope="module")
def ph():
    return make_ground_effect("phillips_hunsaker", AR)


@pytest.fixture(scope="module")
def wies():
    return make_ground_effect("wieselsberger", AR)


# docs/spec.md §4.2 anchor values of Phillips & Hunsaker 2013 at AR 4.5 (rectangular wing)
ANCHORS = [(0.1, 1.15, 0.54), (0.5, 1.03, 0.91)]


@pytest.mark.parametrize("x, k_l, k_d", ANCHORS)
def test_phillips_hunsaker_published_anchors(ph, x, k_l, k_d):
    got_l, got_d = factors(ph, x, AR)
    assert got_l == pytest.approx(k_l, abs=0.02)
    assert got_d == pytest.approx(k_d, abs=0.02)


def test_phillips_hunsaker_at_quarter_span(ph):
    # Hand-evaluated from the correlation (R_A = 4.5, R_T = 1):
    # delta_L = 1 - 2.25 (1 - 0.997)(4.5^0.717 + 13.6) = 0.888355
    # k_L = 1 + 0.888355 * 288 * 0.25^0.787 * exp(-9.14 * 0.25^0.327) / 4.5^0.882 = 1.06845
    # delta_D = 1 - 0.157 (1 - 0.373)(4.5^0.417 - 1.27) = 0.940704
    # k_D = 1 - 0.940704 exp(-4.74 * 0.25^0.814) - 0.0625 exp(-3.88 * 0.25^0.758) = 0.78093
    k_l, k_d = factors(ph, 0.25, AR)
    assert k_l == pytest.approx(1.06845, abs=2e-4)
    assert k_d == pytest.approx(0.78093, abs=2e-4)


def test_aspect_ratio_passed_equals_cached(ph):
    # The cached-AR fast path and the general path must agree.
    a = factors(ph, 0.2, AR)
    b = factors(ph, 0.2, AR + 1e-12)
    assert a[0] == pytest.approx(b[0], rel=1e-9)
    assert a[1] == pytest.approx(b[1], rel=1e-9)


def test_lift_gain_grows_as_aspect_ratio_falls(ph):
    # P&H: the lift influence ratio scales ~ AR^-0.882.
    assert factors(ph, 0.1, 3.0)[0] > factors(ph, 0.1, 4.5)[0] > factors(ph, 0.1, 8.0)[0]


@pytest.mark.parametrize(
    "x, k_d",
    [
        (0.1, 1.0 - (1.0 - 0.132) / (1.05 + 0.74)),  # 0.515084
        (0.25, 1.0 - (1.0 - 0.33) / (1.05 + 1.85)),  # 0.768966
        (0.5, 1.0 - (1.0 - 0.66) / (1.05 + 3.7)),  # 0.928421
    ],
)
def test_wieselsberger_formula(wies, x, k_d):
    k_l, got_d = factors(wies, x, AR)
    assert got_d == pytest.approx(k_d, abs=1e-12)
    tau = 2.0 / AR  # lifting-line slope ratio a0/(pi AR) with a0 = 2 pi
    assert k_l == pytest.approx((1.0 + tau) / (1.0 + k_d * tau), abs=1e-12)


def test_wieselsberger_clamped_to_one(wies):
    # 1 - 1.32 x < 0 beyond x = 0.758: the raw formula exceeds 1 there; it is clamped.
    assert factors(wies, 0.9, AR) == (1.0, 1.0)


def test_none_model_is_identity():
    m = make_ground_effect("none", AR)
    for x in (-1.0, 0.0, 0.05, 0.3, 5.0):
        assert factors(m, x, AR) == (1.0, 1.0)


def test_unknown_name_lists_valid_names():
    with pytest.raises(ConfigError) as err:
        make_ground_effect("boschetti", AR)
    for n in MODEL_NAMES:
        assert n in str(err.value)


def test_every_model_code_has_its_own_branch_and_a_code_without_one_is_an_error(monkeypatch):
    import ast
    import inspect

    from flyfish_mj.physics import ground_effect as ge

    tree = ast.parse(inspect.getsource(ge.factors_at))
    branched = {n.comparators[0].value for n in ast.walk(tree) if isinstance(n, ast.Compare)
                and isinstance(n.left, ast.Name) and n.left.id == "code" and isinstance(n.ops[0], ast.Eq)}
    assert branched == set(ge.KERNEL_CODES) == set(ge._CODES.values())
    # each model its own factors (none the identity): no code falls through to another model
    kls = {name: factors(make_ground_effect(name, AR), 0.1, AR) for name in MODEL_NAMES}
    assert kls["none"] == (1.0, 1.0) and len(set(kls.values())) == len(MODEL_NAMES)
    # a name added without a branch is refused, not run as another model
    monkeypatch.setattr(ge, "MODEL_NAMES", MODEL_NAMES + ("new_model",))
    monkeypatch.setitem(ge._CODES, "new_model", len(MODEL_NAMES))
    with pytest.raises(NotImplementedError, match="no branch for"):
        make_ground_effect("new_model", AR)


def test_bad_parameters_rejected():
    with pytest.raises(ConfigError):
        make_ground_effect("phillips_hunsaker", -1.0)
    with pytest.raises(ConfigError):
        make_ground_effect("phillips_hunsaker", AR, blend_start=2.0, blend_end=1.0)


def _grid(lo, hi, n):
    return [lo + (hi - lo) * i / (n - 1) for i in range(n)]


@pytest.mark.parametrize("name", ["phillips_hunsaker", "wieselsberger"])
@pytest.mark.parametrize("ar", [2.0, 4.5, 9.0])
def test_monotone_in_height(name, ar):
    m = make_ground_effect(name, 4.5)
    prev_l, prev_d = factors(m, 0.0, ar)
    for x in _grid(0.0, 3.0, 3001):
        k_l, k_d = factors(m, x, ar)
        assert k_l <= prev_l + 1e-12, (x, k_l, prev_l)
        assert k_d >= prev_d - 1e-12, (x, k_d, prev_d)
        assert k_l >= 1.0 and k_d <= 1.0
        prev_l, prev_d = k_l, k_d


@pytest.mark.parametrize("name", ["phillips_hunsaker", "wieselsberger"])
def test_continuous_no_jumps(name):
    # Step in h/b of 1e-4: a jump would show as a difference far above slope * step.
    m = make_ground_effect(name, AR)
    dx = 1e-4
    xs = _grid(X_MIN, 2.5, 24500)
    prev = factors(m, xs[0], AR)
    for x in xs[1:]:
        cur = factors(m, x, AR)
        assert abs(cur[0] - prev[0]) < 30.0 * dx
        assert abs(cur[1] - prev[1]) < 30.0 * dx
        prev = cur


def test_blend_is_c1_at_both_ends(ph):
    # One-sided slopes agree at blend_start and blend_end (smoothstep has zero end slopes).
    h = 1e-6
    for x0 in (ph.blend_start, ph.blend_end):
        for i in (0, 1):
            left = (factors(ph, x0, AR)[i] - factors(ph, x0 - h, AR)[i]) / h
            right = (factors(ph, x0 + h, AR)[i] - factors(ph, x0, AR)[i]) / h
            assert left == pytest.approx(right, abs=1e-4)


def test_exactly_one_far_away(ph):
    assert factors(ph, ph.blend_end, AR) == (1.0, 1.0)
    assert factors(ph, 10.0, AR) == (1.0, 1.0)
    # ... and not yet 1 just inside the blend
    k_l, k_d = factors(ph, 0.5 * (ph.blend_start + ph.blend_end), AR)
    assert 1.0 < k_l < 1.01 and 0.97 < k_d < 1.0


def test_clamped_below_minimum_height(ph):
    at_min = factors(ph, X_MIN, AR)
    for x in (0.0, -0.3, 0.01):
        assert factors(ph, x, AR) == at_min
    assert all(math.isfinite(v) for v in at_min)
