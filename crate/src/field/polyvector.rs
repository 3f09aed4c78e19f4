//! The polyvector representation of a cross (TopGen Section 4.3, after NeuFrameQ and
//! Diamanti et al. 2014): for cross directions ±u, ±v (complex, in the face frame),
//! (w² − u²)(w² − v²) = w⁴ + c0·w² + c1, so c0 = −(u² + v²) and c1 = u²v². This is what the
//! network predicts per face, 4 reals `[Re c0, Im c0, Re c1, Im c1]`. An orthogonal unit
//! cross at angle θ (v = iu, u = e^{iθ}) has c0 = 0, c1 = −e^{4iθ}; its smooth-field
//! unknown (Knöppel et al. 2013, Section 3) is z = e^{4iθ}.

use super::Complex;

/// The polyvector coefficients (c0, c1) of one cross.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Polyvector {
    /// c0 = −(u² + v²).
    pub c0: Complex,
    /// c1 = u²v².
    pub c1: Complex,
}

impl Polyvector {
    /// The coefficients of the cross ±u, ±v (any lengths and angle between them).
    pub fn from_vectors(u: Complex, v: Complex) -> Polyvector {
        let (u2, v2) = (u * u, v * v);
        Polyvector {
            c0: -(u2 + v2),
            c1: u2 * v2,
        }
    }

    /// The coefficients of the orthogonal unit cross at angle `theta` (directions θ + kπ/2).
    pub fn from_angle(theta: f64) -> Polyvector {
        Polyvector::from_rosy(Complex::from_angle(4.0 * theta))
    }

    /// The coefficients of the orthogonal unit cross whose 4-RoSy value is `z` = e^{4iθ}
    /// (normalized first; zero or non-finite `z` gives the cross at θ = 0).
    pub fn from_rosy(z: Complex) -> Polyvector {
        let z = z.normalized(0.0).unwrap_or(Complex::ONE);
        Polyvector {
            c0: Complex::ZERO,
            c1: -z,
        }
    }

    /// Reads `[Re c0, Im c0, Re c1, Im c1]`, the network's per-face output layout.
    pub fn from_array(a: [f32; 4]) -> Polyvector {
        Polyvector {
            c0: Complex::new(a[0] as f64, a[1] as f64),
            c1: Complex::new(a[2] as f64, a[3] as f64),
        }
    }

    /// Writes `[Re c0, Im c0, Re c1, Im c1]`.
    pub fn to_array(self) -> [f32; 4] {
        [
            self.c0.re as f32,
            self.c0.im as f32,
            self.c1.re as f32,
            self.c1.im as f32,
        ]
    }

    /// The coefficients with non-finite parts replaced by zero (a noisy prediction never
    /// turns into NaN downstream).
    fn sanitized(self) -> Polyvector {
        let fix = |z: Complex| if z.is_finite() { z } else { Complex::ZERO };
        Polyvector {
            c0: fix(self.c0),
            c1: fix(self.c1),
        }
    }

    /// The two cross directions (u, v), each up to sign, from the roots s = w² of
    /// s² + c0·s + c1 = 0 (DESIGN.md: s = (−c0 ± √(c0² − 4c1))/2, u = √s1, v = √s2). Uses
    /// the cancellation-free form of the quadratic formula, so the round trip is exact to
    /// rounding for orthogonal and non-orthogonal crosses. Every coefficient pair decodes
    /// to some (possibly non-orthogonal, non-unit) cross; the result is always finite.
    pub fn vectors(self) -> (Complex, Complex) {
        let p = self.sanitized();
        let r = (p.c0 * p.c0 - p.c1.scale(4.0)).sqrt();
        // q = −(c0 + sign·r)/2 with the sign that avoids cancellation; s1 = q, s2 = c1/q.
        let (plus, minus) = (p.c0 + r, p.c0 - r);
        let q = if plus.norm_sqr() >= minus.norm_sqr() {
            plus
        } else {
            minus
        }
        .scale(-0.5);
        let (s1, s2) = if q.norm_sqr() > 0.0 {
            (q, p.c1 / q)
        } else {
            (Complex::ZERO, Complex::ZERO)
        };
        (s1.sqrt(), s2.sqrt())
    }

    /// The nearest orthogonal unit cross, as its 4-RoSy value z = e^{4iθ}: the normalized
    /// u⁴ + v⁴ = c0² − 2c1 (for an orthogonal cross v⁴ = u⁴, so this is exact there; for a
    /// skewed or noisy one it is the symmetric 4-RoSy average of its two directions). When
    /// that sum cancels (u, v 45° apart) the longer direction decides; all-zero or
    /// non-finite input gives θ = 0. Never NaN.
    pub fn rosy(self) -> Complex {
        let p = self.sanitized();
        let w = p.c0 * p.c0 - p.c1.scale(2.0);
        let scale = p.c0.norm_sqr() + p.c1.abs();
        if let Some(z) = w.normalized(1e-9 * scale) {
            return z;
        }
        let (u, v) = p.vectors();
        let longer = if u.norm_sqr() >= v.norm_sqr() { u } else { v };
        let u2 = longer * longer;
        (u2 * u2).normalized(0.0).unwrap_or(Complex::ONE)
    }

    /// How clearly the coefficients name one orthogonal cross, in [0, 1]: |c0² − 2c1| / 2,
    /// clamped. A unit orthogonal cross gives 1; a prediction whose two directions are
    /// short, or 45° apart (no cross between them is preferred), gives less. The field
    /// solve weighs a predicted target by it. 0 for non-finite coefficients.
    pub fn confidence(self) -> f64 {
        let p = self.sanitized();
        let w = p.c0 * p.c0 - p.c1.scale(2.0);
        if self.c0.is_finite() && self.c1.is_finite() {
            (w.abs() / 2.0).min(1.0)
        } else {
            0.0
        }
    }

    /// [`Polyvector::rosy`] for a usable prediction; `None` when a coefficient is not
    /// finite or both are zero (nothing to follow: a solver target should skip the face).
    pub fn try_rosy(self) -> Option<Complex> {
        let usable = self.c0.is_finite()
            && self.c1.is_finite()
            && (self.c0.norm_sqr() > 0.0 || self.c1.norm_sqr() > 0.0);
        usable.then(|| self.rosy())
    }

    /// The angle θ of the nearest orthogonal unit cross (see [`Polyvector::rosy`]), in
    /// (−π/4, π/4].
    pub fn angle(self) -> f64 {
        rosy_angle(self.rosy())
    }
}

/// The cross angle θ in (−π/4, π/4] of the 4-RoSy value z = e^{4iθ}; 0 for zero or NaN.
pub fn rosy_angle(z: Complex) -> f64 {
    z.arg() / 4.0
}

/// The 4-RoSy value e^{4iθ} of the cross at angle `theta`.
pub fn angle_rosy(theta: f64) -> Complex {
    Complex::from_angle(4.0 * theta)
}

/// The 4-RoSy distance between two cross angles: the smallest |a − b + kπ/2|, in [0, π/4].
pub fn rosy_distance(a: f64, b: f64) -> f64 {
    let q = std::f64::consts::FRAC_PI_2;
    let d = (a - b).rem_euclid(q);
    d.min(q - d)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    /// Whether `{±u, ±v}` and `{±a, ±b}` are the same set, to `tol`.
    fn same_cross(u: Complex, v: Complex, a: Complex, b: Complex, tol: f64) -> bool {
        let same = |x: Complex, y: Complex| (x - y).abs() < tol || (x + y).abs() < tol;
        (same(u, a) && same(v, b)) || (same(u, b) && same(v, a))
    }

    #[test]
    fn polyvector_round_trip_orthogonal_and_skewed() {
        let mut rng = Rng::new(7);
        for _ in 0..200 {
            let ta = (rng.next_f64() - 0.5) * 7.0;
            let tb = ta + 0.2 + rng.next_f64() * 2.5;
            let u = Complex::from_angle(ta).scale(0.3 + rng.next_f64());
            let v = Complex::from_angle(tb).scale(0.3 + rng.next_f64());
            let (a, b) = Polyvector::from_vectors(u, v).vectors();
            assert!(same_cross(u, v, a, b, 1e-10), "{u:?} {v:?} -> {a:?} {b:?}");
            let w = u * Complex::I;
            let (a, b) = Polyvector::from_vectors(u, w).vectors();
            assert!(same_cross(u, w, a, b, 1e-10));
            let theta = ta;
            let p = Polyvector::from_angle(theta);
            assert!(p.c0.abs() < 1e-12);
            assert!(rosy_distance(p.angle(), theta) < 1e-12);
            let (a, b) = p.vectors();
            let e = Complex::from_angle(theta);
            assert!(same_cross(e, e * Complex::I, a, b, 1e-10));
            let back = Polyvector::from_array(p.to_array());
            assert!(rosy_distance(back.angle(), theta) < 1e-6);
        }
    }

    #[test]
    fn polyvector_noisy_decode_is_robust() {
        let mut rng = Rng::new(11);
        let mut worst = 0.0f64;
        for _ in 0..500 {
            let theta = (rng.next_f64() - 0.5) * 4.0;
            let mut a = Polyvector::from_angle(theta).to_array();
            for x in &mut a {
                *x += (rng.next_f32() - 0.5) * 0.2;
            }
            let p = Polyvector::from_array(a);
            let got = p.angle();
            assert!(got.is_finite());
            worst = worst.max(rosy_distance(got, theta));
            let (u, v) = p.vectors();
            assert!(u.is_finite() && v.is_finite());
        }
        assert!(worst < 5f64.to_radians(), "worst {}", worst.to_degrees());
        for bad in [
            [0.0; 4],
            [f32::NAN; 4],
            [f32::INFINITY, 0.0, 1.0, f32::NEG_INFINITY],
            [1e30, -1e30, 1e30, 1e30],
            [1e-30, 0.0, 0.0, 1e-38],
        ] {
            let p = Polyvector::from_array(bad);
            assert!(p.angle().is_finite(), "{bad:?}");
            let (u, v) = p.vectors();
            assert!(u.is_finite() && v.is_finite(), "{bad:?}");
        }
        // u and v 45 degrees apart: u^4 + v^4 cancels, the longer one decides.
        let u = Complex::from_angle(0.1).scale(2.0);
        let v = Complex::from_angle(0.1 + std::f64::consts::FRAC_PI_4);
        let p = Polyvector::from_vectors(u, v);
        assert!(rosy_distance(p.angle(), 0.1) < 1e-9);
        assert!(p.try_rosy().is_some());
        assert!(Polyvector::from_array([0.0; 4]).try_rosy().is_none());
        assert!(Polyvector::from_array([f32::NAN, 0.0, 1.0, 0.0])
            .try_rosy()
            .is_none());
    }

    #[test]
    fn rosy_distance_is_quarter_periodic() {
        let q = std::f64::consts::FRAC_PI_2;
        assert!(rosy_distance(0.1, 0.1 + 3.0 * q) < 1e-12);
        assert!((rosy_distance(0.0, q / 2.0) - q / 2.0).abs() < 1e-12);
        assert!((rosy_distance(0.05, -0.05 + q) - 0.1).abs() < 1e-12);
    }
}
