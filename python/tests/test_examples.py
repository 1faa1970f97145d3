"""The examples under examples/python run, and what they claim holds."""

import importlib.util
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("gymnasium")
import flexarm  # noqa: E402
import flexarm.gym as fg  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]


def load(name):
    spec = importlib.util.spec_from_file_location(name, ROOT / "examples" / "python" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_tune_pd_improves_on_its_start_and_ranks_on_the_suite(tmp_path):
    """A small budget (2 iterations of 8, 2 s episodes): the best gains found beat the
    search's starting gains (kp = 5, kd = 0.5) on the same episode, and evaluate writes a
    leaderboard holding the tuned row beside every paper-v1 baseline."""
    tune_pd = load("tune_pd")
    (kp, kd), ret, _ = tune_pd.tune(iterations=2, population=8, duration=2.0, log=lambda *_: None)
    venv = fg.make_vec("flexarm/SRV02Sine-v0", 1, duration_s=2.0)
    start = tune_pd.episode_returns(venv, np.array([[5.0, 0.5]]))[0]
    assert ret > start
    rows = flexarm.evaluate(tune_pd.MotorPd(kp, kd), suite="paper-v1", out=str(tmp_path), label="tuned_pd")
    labels = [r["controller"] for r in rows]
    assert "tuned_pd" in labels and "lqr" in labels and len(rows) == 7
    assert [r["rank"] for r in rows] == list(range(1, 8))
    assert (tmp_path / "leaderboard-paper-v1" / "leaderboard.md").read_text().count("tuned_pd") >= 5


def test_a_python_law_scores_on_the_leaderboard_what_the_environment_returns(tmp_path):
    """The leaderboard runs a Python law as a digital law of the task's scenario; stepping the
    environment with the same law gives the same return (the same loop), to 1e-9 relative
    (the sums run in the same order; the margin is for nothing but safety)."""
    tune_pd = load("tune_pd")
    law = tune_pd.MotorPd(40.0, 2.0)
    rows = flexarm.evaluate(law, suite="paper-v1", out=str(tmp_path), label="pd")
    row = next(r for r in rows if r["controller"] == "pd")
    env = fg.FlexarmEnv("SRV02Sine-v0")
    obs, info = env.reset(seed=0)
    ret, done = 0.0, False
    while not done:
        u = law.step(info["t"], obs[:4], info["reference"])
        obs, r, te, tr, info = env.step(np.array([u / env.limits[0]]))
        ret += r
        done = te or tr
    assert ret == pytest.approx(row["SRV02Sine-v0/analytic/reward"], rel=1e-9)
