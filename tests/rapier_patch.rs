//! The vendored rapier's allocation fixes change no number (vendor/README.md). The one patch
//! that rewrites arithmetic is the multibody's mass-matrix LU: `ReusableLu` must give nalgebra's
//! `LU` results bit for bit, whatever the size sequence it is reused over.

use nalgebra::{DMatrix, DVector, LU};
use rapier3d_f64::dynamics::ReusableLu;

/// A small seeded generator (64-bit LCG, top bits) for reproducible matrices in [-1, 1).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
}

#[test]
fn reusable_lu_matches_nalgebra_lu_bit_for_bit() {
    let mut rng = Lcg(0x5eed);
    let mut lu = ReusableLu::new();
    // Sizes change, repeat and shrink, so storage is both reused and reallocated (not 0: a
    // 0 × 0 solve panics in nalgebra itself, and a multibody never solves with no DoF).
    let sizes = [2, 2, 3, 1, 5, 5, 8, 4, 4, 2, 6, 3];
    for (case, &n) in sizes.iter().cycle().take(200).enumerate() {
        let mut m = DMatrix::from_fn(n, n, |_, _| rng.next());
        match case % 4 {
            // Diagonally dominant (no pivoting, like a mass matrix).
            0 => m += DMatrix::identity(n, n) * (2.0 * n as f64),
            // A zero column: the factorization skips it and the solve reports singular.
            1 if n > 1 => m.column_mut(n / 2).fill(0.0),
            _ => {}
        }
        let b = DVector::from_fn(n, |_, _| rng.next());
        let reference = LU::new(m.clone());
        lu.factor(m.view((0, 0), (n, n)));
        let (mut x_ref, mut x) = (b.clone(), b.clone());
        let ok_ref = reference.solve_mut(&mut x_ref);
        let ok = lu.solve_mut(&mut x);
        assert_eq!(ok, ok_ref, "case {case} (n = {n}): invertibility");
        if ok_ref {
            for i in 0..n {
                assert_eq!(
                    x[i].to_bits(),
                    x_ref[i].to_bits(),
                    "case {case} (n = {n}), x[{i}]: {} vs nalgebra {}",
                    x[i],
                    x_ref[i]
                );
            }
        }
    }
}
