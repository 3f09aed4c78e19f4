//! A minimal f64 complex number for the cross-field algebra: tangent vectors in a face
//! frame are complex numbers (DESIGN.md, "Representations"), a 4-RoSy cross is z = e^{4iθ}
//! (Knöppel et al. 2013, Section 3) and the polyvector coefficients (c0, c1) are complex
//! (Diamanti et al. 2014; TopGen Section 4.3).

use std::ops::{Add, Div, Mul, Neg, Sub};

/// A complex number `re + i·im` in f64.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Complex {
    /// Real part.
    pub re: f64,
    /// Imaginary part.
    pub im: f64,
}

impl Complex {
    /// Zero.
    pub const ZERO: Complex = Complex { re: 0.0, im: 0.0 };
    /// One.
    pub const ONE: Complex = Complex { re: 1.0, im: 0.0 };
    /// The imaginary unit.
    pub const I: Complex = Complex { re: 0.0, im: 1.0 };

    /// `re + i·im`.
    pub const fn new(re: f64, im: f64) -> Complex {
        Complex { re, im }
    }

    /// The unit complex number e^{iθ}.
    pub fn from_angle(theta: f64) -> Complex {
        Complex::new(theta.cos(), theta.sin())
    }

    /// The argument in (−π, π]; 0 for zero or non-finite values.
    pub fn arg(self) -> f64 {
        if self.is_finite() {
            self.im.atan2(self.re)
        } else {
            0.0
        }
    }

    /// The modulus |z|.
    pub fn abs(self) -> f64 {
        self.re.hypot(self.im)
    }

    /// The squared modulus |z|².
    pub fn norm_sqr(self) -> f64 {
        self.re * self.re + self.im * self.im
    }

    /// The complex conjugate.
    pub fn conj(self) -> Complex {
        Complex::new(self.re, -self.im)
    }

    /// `self / |self|`, or `None` when the modulus is below `eps` or not finite.
    pub fn normalized(self, eps: f64) -> Option<Complex> {
        let r = self.abs();
        (r.is_finite() && r > eps).then(|| Complex::new(self.re / r, self.im / r))
    }

    /// Whether both parts are finite.
    pub fn is_finite(self) -> bool {
        self.re.is_finite() && self.im.is_finite()
    }

    /// The principal square root (non-negative real part), computed without cancellation.
    pub fn sqrt(self) -> Complex {
        let r = self.abs();
        if r == 0.0 || !r.is_finite() {
            return Complex::ZERO;
        }
        if self.re >= 0.0 {
            let t = ((r + self.re) * 0.5).sqrt();
            Complex::new(t, self.im / (2.0 * t))
        } else {
            let t = ((r - self.re) * 0.5).sqrt();
            Complex::new(self.im.abs() / (2.0 * t), t.copysign(self.im))
        }
    }

    /// `self` times the real `s`.
    pub fn scale(self, s: f64) -> Complex {
        Complex::new(self.re * s, self.im * s)
    }
}

impl Add for Complex {
    type Output = Complex;
    fn add(self, o: Complex) -> Complex {
        Complex::new(self.re + o.re, self.im + o.im)
    }
}

impl Sub for Complex {
    type Output = Complex;
    fn sub(self, o: Complex) -> Complex {
        Complex::new(self.re - o.re, self.im - o.im)
    }
}

impl Mul for Complex {
    type Output = Complex;
    fn mul(self, o: Complex) -> Complex {
        Complex::new(
            self.re * o.re - self.im * o.im,
            self.re * o.im + self.im * o.re,
        )
    }
}

impl Div for Complex {
    type Output = Complex;
    /// Division; dividing by zero gives zero (callers guard the cases where it matters).
    fn div(self, o: Complex) -> Complex {
        let d = o.norm_sqr();
        if d == 0.0 {
            return Complex::ZERO;
        }
        (self * o.conj()).scale(1.0 / d)
    }
}

impl Neg for Complex {
    type Output = Complex;
    fn neg(self) -> Complex {
        Complex::new(-self.re, -self.im)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sqrt_squares_back() {
        for &(re, im) in &[
            (1.0, 0.0),
            (-1.0, 0.0),
            (-4.0, 1e-12),
            (3.0, -4.0),
            (-3.0, -4.0),
        ] {
            let z = Complex::new(re, im);
            let s = z.sqrt();
            assert!(s.re >= 0.0);
            assert!((s * s - z).abs() < 1e-12 * (1.0 + z.abs()));
        }
        assert_eq!(Complex::ZERO.sqrt(), Complex::ZERO);
        assert_eq!(Complex::new(f64::NAN, 0.0).arg(), 0.0);
    }
}
