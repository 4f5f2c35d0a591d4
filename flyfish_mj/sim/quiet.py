"""The batch engine's quiet ticks, compiled: many control ticks of many worlds in one native call.

A glide's tick is one or two RK4 steps of physics (15-30 us a world) but the engine's tick in
numpy (sim/engine.py: the actuators, the entry watch's step choice, what every run follows, the
task's metrics, the divergence check, the trajectory's samples) costs 0.2-0.6 ms a tick whatever
the batch's size, and made a run alone 4-5x the per-run loop it replaced. Most ticks of a run
change nothing but numbers: no event, no phase, no crossing to interpolate. `quiet` runs those
ticks here (the glide's, the escape's, the float's and the mission's: engine.QUIET_CODES), compiled with the physics (the stepper's `tick`, called in-process with the GIL
released), and hands back to the engine's numpy code only a world whose tick needs it:

    before the tick  a world whose task's schedule acts now (the glide's fold at the apex or at
                     fold_time, its end once it is back on the water; the mission's phase
                     changes, wings, motor cut) or that ends: code 1
    after the tick   a world with a MuJoCo reset, an exit, apex, glide end or touchdown
                     crossing, a water entry's contact or window end, the re-entry phase's end,
                     a divergence suspect, a full trajectory buffer, a progress report due, or
                     an air/water step choice too close to call in the last bit: code 2

Code 1 stops before any world's tick (the engine runs the schedule of the worlds marked in
`rare` and comes back with stage 1: tick the live worlds now); code 2 stops after the tick's
physics, every other world's tick completed here (the engine completes the marked ones with its
own numpy code, Worlds._post). Each world's arithmetic is the numpy code's, element by element
(the same IEEE operations in the same order; clip, maximum and where as numpy evaluates them;
libm's expm1 and asin through math and its pow by a bound name, as engine.libm calls them), so a world's floats do not depend on which path took
its tick (tests/scenario/test_engine.py compares the two). A world's hypot in a sea (numba's is
libm's, CPython's math.hypot is its own) only decides a comparison; a margin of 1e-12 m either
side leaves it here, closer the tick is the engine's.

This module is compiled as part of the stepper (sim/native.py appends its source to the
stepper's generated module: `tick` is the stepper's), never imported by itself.
"""
import math

import numba
import numpy as np
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

from flyfish_mj.physics import layout as L

Q_WET = L.O_WET
Q_WING_WET = L.O_WING_WET
Q_CLEAR = L.O_CLEAR
Q_CLEAR_HULL = L.O_CLEAR_HULL
Q_ACTIVE = L.O_ACTIVE
Q_ALPHA = L.O_ALPHA
Q_AIRSPEED = L.O_AIRSPEED
DEG = 180.0 / math.pi  # numpy's degrees: x * (180 / pi)
POW_SYMBOL = "flyfish_mj_pow"  # libm's pow, bound by sim/native.py (LLVM would make pow(x, 2.0) x * x: 0.08 % differ)


@intrinsic
def _pow(typingctx, x, y):
    """libm's pow(x, y), what Python's x ** y calls, by a name LLVM does not know (so not rewritten)."""
    def codegen(context, builder, signature, args):
        import llvmlite.ir as ir

        d = ir.DoubleType()
        fn = cgutils.get_or_insert_function(builder.module, ir.FunctionType(d, [d, d]), POW_SYMBOL)
        return builder.call(fn, args)

    return types.float64(types.float64, types.float64), codegen


@numba.njit(cache=True, nogil=True)
def _maximum(a, b):
    """numpy.maximum's float (NaN wins)."""
    if math.isnan(a) or math.isnan(b):
        return a + b
    return a if a >= b else b


@numba.njit(cache=True, nogil=True)
def _minimum(a, b):
    """numpy.minimum's float (NaN wins)."""
    if math.isnan(a) or math.isnan(b):
        return a + b
    return a if a <= b else b


@numba.njit(cache=True, nogil=True)
def _clip(x, lo, hi):
    """numpy.clip's float (NaN kept, then max, then min, as its macro)."""
    if not math.isnan(x):
        x = x if x > lo else lo
    if not math.isnan(x):
        x = x if x < hi else hi
    return x


@numba.njit(cache=True, nogil=True)
def _actuate(k, period, wa0, wa1, pa0, pa1, prop, ctrl, a_full, a_rate, a_inv_full, a_band, a_slope, a_stiff,
             a_scale, a_rad, a_max, a_volume, a_friction, a_pressure, a_moving, a_target, a_pelvic, a_pelvic_lr,
             a_split, a_throttle):
    """engine.Actuators.apply for world k: the syringes stepped by one control period, the controls written."""
    full = a_full[k]
    for side in range(2):
        if not (a_volume[k, side] != a_target[k, side] or a_moving[k, side]):
            continue
        tt = _clip(a_target[k, side], 0.0, full)
        v0 = a_volume[k, side]
        dv = tt - v0
        lim = a_rate[k] * period[k]
        if dv > lim:
            dv = lim
        elif dv < -lim:
            dv = -lim
        v = v0 + dv
        if v > full:
            v = full
        elif v < 0.0:
            v = 0.0
        u = v * a_inv_full[k]
        h = a_band[k] * u * (1.0 - u)
        f = a_friction[k, side] + a_slope[k] * dv
        if f > h:
            f = h
        elif f < -h:
            f = -h
        c = a_stiff[k]
        if c > 1e-9:
            p = a_scale[k] * math.expm1(c * u) + f
        else:
            p = a_scale[k] * u + f
        if not p > 0.0:
            p = 0.0
        moved = (v != v0) or (f != a_friction[k, side])
        a_volume[k, side] = v
        a_friction[k, side] = f
        a_pressure[k, side] = p
        a_moving[k, side] = moved
        a = a_rad[k] * p
        if a < 0.0:
            a = 0.0
        elif a > a_max[k]:
            a = a_max[k]
        ctrl[k, wa0 if side == 0 else wa1] = a
    if a_split[k]:
        ctrl[k, pa0] = a_pelvic_lr[k, 0]
        ctrl[k, pa1] = a_pelvic_lr[k, 1]
    else:
        ctrl[k, pa0] = a_pelvic[k]
        ctrl[k, pa1] = a_pelvic[k]
    ctrl[k, prop] = a_throttle[k]


@numba.njit(cache=True, nogil=True)
def _soon(k, out, linvel, period, waves, wave_rate, wave_slope, margin):
    """Returns world k's next step choice (1: near the water, 0: air) as Worlds._read makes it,
    or -1 where a sea's hypot (libm's here, CPython's there) could tip the comparison."""
    o = out[k]
    wings_dry = o[Q_WING_WET] <= 0.0 and o[Q_WING_WET + 1] <= 0.0
    if o[Q_WET] > 0.0 or not wings_dry or o[Q_ACTIVE] > 0.0:
        return 1
    lz = linvel[k, 2]
    sink = -lz * period[k] if lz < 0.0 else 0.0
    if waves[k]:
        sink += (wave_rate[k] + wave_slope[k] * math.hypot(linvel[k, 0], linvel[k, 1])) * period[k]
        gap = o[Q_CLEAR] - (sink + margin)
        if abs(gap) <= 1e-12:
            return -1
    return 1 if o[Q_CLEAR] <= sink + margin else 0


@numba.njit(cache=True, nogil=True)
def _suspect(k, qpos, qvel, warn, div_cols, energy, e_lim, power, t):
    """Engine._suspect for world k."""
    for i in range(qpos.shape[1]):
        if not math.isfinite(qpos[k, i]):
            return True
    m = 0.0
    for i in range(qvel.shape[1]):
        x = qvel[k, i]
        if not math.isfinite(x):
            return True
        ax = abs(x)
        if ax > m:
            m = ax
    for j in range(div_cols.size):
        if warn[k, div_cols[j]] != 0:
            return True
    e = energy[k, 0] + energy[k, 1]
    if not (abs(e) <= e_lim[k] + power[k] * t[k]):
        return True
    return not (m <= 1e3)


@numba.njit(cache=True, nogil=True)
def _mission_before(k, mc, mcodes, t, phase, phase_t0, xmat, xpos, qvel, root_dof, speed, accel, wet, wings_dry,
                    apex_now, a_folded, a_pelvic, a_throttle, g_fold_at_apex, g_fold_time, x_depth, x_hold_z,
                    x_climb_at, x_climb_target, x_throttle, x_hops_done, x_hops):
    """tasks/mission.py's before_tick and ends for world k: True where the schedule acts or the
    mission ends (the engine's numpy runs it), else its quiet commands written (the pelvic fins'
    pitch PD, the motor back on in the dive). mc: PITCH_V_REF, PITCH_SCHEDULE_MAX, PITCH_KP,
    PITCH_KD, PELVIC_LIMIT, SETTLED_ACCEL, DIVE_PITCH; mcodes: the phase codes accelerate, wait,
    climb, dive and the six of a hop in the air (mission.AIR)."""
    ph = phase[k]
    tk = t[k]
    dtp = tk - phase_t0[k]
    air = False
    for j in range(4, mcodes.size):
        if ph == mcodes[j]:
            air = True
    if ph == mcodes[3] and x_hops_done[k] >= x_hops[k] and tk - phase_t0[k] > 1.0:
        return True  # the end
    z = xpos[k, 2]
    target = 0.0
    if ph == mcodes[0]:
        if dtp > 0.5 and (accel[k] < mc[5] or dtp > 6.0):
            return True
        target = _maximum(-0.2, _minimum(0.2, 0.5 * (-x_depth[k] - z)))
    elif ph == mcodes[1]:
        if tk >= x_climb_at[k] - 1e-9:
            return True
        target = _maximum(-0.2, _minimum(0.2, 0.5 * (x_hold_z[k] - z)))
    elif ph == mcodes[2]:
        if (wings_dry[k] and a_folded[k]) or wet[k] <= 0.0:
            return True
        target = x_climb_target[k]
    elif air:
        if not a_folded[k] and ((apex_now[k] and g_fold_at_apex[k]) or (g_fold_time[k] >= 0.0 and tk >= g_fold_time[k])):
            return True
        if wet[k] > 0.05:
            return True
    elif ph == mcodes[3]:
        if dtp > 1.2 and x_hops_done[k] < x_hops[k]:
            return True
        target = mc[6]
    if air:
        a_pelvic[k] = 0.0
    else:  # mission.pitch_commands
        theta = math.asin(_clip(xmat[k, 6], -1.0, 1.0))
        nose_up = -qvel[k, root_dof + 4]
        q = mc[0] / _maximum(speed[k], 1.0)
        sched = _minimum(mc[1], _pow(q, 2.0))
        u = sched * (mc[2] * (target - theta) - mc[3] * nose_up)
        a_pelvic[k] = _maximum(-mc[4], _minimum(mc[4], u))
    if ph == mcodes[3] and dtp > 0.4:
        a_throttle[k] = x_throttle[k]
    return False



@numba.njit(cache=True, nogil=True)
def quiet(code, budget, schedule, has_progress, integ, prop, nq, nv, nu, ns, root, root_dof, q0, w0, w1, wa0, wa1,
          pa0, pa1, reentry_code, bad0, bad1, bad2, refine_s, window_s, margin, div_every,
          stage, why, ran, p_nstep, p_refine, p_wet0,
          mp_water, mp_air, mp_entry, dp, n_water, n_air, n_entry,
          ctrl, fresh, seen_t, seen_dt, seen_q, seen_v, seen_u, watch, peaks,
          t, qpos, qvel, acc, com, linvel, xpos, xmat, out, sens, warn, energy,
          active, started, finished, ok, t_end, period, ticks, steps, water_steps, entry_steps, resets, every, e_lim,
          power, div_cols, t_prev, speed, accel, wet, wings_dry, apex_now, wet_soon, phase, waves, wave_rate,
          wave_slope, hw_armed, hw_has_prev, hw_prev, hw_t0, hw_closing, traj, traj_phase, traj_n,
          a_full, a_rate, a_inv_full, a_band, a_slope, a_stiff, a_scale, a_rad, a_max, a_volume, a_friction,
          a_pressure, a_moving, a_target, a_folded, a_pelvic, a_pelvic_lr, a_split, a_throttle,
          g_fold_at_apex, g_fold_time, g_end_after, m_has, m_t, m_cg, m_vel, m_clear, m_hull, m_z0, m_apex,
          m_glide_end_t, m_touchdown_t, m_cleared, m_max_aoa, m_rising, phase_t0, x_depth, x_hold_z, x_climb_at,
          x_climb_target, x_throttle, x_hops_done, x_hops, x_exit_speed, x_later_z0, x_later_rising, mc, mcodes):
    """Runs quiet ticks of a batch (the module docstring), world after world (each its own run:
    a world's ticks in a row keep its MjData in the cache), each until it needs the engine or
    has run budget[k] ticks; why[k] says where world k stopped: 0 the budget (after a tick), 1 before a
    tick (not live, or its schedule acts: the engine runs it), 2 after a tick whose rest is the
    engine's (Worlds._post; p_nstep, p_refine, p_wet0 hold what it needs), -1 not started or
    finished; ran[k] the ticks it ran. schedule: the task's schedule runs (False: the caller
    commands the worlds between calls, as the environments do). code: the task's per-tick work (0: none, the float; 1: the glide's; 2: the
    escape's, the glide's with its end at the glide end; 3: the mission's). stage[k] 1: world k
    starts at its tick (the engine has run its schedule); reset to 0. The run_to_end loop's
    order throughout. Returns the ticks run."""
    n = t.size
    one = np.zeros(1, np.int64)
    mp = np.zeros(n, np.int64)
    soon = np.zeros(n, np.int64)
    total = 0
    for k in range(n):
        why[k] = -1
        watch[k] = False
        if finished[k] or not started[k]:
            continue
        st = stage[k]
        stage[k] = 0
        done = 0
        while True:
            ran[k] = done
            if done >= budget[k]:
                why[k] = 0
                break
            if st == 0:
                if not (active[k] and t[k] < t_end[k] and ok[k]):
                    why[k] = 1
                    break
                pre = False
                if not schedule:
                    pass  # the caller commands the worlds (the environments): no schedule
                elif code == 3:
                    if _mission_before(k, mc, mcodes, t, phase, phase_t0, xmat, xpos, qvel, root_dof, speed, accel,
                                       wet, wings_dry, apex_now, a_folded, a_pelvic, a_throttle, g_fold_at_apex,
                                       g_fold_time, x_depth, x_hold_z, x_climb_at, x_climb_target, x_throttle,
                                       x_hops_done, x_hops):
                        pre = True
                elif code >= 1:  # the glide's schedule (tasks/glide.py: before_tick, ends)
                    if not a_folded[k] and ((apex_now[k] and g_fold_at_apex[k])
                                            or (g_fold_time[k] >= 0.0 and t[k] >= g_fold_time[k])):
                        pre = True
                    ea = g_end_after[k]
                    if math.isnan(ea):
                        if not math.isnan(m_glide_end_t[k]) and not math.isnan(m_touchdown_t[k]):
                            pre = True
                    elif t[k] >= ea - 1e-9:
                        pre = True
                    if code == 2 and not math.isnan(m_glide_end_t[k]):
                        pre = True
                if pre:
                    why[k] = 1
                    break
            st = 0
            # -- the tick (Worlds._physics)
            _actuate(k, period, wa0, wa1, pa0, pa1, prop, ctrl, a_full, a_rate, a_inv_full, a_band, a_slope, a_stiff,
                     a_scale, a_rad, a_max, a_volume, a_friction, a_pressure, a_moving, a_target, a_pelvic,
                     a_pelvic_lr, a_split, a_throttle)
            ws = wet_soon[k]
            p_wet0[k] = ws
            entering = not math.isnan(hw_t0[k])
            wt = entering or (hw_closing[k] and ws)
            rf = wt and (not entering or t[k] < hw_t0[k] + refine_s)
            watch[k] = wt
            p_refine[k] = rf
            if rf:
                p_nstep[k] = n_entry[k]
                mp[k] = mp_entry[k]
            elif ws:
                p_nstep[k] = n_water[k]
                mp[k] = mp_water[k]
            else:
                p_nstep[k] = n_air[k]
                mp[k] = mp_air[k]
            one[0] = k
            tick(one, mp, dp, p_nstep, integ, prop, nq, nv, nu, ns, root, root_dof, ctrl, fresh, seen_t, seen_dt,
                 seen_q, seen_v, seen_u, watch, peaks, t, qpos, qvel, acc, com, linvel, xpos, xmat, out, sens, warn,
                 energy)
            watch[k] = False
            done += 1
            total += 1
            ran[k] = done
            # -- what needs the engine after it (Worlds._post's rare branches)
            r = False
            counts = np.int64(warn[k, bad0]) + np.int64(warn[k, bad1]) + np.int64(warn[k, bad2])
            tk = ticks[k] + 1
            o = out[k]
            clear = o[Q_CLEAR]
            if counts != resets[k]:
                r = True
            elif has_progress and tk % 50 == 0:
                r = True
            elif tk % every[k] == 0 and traj_n[k] >= traj.shape[1]:
                r = True
            elif phase[k] == reentry_code and o[Q_WET] >= 1.0:
                r = True
            elif hw_armed[k] and hw_has_prev[k] and clear <= 0.0 and 0.0 < hw_prev[k, 1]:
                r = True  # an entry's contact
            elif not math.isnan(hw_t0[k]) and not (t[k] < hw_t0[k] + window_s):
                r = True  # an entry's window over
            elif code >= 1 and not m_has[k]:
                pass  # the first tick: nothing to compare with yet (FlightMetrics.update's `first`)
            elif code == 3 and math.isnan(x_exit_speed[k]):
                r = m_hull[k] <= 0.0 and 0.0 < o[Q_CLEAR_HULL]  # the exit (FlightMetrics.exit_crossings)
            elif code == 3 and not math.isnan(m_touchdown_t[k]):  # a later hop (LaterHops.tick)
                vz = linvel[k, 2]
                z0 = x_later_z0[k]
                if m_hull[k] <= 0.0 and 0.0 < o[Q_CLEAR_HULL]:
                    r = True
                elif not math.isnan(z0):
                    if x_later_rising[k] and vz < 0.0 and 0.0 <= m_vel[k, 2]:
                        r = True
                    elif not x_later_rising[k] and com[k, 2] <= z0 and z0 < m_cg[k, 2]:
                        r = True
            elif code >= 1:  # the glide, or the mission's first hop from its exit (FlightMetrics.update)
                vz = linvel[k, 2]
                pvz = m_vel[k, 2]
                if m_rising[k] and vz < 0.0 and 0.0 <= pvz:
                    r = True  # the apex
                elif (math.isnan(m_glide_end_t[k]) and not m_rising[k] and com[k, 2] - m_z0[k] <= 0.0
                      and 0.0 < m_cg[k, 2] - m_z0[k]):
                    r = True  # the glide end
                elif m_cleared[k] and math.isnan(m_touchdown_t[k]) and clear <= 0.0 and 0.0 < m_clear[k]:
                    r = True  # the touchdown
            if not r:
                s = _soon(k, out, linvel, period, waves, wave_rate, wave_slope, margin)
                if s < 0:
                    r = True
                else:
                    soon[k] = s
                    if (tk % div_every == 0 or s == 1) and _suspect(k, qpos, qvel, warn, div_cols, energy, e_lim,
                                                                    power, t):
                        r = True
            if r:
                why[k] = 2
                break
            # -- the tick completed (Worlds._post, _read, the task's after_tick, _entries)
            ns_k = p_nstep[k]
            steps[k] += ns_k
            if p_refine[k]:
                entry_steps[k] += ns_k
            elif p_wet0[k]:
                water_steps[k] += ns_k
            ticks[k] += 1
            t_prev[k] = t[k]
            r0 = root_dof
            vx = qvel[k, r0]
            vy = qvel[k, r0 + 1]
            vz = qvel[k, r0 + 2]
            sp = math.sqrt(vx * vx + vy * vy + vz * vz)
            speed[k] = sp
            accel[k] = (acc[k, 0] * vx + acc[k, 1] * vy + acc[k, 2] * vz) / sp if sp > 1e-9 else 0.0
            o = out[k]
            wet[k] = o[Q_WET]
            wings_dry[k] = o[Q_WING_WET] <= 0.0 and o[Q_WING_WET + 1] <= 0.0
            apex_now[k] = False
            if ticks[k] % every[k] == 0:
                at = traj_n[k]
                row = traj[k, at]
                row[0] = t[k]
                for i in range(3):
                    row[1 + i] = com[k, i]
                for i in range(4):
                    row[4 + i] = qpos[k, q0 + 3 + i]
                for i in range(3):
                    row[8 + i] = qvel[k, r0 + i]
                row[11] = o[Q_ALPHA]
                row[12] = qpos[k, w0]
                row[13] = qpos[k, w1]
                row[14] = o[Q_WET]
                traj_phase[k, at] = phase[k]
                traj_n[k] = at + 1
            clear = o[Q_CLEAR]
            if code >= 1:  # FlightMetrics.update's quiet part (a mission's first hop only), prev.keep
                flying = code != 3 or (not math.isnan(x_exit_speed[k]) and math.isnan(m_touchdown_t[k]))
                if flying and not m_has[k]:  # the first tick: `cleared` from its clearance (a glide's: False)
                    m_cleared[k] = clear > 0.0 and code == 3
                if flying and o[Q_AIRSPEED] > 0.5 and math.isnan(m_glide_end_t[k]):
                    deg = o[Q_ALPHA] * DEG
                    if deg > m_max_aoa[k]:
                        m_max_aoa[k] = deg
                if flying and m_has[k]:
                    dz = com[k, 2] - m_z0[k]
                    if dz > m_apex[k]:
                        m_apex[k] = dz
                    if clear > 0.0:
                        m_cleared[k] = True
                m_has[k] = True
                m_t[k] = t[k]
                for i in range(3):
                    m_cg[k, i] = com[k, i]
                    m_vel[k, i] = linvel[k, i]
                m_clear[k] = clear
                m_hull[k] = o[Q_CLEAR_HULL]
            # the entry watch (Worlds._entries' quiet part)
            if clear > 0.0 and math.isnan(hw_t0[k]):
                hw_armed[k] = True
            hw_closing[k] = hw_armed[k] and hw_has_prev[k] and clear < hw_prev[k, 1]
            lx = linvel[k, 0]
            ly = linvel[k, 1]
            lz = linvel[k, 2]
            hw_prev[k, 0] = t[k]
            hw_prev[k, 1] = clear
            hw_prev[k, 2] = math.sqrt(lx * lx + ly * ly + lz * lz)
            hw_has_prev[k] = True
            wet_soon[k] = soon[k] == 1
    return total
