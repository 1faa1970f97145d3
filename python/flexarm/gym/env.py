"""The Gymnasium environment of one flexarm task (docs/TASKS.md has every task's details)."""

from __future__ import annotations

import numpy as np
import gymnasium as gym
from gymnasium import spaces

from .. import _native
from .._native import FlexarmError

#: Every observation entry is clamped to this bound (rad, rad/s): the simulator's state limit,
#: beyond which an episode is terminated as diverged.
OBS_BOUND = 1e6


def _options(options):
    """(set, randomize) of `reset`'s options, each a dict or None."""
    if options is None:
        return None, None
    if not isinstance(options, dict):
        raise FlexarmError(f"options: give a dict (got a {type(options).__name__})")
    unknown = set(options) - {"randomize", "set"}
    if unknown:
        raise FlexarmError(f"options: unknown key(s) {sorted(unknown)}; the keys are 'set' and 'randomize'")
    return options.get("set"), options.get("randomize")


def _actions(action, m, n, batched=False):
    """`action` as an (m, n) float64 array, or a FlexarmError that says what to give: one
    value per stage ((n,), or a scalar for one stage), or with `batched` an (m, n) array."""
    if type(action) is np.ndarray and action.dtype == np.float64 and action.shape == ((m, n) if batched else (n,)):
        return action.reshape(m, n)
    want = f"({m}, {n})" if batched else f"({n},)"
    try:
        a = np.asarray(action, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise FlexarmError(f"action: {e}; give {want} numbers in [−1, 1]") from None
    ok = a.shape == (m, n) if batched else (a.size == n and a.ndim <= 1)
    if not ok:
        raise FlexarmError(
            f"action: shape {a.shape}, expected {want}: one value per stage in [−1, 1]"
            + (", one row per environment" if batched else "")
        )
    return a.reshape(m, n)


def _seed_of(seed):
    if seed is None:
        return None
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise FlexarmError(f"seed = {seed!r}: give an integer ≥ 0 or None")
    return int(seed) % (1 << 64)


class FlexarmEnv(gym.Env):
    """A flexarm task as a Gymnasium environment: ``gymnasium.make("flexarm/SRV02Sine-v0")``.

    Each step holds the action over one control period (``control_period_s``, default 1 ms),
    while the plant integrates underneath at its own step; the loop (sensors, saturation, DAC,
    delay) is the one ``flexarm run`` runs on the task's scenario file under
    ``scenarios/tasks/``.

    Parameters
    ----------
    task_id : str
        ``"SRV02Sine-v0"``, ``"SRV02Square-v0"``, ``"SRV02RigSine-v0"``, ``"2DSFLSine-v0"`` or
        ``"Chain4VerticalSine-v0"`` (the ``flexarm/`` prefix is optional).
    plant : {"analytic", "rapier"}
        The paper's analytic model (default) or the rapier multibody.
    control_period_s : float, optional
        The control period T, s: a whole multiple of the plant's step (1e-4 s).
    duration_s : float, optional
        The episode's length, s (default: the task's, 20 s or 10 s); ``truncated`` is set there.

    Spaces
    ------
    observation : Box(6N,) float64, each entry in [−1e6, 1e6]
        The measured state [y1, ẏ1, θ1, θ̇1, …, yN, …, θ̇N] (rad, rad/s; y = θ + α the link
        angle, θ the motor angle; through the task's sensors, so quantized and noisy on the
        rig), then the reference [xd1, ẋd1, …, xdN, ẋdN] (rad, rad/s).
    action : Box(N,) float64 in [−1, 1]
        The input of each stage as a fraction of its saturation limit (±10 V on the SRV02, the
        URDF's limit on the chains; ``env.unwrapped.limits``); values outside are clipped.

    Reward
    ------
    r = −(T/D) · c / c_ref with c = Σ_j (e1_j/1°)² + (α_j/1°)² + 0.01 (u_j/ū_j)² from the true
    tracking error e1 = y − xd and deflection α after the step and the applied input, capped at
    a 180° error per stage; c_ref is the task's LQR baseline's mean cost, so that the baseline's
    episode return is −1. An episode that diverges pays the cap for every remaining step.

    Episode end
    -----------
    ``terminated``: the state left ±1e6 or stopped being finite (or the rapier plant failed);
    ``info["stop_reason"]`` says why. ``truncated``: the episode reached ``duration_s``.

    Info
    ----
    ``t`` (s), ``e1``, ``alpha`` (rad, true), ``u`` (applied input, V or A), ``state`` (true),
    ``reference`` (N, 5: xd … x⁗d), ``constraint_values`` (2N: |u_j|/ū_j − 1, then
    |α_j| − α_limit, rad; ≤ 0 is satisfied), ``constraint_violation`` (int), ``drawn`` (the
    episode's randomized fields), ``stop_reason``.

    Randomization
    -------------
    ``reset(seed=s, options={"randomize": {field: draw, …}})`` draws scenario fields with the
    sweep files' distributions, e.g. ``{"plant.stiffness_scale": {"dist": "uniform", "low": 0.8,
    "high": 1.2}, "plant.disturbance.amplitude": {"dist": "normal", "mean": 0.35, "std": 0.1,
    "min": 0.0}, "plant.friction.coulomb_nm": {...}}``. ``options["set"]`` fixes fields before
    the draws (``{"plant.payload": {"mass_kg": 0.01, "position_m": [0.298, 0, 0]}}``, so that
    ``"plant.payload.mass_kg"`` can then be drawn). The seed drives the draws and the sensors'
    noise; a reset without a seed runs the next episode of the same series. Options stay in
    force until a reset gives others.
    """

    metadata = {"render_modes": []}

    def __init__(self, task_id, plant="analytic", control_period_s=None, duration_s=None):
        if plant not in ("analytic", "rapier"):
            raise FlexarmError(f"plant = {plant!r}: give \"analytic\" or \"rapier\"")
        for name, v in (("control_period_s", control_period_s), ("duration_s", duration_s)):
            if v is not None and not (isinstance(v, (int, float)) and np.isfinite(v) and v > 0):
                raise FlexarmError(f"{name} = {v!r}: give a number > 0 (s)")
        self._args = dict(
            task_id=task_id, plant=plant, control_period_s=control_period_s, duration_s=duration_s
        )
        self._options = (None, None)
        self._core = _native.Episodes(**self._args)
        self.task_id = task_id
        n = self._core.n_stages
        self.n_stages = n
        self.limits = self._core.limits
        self.control_period_s = self._core.control_period_s
        self.max_steps = self._core.max_steps
        self.alpha_limit = self._core.alpha_limit
        self.observation_space = spaces.Box(-OBS_BOUND, OBS_BOUND, shape=(6 * n,), dtype=np.float64)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(n,), dtype=np.float64)
        self._started = False

    @property
    def scenario(self):
        """The task's scenario (``flexarm.Scenario``; its controller is the LQR baseline)."""
        return self._core.scenario

    def _rebuild(self, options):
        """New episodes if `options` differ from the current ones; whether it rebuilt."""
        if options is None or _options(options) == self._options:
            return False
        fixed, randomize = _options(options)
        self._core = _native.Episodes(**self._args, randomize=randomize, set=fixed)
        self._options = (fixed, randomize)
        return True

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        rebuilt = self._rebuild(options)
        s = _seed_of(seed)
        # Without a seed: the series' next episode, or, for new episodes (the first reset, new
        # options), a series seeded from the environment's np_random.
        if s is None and (rebuilt or not self._started):
            s = int(self.np_random.integers(0, 2**63))
        obs = self._core.reset([s])[0]
        self._started = True
        return obs, self._info()

    def step(self, action):
        if not self._started:
            raise FlexarmError("step() before reset(): call reset() first")
        obs, r, te, tr, _, info = self._core.step(_actions(action, 1, self.n_stages), False)
        return obs[0], float(r[0]), bool(te[0]), bool(tr[0]), self._info(info)

    def _info(self, d=None):
        d = self._core.info() if d is None else d
        info = {k: v[0] for k, v in d.items() if k != "drawn"}
        info["t"] = float(info["t"])
        info["constraint_violation"] = int(info["constraint_violation"])
        info["drawn"] = {f: float(v[0]) for f, v in d["drawn"].items()}
        return info
