//! Numerical building blocks below every layer that simulates: classical RK4 ([`rk4`]), the
//! Radau IIA stiff solver ([`radau`]), counter-based random numbers ([`rng`]), a sine on a
//! uniform grid ([`sine`]), a memo of time-only terms, and the whole-multiple test of periods.

pub mod radau;
pub mod rk4;
pub mod rng;
pub mod sine;

pub use rk4::{rk4_step, rk4_step_from, Rk4, EULER_REAL_STABILITY, RK4_REAL_STABILITY};

/// n = a/b if a is a whole multiple n ≥ 1 of b, to 1e-9 relative (periods, steps and durations
/// are written in decimal, so n·b rounds to a only within a few ulp), else `None` (also for
/// b ≤ 0 and for a non-finite a or b).
pub fn whole_multiple(a: f64, b: f64) -> Option<u64> {
    let n = (a / b).round();
    (n >= 1.0 && ((n * b - a) / a).abs() < 1e-9).then_some(n as u64)
}

/// Memoises a function of time over consecutive calls at the same instant (the two middle RK4
/// stages), so sin/cos-based terms are evaluated three times per step instead of four.
#[derive(Clone, Copy, Debug)]
pub struct TimeMemo<T: Copy> {
    t: f64,
    v: Option<T>,
}

impl<T: Copy> Default for TimeMemo<T> {
    fn default() -> Self {
        Self::new()
    }
}

impl<T: Copy> TimeMemo<T> {
    pub fn new() -> Self {
        TimeMemo {
            t: f64::NAN,
            v: None,
        }
    }

    #[inline]
    pub fn get(&mut self, t: f64, f: impl FnOnce(f64) -> T) -> T {
        match self.v {
            Some(v) if self.t == t => v,
            _ => {
                let v = f(t);
                self.t = t;
                self.v = Some(v);
                v
            }
        }
    }
}
