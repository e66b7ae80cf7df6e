//! Compositions of a symmetric one-step method `Φ_h` (HLW, *Geometric Numerical Integration*,
//! §II.4, §V.3):
//!
//! ```text
//! Ψ_h = Φ_{γ_s h} ∘ … ∘ Φ_{γ_1 h},      Σ γ_k = 1,  γ_{s+1−k} = γ_k (symmetric)
//! ```
//!
//! For a symmetric base of order 2 the coefficient lists below raise the order to 4 or 6; the
//! composition inherits symplecticity and every first integral the base conserves, and is itself
//! symmetric. Conditions for order 4: `Σγ = 1`, `Σγ³ = 0`; order 6 needs in addition `Σγ⁵ = 0`
//! and one condition on products (HLW §V.3.2).
//!
//! - `triple-jump` (Creutz & Gocksch 1989, Yoshida 1990, Suzuki 1990; HLW (II.4.4)):
//!   `γ1 = γ3 = 1/(2 − 2^{1/3})`, `γ2 = −2^{1/3} γ1`, order 4;
//! - `suzuki5` (Suzuki 1990; HLW (II.4.5)): `γ1 = γ2 = γ4 = γ5 = 1/(4 − 4^{1/3})`,
//!   `γ3 = −4^{1/3} γ1`, order 4 with smaller error constants;
//! - `kahan-li9` (Kahan & Li 1997; HLW (V.3.12)): nine stages, order 6, the coefficients to 26
//!   digits as published.
//!
//! Each stage `k` has its own instance of the base scheme, so a Newton-based base keeps one
//! step size per instance and its predictor extrapolates the stage's own unknowns from the
//! previous steps. Dense output: the shared cubic Hermite interpolant ([`super::fixed_step`]).

use super::fixed_step::{DynFixedStep, FixedStepMethod, OneStep};
use crate::dynamics::Mechanical;
use crate::error::Result;
use std::sync::Arc;

/// A coefficient list: `scheme = "…"` of a method file, `--scheme` on the command line.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize, clap::ValueEnum,
)]
#[serde(rename_all = "kebab-case")]
pub enum Scheme {
    /// Three stages, order 4.
    TripleJump,
    /// Five stages, order 4.
    Suzuki5,
    /// Nine stages, order 6.
    KahanLi9,
}

/// Kahan & Li's `γ1 … γ5` (the others by symmetry), HLW (V.3.12), as published (26 digits,
/// rounded to `f64` by the compiler).
#[allow(clippy::excessive_precision)]
const KAHAN_LI: [f64; 5] = [
    0.392_161_444_007_314_139_279_250_56,
    0.332_599_136_789_359_438_599_748_64,
    -0.706_246_172_557_639_359_809_964_82,
    0.082_213_596_293_550_800_231_490_45,
    0.798_543_990_934_829_963_398_950_35,
];

impl Scheme {
    /// Every scheme, for error messages and tests.
    pub const ALL: [Scheme; 3] = [Scheme::TripleJump, Scheme::Suzuki5, Scheme::KahanLi9];

    /// Name in `methods/*.toml` (`scheme = "…"`).
    pub fn name(self) -> &'static str {
        match self {
            Scheme::TripleJump => "triple-jump",
            Scheme::Suzuki5 => "suzuki5",
            Scheme::KahanLi9 => "kahan-li9",
        }
    }

    /// Order of the composition of a symmetric base of order 2.
    pub fn order(self) -> usize {
        match self {
            Scheme::TripleJump | Scheme::Suzuki5 => 4,
            Scheme::KahanLi9 => 6,
        }
    }

    /// The coefficients `γ_1 … γ_s`.
    pub fn coefficients(self) -> Vec<f64> {
        match self {
            Scheme::TripleJump => {
                let g = 1.0 / (2.0 - 2f64.cbrt());
                vec![g, -2f64.cbrt() * g, g]
            }
            Scheme::Suzuki5 => {
                let g = 1.0 / (4.0 - 4f64.cbrt());
                vec![g, g, -4f64.cbrt() * g, g, g]
            }
            Scheme::KahanLi9 => {
                let mut v = KAHAN_LI.to_vec();
                v.extend(KAHAN_LI[..4].iter().rev());
                v
            }
        }
    }
}

/// A composition of a symmetric fixed-step base method with step `dt`.
#[derive(Clone)]
pub struct Composition {
    /// The base method (its own `dt` is ignored: it is called with `γ_k dt`).
    pub base: Arc<dyn DynFixedStep>,
    /// The coefficient list.
    pub scheme: Scheme,
    /// Step size of the composed method (scaled time, units 1/ω_n).
    pub dt: f64,
}

impl FixedStepMethod for Composition {
    type Scheme = Composed;

    fn dt(&self) -> f64 {
        self.dt
    }

    fn scheme(&self, sys: &dyn Mechanical) -> Composed {
        let gammas = self.scheme.coefficients();
        Composed {
            stages: gammas.iter().map(|_| self.base.boxed_scheme(sys)).collect(),
            gammas,
            a: vec![0.0; sys.state_len()],
            b: vec![0.0; sys.state_len()],
        }
    }
}

/// One composed step (see the module doc).
pub struct Composed {
    stages: Vec<Box<dyn OneStep>>,
    gammas: Vec<f64>,
    a: Vec<f64>,
    b: Vec<f64>,
}

impl OneStep for Composed {
    fn name(&self) -> &'static str {
        super::Kind::Compose.name()
    }

    fn advance(
        &mut self,
        sys: &dyn Mechanical,
        t: f64,
        h: f64,
        nominal: bool,
        y0: &[f64],
        y1: &mut [f64],
    ) -> Result<()> {
        self.a.copy_from_slice(y0);
        let mut tk = t;
        for (stage, g) in self.stages.iter_mut().zip(&self.gammas) {
            stage.advance(sys, tk, g * h, nominal, &self.a, &mut self.b)?;
            std::mem::swap(&mut self.a, &mut self.b);
            tk += g * h;
        }
        y1.copy_from_slice(&self.a);
        Ok(())
    }

    fn newton_iterations(&self) -> usize {
        self.stages.iter().map(|s| s.newton_iterations()).sum()
    }
}
