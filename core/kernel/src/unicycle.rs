//! The paper's unicycle tick (eq. 6) and the angle wrap every heading goes through.

/// Wraps an angle in degrees into [-180, 180).
///
/// An angle already in range is returned as it is, bit for bit: `(a + 180) mod 360 - 180`
/// would round away its low bits.
pub fn wrap_degrees(theta: f64) -> f64 {
    if (-180.0..180.0).contains(&theta) {
        return theta;
    }
    let wrapped = (theta + 180.0).rem_euclid(360.0) - 180.0;
    // rem_euclid can round up to exactly 360 for tiny negative inputs.
    if wrapped >= 180.0 { wrapped - 360.0 } else { wrapped }
}

/// Wraps an angle in degrees into [-180, 180) by `(a + 180) mod 360 - 180`, which rounds away
/// the low bits of an angle already in range; a non-finite angle gives 0.
///
/// The exact [`wrap_degrees`] is the one to use. This one is what the bundled social player and
/// the planners (rrt-mpc's model, the constant-velocity forecast, the predictor's features) were
/// tuned and measured with: moving them to the exact wrap changes their trajectories in the
/// last bits, and with them every figure in docs/RESULTS.md that they produce, so the switch
/// waits for a release that reruns those figures (docs/DESIGN.md, "The shared kernel").
pub fn wrap_degrees_rounding(theta: f64) -> f64 {
    if !theta.is_finite() {
        return 0.0;
    }
    let w = (theta + 180.0).rem_euclid(360.0) - 180.0;
    // rem_euclid can round up to exactly 360 for tiny negative inputs (the old planning copy
    // returned 180 there).
    if w >= 180.0 { w - 360.0 } else { w }
}

/// One tick of eq. 6: moves `v_p` px along heading `theta` (degrees), then turns by `v_r`
/// degrees. Returns the displacement and the new heading, before walls are taken into account.
///
/// The sine and cosine are `libm`'s, so a native planner, a wasm guest and the simulator agree
/// to the bit.
pub fn unicycle_step(theta: f64, v_p: f64, v_r: f64) -> ((f64, f64), f64) {
    let rad = theta.to_radians();
    ((v_p * libm::cos(rad), v_p * libm::sin(rad)), wrap_degrees(theta + v_r))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn wrap_edges() {
        assert_eq!(wrap_degrees(180.0), -180.0);
        assert_eq!(wrap_degrees(-180.0), -180.0);
        assert_eq!(wrap_degrees(190.0), -170.0);
        assert_eq!(wrap_degrees(-190.0), 170.0);
        assert_eq!(wrap_degrees(720.0), 0.0);
        // The case the old planning copy got wrong: (a + 180) rounds to 0, mod gives 0, but for
        // a value just below -180 rem_euclid rounds up to 360.
        assert!(wrap_degrees(-180.0 - 1e-14) < 180.0);
    }

    #[test]
    fn in_range_angles_keep_every_bit() {
        let a = 37.123_456_789_012_345_f64;
        assert_eq!(wrap_degrees(a).to_bits(), a.to_bits());
        assert_ne!(((a + 180.0).rem_euclid(360.0) - 180.0).to_bits(), a.to_bits(), "the naive wrap rounds");
    }

    #[test]
    fn the_rounding_wrap_differs_only_in_the_low_bits() {
        for a in [-1e9, -540.0, -180.0, -1e-18, 0.0, 37.123_456_789_012_345, 179.999, 180.0, 720.5, 1e9] {
            let (r, e) = (wrap_degrees_rounding(a), wrap_degrees(a));
            assert!((-180.0..180.0).contains(&r), "{a} -> {r}");
            assert!((r - e).abs() < 1e-9 || (r - e).abs() > 359.999_999, "{a}: {r} against {e}");
        }
        assert_eq!(wrap_degrees_rounding(-180.0 - 1e-14), -180.0, "never 180");
        assert_eq!(wrap_degrees_rounding(f64::NAN), 0.0);
    }

    #[test]
    fn step_moves_along_the_heading() {
        let ((dx, dy), theta) = unicycle_step(90.0, 2.0, 2.0);
        assert!(dx.abs() < 1e-12 && (dy - 2.0).abs() < 1e-12);
        assert_eq!(theta, 92.0);
        let ((dx, _), theta) = unicycle_step(179.0, -1.0, 2.0);
        assert!(dx > 0.99, "reversing moves backwards");
        assert_eq!(theta, -179.0);
    }

    proptest! {
        #[test]
        fn wrap_lands_in_range_and_keeps_the_angle(theta in -1e6f64..1e6) {
            let w = wrap_degrees(theta);
            prop_assert!((-180.0..180.0).contains(&w), "{theta} -> {w}");
            let turns = (theta - w) / 360.0;
            prop_assert!((turns - turns.round()).abs() < 1e-6, "{theta} -> {w} is not a whole turn away");
        }

        #[test]
        fn a_step_covers_exactly_v_p(theta in -180f64..180.0, v_p in -2f64..2.0, v_r in -2f64..2.0) {
            let ((dx, dy), t) = unicycle_step(theta, v_p, v_r);
            prop_assert!((dx.hypot(dy) - v_p.abs()).abs() < 1e-12);
            prop_assert!((-180.0..180.0).contains(&t));
        }
    }
}
