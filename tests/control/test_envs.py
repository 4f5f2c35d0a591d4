"""The Gymnasium environments: gymnasium's own checker, seeded determinism, random policies that
stay in the documented spaces, divergence reported, bad actions refused, the vector API,
observers (MCAP), and the same physics as simulate()."""

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import flyfish_mj  # noqa: F401  (registers the envs)
from flyfish_mj import Params, simulate
from flyfish_mj.envs import ENV_IDS
from flyfish_mj.envs.base import command_to_action

IDS = sorted(ENV_IDS)
SHORT = {"flyfish_mj/Mission-v0": {"max_episode_s": 4.0}}  # keeps the mission's tests short


@pytest.mark.parametrize("env_id", IDS)
def test_check_env_passes_without_a_warning(env_id):
    env = gym.make(env_id, render_mode="rgb_array", render_width=32, render_height=32)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)
    frame = env.unwrapped.render()
    assert frame.shape == (32, 32, 3) and frame.dtype == np.uint8 and frame.std() > 0
    env.close()


def _rollout(env_id, seed, steps=10_000, **kw):
    env = gym.make(env_id, **{**SHORT.get(env_id, {}), **kw})
    env.action_space.seed(seed)
    obs, info = env.reset(seed=seed)
    out = [obs]
    rewards = []
    for _ in range(steps):
        obs, r, term, trunc, info = env.step(env.action_space.sample())
        out.append(obs)
        rewards.append(r)
        if term or trunc:
            break
    env.close()
    return np.array(out), np.array(rewards), info


@pytest.mark.parametrize("env_id", IDS)
def test_a_seeded_rollout_repeats_exactly(env_id):
    o1, r1, i1 = _rollout(env_id, 7, full_state=True)
    o2, r2, i2 = _rollout(env_id, 7, full_state=True)
    assert np.array_equal(o1, o2) and np.array_equal(r1, r2)
    o3, _, _ = _rollout(env_id, 8, full_state=True)
    assert not np.array_equal(o1[:len(o3)], o3[:len(o1)])  # another seed, another episode


@pytest.mark.parametrize("env_id", IDS)
def test_random_policy_stays_in_the_spaces(env_id):
    env = gym.make(env_id, full_state=True, **SHORT.get(env_id, {}))
    env.action_space.seed(0)
    for episode in range(2):
        obs, info = env.reset(seed=episode)
        assert obs in env.observation_space
        while True:
            obs, r, term, trunc, info = env.step(env.action_space.sample())
            assert obs in env.observation_space and math.isfinite(r)
            assert info["diverged"] is False, info.get("message")
            if term or trunc:
                break
        assert info["status"] == "ok" and "metrics" in info
    env.close()


def test_returns_are_the_metrics():
    env = gym.make("flyfish_mj/Glide-v0", exit_angle_deg=35.0, exit_speed=10.0)
    env.reset(seed=0)
    total = 0.0
    while True:
        _, r, term, trunc, info = env.step(command_to_action(90.0, 0.0))
        total += r
        if term or trunc:
            break
    assert term and not trunc
    # holding 90 deg wings with level fins is the open-loop paper glide: the same run as simulate()
    ref = simulate(Params().replace(**{"scenario.discharge_angle": 35.0, "scenario.speed": 10.0}))
    assert total == pytest.approx(info["metrics"]["glide_distance_m"], abs=1e-9)
    assert info["metrics"]["glide_distance_m"] == ref.metrics["glide_distance_m"]
    env.close()

    env = gym.make("flyfish_mj/Escape-v0", exit_angle_deg=15.0, exit_speed=10.0)
    _, info = env.reset(seed=0)
    h = info["apex_height_m"]
    assert info["ballistic_distance_m"] > 0 and h > 0.3
    total = 0.0
    while True:
        _, r, term, trunc, info = env.step(command_to_action(0.0, 0.0))
        total += r
        if term or trunc:
            break
    # folding at the first tick after the apex is E3's fold_at_apex
    ref = simulate(Params().replace(**{"scenario.discharge_angle": 15.0, "scenario.fold_at_apex": True}))
    assert -total == pytest.approx(ref.metrics["post_apex_distance_m"], abs=1e-9)
    env.close()


def test_a_diverged_episode_ends_and_says_so():
    env = gym.make("flyfish_mj/Glide-v0")
    obs0, _ = env.reset(seed=0)
    env.unwrapped.sim.data.qvel[0] = np.nan  # a state gone bad
    obs, r, term, trunc, info = env.step(env.action_space.sample())
    assert term and not trunc and info["diverged"] is True and "at t = 0.0040 s" in info["message"]
    assert obs in env.observation_space and np.array_equal(obs, obs0)  # the last valid observation
    with pytest.raises(RuntimeError, match="call reset"):
        env.step(env.action_space.sample())
    env.close()


@pytest.mark.parametrize("env_id", ["flyfish_mj/Glide-v0", "flyfish_mj/Escape-v0"])
def test_a_state_gone_bad_mid_flight_ends_the_episode_where_it_was(env_id):
    # MuJoCo resets a bad state to qpos0 at t = 0: that state is never read as the robot's
    env = gym.make(env_id, exit_angle_deg=35.0, exit_speed=10.0)
    env.reset(seed=0)
    for _ in range(10):
        obs_ok, r, term, trunc, info_ok = env.step(env.action_space.sample())
        assert not (term or trunc)
    sim = env.unwrapped.sim
    t_bad = sim.t
    sim.data.qvel[0] = np.nan
    obs, r, term, trunc, info = env.step(env.action_space.sample())
    assert term and info["diverged"] and r == 0.0
    assert info["t"] == pytest.approx(t_bad + sim.period) and f"t = {t_bad + sim.period:.4f} s" in info["message"]
    assert np.array_equal(obs, obs_ok)  # the last valid observation
    assert [e[1] for e in info["events"]][-1] == "divergence"
    assert not {"glide_end", "re-entry"} & {e[1] for e in info["events"]}  # nothing the reset state "did"
    res = sim.result
    assert res.status == "diverged" and res.trajectory["t"][-1] <= t_bad + 1e-12
    env.close()


def test_bad_actions_and_calls_are_refused_with_what_is_allowed():
    env = gym.make("flyfish_mj/Mission-v0").unwrapped
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(5))
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(5,\).*throttle"):
        env.step(np.zeros(4))
    with pytest.raises(ValueError, match=r"finite.*\[-1, 1\]"):
        env.step(np.array([0, 0, np.nan, 0, 0]))
    with pytest.raises(ValueError, match=r"pelvic_left = 2.*\[-1, 1\]"):
        env.step(np.array([0, 0, 2.0, 0, 0]))
    with pytest.raises(ValueError, match="numbers"):
        env.step("open")
    with pytest.raises(ValueError, match="unknown reset option.*allowed: observers"):
        env.reset(options={"exit_speed": 3})
    g = gym.make("flyfish_mj/Glide-v0").unwrapped
    with pytest.raises(ValueError, match=r"exit_angle_deg.*1 \.\. 89"):
        g.reset(options={"exit_angle_deg": 120})
    with pytest.raises(ValueError, match="ticks_per_step"):
        gym.make("flyfish_mj/Glide-v0", ticks_per_step=0)
    env.close()
    g.close()


def test_vector_env_steps_several_runs_as_one_each():
    actions = np.random.default_rng(3).uniform(-1, 1, (40, 2, 4)).astype(np.float32)
    venv = gym.make_vec("flyfish_mj/Glide-v0", num_envs=2, vectorization_mode="sync")
    obs, _ = venv.reset(seed=[11, 12])
    vec = [obs]
    for a in actions:
        obs, r, term, trunc, _ = venv.step(a)
        vec.append(obs)
        if term.any() or trunc.any():
            break
    venv.close()
    vec = np.array(vec)
    for k, seed in enumerate((11, 12)):  # each sub-env is the run a lone env makes
        env = gym.make("flyfish_mj/Glide-v0")
        single = [env.reset(seed=seed)[0]]
        for a in actions[:len(vec) - 1]:
            single.append(env.step(a[k])[0])
        env.close()
        assert np.array_equal(vec[:, k], np.array(single))


def test_an_episode_logs_to_mcap(tmp_path):
    from flyfish_mj.mcap.logger import McapLogger
    from flyfish_mj.mcap.reader import read_run

    env = gym.make("flyfish_mj/Glide-v0", exit_angle_deg=30.0, exit_speed=10.0)
    env.reset(seed=0, options={"observers": [McapLogger(tmp_path / "glide.mcap", rate_hz=50)]})
    total = 0.0
    while True:
        _, r, term, trunc, _ = env.step(command_to_action(90.0, 5.0))
        total += r
        if term or trunc:
            break
    env.close()
    run = read_run(tmp_path / "glide.mcap")
    assert run.result["glide_distance_m"] == pytest.approx(total, abs=1e-6)
    names = [e[1] for e in run.events]  # the logger opens with the run's line and closes with its result
    assert names[:2] == ["run", "exit"] and "glide_end" in names and names[-1] == "finished"


def test_the_scripted_mission_hops_and_is_paid_per_energy():
    from flyfish_mj.envs.mission import ScriptedMission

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
    assert term and not trunc and info["hops"] == 2 and not info["diverged"]
    assert all(r == 0.0 for r in rewards[:-1])  # paid at the end only
    assert rewards[-1] == pytest.approx(1000.0 * info["distance_m"] / info["energy_j"])
    assert 0.5 * 300.0 * info["t"] < info["energy_j"] < 300.0 * info["t"]  # throttle x 300 W, motor off in the air
