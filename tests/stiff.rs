//! The stiff integrator (`timing.integrator = "stiff"`, Radau IIA of order 5 with error
//! control, `docs/CONTROLLER.md` §9) on the paper's loop: it agrees with RK4 where RK4 is
//! converged, its steps follow the solution's own time scales, and on the as-printed scenarios
//! it reproduces an independent stiff solve.

use flexarm::scenario::{Integrator, Scenario};
use flexarm::sim::RunOutput;

mod common;
use common::scenario;

fn run(s: &Scenario) -> RunOutput {
    let out = s.run(&mut |_| {}).unwrap();
    assert!(out.stopped.is_none(), "{}: {:?}", s.spec.name, out.stopped);
    out
}

/// The smoothed scenario `name` over `duration` s, with the stiff integrator at rtol 1e-9 and
/// the recording grid of the RK4 run (1 ms).
fn stiff_version(name: &str, duration: f64) -> (Scenario, Scenario) {
    let rk4 = scenario(name)
        .modified(|s| s.timing.duration_s = duration)
        .unwrap();
    let stiff = rk4
        .modified(|s| {
            s.timing.integrator = Integrator::Stiff;
            s.timing.rtol = Some(1e-9);
            s.timing.atol = Some(1e-11);
            s.timing.period_s = 1e-3;
        })
        .unwrap();
    (rk4, stiff)
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// On the smoothed references, where RK4 at 1e-5 s is converged (`docs/CONTROLLER.md` §5),
/// the stiff solve at rtol 1e-9 gives the same trajectory: tip and motor angles within
/// 1e-9 rad (rtol times the 0.6 rad amplitude, times a small factor for the global error of a
/// locally controlled method; measured: 1.4e-11 rad), the voltage within 1e-4 V (s2 rides at
/// 0.99 ε2, where Vm moves 140 V per unit of s2, so the SMD states' 1e-7 differences between
/// the two integrators show here; measured: 1.8e-5 V), and the same headline metrics to 1e-5
/// relative.
#[test]
fn stiff_agrees_with_rk4_on_the_smoothed_scenarios() {
    for name in ["paper_sine", "paper_square"] {
        let (rk4, stiff) = stiff_version(name, 6.0);
        let (a, b) = (run(&rk4), run(&stiff));
        assert!(b.solver.is_some() && a.solver.is_none());
        let (ta, tb) = (&a.trajectory, &b.trajectory);
        assert_eq!(ta.t.len(), tb.t.len(), "{name}: the same recording grid");
        assert!(max_diff(&ta.t, &tb.t) < 1e-12);
        let (sa, sb) = (&ta.stages[0], &tb.stages[0]);
        let dy = max_diff(&sa.y, &sb.y);
        let dth = max_diff(&sa.theta, &sb.theta);
        let dv = max_diff(&sa.u, &sb.u);
        eprintln!("{name}: Δy {dy:e} rad, Δθ {dth:e} rad, ΔVm {dv:e} V");
        assert!(dy < 1e-9 && dth < 1e-9, "{name}: Δy {dy:e}, Δθ {dth:e} rad");
        assert!(dv < 1e-4, "{name}: ΔVm {dv:e} V");
        let (ma, mb) = (&a.metrics, &b.metrics);
        for (k, x, y) in [
            ("rms_e1_deg", ma.rms_e1_deg, mb.rms_e1_deg),
            (
                "max_abs_alpha_deg",
                ma.max_abs_alpha_deg,
                mb.max_abs_alpha_deg,
            ),
            ("max_abs_vm", ma.max_abs_vm, mb.max_abs_vm),
        ] {
            assert!((x - y).abs() <= 1e-5 * x.abs(), "{name}: {k} {x} vs {y}");
        }
    }
}

/// The step-size history follows the solution: on the raw square the integrator takes steps
/// below 1e-9 s in the voltage impulse at t = 0 and at the switch at t = 5 s (the slam of s2
/// into its barrier lasts femtoseconds, the impulse tens of microseconds), and steps above
/// 1e-4 s between them (the loop's slow modes are 0.1–1 s; the SMD's −1e5 s⁻¹ mode, which
/// pins RK4 to 2.8e-5 s, does not limit an L-stable method), up to the 1e-2 s cap.
#[test]
fn stiff_steps_are_small_at_the_impulses_and_large_elsewhere() {
    let sc = scenario("paper_square_raw_stiff")
        .modified(|s| s.timing.duration_s = 6.0)
        .unwrap();
    let out = run(&sc);
    let log = out.solver.as_ref().expect("a stiff run logs its steps");
    let in_window = |a: f64, b: f64| log.steps.iter().filter(move |s| s.t >= a && s.t < b);
    let min_h = |a: f64, b: f64| in_window(a, b).map(|s| s.h).fold(f64::INFINITY, f64::min);
    assert!(min_h(0.0, 1e-3) < 1e-9, "t = 0: {}", min_h(0.0, 1e-3));
    assert!(min_h(5.0, 5.001) < 1e-9, "t = 5 s: {}", min_h(5.0, 5.001));
    let mut quiet: Vec<f64> = in_window(1.0, 4.0).map(|s| s.h).collect();
    quiet.sort_by(f64::total_cmp);
    let median = quiet[quiet.len() / 2];
    assert!(median > 1e-4, "median step on [1, 4] s: {median:e}");
    let largest = log.step_range().1;
    assert!(
        (largest - 1e-2).abs() < 1e-9,
        "the cap max_step_s = 1e-2 is reached: {largest:e}"
    );
    // Steps are contiguous and cover the run.
    for w in log.steps.windows(2) {
        let end = w[0].t + w[0].h;
        assert!((w[1].t - end).abs() <= 1e-12 * end.max(1.0), "gap at {end}");
    }
}

/// The peak of one step log's |u_end| over [a, b).
fn peak_u(out: &RunOutput, a: f64, b: f64) -> (f64, f64) {
    let log = out.solver.as_ref().unwrap();
    log.steps
        .iter()
        .filter(|s| s.t >= a && s.t < b)
        .map(|s| (s.u.abs(), s.t + s.h))
        .fold((0.0, 0.0), |m, x| if x.0 > m.0 { x } else { m })
}

/// The as-printed sine (raw reference, SMD at zero, no saturation) against an independent
/// stiff solve of the same equations: a Python implementation written from the paper's
/// equations alone, with exact Jacobians by dual numbers, solved by SciPy's Radau and BDF at
/// rtol 1e-9, 1e-10 and 1e-11 (not part of the project). Its values agree across those six
/// solves to 1e-9 relative: peak |Vm| 92923.387 V at t = 1.5105e-9 s, peak |e1| 2.0331505° at
/// t = 0.251 s, max |s1|/ε1 0.35944474, max |s2|/ε2 = 1 − 1.5106e-9, no escape. Accepted:
/// 1e-5 relative on each (the 5 % the project promises, with room left only for rounding).
#[test]
fn as_printed_sine_matches_an_independent_stiff_solve() {
    let out = run(&scenario("paper_sine_raw_stiff"));
    let m = &out.metrics;
    let close = |x: f64, want: f64, what: &str| {
        assert!(
            (x - want).abs() <= 1e-5 * want.abs(),
            "{what}: {x} vs {want}"
        );
    };
    let (vpeak, tpeak) = peak_u(&out, 0.0, 1e-3);
    close(vpeak, 92923.387, "peak |Vm| (V)");
    close(m.max_abs_vm, 92923.387, "max_abs_vm (V)");
    assert!(
        (tpeak - 1.5105e-9).abs() < 2e-10,
        "time of the peak {tpeak:e} s"
    );
    close(m.max_abs_e1_deg, 2.0331505, "max |e1| (deg)");
    close(m.max_abs_s1_ratio.unwrap(), 0.35944474, "max |s1|/ε1");
    let gap = 1.0 - m.max_abs_s2_ratio.unwrap();
    assert!(
        (gap - 1.5106e-9).abs() < 1e-3 * 1.5106e-9,
        "1 − max |s2|/ε2 = {gap:e}"
    );
    assert_eq!(m.barrier_escapes, 0);
}

/// The as-printed square against the same independent solve (SciPy's Radau at rtol 1e-10 over
/// 20 s): peak |Vm| 166 703.22 V after t = 0 and 192 569.19 V at most after the switches, |e1|
/// below 0.1° for good from 1.99983 s, max |s1|/ε1 0.41736902, max |s2|/ε2 = 1 − 7.2891e-10, no
/// escape. Accepted: 1e-5 relative on the voltages and s1 (rounding only), 1e-3 on the s2 gap
/// (a gap of 7e-10 of ε2 is a few thousand ulps of s2), and the settling time to the 1 ms
/// recording grid.
#[test]
fn as_printed_square_matches_an_independent_stiff_solve() {
    let out = run(&scenario("paper_square_raw_stiff"));
    let m = &out.metrics;
    let close = |x: f64, want: f64, what: &str| {
        assert!(
            (x - want).abs() <= 1e-5 * want.abs(),
            "{what}: {x} vs {want}"
        );
    };
    close(
        peak_u(&out, 0.0, 1e-3).0,
        166703.22,
        "peak |Vm| after t = 0 (V)",
    );
    close(m.max_abs_vm, 192569.19, "max_abs_vm (V)");
    close(m.max_abs_s1_ratio.unwrap(), 0.41736902, "max |s1|/ε1");
    let gap = 1.0 - m.max_abs_s2_ratio.unwrap();
    assert!(
        (gap - 7.2891e-10).abs() < 1e-3 * 7.2891e-10,
        "1 − max |s2|/ε2 = {gap:e}"
    );
    assert_eq!(m.barrier_escapes, 0);
    // |e1| < 0.1° from 1.99983 s until the switch at 5 s, on the recording grid.
    let tr = &out.trajectory;
    let st = &tr.stages[0];
    let settled = (0..tr.t.len())
        .filter(|&k| tr.t[k] < 5.0)
        .rfind(|&k| (st.y[k] - st.xd[k]).abs().to_degrees() >= 0.1)
        .map(|k| tr.t[k + 1])
        .unwrap();
    assert!((settled - 1.99983).abs() <= 1e-3, "settled at {settled} s");
}

/// Started consistently (vo(0) = u̇(0)), the raw sine has no impulse but a genuine finite-time
/// escape of the continuous system: an independent stiff reproduction (BDF, rtol 1e-10, in
/// coordinates that include s1 and s2) found s1 reaching ε1 at about 0.197 s. The stiff
/// integrator finds the same escape, of s1, within 1 ms of it (RK4 instead leaves the s2 band
/// at 8.5e-5 s).
#[test]
fn consistent_start_escapes_where_an_independent_solve_does() {
    let sc = scenario("paper_sine_raw_stiff")
        .modified(|s| {
            s.timing.duration_s = 0.25;
            if let flexarm::scenario::ControllerSpec::BarrierIsmc(c) = &mut s.controller {
                c.smd_start = flexarm::control::SmdStart::Consistent;
            } else {
                panic!("the as-printed file runs the barrier ISMC");
            }
        })
        .unwrap();
    let out = sc.run(&mut |_| {}).unwrap();
    let e = out.first_escape.expect("the consistent start escapes");
    assert_eq!(e.which, 1, "s1 escapes first");
    assert!((e.t - 0.197).abs() < 1e-3, "escape at {} s", e.t);
}

/// With the ±10 V DAC the impulse cannot be delivered: s2 reaches its band where the same
/// independent solve (SciPy's Radau at rtol 1e-10, in s coordinates) first finds |s2| ≥ ε2,
/// at 1.5115e-9 s; accepted within 0.2 % (the slam's time scale is femtoseconds; the two
/// locate the crossing differently, one at the step that fails to stay inside, one at an
/// evaluation past it). From there the run goes on by RK4 (`stiff_handover_s`).
#[test]
fn dac_run_escapes_where_an_independent_solve_does() {
    let sc = scenario("paper_sine_raw_stiff_dac")
        .modified(|s| s.timing.duration_s = 0.01)
        .unwrap();
    let out = sc.run(&mut |_| {}).unwrap();
    let e = out.first_escape.expect("the DAC run escapes");
    assert_eq!(e.which, 2, "s2 escapes first");
    assert!(
        (e.t - 1.5115e-9).abs() < 2e-3 * 1.5115e-9,
        "escape at {:e} s",
        e.t
    );
    let handover = out.solver.as_ref().unwrap().handover.unwrap();
    assert_eq!(handover, e.t);
    assert!(out.stopped.is_none() && out.metrics.max_abs_vm <= 10.0 + 1e-12);
}
