"""Policies for the flexarm tasks: ``action = policy(obs, info)``.

A policy sees the observation and the step's info (``info["reference"]`` holds the reference's
higher derivatives, which the built-in laws' feedforward uses). Both work on a single
environment; on a vector environment call them per row.
"""

from __future__ import annotations

import numpy as np

from .._native import BuiltinLaw


class RandomPolicy:
    """Uniform random actions in [−1, 1] per stage, from its own seeded generator."""

    def __init__(self, env, seed=0):
        self.n = env.action_space.shape[-1]
        self.rng = np.random.default_rng(seed)

    def __call__(self, obs, info):
        return self.rng.uniform(-1.0, 1.0, size=self.n)


class LawPolicy:
    """A built-in static law (``"lqr"``, ``"pole_placement"``, ``"motor_pd"``,
    ``"decoupled_lqr"``) as a policy: u = law(t, measured state, reference), then the action
    u/ū (clipped by the environment at ±1, which is the loop's saturation). With
    ``controller=None``, the task's own baseline (the LQR); its episode return is then −1
    on the task's default settings (docs/TASKS.md)."""

    def __init__(self, env, controller=None):
        base = env.unwrapped
        self.law = BuiltinLaw(base.scenario, controller)
        self.n = base.n_stages
        self.limits = np.asarray(base.limits)
        self.name = self.law.name

    def __call__(self, obs, info):
        x = np.asarray(obs[: 4 * self.n], dtype=np.float64)
        u = self.law.step(float(info["t"]), x, np.asarray(info["reference"], dtype=np.float64))
        return u / self.limits


def lqr(env):
    """The task's LQR baseline as a policy (``LawPolicy(env)``)."""
    return LawPolicy(env)
