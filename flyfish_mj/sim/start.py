"""What the scenarios' start states share (sim/tasks: each task builds its own): the pitch
quaternion, the wings, the sea under a point and the wave phase a glide starts on, the
mission's neutral ballast."""

from __future__ import annotations

import math

import mujoco

from ..params import Params
from ..physics import layout as L
from ..physics import waves as wv
from ..physics.hull import make_hull_strips
from .model import Indices


def quat_pitch(theta: float) -> tuple[float, float, float, float]:
    """Returns the MuJoCo (w, x, y, z) quaternion of a nose-up pitch by theta (rad)."""
    # nose-up is a rotation about -y (body y is left)
    return (math.cos(0.5 * theta), 0.0, -math.sin(0.5 * theta), 0.0)


def set_wings(model: mujoco.MjModel, data: mujoco.MjData, ix: Indices, angle: float) -> None:
    """Sets both wings to an opening angle in rad (their drawn rays follow: model.place_rays)."""
    for side in (0, 1):
        data.qpos[ix.wing_qpos[side]] = angle


def surface_at(C, x: float, y: float, t: float = 0.0) -> float | None:
    """Returns the wave elevation (m) above the still level at world (x, y), time t, of the run's
    constants C; None in still water (no wave table)."""
    n = int(C[L.C_WAVE_N]) if C is not None else 0
    if n == 0:
        return None
    return wv.elevation(C, int(C[L.C_WAVE_OFF]), n, x, y, t)


PHASE_SEARCH_POINTS = 2000  # grid over one longest wavelength ahead


def wave_phase_point(C, phase: str) -> tuple[float, str]:
    """Returns (x m, description) of the point ahead of x = 0 on the line y = 0 where the surface
    at t = 0 is at `phase` within one wavelength of the sea's longest component: the crest (the
    highest surface), the trough (the lowest), up-slope (the steepest rise ahead, d eta/dx max) or
    down-slope (the steepest fall, d eta/dx min). For one regular wave these are its crest, trough
    and mean-level crossings."""
    off, n = int(C[L.C_WAVE_OFF]), int(C[L.C_WAVE_N])
    k_min = min(C[off + wv.WH_COLS + i * wv.WV_COLS + wv.WV_K] for i in range(n))
    length = 2.0 * math.pi / k_min
    x = [length * i / PHASE_SEARCH_POINTS for i in range(PHASE_SEARCH_POINTS)]
    val = []
    for xi in x:
        eta, sx, _, _ = wv.surface(C, off, n, xi, 0.0, 0.0)
        val.append(eta if phase in ("crest", "trough") else sx)
    sign = 1.0 if phase in ("crest", "up-slope") else -1.0
    i = max(range(len(x)), key=lambda j: sign * val[j])
    # refine: the vertex of the parabola through the best grid point and its neighbours
    h = x[1] - x[0]
    f0, f1, f2 = (sign * val[(i - 1) % len(x)], sign * val[i], sign * val[(i + 1) % len(x)])
    den = f0 - 2.0 * f1 + f2
    xi = x[i] + (0.5 * h * (f0 - f2) / den if den < 0.0 else 0.0)
    eta, sx, _, _ = wv.surface(C, off, n, xi, 0.0, 0.0)
    return xi, f" from the wave's {phase} at x = {xi:.3f} m (surface {eta:+.3f} m, slope {sx:+.3f})"


def neutral_ballast_ml(params: Params) -> float:
    """Returns the ballast water (mL) that makes the robot (dry mass robot.mass) neutrally buoyant
    fully submerged."""
    v_hull = make_hull_strips().hull_volume
    rho = params.environment.water_density
    return max(0.0, (rho * v_hull - params.robot.mass) / rho * 1e6)
