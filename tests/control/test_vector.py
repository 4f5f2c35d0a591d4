"""The batched vector envs (envs/base.FlyfishVectorEnv, gymnasium.make_vec(..., "vector_entry_point")):
every step is what Gymnasium's own SyncVectorEnv over the lone envs gives with the same seeds —
observations, rewards, terminations, truncations, infos, autoreset in each of Gymnasium's modes —
and the same seed gives the same episodes."""

import gymnasium as gym
import numpy as np
import pytest

from flyfish_mj import envs
from flyfish_mj.envs.base import FlyfishVectorEnv

envs.register()
AR = gym.vector.AutoresetMode
FAST = {"ticks_per_step": 25}  # 0.1 s a step: episodes end within the test's steps


def _vec(env_id, n, mode="vector_entry_point", **kw):
    return gym.make_vec(env_id, num_envs=n, vectorization_mode=mode, **{**FAST, **kw})


def _same_info(a, b, where):
    assert set(a) == set(b), f"{where}: keys {sorted(set(a) ^ set(b))}"
    for k in a:
        x, y = a[k], b[k]
        if isinstance(x, dict):
            _same_info(x, y, f"{where}.{k}")
        elif isinstance(x, np.ndarray) and x.dtype == object:
            for i, (u, v) in enumerate(zip(x, y)):
                if isinstance(u, dict):
                    _same_info(u, v, f"{where}.{k}[{i}]")
                elif isinstance(u, np.ndarray):
                    assert np.array_equal(u, v), f"{where}.{k}[{i}]"
                else:
                    assert u == v or (u is None and v is None), f"{where}.{k}[{i}]: {u!r} != {v!r}"
        else:
            assert np.array_equal(np.asarray(x), np.asarray(y)), f"{where}.{k}: {x!r} != {y!r}"


def _compare(env_id, n, steps, autoreset, **kw):
    ours = _vec(env_id, n, autoreset_mode=autoreset, **kw)
    ref = _vec(env_id, n, "sync", vector_kwargs={"autoreset_mode": autoreset}, **kw)
    assert isinstance(ours.unwrapped, FlyfishVectorEnv) and ours.metadata["autoreset_mode"] == autoreset
    assert ours.single_observation_space == ref.single_observation_space
    assert ours.observation_space == ref.observation_space and ours.action_space == ref.action_space
    o1, i1 = ours.reset(seed=7)
    o2, i2 = ref.reset(seed=7)
    assert np.array_equal(o1, o2) and o1.dtype == ours.observation_space.dtype
    _same_info(i1, i2, "reset")
    rng = np.random.default_rng(0)
    ended = 0
    for k in range(steps):
        a = rng.uniform(-1, 1, (n, ours.single_action_space.shape[0])).astype(np.float32)
        out1, out2 = ours.step(a), ref.step(a)
        assert ours.observation_space.contains(out1[0])
        for name, x, y in zip(("obs", "reward", "terminated", "truncated"), out1[:4], out2[:4]):
            assert np.array_equal(x, y), f"step {k}: {name} {x} != {y}"
        _same_info(out1[4], out2[4], f"step {k}")
        ended += int(np.sum(out1[2] | out1[3]))
    ours.close()
    ref.close()
    return ended


@pytest.mark.parametrize("autoreset", [AR.NEXT_STEP, AR.SAME_STEP])
def test_glide_vector_env_is_sync_vector_env_step_for_step(autoreset):
    assert _compare("flyfish_mj/Glide-v0", 3, 40, autoreset) >= 3  # episodes ended and were reset


def test_escape_and_mission_vector_envs_are_sync_vector_env_step_for_step():
    assert _compare("flyfish_mj/Escape-v0", 2, 25, AR.NEXT_STEP) >= 2
    _compare("flyfish_mj/Mission-v0", 2, 20, AR.NEXT_STEP, max_episode_s=3.0)


def test_a_randomised_variant_is_sync_vector_env_step_for_step():
    _compare("flyfish_mj/GlideRandomized-v0", 2, 12, AR.NEXT_STEP)


def test_every_registered_id_has_a_batched_vector_env():
    for env_id in envs.ENV_IDS:
        assert gym.spec(env_id).vector_entry_point is not None
        v = _vec(env_id, 2)
        assert isinstance(v.unwrapped, FlyfishVectorEnv) and v.num_envs == 2
        obs, info = v.reset(seed=1)
        assert obs.shape == (2,) + v.single_observation_space.shape and v.observation_space.contains(obs)
        v.close()


def test_same_seed_same_episodes():
    runs = []
    for _ in range(2):
        v = _vec("flyfish_mj/Glide-v0", 4)
        obs, _ = v.reset(seed=11)
        rng = np.random.default_rng(3)
        rows = [obs]
        for _ in range(30):
            rows.append(v.step(rng.uniform(-1, 1, (4, 4)))[0])
        runs.append(np.stack(rows))
        v.close()
    assert np.array_equal(runs[0], runs[1])


def test_disabled_autoreset_needs_a_masked_reset():
    v = _vec("flyfish_mj/Glide-v0", 2, autoreset_mode=AR.DISABLED)
    v.reset(seed=0)
    done = np.zeros(2, bool)
    for _ in range(60):
        _, _, te, tr, _ = v.step(np.zeros((2, 4)))
        done = te | tr
        if done.any():
            break
    assert done.any()
    with pytest.raises(RuntimeError, match="reset_mask"):
        v.step(np.zeros((2, 4)))
    obs, info = v.reset(options={"reset_mask": done})
    assert v.observation_space.contains(obs)
    v.step(np.zeros((2, 4)))
    v.close()


@pytest.mark.parametrize("bad,match", [
    (np.zeros((3, 4)), "shape"), (np.full((2, 4), 2.0), "out of range"), ("x", "actions must be"),
])
def test_bad_actions_are_refused(bad, match):
    v = _vec("flyfish_mj/Glide-v0", 2)
    v.reset(seed=0)
    with pytest.raises(ValueError, match=match):
        v.step(bad)
    v.close()


@pytest.mark.parametrize("env_id", ["flyfish_mj/Glide-v0", "flyfish_mj/Escape-v0"])
def test_the_compiled_quiet_ticks_step_the_envs_as_the_numpy_ticks(env_id):
    # an env step's ticks on the engine's compiled quiet ticks (Worlds.advance) or all in numpy:
    # the same observations, rewards, ends and infos, through episodes' ends and autoresets
    runs = []
    for compiled in (True, False):
        vec = gym.make_vec(env_id, num_envs=6, vectorization_mode="vector_entry_point", ticks_per_step=5)
        vec.action_space.seed(3)
        out = [vec.reset(seed=11)]
        for c in vec.unwrapped.cores:
            c.w.compiled_ticks = compiled
        for _ in range(120):
            out.append(vec.step(vec.action_space.sample()))
        vec.close()
        runs.append(out)
    ends = 0
    for k, (a, b) in enumerate(zip(*runs)):
        for x, y in zip(a[:-1], b[:-1]):
            np.testing.assert_array_equal(x, y, err_msg=f"step {k}")
        _same_info(a[-1], b[-1], f"step {k}")
        if k:
            ends += int(np.sum(a[2] | a[3]))
    assert ends >= 3  # episodes ended (and restarted) within the steps compared
