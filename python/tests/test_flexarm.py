"""Tests of the Python package against independent implementations and the Rust runs.

Every tolerance says why it is what it is. Run by the README's one test command
(`scripts/test`), after `cargo test --release`.
"""

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import flexarm

ROOT = Path(__file__).resolve().parents[2]


def lqr_sine_sampled(duration=None):
    sc = flexarm.Scenario.builtin("lqr_sine").set("timing.coupling", "sampled")
    if duration is not None:
        sc.set("timing.duration_s", duration)
    return sc


class PythonLqr:
    """The LQR baseline re-implemented in Python: K from python-control's `lqr` on
    `flexarm.linearize`, the model-inverse feedforward of `src/control/linear.rs`
    (x_ref = [xd, ẋd, xd − ẍd/a1, ẋd − x⃛d/a1],
    V_ff = (ẍd − x⁗d/a1 − b1 ẍd/a1 + F1 (ẋd − x⃛d/a1)) / F2), Vm = V_ff − K (x − x_ref)."""

    def __init__(self, arm, q=(232.0, 0.0, 0.0, 0.0), r=1.0):
        import control

        A, B, _, _ = flexarm.linearize(arm)
        K, _, _ = control.lqr(A, B, np.diag(q), np.array([[r]]))
        self.K = np.asarray(K).ravel()
        self.a1, self.b1, self.f1, self.f2 = A[1, 0], A[3, 0], -A[3, 3], B[3, 0]

    def step(self, t, x, refs):
        xd, v, acc, jerk, snap = refs[0]
        a1, b1, f1, f2 = self.a1, self.b1, self.f1, self.f2
        x_ref = np.array([xd, v, xd - acc / a1, v - jerk / a1])
        v_ff = (acc - snap / a1 - b1 * acc / a1 + f1 * (v - jerk / a1)) / f2
        return v_ff - self.K @ (x - x_ref)


def test_a_python_lqr_reproduces_the_builtin_lqr():
    """The Python LQR through `run(controller=)` against the built-in `Lqr` on the LQR sine
    scenario, sampled at 1e-5 s for 20 s: both compute the same law from independently solved
    Riccati equations (python-control/SLICOT vs the crate's Newton–Kleinman), so the gains agree
    to ~1e-12 and the two closed loops, which are stable, stay within 1e-9 (rad, and relative on
    every metric) although the operations are ordered differently."""
    sc = lqr_sine_sampled()
    builtin = flexarm.run(sc)
    arm = flexarm.Arm.preset("srv02")
    mine = flexarm.run(sc, controller=PythonLqr(arm))
    assert builtin.completed and mine.completed
    for col in ("y", "alpha", "theta"):
        a, b = builtin.trajectory[col], mine.trajectory[col]
        assert a.shape == b.shape
        assert np.max(np.abs(a - b)) < 1e-9, col
    for k, v in builtin.metrics.items():
        if isinstance(v, float) and k in mine.metrics:
            w = mine.metrics[k]
            assert abs(v - w) <= 1e-9 * max(abs(v), 1e-12) + 1e-15, (k, v, w)


def test_linearize_srv02_is_the_papers_eq9():
    """A and B of the SRV02 are the 4-state model's (docs/MODEL.md, M6) from the paper's
    Table 1 values, computed here by hand: a1 = −Ks/Jarm, b1 = Ks/Jeq,
    F1 = (Beq Rm + ηm ηg Kt Km Kg²)/(Jeq Rm), F2 = ηm ηg Kt Kg/(Jeq Rm); 1e-12 relative
    leaves room for the URDF's inertias, which are sums of link inertials."""
    Ks, Jarm, Jeq, Beq = 1.3, 0.0033, 0.0018, 0.015
    Km, Kt, Kg, Rm, eta_m, eta_g = 0.0077, 0.00767, 70.0, 2.6, 0.69, 0.90
    a1, b1 = -Ks / Jarm, Ks / Jeq
    F1 = (Beq * Rm + eta_m * eta_g * Kt * Km * Kg**2) / (Jeq * Rm)
    F2 = eta_m * eta_g * Kt * Kg / (Jeq * Rm)
    A, B, C, D = flexarm.linearize(flexarm.Arm.preset("srv02"))
    want_A = np.array([[0, 1, 0, 0], [a1, 0, -a1, 0], [0, 0, 0, 1], [b1, 0, -b1, -F1]])
    want_B = np.array([[0], [0], [0], [F2]])
    np.testing.assert_allclose(A, want_A, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(B, want_B, rtol=1e-12)
    np.testing.assert_array_equal(C, np.eye(4))
    np.testing.assert_array_equal(D, np.zeros((4, 1)))


def central(plant, x, u, h=1e-5):
    """Central differences of `plant.derivative` (truncation O(h²) ≈ 1e-10 relative here)."""
    n = len(x)
    m = len(u)
    A = np.zeros((n, n))
    B = np.zeros((n, m))
    for j in range(n):
        e = np.zeros(n)
        e[j] = h
        A[:, j] = (plant.derivative(0.0, x + e, u) - plant.derivative(0.0, x - e, u)) / (2 * h)
    for j in range(m):
        e = np.zeros(m)
        e[j] = h
        B[:, j] = (plant.derivative(0.0, x, u + e) - plant.derivative(0.0, x, u - e)) / (2 * h)
    return A, B


@pytest.mark.parametrize(
    "arm",
    [
        flexarm.Arm.preset("srv02"),
        flexarm.Arm.preset("quanser_2dsfl"),
        flexarm.Arm.preset("chain", stages=3, plane="vertical"),
    ],
    ids=["srv02", "quanser_2dsfl", "chain3_vertical"],
)
def test_linearize_matches_central_differences_of_the_derivative(arm):
    """About rest, against central differences of `Plant.derivative` with another step
    (1e-5 here, 1e-6 inside linearize): 1e-7 relative to the largest entry."""
    n = arm.n_stages
    plant = flexarm.Plant(arm)
    A, B, _, _ = flexarm.linearize(arm)
    A2, B2 = central(plant, np.zeros(4 * n), np.zeros(n))
    scale = max(np.max(np.abs(A)), 1.0)
    assert np.max(np.abs(A - A2)) < 1e-7 * scale
    assert np.max(np.abs(B - B2)) < 1e-7 * max(np.max(np.abs(B)), 1.0)


def test_control_ss_takes_linearize():
    control = pytest.importorskip("control")
    sys_ = control.ss(*flexarm.linearize(flexarm.Arm.preset("srv02")))
    assert sys_.nstates == 4 and sys_.ninputs == 1


def test_plant_advance_reproduces_the_run_bit_for_bit():
    """`Plant.advance` stepped from Python with the recorded input reproduces the open-loop
    run of `openloop_sine` on the analytic plant exactly: the same model, the same RK4 step,
    the same inputs (the run records every tick here)."""
    sc = flexarm.Scenario.builtin("openloop_sine")
    sc.set("plant.kind", "analytic").set("timing.period_s", 1e-3)
    sc.set("output.record_every_s", 1e-3).set("timing.duration_s", 0.5)
    res = flexarm.run(sc)
    tr = res.trajectory
    plant = flexarm.Plant(sc.true_arm, "analytic", substeps=1)
    plant.reset(np.zeros(4))
    T = 1e-3
    for k in range(len(tr["t"])):
        x = plant.state
        assert (x[0], x[1], x[2], x[3]) == (
            tr["y"][k],
            tr["y_dot"][k],
            tr["theta"][k],
            tr["theta_dot"][k],
        ), k
        plant.advance(k * T, T, float(tr["vm"][k]))


def test_runs_are_deterministic():
    sc = lqr_sine_sampled(duration=1.0)
    a = flexarm.run(sc, controller=PythonLqr(flexarm.Arm.preset("srv02")))
    b = flexarm.run(sc, controller=PythonLqr(flexarm.Arm.preset("srv02")))
    for k in a.trajectory:
        np.testing.assert_array_equal(a.trajectory[k], b.trajectory[k])
    assert a.metrics == b.metrics


def test_write_gives_the_cli_folder(tmp_path):
    res = flexarm.run(lqr_sine_sampled(duration=0.2))
    files = res.write(str(tmp_path / "run"))
    names = sorted(Path(f).name for f in files)
    assert names == ["metrics.json", "scenario.toml", "trajectory.csv"]
    import json

    assert json.loads((tmp_path / "run" / "metrics.json").read_text()) == res.metrics


def gif_frame_delays(data):
    """The delay (1/100 s) of each frame of a GIF file, by walking its blocks (GIF89a spec)."""
    assert data[:6] == b"GIF89a"
    pos = 13
    if data[10] & 0x80:
        pos += 3 * 2 ** ((data[10] & 7) + 1)
    delays, delay = [], None

    def skip_sub_blocks(p):
        while data[p]:
            p += data[p] + 1
        return p + 1

    while data[pos] != 0x3B:
        if data[pos] == 0x21:
            if data[pos + 1] == 0xF9:
                delay = int.from_bytes(data[pos + 4 : pos + 6], "little")
            pos = skip_sub_blocks(pos + 2)
        elif data[pos] == 0x2C:
            flags = data[pos + 9]
            pos += 10
            if flags & 0x80:
                pos += 3 * 2 ** ((flags & 7) + 1)
            pos = skip_sub_blocks(pos + 1)
            delays.append(delay)
        else:
            raise AssertionError(f"unknown GIF block 0x{data[pos]:02x} at {pos}")
    return delays


def test_animate_writes_the_gif_of_the_run(tmp_path):
    """RunResult.animate writes what `flexarm run --animate` writes: a 0.2 s run is
    ceil(0.2 s * 25/s) + 1 = 6 frames of 4/100 s."""
    res = flexarm.run(lqr_sine_sampled(duration=0.2))
    path = res.animate(str(tmp_path / "arm.gif"))
    assert Path(path) == tmp_path / "arm.gif"
    assert gif_frame_delays((tmp_path / "arm.gif").read_bytes()) == [4] * 6


BAD = {
    "x0 shape": ("flexarm.Plant(flexarm.Arm.preset('srv02')).reset(np.zeros(3))", "x0"),
    "x0 nan": ("flexarm.Plant(flexarm.Arm.preset('srv02')).reset(np.array([0, np.nan, 0, 0.]))", "x0[1]"),
    "u inf": ("flexarm.Plant(flexarm.Arm.preset('srv02')).advance(0.0, 1e-3, float('inf'))", "u[0]"),
    "u length": ("flexarm.Plant(flexarm.Arm.preset('quanser_2dsfl')).advance(0.0, 1e-3, [1.0])", "u"),
    "unknown field": ("flexarm.Scenario.builtin('paper_sine').set('timing.perod_s', 1e-3)", "perod_s"),
    "unknown builtin": ("flexarm.Scenario.builtin('no_such')", "paper_sine"),
    "controller raises": (
        "class C:\n    def step(self, t, x, r):\n        raise ValueError('no law yet')\n"
        "flexarm.run(sc, controller=C())",
        "no law yet",
    ),
    "wrong length": (
        "class C:\n    def step(self, t, x, r):\n        return [1.0, 2.0]\n"
        "flexarm.run(sc, controller=C())",
        "one per stage",
    ),
    "a string": (
        "class C:\n    def step(self, t, x, r):\n        return 'volts'\n"
        "flexarm.run(sc, controller=C())",
        "return a float",
    ),
    "no step": ("flexarm.run(sc, controller=object())", "step(t, x, refs)"),
    "continuous coupling": (
        "class C:\n    def step(self, t, x, r):\n        return 0.0\n"
        "flexarm.run(flexarm.Scenario.builtin('paper_sine'), controller=C())",
        'timing.coupling = "sampled"',
    ),
    "bad plant": ("flexarm.run(sc, plant='mujoco')", "rapier"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_input_is_a_python_exception_naming_the_fix(case):
    """Each bad input raises flexarm.FlexarmError (a ValueError) whose message (or its cause)
    names the argument or field; run in a subprocess, so a crash would show as its exit."""
    code, want = BAD[case]
    script = textwrap.dedent(
        """
        import sys, numpy as np, flexarm
        sc = flexarm.Scenario.builtin('paper_sine').set('timing.coupling', 'sampled').set('timing.duration_s', 0.01)
        try:
        {body}
        except flexarm.FlexarmError as e:
            msg = str(e) + ' | ' + str(e.__cause__)
            print(msg)
            sys.exit(3 if {want!r} in msg else 4)
        sys.exit(5)
        """
    ).format(body=textwrap.indent(code, "    "), want=want)
    p = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert p.returncode == 3, (case, p.returncode, p.stdout, p.stderr)


def test_non_finite_u_stops_the_run_with_its_time():
    class Nan:
        def step(self, t, x, r):
            return float("nan") if t >= 0.005 else 0.0

    sc = flexarm.Scenario.builtin("paper_sine").set("timing.coupling", "sampled")
    res = flexarm.run(sc.set("timing.duration_s", 0.01), controller=Nan())
    assert not res.completed
    assert "0.005" in res.stop_reason


def test_the_quickstart_runs(tmp_path):
    p = subprocess.run(
        [sys.executable, str(ROOT / "examples/python/quickstart.py"), str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "tip_pd" / "metrics.json").is_file()


def test_compare_puts_a_python_law_beside_the_builtin_ones(tmp_path):
    """The Python LQR next to the built-in LQR in one comparison: its rows equal the built-in
    law's to 1e-9 (the same law, as in the run test), and the report names it."""
    sc = lqr_sine_sampled(duration=2.0)
    rows = flexarm.compare(
        [sc],
        {"lqr": "lqr", "py_lqr": PythonLqr(flexarm.Arm.preset("srv02"))},
        out=str(tmp_path),
        plots=False,
    )
    by = {r["controller"]: r for r in rows}
    assert set(by) == {"lqr", "py_lqr"}
    for k, v in by["lqr"].items():
        if isinstance(v, float):
            assert abs(v - by["py_lqr"][k]) <= 1e-9 * max(abs(v), 1e-12) + 1e-15, k
    report = (tmp_path / "compare" / "report.md").read_text()
    assert "py_lqr" in report


def test_rollout_is_the_runs_one_by_one_on_any_thread_count():
    scs = [lqr_sine_sampled(duration=0.5).set("plant.stiffness_scale", s) for s in (0.8, 1.0, 1.2)]
    law = PythonLqr(flexarm.Arm.preset("srv02"))
    one = flexarm.rollout(scs, controller=law, threads=1)
    two = flexarm.rollout(scs, controller=law, threads=2)
    alone = [flexarm.run(s, controller=law) for s in scs]
    for a, b, c in zip(one, two, alone):
        for k in a.trajectory:
            np.testing.assert_array_equal(a.trajectory[k], b.trajectory[k])
            np.testing.assert_array_equal(a.trajectory[k], c.trajectory[k])
        assert a.metrics == b.metrics == c.metrics
    builtin = flexarm.rollout(scs, threads=2)
    assert [r.metrics["controller"] for r in builtin] == ["lqr"] * 3


def test_sweep_runs_a_python_law_named_in_the_sweep_file(tmp_path):
    """A sweep file's controller axis names the Python LQR (`kind = "user"`) beside the
    built-in one; its rows in results.csv equal the built-in rows to 1e-9 (the same law)."""
    import csv

    f = tmp_path / "py.toml"
    f.write_text(
        f'name = "py"\nbase = "{ROOT}/scenarios/lqr_sine.toml"\n'
        '[set.timing]\ncoupling = "sampled"\nduration_s = 0.5\n'
        '[[axis]]\nfield = "controller"\nname = "law"\n'
        'values = [{ kind = "lqr" }, { kind = "user", name = "py_lqr" }]\nlabels = ["lqr", "py_lqr"]\n'
    )
    folder = flexarm.sweep(str(f), laws={"py_lqr": PythonLqr(flexarm.Arm.preset("srv02"))}, out=str(tmp_path))
    rows = list(csv.DictReader(open(Path(folder) / "results.csv")))
    assert [r["law"] for r in rows] == ["lqr", "py_lqr"]
    a, b = float(rows[0]["rms_e1_deg"]), float(rows[1]["rms_e1_deg"])
    assert abs(a - b) <= 1e-9 * a
    with pytest.raises(flexarm.FlexarmError, match="py_lqr"):
        flexarm.sweep(str(f), out=str(tmp_path / "none"))


def test_python_controls_lqr_gives_the_builtin_gain():
    """python-control's `lqr` (SLICOT's Schur method) on `linearize(srv02)` with the scenario's
    weights gives the crate's K (Newton–Kleinman) to 1e-8 relative: two independent CARE
    solvers agree to ~1e-12; 1e-8 leaves room for the conditioning of this weight choice."""
    control = pytest.importorskip("control")
    A, B, _, _ = flexarm.linearize(flexarm.Arm.preset("srv02"))
    K, _, _ = control.lqr(A, B, np.diag([232.0, 0.0, 0.0, 0.0]), np.array([[1.0]]))
    K = np.asarray(K).ravel()
    builtin = flexarm.Scenario.builtin("lqr_sine").lqr_gain()
    assert np.max(np.abs(K - builtin)) <= 1e-8 * np.max(np.abs(builtin))
