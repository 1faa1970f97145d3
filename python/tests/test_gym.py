"""flexarm.gym: the Gymnasium contract, reproducibility, vector = single, and bad input."""

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")
import flexarm  # noqa: E402
import flexarm.gym as fg  # noqa: E402
from gymnasium.utils.env_checker import check_env  # noqa: E402

SHORT = 0.05  # s: 50 steps, enough for check_env's resets and steps


@pytest.mark.parametrize("plant", ["analytic", "rapier"])
@pytest.mark.parametrize("task", fg.TASKS)
def test_check_env_passes_on_every_task_and_plant(task, plant):
    env = gym.make(f"flexarm/{task}", plant=plant, duration_s=SHORT)
    check_env(env.unwrapped)


def rollout(env, seed, actions, options=None):
    obs, info = env.reset(seed=seed, options=options)
    out = [obs]
    for a in actions:
        obs, r, te, tr, info = env.step(a)
        out.append(np.concatenate([obs, [r, te, tr], info["e1"]]))
        if te or tr:
            break
    return np.array(out[1:]), out[0]


def test_a_seed_reproduces_an_episode_exactly():
    """The rig task (noise on the encoders) with stiffness and disturbance drawn: the same
    seed gives the same episode bit for bit, another seed another one."""
    opts = {"randomize": {
        "plant.stiffness_scale": {"dist": "uniform", "low": 0.8, "high": 1.2},
        "plant.disturbance.amplitude": {"dist": "normal", "mean": 0.35, "std": 0.1, "min": 0.0},
    }}
    env = gym.make("flexarm/SRV02RigSine-v0", duration_s=0.2)
    acts = np.random.default_rng(1).uniform(-1, 1, size=(200, 1))
    a, a0 = rollout(env, 7, acts, opts)
    info = env.unwrapped._info()
    b, b0 = rollout(env, 7, acts, opts)
    c, _ = rollout(env, 8, acts, opts)
    assert np.array_equal(a0, b0) and np.array_equal(a, b)
    assert not np.array_equal(a, c)
    drawn = info["drawn"]
    assert 0.8 <= drawn["plant.stiffness_scale"] < 1.2 and drawn["plant.disturbance.amplitude"] >= 0


def test_vector_env_equals_the_single_envs_across_an_autoreset():
    """Three environments of 12 steps, stepped 30 times with random actions: each row equals a
    single environment reset with seed 5 + i, stepped with the same actions, and reset without
    a seed where the vector autoresets (next-step mode: reward 0, flags False)."""
    m, steps = 3, 30
    venv = fg.make_vec("flexarm/SRV02RigSine-v0", m, duration_s=0.012)
    acts = np.random.default_rng(2).uniform(-1.2, 1.2, size=(steps, m, 1))
    vobs, _ = venv.reset(seed=5)
    rows = [[] for _ in range(m)]
    for k in range(steps):
        o, r, te, tr, info = venv.step(acts[k])
        for i in range(m):
            rows[i].append(np.concatenate([o[i], [r[i], te[i], tr[i]], info["e1"][i]]))
    for i in range(m):
        env = fg.FlexarmEnv("SRV02RigSine-v0", duration_s=0.012)
        obs, _ = env.reset(seed=5 + i)
        assert np.array_equal(obs, vobs[i])
        ended = False
        for k in range(steps):
            if ended:
                obs, info = env.reset()
                got = np.concatenate([obs, [0.0, False, False], info["e1"]])
                ended = False
            else:
                obs, r, te, tr, info = env.step(acts[k][i])
                got = np.concatenate([obs, [r, te, tr], info["e1"]])
                ended = te or tr
            assert np.array_equal(got, rows[i][k]), (i, k)


def test_gymnasium_make_vec_uses_the_native_vector_env():
    venv = gym.make_vec("flexarm/SRV02Sine-v0", num_envs=2, vectorization_mode="vector_entry_point", duration_s=SHORT)
    assert isinstance(venv, fg.FlexarmVectorEnv)
    obs, _ = venv.reset(seed=0)
    assert obs.shape == (2, 6)


@pytest.mark.parametrize("task", fg.TASKS)
def test_random_and_lqr_policies_run_every_task(task):
    env = gym.make(f"flexarm/{task}", duration_s=0.3)
    for policy in (fg.policies.RandomPolicy(env, seed=3), fg.policies.lqr(env)):
        obs, info = env.reset(seed=0)
        done = False
        while not done:
            obs, r, te, tr, info = env.step(policy(obs, info))
            assert np.isfinite(r) and np.all(np.isfinite(obs))
            done = te or tr
        assert tr and not te


def test_the_lqr_policy_scores_minus_one_on_its_task():
    """tasks.toml's cost_ref is the LQR's mean cost: its return is −1 to the registry's
    6-digit rounding (5e-6, doubled for margin)."""
    env = gym.make("flexarm/SRV02Square-v0")
    pol = fg.policies.lqr(env)
    obs, info = env.reset(seed=0)
    ret, done = 0.0, False
    while not done:
        obs, r, te, tr, info = env.step(pol(obs, info))
        ret += r
        done = te or tr
    assert abs(ret + 1.0) < 1e-5


@pytest.mark.parametrize("kwargs, match", [
    (dict(plant="mujoco"), "plant"),
    (dict(control_period_s=1.5e-4), "whole multiple"),
    (dict(control_period_s=-1e-3), "control_period_s"),
    (dict(duration_s=0.0), "duration_s"),
])
def test_bad_kwargs_raise_a_clear_error(kwargs, match):
    with pytest.raises(flexarm.FlexarmError, match=match):
        gym.make("flexarm/SRV02Sine-v0", **kwargs)


def test_unknown_task_names_the_tasks():
    with pytest.raises(flexarm.FlexarmError, match="SRV02Sine-v0"):
        fg.FlexarmEnv("SRV02Sin-v0")


def test_bad_actions_and_options_raise():
    env = gym.make("flexarm/2DSFLSine-v0", duration_s=SHORT)
    with pytest.raises(flexarm.FlexarmError, match="reset"):
        env.unwrapped.step(np.zeros(2))
    env.reset(seed=0)
    with pytest.raises(flexarm.FlexarmError, match="shape"):
        env.step(np.zeros(3))
    with pytest.raises(flexarm.FlexarmError, match="finite"):
        env.step(np.array([0.0, np.nan]))
    with pytest.raises(flexarm.FlexarmError, match="randomize"):
        env.reset(seed=0, options={"randomize": {"plant.stifness_scale": {"dist": "uniform", "low": 0.8, "high": 1.2}}})
    with pytest.raises(flexarm.FlexarmError, match="uniform"):
        env.reset(seed=0, options={"randomize": {"plant.stiffness_scale": {"dist": "uniform", "low": 1.2, "high": 0.8}}})
    with pytest.raises(flexarm.FlexarmError, match="options"):
        env.reset(seed=0, options={"randomise": {}})
    with pytest.raises(flexarm.FlexarmError, match="set"):
        env.reset(seed=0, options={"set": {"plant.stiffness_scale": -1.0}})
    venv = fg.make_vec("flexarm/2DSFLSine-v0", 2, duration_s=SHORT)
    venv.reset(seed=0)
    with pytest.raises(flexarm.FlexarmError, match=r"\(2, 2\)"):
        venv.step(np.zeros((3, 2)))


def test_set_then_randomize_draws_a_payload():
    """A payload the task lacks is fixed by options["set"], then its mass drawn: the draw lands
    in its range and changes the rapier plant's response (a heavier link lags more)."""
    env = gym.make("flexarm/SRV02Sine-v0", plant="rapier", duration_s=0.5)
    opts = {
        "set": {"plant.payload": {"mass_kg": 0.01, "position_m": [0.298, 0.0, 0.0]}},
        "randomize": {"plant.payload.mass_kg": {"dist": "uniform", "low": 0.02, "high": 0.05}},
    }
    a = np.full((500, 1), 0.5)
    with_payload, _ = rollout(env, 4, a, opts)
    assert 0.02 <= env.unwrapped._info()["drawn"]["plant.payload.mass_kg"] < 0.05
    bare, _ = rollout(env, 4, a, {})
    assert not np.array_equal(with_payload, bare)
