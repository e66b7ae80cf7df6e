//! Second-order jets: a value with its first two derivatives along one variable,
//! `u = (u, u', u'')`, and the arithmetic of forward-mode differentiation (chain and product
//! rules to second order):
//!
//! ```text
//! (u v)'' = u'' v + 2 u' v' + u v''
//! (u / v)  = u · (1/v),   (1/v)' = −v'/v²,   (1/v)'' = 2v'²/v³ − v''/v²
//! f(u)'   = f'(u) u',     f(u)'' = f''(u) u'² + f'(u) u''
//! ```
//!
//! The expressions of a gait (`docs/model.md` §8) are evaluated in jets of the time `t`, so the
//! shape rates `Γ̇` and accelerations `Γ̈` are exact to round-off.

use super::Scalar;
use std::ops::{Add, Div, Mul, Neg, Sub};

/// `(value, first derivative, second derivative)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Jet {
    /// The value `u`.
    pub v: f64,
    /// `u'`.
    pub d1: f64,
    /// `u''`.
    pub d2: f64,
}

impl Jet {
    /// The independent variable at `x`: `(x, 1, 0)`.
    pub fn variable(x: f64) -> Jet {
        Jet {
            v: x,
            d1: 1.0,
            d2: 0.0,
        }
    }

    /// `f(self)` given `f(u)`, `f'(u)`, `f''(u)` at `u = self.v`.
    fn chain(self, f: f64, df: f64, ddf: f64) -> Jet {
        Jet {
            v: f,
            d1: df * self.d1,
            d2: ddf * self.d1 * self.d1 + df * self.d2,
        }
    }

    fn is_constant(self) -> bool {
        self.d1 == 0.0 && self.d2 == 0.0
    }
}

impl Add for Jet {
    type Output = Jet;
    fn add(self, o: Jet) -> Jet {
        Jet {
            v: self.v + o.v,
            d1: self.d1 + o.d1,
            d2: self.d2 + o.d2,
        }
    }
}

impl Sub for Jet {
    type Output = Jet;
    fn sub(self, o: Jet) -> Jet {
        Jet {
            v: self.v - o.v,
            d1: self.d1 - o.d1,
            d2: self.d2 - o.d2,
        }
    }
}

impl Neg for Jet {
    type Output = Jet;
    fn neg(self) -> Jet {
        Jet {
            v: -self.v,
            d1: -self.d1,
            d2: -self.d2,
        }
    }
}

impl Mul for Jet {
    type Output = Jet;
    fn mul(self, o: Jet) -> Jet {
        Jet {
            v: self.v * o.v,
            d1: self.d1 * o.v + self.v * o.d1,
            d2: self.d2 * o.v + 2.0 * self.d1 * o.d1 + self.v * o.d2,
        }
    }
}

impl Div for Jet {
    type Output = Jet;
    fn div(self, o: Jet) -> Jet {
        let r = 1.0 / o.v;
        self * o.chain(r, -r * r, 2.0 * r * r * r)
    }
}

/// `(f'(x), f''(x))` of function `k` of [`super::FUNCTIONS`] (same order).
fn derivatives(k: usize, x: f64) -> (f64, f64) {
    let sec = 1.0 / x.cos();
    let csc = 1.0 / x.sin();
    match k {
        0 => (x.cos(), -x.sin()),
        1 => (-x.sin(), -x.cos()),
        2 => (sec * sec, 2.0 * x.tan() * sec * sec),
        3 => (sec * x.tan(), sec * (x.tan().powi(2) + sec * sec)),
        4 => (-csc / x.tan(), csc * ((1.0 / x.tan()).powi(2) + csc * csc)),
        5 => (-csc * csc, 2.0 * csc * csc / x.tan()),
        6 | 7 => {
            let s = if k == 6 { 1.0 } else { -1.0 };
            let w = 1.0 - x * x;
            (s / w.sqrt(), s * x / (w * w.sqrt()))
        }
        8 => (1.0 / (1.0 + x * x), -2.0 * x / (1.0 + x * x).powi(2)),
        9 => (0.5 / x.sqrt(), -0.25 / (x * x.sqrt())),
        10 => (x.exp(), x.exp()),
        11 => (1.0 / x, -1.0 / (x * x)),
        _ => (x.signum(), 0.0),
    }
}

impl Scalar for Jet {
    fn constant(x: f64) -> Jet {
        Jet {
            v: x,
            d1: 0.0,
            d2: 0.0,
        }
    }

    fn value(self) -> f64 {
        self.v
    }

    /// `u^c` by the power rule when the exponent is constant (negative bases allowed), else
    /// `exp(e ln u)`.
    fn pow(self, e: Jet) -> Jet {
        if e.is_constant() {
            let c = e.v;
            let f = self.v.powf(c);
            let df = if c == 0.0 {
                0.0
            } else {
                c * self.v.powf(c - 1.0)
            };
            let ddf = if c == 0.0 || c == 1.0 {
                0.0
            } else {
                c * (c - 1.0) * self.v.powf(c - 2.0)
            };
            return self.chain(f, df, ddf);
        }
        let l = self.chain(self.v.ln(), 1.0 / self.v, -1.0 / (self.v * self.v));
        let x = e * l;
        x.chain(x.v.exp(), x.v.exp(), x.v.exp())
    }

    fn apply(self, k: usize) -> Jet {
        let (df, ddf) = derivatives(k, self.v);
        self.chain((super::FUNCTIONS[k].1)(self.v), df, ddf)
    }
}

#[cfg(test)]
mod tests {
    use super::super::{eval_jet, FUNCTIONS};

    /// Every function's jet against central differences of its value (an independent check of
    /// the derivative table), at a point inside every function's domain.
    #[test]
    fn derivatives_match_differences() {
        for (name, f) in FUNCTIONS {
            let x0 = 0.37;
            let src = format!("{name}(0.5*t + 0.2)");
            let j = eval_jet(&src, "t", x0).unwrap();
            let g = |t: f64| f(0.5 * t + 0.2);
            let h = 1e-4;
            let d1 = (g(x0 + h) - g(x0 - h)) / (2.0 * h);
            let d2 = (g(x0 + h) - 2.0 * g(x0) + g(x0 - h)) / (h * h);
            assert_eq!(j.v, g(x0), "{name}");
            assert!(
                (j.d1 - d1).abs() < 1e-7 * (1.0 + d1.abs()),
                "{name}: {} vs {d1}",
                j.d1
            );
            assert!(
                (j.d2 - d2).abs() < 1e-5 * (1.0 + d2.abs()),
                "{name}: {} vs {d2}",
                j.d2
            );
        }
    }

    #[test]
    fn products_quotients_powers() {
        let t = 0.7_f64;
        let j = eval_jet("t^3 - 2/t + 2^t + (-t)^2", "t", t).unwrap();
        let l2 = 2f64.ln();
        let v = t.powi(3) - 2.0 / t + 2f64.powf(t) + t * t;
        let d1 = 3.0 * t * t + 2.0 / (t * t) + l2 * 2f64.powf(t) + 2.0 * t;
        let d2 = 6.0 * t - 4.0 / t.powi(3) + l2 * l2 * 2f64.powf(t) + 2.0;
        assert!((j.v - v).abs() < 1e-14);
        assert!((j.d1 - d1).abs() < 1e-13);
        assert!((j.d2 - d2).abs() < 1e-12);
        let c = eval_jet("0.2*sin(t)*cos(2*t)", "t", 1.1).unwrap();
        let (s, co, s2, c2) = (1.1f64.sin(), 1.1f64.cos(), 2.2f64.sin(), 2.2f64.cos());
        assert!((c.d1 - 0.2 * (co * c2 - 2.0 * s * s2)).abs() < 1e-15);
        assert!((c.d2 - 0.2 * (-5.0 * s * c2 - 4.0 * co * s2)).abs() < 1e-14);
    }
}
