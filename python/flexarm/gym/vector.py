"""Vector environments: many episodes of one task stepped in one Rust call."""

from __future__ import annotations

import numpy as np
from gymnasium import spaces
from gymnasium.vector import VectorEnv
from gymnasium.vector.utils import batch_space
from gymnasium.vector.vector_env import AutoresetMode

from .. import _native
from .._native import FlexarmError
from .env import FlexarmEnv, _actions, _options, _seed_of


class FlexarmVectorEnv(VectorEnv):
    """``num_envs`` environments of one task, stepped together in Rust on all cores with the
    interpreter released: ``flexarm.gym.make_vec("flexarm/SRV02Sine-v0", 64)``.

    The spaces, reward, episode end and info keys are :class:`FlexarmEnv`'s, batched (info
    values are arrays with one row per environment). Autoreset follows Gymnasium's next-step
    mode (``metadata["autoreset_mode"]``): the step after an episode ends resets that
    environment and returns its first observation with reward 0 and both flags False.

    Sub-environment i, reset with seed s + i (``reset(seed=s)``) or a list of seeds, gives
    exactly the transitions of a :class:`FlexarmEnv` reset with the same seed and stepped with
    the same actions; an autoreset is that environment's ``reset()`` without a seed.
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(self, task_id, num_envs, plant="analytic", control_period_s=None, duration_s=None):
        if not isinstance(num_envs, (int, np.integer)) or isinstance(num_envs, bool) or num_envs < 1:
            raise FlexarmError(f"num_envs = {num_envs!r}: give an integer ≥ 1")
        one = FlexarmEnv(task_id, plant=plant, control_period_s=control_period_s, duration_s=duration_s)
        self._args = dict(one._args, num_envs=int(num_envs))
        self._options = (None, None)
        self._core = _native.Episodes(**self._args)
        self.num_envs = int(num_envs)
        self.n_stages = one.n_stages
        self.limits = one.limits
        self.control_period_s = one.control_period_s
        self.max_steps = one.max_steps
        self.alpha_limit = one.alpha_limit
        self.single_observation_space = one.observation_space
        self.single_action_space = one.action_space
        self.observation_space = batch_space(one.observation_space, self.num_envs)
        self.action_space = batch_space(one.action_space, self.num_envs)
        self._started = False

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        rebuilt = options is not None and _options(options) != self._options
        if rebuilt:
            fixed, randomize = _options(options)
            self._core = _native.Episodes(**self._args, randomize=randomize, set=fixed)
            self._options = (fixed, randomize)
        if seed is None:
            seeds = [None] * self.num_envs
            if rebuilt or not self._started:
                base = int(self.np_random.integers(0, 2**63))
                seeds = [base + i for i in range(self.num_envs)]
        elif isinstance(seed, (list, tuple)):
            if len(seed) != self.num_envs:
                raise FlexarmError(f"seed: {len(seed)} seeds for {self.num_envs} environments")
            seeds = [_seed_of(s) for s in seed]
        else:
            s = _seed_of(seed)
            seeds = [s + i for i in range(self.num_envs)]
        obs = self._core.reset(seeds)
        self._started = True
        return obs, self._info()

    def step(self, actions):
        if not self._started:
            raise FlexarmError("step() before reset(): call reset() first")
        obs, r, te, tr, _, info = self._core.step(_actions(actions, self.num_envs, self.n_stages, batched=True), True)
        return obs, r, te, tr, info

    def _info(self):
        return self._core.info()
