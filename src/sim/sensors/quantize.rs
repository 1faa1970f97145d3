//! Quantization to a uniform step: the encoders' counts and the DAC's levels.

/// Q(v) = Δ round(v/Δ): the nearest multiple of the step Δ > 0 (in v's unit: rad for an
/// encoder, Δ = 2π/counts; V or A for a DAC, Δ = 2 range / 2^bits), ties away from zero
/// (`f64::round`'s rule). Computed as Δ · round(v · (1/Δ)) + 0, the + 0 making the zero level
/// +0 also for a small negative v (so that a recorded input at the zero level reads `0`, not
/// `-0`); a NaN stays NaN. Source: the encoder and DAC models of `docs/HARDWARE.md` ("The
/// models and their timing").
#[inline]
pub fn quantize(v: f64, step: f64) -> f64 {
    step * (v * (1.0 / step)).round() + 0.0
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Quantization: the nearest multiple, ties away from zero, also just below a tie and far
    /// from 0. The references are exact: a count of Δ = 2π/4096 times a small integer.
    #[test]
    fn quantize_rounds_to_the_nearest_count() {
        let d = std::f64::consts::TAU / 4096.0;
        assert_eq!(quantize(0.0, d), 0.0);
        assert_eq!(quantize(0.49 * d, d), 0.0);
        // The zero level is +0 from either side (a recorded 0 must not read -0).
        assert!(quantize(-0.49 * d, d).is_sign_positive());
        assert_eq!(quantize(0.51 * d, d), d);
        assert_eq!(quantize(-3.7 * d, d), -4.0 * d);
        assert_eq!(quantize(2.5, 1.0), 3.0);
        assert_eq!(quantize(-2.5, 1.0), -3.0);
        assert_eq!(quantize(0.5f64.next_down(), 1.0), 0.0);
        assert_eq!(quantize(2.5f64.next_down(), 1.0), 2.0);
        assert_eq!(quantize(1.5, 0.5), 1.5);
        // Far from 0 the result is still a whole number of steps, the nearest one: within
        // half a step (plus the product's rounding, 1 ulp of v) of v.
        for v in [12345.678, -9876.54321, 1e6] {
            let q = quantize(v, d);
            let n = q / d;
            assert!((n - n.round()).abs() < 1e-6, "{v}: {n} steps");
            assert!(
                (q - v).abs() <= 0.5 * d + f64::EPSILON * v.abs(),
                "{v}: {q}"
            );
        }
        assert!(quantize(f64::NAN, d).is_nan());
    }
}
