"""Mission-v0's hops and reward: the hop counter against hand-made flights, the thresholds from
the robot's geometry, the scripted mission flying its hops for the README's score, and random
policies that cannot score without flying."""

import math
import re
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import flyfish_mj  # noqa: F401  (registers the envs)
from flyfish_mj import Params
from flyfish_mj.envs.base import command_to_action
from flyfish_mj.envs.mission import HopCounter, ScriptedMission, hop_thresholds, mission_reward

README = Path(__file__).resolve().parents[2] / "README.md"
DT = 0.004  # s: the control tick


def _fly(counter: HopCounter, flight, t0: float = 0.0):
    """Feeds (clearance, cg_height, wet) ticks; returns the ticks at which a hop completed."""
    done = []
    for k, (clear, h, wet) in enumerate(flight):
        if counter.tick(t0 + k * DT, clear, h, wet):
            done.append(k)
    return done


def _ballistic(h_peak: float, n_under: int = 5):
    """Ticks of a flight out of the water: under water, then a parabola of the CG peaking at h_peak
    (the lowest point 0.1 m below the CG), then under water again."""
    g = 9.81
    t_air = 2.0 * math.sqrt(2.0 * (h_peak - 0.1) / g)  # from clearance 0 up and back down
    under = [(-0.2, -0.1, 1.0)] * n_under
    air = []
    for k in range(1, int(t_air / DT)):
        t = k * DT
        cg = 0.1 + math.sqrt(2.0 * g * (h_peak - 0.1)) * t - 0.5 * g * t * t
        air.append((cg - 0.1, cg, 0.0))
    return under + air + [(-0.01, 0.09, 0.1)] + under


def test_the_hop_thresholds_come_from_the_robots_reach():
    h, t = hop_thresholds(Params())
    # the wing tips of the open wings: 0.2275 m out and 0.06 m ahead of the CG
    assert h == pytest.approx(math.hypot(0.2275, 0.0596), abs=2e-3)
    assert t == pytest.approx(math.sqrt(2.0 * h / 9.81))
    assert 0.2 < h < 0.25 and 0.2 < t < 0.23


def test_a_hop_is_a_flight_high_and_long_enough():
    h_min, t_min = hop_thresholds(Params())
    c = HopCounter(h_min, t_min)
    assert _fly(c, _ballistic(0.6)) and c.hops == 1 and c.heights[0] == pytest.approx(0.6, abs=0.01)
    assert c.air_times[0] == pytest.approx(2.0 * math.sqrt(2.0 * 0.5 / 9.81), abs=2 * DT)
    # too low: the CG under the robot's reach (its tail or a wing still near the water)
    c = HopCounter(h_min, t_min)
    assert not _fly(c, _ballistic(h_min - 0.01)) and c.hops == 0
    # the 4 ms "hop" of the old counter: out for one tick
    c = HopCounter(h_min, t_min)
    assert not _fly(c, [(-0.1, 0.0, 1.0), (0.01, 0.3, 0.0), (-0.01, 0.25, 0.2)]) and c.hops == 0
    # high enough but pulled down fast: shorter than the fall from h_min
    c = HopCounter(h_min, t_min)
    short = [(-0.1, 0.0, 1.0)] + [(0.2, 0.3, 0.0)] * int(0.8 * t_min / DT) + [(-0.01, 0.1, 0.1)]
    assert not _fly(c, short) and c.hops == 0
    # a flight counts only from the water: a bounce off the surface is not a second hop
    c = HopCounter(h_min, t_min)
    flight = _ballistic(0.6)
    skip = [(-0.005, 0.1, 0.2)] + flight[5:-5]  # touches (hull 20 % wet) and is out again
    assert len(_fly(c, flight[:-5] + skip)) == 1 and c.hops == 1
    c2 = HopCounter(h_min, t_min)
    assert len(_fly(c2, flight + flight)) == 2  # back under water in between: two hops


def test_the_reward_is_distance_per_energy_times_the_hops_flown():
    assert mission_reward(50.0, 1250.0, 2, 2) == pytest.approx(40.0)
    assert mission_reward(50.0, 1250.0, 1, 2) == pytest.approx(20.0)
    assert mission_reward(50.0, 1250.0, 0, 2) == 0.0
    assert mission_reward(5.0, 0.0, 2, 2) == pytest.approx(5000.0)  # the 1 J floor


def _readme_score():
    text = README.read_text()
    m = re.search(r"ScriptedMission`[^|]*?: 2 hops \(CG ([\d.]+) and ([\d.]+) m above the water[^)]*\), "
                  r"([\d.]+) m on ([\d.]+) kJ: ([\d.]+) m/kJ", text)
    assert m, "the README's Mission row gives the scripted mission's score"
    return [float(v) for v in m.groups()]


def test_the_scripted_mission_flies_its_hops_and_scores_what_the_readme_says():
    env = gym.make("flyfish_mj/Mission-v0", full_state=True, hops=2)
    obs, _ = env.reset(seed=0)
    policy = ScriptedMission()
    rewards = []
    while True:
        obs, r, term, trunc, info = env.step(policy(obs))
        rewards.append(r)
        if term or trunc:
            break
    env.close()
    assert term and not trunc and info["hops"] == 2 and not info["diverged"] and "limit" not in info
    assert all(r == 0.0 for r in rewards[:-1])  # paid at the end only
    assert rewards[-1] == pytest.approx(1000.0 * info["distance_m"] / info["energy_j"])
    # both hops flown to the end: the episode ends after the second one's re-entry
    # (0.91 and 1.07 m since issue 18: the fluid's dT/dk draws the folded wings a little open under
    # water and the robot leaves it slower; 1.05 and 1.17 m before)
    assert len(info["hop_heights_m"]) == 2 and min(info["hop_heights_m"]) > 0.5
    assert min(info["hop_air_times_s"]) > 0.8
    assert 0.5 * 300.0 * info["t"] < info["energy_j"] < 300.0 * info["t"]  # throttle x 300 W, motor off in the air
    h1, h2, dist, kj, score = _readme_score()
    assert [round(v, 2) for v in info["hop_heights_m"]] == [h1, h2]
    assert round(info["distance_m"], 2) == dist and round(info["energy_j"] / 1000.0, 3) == kj
    assert round(rewards[-1], 2) == score


def _random_episodes(seeds, max_s=20.0):
    """Returns per seed (reward, the CG's highest height above the water at any tick)."""
    env = gym.make("flyfish_mj/Mission-v0", full_state=True, max_episode_s=max_s)
    lay = {name: sl for name, sl, _ in env.unwrapped.layout}
    out = []
    for seed in seeds:
        env.action_space.seed(seed)
        obs, _ = env.reset(seed=seed)
        top, ret = float(obs[lay["cg"]][2]), 0.0
        while True:
            obs, r, term, trunc, info = env.step(env.action_space.sample())
            top, ret = max(top, float(obs[lay["cg"]][2])), ret + r
            if term or trunc:
                break
        assert not info["diverged"], info.get("message")
        out.append((ret, top, info["hops"]))
    env.close()
    return out


def test_random_actions_score_only_by_flying():
    for ret, top, hops in _random_episodes(range(3), max_s=6.0):
        assert (ret > 0.0) == (hops > 0)
        if ret > 0.0:
            assert top >= 0.2


def test_twenty_random_episodes_score_only_by_flying_as_the_readme_says():
    # no episode with a positive reward keeps the CG below 0.2 m at every tick
    runs = _random_episodes(range(20))
    for ret, top, hops in runs:
        if ret > 0.0:
            assert top >= 0.2 and hops > 0
    scoring = [(ret, top) for ret, top, _ in runs if ret > 0.0]
    assert scoring  # (random actions do fly sometimes: the check bites)
    m = re.search(r"over seeds 0–19, (\d+) episodes score \(([\d.]+) m/kJ on average over the 20\), each with\s+"
                  r"its CG at least ([\d.]+) m up", README.read_text())
    assert m, "the README says what random actions score in Mission"
    count, mean, low = int(m.group(1)), float(m.group(2)), float(m.group(3))
    assert len(scoring) == count
    assert round(float(np.mean([ret for ret, _, _ in runs])), 1) == mean
    assert math.floor(100.0 * min(top for _, top in scoring)) / 100.0 == low


def test_a_mission_that_never_leaves_the_water_scores_nothing():
    env = gym.make("flyfish_mj/Mission-v0", max_episode_s=3.0)
    env.reset(seed=0)
    while True:  # half throttle, nose slightly down: swims on under the surface
        _, r, term, trunc, info = env.step(command_to_action(0.0, -3.0, 0.5))
        if term or trunc:
            break
    assert r == 0.0 and info["hops"] == 0 and info["energy_j"] == pytest.approx(0.5 * 300.0 * info["t"], rel=1e-6)
    env.close()
