"""flexarm's benchmark tasks as Gymnasium environments (``pip install "./python[gym]"``).

``import flexarm.gym`` registers the tasks, versioned; docs/TASKS.md describes each (its
scenario file under ``scenarios/tasks/``, spaces, reward, episode end, randomization)::

    import gymnasium as gym
    import flexarm.gym

    env = gym.make("flexarm/SRV02Sine-v0", plant="rapier")   # kwargs: plant, control_period_s, duration_s
    obs, info = env.reset(seed=0)
    policy = flexarm.gym.policies.lqr(env)
    obs, reward, terminated, truncated, info = env.step(policy(obs, info))

    venv = flexarm.gym.make_vec("flexarm/SRV02Sine-v0", num_envs=64)   # one Rust call per step

The tasks: ``SRV02Sine-v0``, ``SRV02Square-v0`` (the paper's scenarios I and II),
``SRV02RigSine-v0`` (the 1 kHz rig: encoders, noise, DAC, a period of delay),
``2DSFLSine-v0`` (Quanser's 2-DOF serial flexible link) and ``Chain4VerticalSine-v0`` (four
SRV02 stages under gravity).
"""

from __future__ import annotations

import gymnasium as gym

from .. import _native
from . import policies
from .env import FlexarmEnv
from .vector import FlexarmVectorEnv

#: The registered task ids (without the ``flexarm/`` namespace).
TASKS = list(_native.task_ids())


def make_vec(task_id, num_envs, **kwargs):
    """A :class:`FlexarmVectorEnv` of ``num_envs`` environments of ``task_id`` (kwargs as
    ``gymnasium.make``'s: plant, control_period_s, duration_s)."""
    return FlexarmVectorEnv(task_id, num_envs, **kwargs)


for _id in TASKS:
    _full = f"flexarm/{_id}"
    if _full not in gym.registry:
        gym.register(
            id=_full,
            entry_point=FlexarmEnv,
            vector_entry_point=FlexarmVectorEnv,
            kwargs={"task_id": _id},
            disable_env_checker=False,
        )

__all__ = ["FlexarmEnv", "FlexarmVectorEnv", "TASKS", "make_vec", "policies"]
