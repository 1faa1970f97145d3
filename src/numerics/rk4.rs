//! Classical RK4, the fixed-step integrator shared by the plants and the simulator, on small
//! `Copy` vectors (the 4-state model) and on slices with a preallocated workspace (the N-stage
//! chain and the continuous coupling's joint state), with the same arithmetic in both so that
//! they give the same bits on the same problem.
//!
//! Classical RK4 (Butcher 1987; Hairer, Nørsett & Wanner, *Solving ODEs I*, §II.1) for
//! ẋ = f(t, x), step h:
//! ```text
//! k1 = f(t, x),  k2 = f(t + h/2, x + (h/2) k1),  k3 = f(t + h/2, x + (h/2) k2),  k4 = f(t + h, x + h k3)
//! x⁺ = x + (h/6)(k1 + 2 k2 + 2 k3 + k4)
//! ```
//! evaluated elementwise as `x + (((k1 + k2·2) + k3·2) + k4)·(h/6)`. Global error O(h⁴).

/// RK4's stability limit on the negative real axis: h·|λ| ≤ 2.785 for a real eigenvalue λ < 0
/// (the real root of 1 + z + z²/2 + z³/6 + z⁴/24 = 1 with z = −2.7853).
pub const RK4_REAL_STABILITY: f64 = 2.785;

/// Forward Euler's stability limit on the negative real axis: h·|λ| ≤ 2.
pub const EULER_REAL_STABILITY: f64 = 2.0;

/// One classical RK4 step of ẋ = f(t, x) from (t, x) with step h. Always inlined: on the
/// 4-state model the call and its closure cost more than the step's arithmetic.
#[inline(always)]
pub fn rk4_step<V, F>(t: f64, x: &V, h: f64, mut f: F) -> V
where
    V: Copy + std::ops::Add<Output = V> + std::ops::Mul<f64, Output = V>,
    F: FnMut(f64, &V) -> V,
{
    let k1 = f(t, x);
    rk4_step_from(t, x, h, k1, f)
}

/// One classical RK4 step given its first stage k1 = f(t, x) (already evaluated by the caller,
/// e.g. at the controller tick). The middle stages share the time t + h/2, so `f` may memoise
/// time-only terms between them.
#[inline(always)]
pub fn rk4_step_from<V, F>(t: f64, x: &V, h: f64, k1: V, mut f: F) -> V
where
    V: Copy + std::ops::Add<Output = V> + std::ops::Mul<f64, Output = V>,
    F: FnMut(f64, &V) -> V,
{
    let k2 = f(t + 0.5 * h, &(*x + k1 * (0.5 * h)));
    let k3 = f(t + 0.5 * h, &(*x + k2 * (0.5 * h)));
    let k4 = f(t + h, &(*x + k3 * h));
    *x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0)
}

/// Classical RK4 on a state of any length, in place, with its stage vectors allocated once
/// ([`Rk4::new`]) and reused by every step: no allocation per step.
#[derive(Clone, Debug)]
pub struct Rk4 {
    k1: Vec<f64>,
    k2: Vec<f64>,
    k3: Vec<f64>,
    k4: Vec<f64>,
    tmp: Vec<f64>,
}

impl Rk4 {
    /// A workspace for states of length `n`.
    pub fn new(n: usize) -> Self {
        Rk4 {
            k1: vec![0.0; n],
            k2: vec![0.0; n],
            k3: vec![0.0; n],
            k4: vec![0.0; n],
            tmp: vec![0.0; n],
        }
    }

    /// The state length this workspace serves.
    pub fn len(&self) -> usize {
        self.k1.len()
    }

    pub fn is_empty(&self) -> bool {
        self.k1.is_empty()
    }

    /// The first stage's buffer, for a caller that evaluates k1 = f(t, x) itself before
    /// [`Rk4::step_with_k1`] (e.g. at the controller tick, whose evaluation is recorded).
    pub fn k1_mut(&mut self) -> &mut [f64] {
        &mut self.k1
    }

    /// One step x ← x + (h/6)(k1 + 2k2 + 2k3 + k4) of ẋ = f(t, x); `f(t, x, dx)` writes ẋ
    /// into `dx`. `x.len()` must equal [`Rk4::len`]. Inlined, so that a caller whose `x` has a
    /// length known at compile time gets fixed-size loops.
    #[inline(always)]
    pub fn step(
        &mut self,
        t: f64,
        x: &mut [f64],
        h: f64,
        mut f: impl FnMut(f64, &[f64], &mut [f64]),
    ) {
        let n = x.len();
        f(t, x, &mut self.k1[..n]);
        self.step_with_k1(t, x, h, f);
    }

    /// The same step with k1 already in [`Rk4::k1_mut`].
    #[inline(always)]
    pub fn step_with_k1(
        &mut self,
        t: f64,
        x: &mut [f64],
        h: f64,
        mut f: impl FnMut(f64, &[f64], &mut [f64]),
    ) {
        let n = x.len();
        assert_eq!(n, self.k1.len(), "RK4 workspace of the wrong length");
        let Rk4 {
            k1,
            k2,
            k3,
            k4,
            tmp,
        } = self;
        let (k1, k2, k3, k4, tmp) = (
            &mut k1[..n],
            &mut k2[..n],
            &mut k3[..n],
            &mut k4[..n],
            &mut tmp[..n],
        );
        let half = 0.5 * h;
        for i in 0..n {
            tmp[i] = x[i] + k1[i] * half;
        }
        f(t + half, tmp, k2);
        for i in 0..n {
            tmp[i] = x[i] + k2[i] * half;
        }
        f(t + half, tmp, k3);
        for i in 0..n {
            tmp[i] = x[i] + k3[i] * h;
        }
        f(t + h, tmp, k4);
        let sixth = h / 6.0;
        for i in 0..n {
            x[i] += (k1[i] + k2[i] * 2.0 + k3[i] * 2.0 + k4[i]) * sixth;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    /// The slice integrator gives the same bits as the `Copy`-vector one on the same problem
    /// (a damped oscillator with a time-dependent force): both use the same arithmetic, so any
    /// difference is a change in the formula.
    #[test]
    fn slice_rk4_equals_vector_rk4_bit_for_bit() {
        let f = |t: f64, x: &Vector3<f64>| {
            Vector3::new(x[1], -4.0 * x[0] - 0.3 * x[1] + t.sin(), -x[2] * x[0])
        };
        let mut a = Vector3::new(0.3, -0.1, 1.0);
        let mut b = [a[0], a[1], a[2]];
        let mut w = Rk4::new(3);
        let h = 0.01;
        for k in 0..1000 {
            let t = k as f64 * h;
            a = rk4_step(t, &a, h, f);
            w.step(t, &mut b, h, |t, x, dx| {
                let d = f(t, &Vector3::new(x[0], x[1], x[2]));
                dx.copy_from_slice(d.as_slice());
            });
        }
        assert_eq!(a.as_slice(), &b[..]);
    }

    /// RK4 is fourth order: on ẋ = −x over [0, 1] halving h divides the error by 2⁴ = 16
    /// (accepted 15–17: h = 0.1…0.025 is in the asymptotic range, |λh| ≤ 0.1).
    #[test]
    fn rk4_is_fourth_order() {
        let err = |h: f64| {
            let mut x = [1.0];
            let mut w = Rk4::new(1);
            let n = (1.0 / h).round() as usize;
            for k in 0..n {
                w.step(k as f64 * h, &mut x, h, |_, x, dx| dx[0] = -x[0]);
            }
            (x[0] - (-1.0f64).exp()).abs()
        };
        let (e1, e2, e3) = (err(0.1), err(0.05), err(0.025));
        for r in [e1 / e2, e2 / e3] {
            assert!((15.0..17.0).contains(&r), "ratio {r}");
        }
    }
}
