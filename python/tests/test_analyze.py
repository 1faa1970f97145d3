"""flexarm.analyze against an independent construction: python-control on flexarm.linearize."""

import numpy as np
import pytest

from pathlib import Path

import flexarm

control = pytest.importorskip("control")

ROOT = Path(__file__).resolve().parents[2]


def _sorted(e):
    return np.array(sorted(np.asarray(e), key=lambda c: (round(c.real, 6), c.imag)))


def test_lqr_continuous_eigenvalues_equal_eig_of_a_minus_bk():
    """The LQR's closed loop: flexarm.analyze's continuous eigenvalues are those of A − B K, with
    (A, B) from flexarm.linearize on the scenario's true arm and K from Scenario.lqr_gain(),
    closed and solved by python-control. 1e-6 relative: the analysis's central differences
    (step 1e-7) against linearize's (step 1e-6 or exact), on entries up to 1e3 1/s."""
    sc = flexarm.Scenario.builtin("lqr_sine")
    res = flexarm.analyze(sc)
    A, B, C, D = flexarm.linearize(sc.true_arm)
    K = sc.lqr_gain().reshape(1, 4)
    closed = control.ss(A - B @ K, B, C, D)
    want = _sorted(control.poles(closed))
    got = _sorted(res["continuous"][0])
    assert got.shape == (4,), res["states"]
    np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-6)
    assert res["stable"] and res["verdict"] == "stable" and res["form"] == "continuous"
    assert res["states"] == ["y", "ẏ", "θ", "θ̇"]


def test_paper_gains_pair_and_the_written_folder(tmp_path):
    """The paper's Table 2 gains: the least stable pair +1.01 ± 29.4i 1/s (1 %, as in
    docs/CONTROLLER.md §8), and λ2 varied from 0.01 to 1 crosses to stable; the folder holds
    the three files."""
    sc = flexarm.Scenario.builtin("paper_sine")
    res = flexarm.analyze(sc, vary=("controller.gains.lambda2", [0.01, 0.1, 1.0]), out=tmp_path)
    lead = res["continuous"][0][0]
    assert abs(lead.real - 1.01) < 0.0101 and abs(abs(lead.imag) - 29.4) < 0.294
    assert not res["stable"]
    assert res["margin"][0] > 0 and res["margin"][-1] < 0
    assert 0.01 < res["crossing"] < 0.1
    for f in ["eigenvalues.csv", "locus.png", "analysis.md"]:
        assert (tmp_path / f).stat().st_size > 0


def test_bad_vary_raises():
    sc = flexarm.Scenario.builtin("paper_sine")
    with pytest.raises(flexarm.FlexarmError, match="FIELD=FROM..TO"):
        flexarm.analyze(sc, vary="lambda2")


def test_stiffness_bands_hold_the_soft_2dsfl_and_refuse_bad_input():
    """flexarm.stiffness_bands on the nominal 2DSFL sine: the one-set gains are the largest of
    the per-stage ones, each loop keeps its slope λ/ε = 100 1/s (1e-9: one division), and with
    them the arm with its springs ×0.8 keeps |s| inside its bands over the first second, where
    the scenario's own λ2 = 1 escapes (docs/NLINK.md §3). A law without bands and a delta
    outside (0, 1) raise."""
    nominal = flexarm.Scenario.builtin("nlink/track_sine_2dsfl")
    b = flexarm.stiffness_bands(nominal, delta=0.2)
    g = b["gains"]
    assert g["lambda2"] == max(b["lambda2"]) and g["eps1"] == max(b["eps1"])
    np.testing.assert_allclose(b["lambda1"] / b["eps1"], 100.0, rtol=1e-9)
    np.testing.assert_allclose(b["lambda2"] / b["eps2"], 100.0, rtol=1e-9)
    assert b["linear_stable"] and "controller.gains" in b["report"]
    soft = flexarm.Scenario.load(str(ROOT / "scenarios/nlink/track_sine_2dsfl_ks0.8.toml"))
    soft.set("timing.duration_s", 1.0)
    assert flexarm.run(soft).metrics["barrier_escapes"] > 0
    ruled = flexarm.run(soft.set("controller.gains", dict(g)))
    assert ruled.completed and ruled.metrics["barrier_escapes"] == 0
    assert ruled.metrics["max_abs_s2_ratio"] < 1.0
    with pytest.raises(flexarm.FlexarmError, match="barrier law"):
        flexarm.stiffness_bands(flexarm.Scenario.builtin("lqr_sine"))
    with pytest.raises(flexarm.FlexarmError, match=r"\(0, 1\)"):
        flexarm.stiffness_bands(nominal, delta=1.5)
