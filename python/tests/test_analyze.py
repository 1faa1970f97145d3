"""flexarm.analyze against an independent construction: python-control on flexarm.linearize."""

import numpy as np
import pytest

import flexarm

control = pytest.importorskip("control")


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
