"""Ground effect: multipliers on lift (k_L) and on induced drag (k_D) near the water surface.

docs/spec.md §4.2. `factors(model, h_over_b, aspect_ratio)` returns (k_L, k_D) for one wing half, with
x = h/b: h the height of that wing's aerodynamic centre above the local surface (m), b the
current tip-to-tip span (m). The caller multiplies the lift by k_L and only the *induced* part
of the drag by k_D, and handles the wet regime (h <= 0) itself; here x is simply clamped.

Models (see docs/physics_parts/ground_effect.md for equations and sources):
- "none":               (1, 1).
- "wieselsberger":      (default) k_D = 1 - (1 - 1.32 x)/(1.05 + 7.4 x), clamped <= 1 (Wieselsberger 1922,
                        as quoted in docs/spec.md §4.2); k_L from the lifting-line lift-curve slope with
                        its induced part scaled by k_D: k_L = (1 + tau)/(1 + k_D tau), tau = 2/AR.
- "phillips_hunsaker":  Phillips & Hunsaker 2013 (AIAA 2013-2917 / J. Aircraft 50(4))
                        closed-form correlations of numerical lifting-line solutions with image
                        vortices (small-angle form, taper correction included); coefficients as
                        transcribed in github.com/sammy183/UAVDEX performance.py, checked
                        against the four docs/spec.md §4.2 anchors (all within 0.001).
All models: x clamped to >= X_MIN; the deviation from 1 is faded to exactly 0 with a C1
smoothstep between h/b = blend_start and blend_end (default 1.0 -> 2.0).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import ConfigError
from ._kernel import kernel

X_MIN = 0.05  # h/b lower clamp (docs/spec.md §4.2): the correlations are not meant for contact
AR_MIN = 2.0  # aspect-ratio clamp, assumed: keeps the AR^-0.882 extrapolation bounded when the
AR_MAX = 20.0  # wings are nearly folded (robot AR ~1); 4.5 (open) is well inside.

MODEL_NAMES = ("none", "wieselsberger", "phillips_hunsaker")
_CODES = {name: code for code, name in enumerate(MODEL_NAMES)}  # a model's code is its index
# the codes factors_at (and ar_terms) have a branch for; a name whose code is not here is an error in
# make_ground_effect, never another model run in its place (tests/unit/test_ground_effect.py holds
# this tuple to the branches in the source). Adding a model: README, *Developing*.
KERNEL_CODES = (0, 1, 2)

# Wieselsberger induced-drag ratio constants (docs/spec.md §4.2)
W_A = 1.32
W_B = 1.05
W_C = 7.4
# Lift-curve slope ratio: a0/(pi e AR) with a0 = 2 pi /rad (thin aerofoil) and e = 1 -> 2/AR.
_TAU_NUM = 2.0


@dataclass(frozen=True, slots=True)
class GroundEffectModel:
    """Ground-effect model with its AR/taper-dependent constants precomputed."""

    name: str
    code: int  # 0 none, 1 wieselsberger, 2 phillips_hunsaker (int dispatch on the hot path)
    aspect_ratio_ref: float  # AR whose constants are cached (m^2/m^2)
    taper_ratio: float  # tip/root chord of the equivalent trapezoid (P&H delta corrections)
    blend_start: float  # h/b where the fade to 1 begins
    blend_end: float  # h/b beyond which the factors are exactly 1
    # P&H taper coefficients: delta_L = 1 - cl_t (AR^0.717 + 13.6), delta_D = 1 - cd_t (AR^0.417 - 1.27)
    cl_t: float
    cd_t: float
    # cached at aspect_ratio_ref
    ref_lift_coef: float  # P&H: delta_L * 288 / AR^0.882 ; Wieselsberger: tau = 2/AR
    ref_delta_d: float  # P&H delta_D (unused by Wieselsberger)
    inv_blend_width: float


def _ph_ar_terms(cl_t: float, cd_t: float, ar: float) -> tuple[float, float]:
    """Returns (delta_L * 288 / AR^0.882, delta_D) of Phillips & Hunsaker at aspect ratio ar."""
    delta_l = 1.0 - cl_t * (ar**0.717 + 13.6)
    delta_d = 1.0 - cd_t * (ar**0.417 - 1.27)
    return delta_l * 288.0 / ar**0.882, delta_d


def make_ground_effect(
    name: str,
    aspect_ratio_ref: float = 4.5,
    taper_ratio: float = 1.0,
    blend_start: float = 1.0,
    blend_end: float = 2.0,
) -> GroundEffectModel:
    """Returns a GroundEffectModel for `name` (one of MODEL_NAMES); raises ConfigError otherwise.

    aspect_ratio_ref: AR whose constants are cached (any AR can still be passed to `factors`).
    taper_ratio: equivalent taper ratio for the P&H delta corrections; 1.0 (rectangular) gives
    the docs/spec.md §4.2 anchor values.
    """
    if not isinstance(name, str) or name not in _CODES:
        raise ConfigError(
            f"unknown ground-effect model {name!r}; valid names: {', '.join(MODEL_NAMES)}"
        )
    if _CODES[name] not in KERNEL_CODES:
        raise NotImplementedError(
            f"ground-effect model {name!r} has code {_CODES[name]}, which factors_at has no branch for "
            f"(physics/ground_effect.py: add its branch and its code to KERNEL_CODES)")
    if not (aspect_ratio_ref > 0.0 and math.isfinite(aspect_ratio_ref)):
        raise ConfigError(f"ground-effect aspect_ratio_ref must be > 0, got {aspect_ratio_ref!r}")
    if not (0.0 < taper_ratio <= 1.0):
        raise ConfigError(f"ground-effect taper_ratio must be in (0, 1], got {taper_ratio!r}")
    if not (X_MIN < blend_start < blend_end and math.isfinite(blend_end)):
        raise ConfigError(
            f"ground-effect blend needs {X_MIN} < blend_start < blend_end, "
            f"got {blend_start!r}, {blend_end!r}"
        )
    cl_t = 2.25 * (taper_ratio**0.00273 - 0.997)
    cd_t = 0.157 * (taper_ratio**0.775 - 0.373)
    ar = min(max(aspect_ratio_ref, AR_MIN), AR_MAX)
    code = _CODES[name]
    if code == 1:
        ref_lift, ref_dd = _TAU_NUM / ar, 1.0
    else:  # phillips_hunsaker (none: unused)
        ref_lift, ref_dd = _ph_ar_terms(cl_t, cd_t, ar)
    return GroundEffectModel(
        name=name,
        code=code,
        aspect_ratio_ref=float(aspect_ratio_ref),
        taper_ratio=float(taper_ratio),
        blend_start=float(blend_start),
        blend_end=float(blend_end),
        cl_t=cl_t,
        cd_t=cd_t,
        ref_lift_coef=ref_lift,
        ref_delta_d=ref_dd,
        inv_blend_width=1.0 / (blend_end - blend_start),
    )


def ar_terms(model: GroundEffectModel, aspect_ratio: float) -> tuple[float, float]:
    """Returns the model's aspect-ratio terms (lift coefficient, delta_D) for factors_at.

    P&H: (delta_L 288 / AR^0.882, delta_D); Wieselsberger: (tau = 2/AR, 1). AR clamped to
    [AR_MIN, AR_MAX]. Callers whose AR changes slowly tabulate these once.
    """
    if aspect_ratio == model.aspect_ratio_ref:
        return model.ref_lift_coef, model.ref_delta_d
    ar = aspect_ratio if aspect_ratio > AR_MIN else AR_MIN
    if ar > AR_MAX:
        ar = AR_MAX
    if model.code == 1:
        return _TAU_NUM / ar, 1.0
    return _ph_ar_terms(model.cl_t, model.cd_t, ar)  # code 2 (none: unused)


def factors(model: GroundEffectModel, h_over_b: float, aspect_ratio: float) -> tuple[float, float]:
    """Returns (k_L, k_D): multipliers on lift and on induced drag at h/b and aspect ratio.

    h_over_b is clamped to >= X_MIN, aspect_ratio to [AR_MIN, AR_MAX] (not the hot path: the
    kernel calls factors_at with the aspect-ratio terms tabulated per degree of opening).
    """
    if model.code == 0:
        return 1.0, 1.0
    lift_coef, delta_d = ar_terms(model, aspect_ratio)
    return factors_at(model.code, h_over_b, lift_coef, delta_d, model.blend_start, model.blend_end,
                      model.inv_blend_width)


@kernel
def factors_at(code, h_over_b, lift_coef, delta_d, blend_start, blend_end, inv_blend_width):
    """Returns (k_L, k_D) at h/b of model `code` (0 none, 1 Wieselsberger, 2 Phillips-Hunsaker)
    with the aspect-ratio terms of ar_terms() already evaluated and the blend of the model."""
    if code == 0:
        return 1.0, 1.0
    x = h_over_b if h_over_b > X_MIN else X_MIN
    if x >= blend_end:
        return 1.0, 1.0
    if code == 2:
        lnx = math.log(x)
        k_l = 1.0 + lift_coef * math.exp(0.787 * lnx - 9.14 * math.exp(0.327 * lnx))
        k_d = (
            1.0
            - delta_d * math.exp(-4.74 * math.exp(0.814 * lnx))
            - x * x * math.exp(-3.88 * math.exp(0.758 * lnx))
        )
    elif code == 1:
        k_d = 1.0 - (1.0 - W_A * x) / (W_B + W_C * x)
        if k_d > 1.0:
            k_d = 1.0
        tau = lift_coef
        k_l = (1.0 + tau) / (1.0 + k_d * tau)
    else:  # no such model (make_ground_effect admits only KERNEL_CODES)
        return 1.0, 1.0
    if x > blend_start:
        s = (x - blend_start) * inv_blend_width
        w = 1.0 - s * s * (3.0 - 2.0 * s)  # C1 smoothstep: 1 at blend_start, 0 at blend_end
        k_l = 1.0 + (k_l - 1.0) * w
        k_d = 1.0 + (k_d - 1.0) * w
    return k_l, k_d
