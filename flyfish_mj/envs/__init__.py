"""Gymnasium environments of the robot, registered under the `flyfish_mj/` namespace when
flyfish_mj is imported:

    flyfish_mj/Glide-v0            from the exit, fly as far as possible (return: glide distance, m)
    flyfish_mj/Escape-v0           from a glide's apex, come down in the shortest distance (return:
                                   minus the post-apex distance, m)
    flyfish_mj/Mission-v0          from submerged rest, N hops on as little battery energy as
                                   possible (reward at the end: distance per energy, m/kJ)
    flyfish_mj/GlideSea-v0         Glide in a random sea: Hs 0.05 .. 0.3 m (Douglas 1-2), fully
                                   developed Tp, a new sea (seed) every episode
    flyfish_mj/GlideRandomized-v0  Glide with the robot and its surroundings randomised: mass
                                   +-5 %, CG +-5 mm, syringe rate 3 .. 5 mL/s, sensor noise x 1 .. 10,
                                   wind 0 .. 5 m/s from any direction, sea Hs 0 .. 0.3 m
    flyfish_mj/MissionSea-v0       Mission in a random sea: Hs 0.05 .. 0.3 m

    import gymnasium, flyfish_mj
    env = gymnasium.make("flyfish_mj/Glide-v0", full_state=True)

Each spec has max_episode_steps (the env's own length at the default 20 ms step; another
ticks_per_step or max_episode_s needs gym.make(..., max_episode_steps=...), and the env warns)
and reward_threshold: the mean return of the reference controller the project ships over 50
episodes of the default starts (seeds 0-49; `flyfish-mj baselines --thresholds` measures them):
Glide the open loop (wings held at 90 deg, fins level), Escape folding at the apex, Mission the
scripted schedule (mission.ScriptedMission). Reaching it means doing as well as that controller.

Spaces, actuator limits, the envelope, residual actions and the control period: envs/base.py;
randomisation: domain.py; each task: glide.py, mission.py; baselines: studies/baselines.py. The
physics is the one `simulate` runs: each environment's episodes run its scenario's task
(sim/tasks) on the batch engine (sim/engine.py) with the policy in command, and
gymnasium.make_vec(id, num_envs=N) (vectorization_mode "vector_entry_point", the default for
these ids) steps N episodes as one batch, on two threads (envs/base.FlyfishVectorEnv).
"""

from __future__ import annotations

from ..params import Robot

ENV_IDS = {
    "flyfish_mj/Glide-v0": "flyfish_mj.envs.glide:GlideEnv",
    "flyfish_mj/Escape-v0": "flyfish_mj.envs.glide:EscapeEnv",
    "flyfish_mj/Mission-v0": "flyfish_mj.envs.mission:MissionEnv",
    "flyfish_mj/GlideSea-v0": "flyfish_mj.envs.glide:GlideEnv",
    "flyfish_mj/GlideRandomized-v0": "flyfish_mj.envs.glide:GlideEnv",
    "flyfish_mj/MissionSea-v0": "flyfish_mj.envs.mission:MissionEnv",
}
# the batched form of each (gymnasium.make_vec(id, num_envs=N, vectorization_mode="vector_entry_point"))
VECTOR_IDS = {env_id: entry.replace("Env", "VectorEnv") for env_id, entry in ENV_IDS.items()}
SEA = {"sea_hs": (0.05, 0.3)}  # Douglas sea states 1-2 (WMO code 3700: 0-0.1 and 0.1-0.5 m)
VARIANT_KWARGS = {
    "flyfish_mj/GlideSea-v0": SEA,
    "flyfish_mj/GlideRandomized-v0": {"mass": (Robot.mass * 0.95, Robot.mass * 1.05), "cg_shift": (-0.005, 0.005),
                                      "actuator_rate": (3.0, 5.0), "sensor_noise": (1.0, 10.0),
                                      "wind_speed": (0.0, 5.0), "wind_direction": (-180.0, 180.0),
                                      "sea_hs": (0.0, 0.3)},
    "flyfish_mj/MissionSea-v0": SEA,
}
# steps of 20 ms in the env's default max_episode_s (Escape counts from the exit: its episodes,
# from the apex, are shorter)
MAX_EPISODE_STEPS = {
    "flyfish_mj/Glide-v0": 250, "flyfish_mj/Escape-v0": 300, "flyfish_mj/Mission-v0": 1000,
    "flyfish_mj/GlideSea-v0": 250, "flyfish_mj/GlideRandomized-v0": 250, "flyfish_mj/MissionSea-v0": 1000,
}
# the reference controllers' mean return over seeds 0-49 (module docstring), measured by
# `flyfish-mj baselines --thresholds` (tests/control/test_baselines.py, slow, checks them)
REWARD_THRESHOLDS = {
    "flyfish_mj/Glide-v0": 10.8051, "flyfish_mj/Escape-v0": -4.2741, "flyfish_mj/Mission-v0": 39.6620,
    "flyfish_mj/GlideSea-v0": 10.8049, "flyfish_mj/GlideRandomized-v0": 10.4345, "flyfish_mj/MissionSea-v0": 39.0605,
}


def register() -> None:
    """Registers the environments with gymnasium (idempotent; the classes load on first make)."""
    import gymnasium

    for env_id, entry in ENV_IDS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, entry_point=entry, vector_entry_point=VECTOR_IDS[env_id],
                               disable_env_checker=False,
                               max_episode_steps=MAX_EPISODE_STEPS[env_id], reward_threshold=REWARD_THRESHOLDS[env_id],
                               kwargs=dict(VARIANT_KWARGS.get(env_id, {})))
