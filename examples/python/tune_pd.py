"""Tune a PD on a flexarm task with a derivative-free search, then rank it on a suite.

    target/venv/bin/python examples/python/tune_pd.py [--iterations 8] [--population 32]

The law is a motor-angle PD with the reference's velocity as feedforward,

    u = kp (xd − θ) + kd (ẋd − θ̇)     (V; θ the motor angle, xd the tip's reference),

and the search is the cross-entropy method (numpy only): every iteration draws `population`
gain pairs from a normal distribution in log-gain space, runs each for one episode of
SRV02Sine-v0 — all of them at once, one per environment of the vector environment — and
refits the distribution to the best quarter. The tuned PD is then ranked on the paper suite
beside the baselines (`flexarm.evaluate`), which writes
results/leaderboard-paper-v1/leaderboard.md.
"""

import argparse

import numpy as np

import flexarm
import flexarm.gym as fg


class MotorPd:
    """u = kp (xd − θ) + kd (ẋd − θ̇), V: a flexarm controller (step(t, x, refs) → u)."""

    def __init__(self, kp, kd):
        self.kp, self.kd = float(kp), float(kd)
        self.name = f"tuned_pd(kp={self.kp:.3g}, kd={self.kd:.3g})"

    def step(self, t, x, refs):
        return self.kp * (refs[0, 0] - x[2]) + self.kd * (refs[0, 1] - x[3])


def episode_returns(venv, gains):
    """One episode per row of `gains` (kp, kd), all environments at once; their returns."""
    obs, _ = venv.reset(seed=0)
    kp, kd = gains[:, :1], gains[:, 1:]
    total = np.zeros(venv.num_envs)
    alive = np.ones(venv.num_envs, dtype=bool)
    limit = venv.limits[0]
    for _ in range(venv.max_steps):
        u = kp * (obs[:, [4]] - obs[:, [2]]) + kd * (obs[:, [5]] - obs[:, [3]])
        obs, r, te, tr, _ = venv.step(u / limit)
        total += np.where(alive, r, 0.0)
        alive &= ~(te | tr)
    return total


def tune(iterations=8, population=32, duration=10.0, seed=0, log=print):
    """The cross-entropy search; returns the best (kp, kd), its return and each iteration's
    best return."""
    venv = fg.make_vec("flexarm/SRV02Sine-v0", population, duration_s=duration)
    rng = np.random.default_rng(seed)
    mean, std = np.log([5.0, 0.5]), np.array([1.0, 1.0])
    best, best_ret, history = None, -np.inf, []
    for it in range(iterations):
        gains = np.exp(mean + std * rng.standard_normal((population, 2)))
        ret = episode_returns(venv, gains)
        order = np.argsort(ret)[::-1]
        elite = np.log(gains[order[: max(2, population // 4)]])
        mean, std = elite.mean(axis=0), elite.std(axis=0) + 0.05
        if ret[order[0]] > best_ret:
            best, best_ret = gains[order[0]], ret[order[0]]
        history.append(float(ret[order[0]]))
        log(f"iteration {it + 1}: best return {ret[order[0]]:.4f} (kp = {gains[order[0], 0]:.3g} V/rad, kd = {gains[order[0], 1]:.3g} V s/rad)")
    return best, best_ret, history


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--iterations", type=int, default=8, help="search iterations (default 8)")
    ap.add_argument("--population", type=int, default=32, help="gain pairs per iteration, one environment each (default 32)")
    ap.add_argument("--duration", type=float, default=10.0, help="episode length of the search, s (default 10)")
    ap.add_argument("--suite", default="paper-v1", help="the suite to rank the tuned PD on (default paper-v1)")
    ap.add_argument("--out", default="results", help="folder for leaderboard-<suite>/ (default results)")
    a = ap.parse_args(argv)
    (kp, kd), ret, _ = tune(a.iterations, a.population, a.duration)
    print(f"tuned: kp = {kp:.4g} V/rad, kd = {kd:.4g} V s/rad, return {ret:.4f} on {a.duration} s episodes")
    rows = flexarm.evaluate(MotorPd(kp, kd), suite=a.suite, out=a.out, label="tuned_pd")
    for r in rows:
        print(f"{r['rank']:>2}  {r['controller']:<22} score {r['score']:.4g}{'  (baseline)' if r['baseline'] else ''}")
    print(f"written: {a.out}/leaderboard-{a.suite}/leaderboard.md")
    return rows


if __name__ == "__main__":
    main()
