//! Butcher tableaux `(A, b, c)` of implicit Runge–Kutta methods, built from their nodes and
//! checked on construction (Hairer, Nørsett & Wanner, *Solving ODEs I*, §II.7; Hairer & Wanner,
//! *Solving ODEs II*, §IV.5):
//!
//! ```text
//! row sums      Σ_j a_ij = c_i
//! B(p)          Σ_i b_i c_i^(k−1) = 1/k,            k = 1 … p
//! C(q)          Σ_j a_ij c_j^(k−1) = c_i^k / k,     k = 1 … q
//! ```
//!
//! A *collocation* tableau on distinct nodes `c` has `a_ij = ∫_0^{c_i} ℓ_j`, `b_j = ∫_0^1 ℓ_j`
//! (`ℓ_j` the Lagrange basis on `c`); it satisfies `C(s)`, and `B(p)` with `p` the order of the
//! quadrature on `c` (HNW I, Theorem II.7.8). The integrals are evaluated with a 10-point
//! Gauss–Legendre rule, exact for the degree `s − 1 ≤ 3` integrands, so every coefficient is
//! correct to rounding.
//!
//! A *partitioned* tableau has a second matrix `Ā` for the momenta (Lobatto IIIA–IIIB).

use std::borrow::Cow;
use thiserror::Error;

/// Largest residual accepted by the checks (the coefficients are computed to rounding).
pub const CHECK_TOLERANCE: f64 = 1e-14;

/// A tableau failed one of its checks: which condition, for which row or power, by how much.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum TableauError {
    /// The arrays do not have `s`, `s × s` entries.
    #[error("tableau {name}: {what} has {got} entries, expected {expected}")]
    Shape {
        /// The tableau.
        name: Cow<'static, str>,
        /// Which array (`c`, `b`, `a`, `a_p`).
        what: &'static str,
        /// Its number of entries.
        got: usize,
        /// `s` or `s²`.
        expected: usize,
    },
    /// A simplifying assumption or the row-sum condition is violated.
    #[error("tableau {name}: {condition} fails at k = {k}, row {row}: residual {residual:.3e}")]
    Condition {
        /// The tableau.
        name: Cow<'static, str>,
        /// `B(p)`, `C(q)` or the row-sum condition.
        condition: &'static str,
        /// The power `k` of the condition.
        k: usize,
        /// The stage row (0 for `B`).
        row: usize,
        /// `|Σ … − 1/k|`, the residual.
        residual: f64,
    },
}

/// A Butcher tableau, optionally partitioned (`a_p` for the momenta).
#[derive(Debug, Clone, PartialEq)]
pub struct Tableau {
    /// Kind name (`methods/*.toml`) or the tableau file's `name`, used in errors.
    pub name: Cow<'static, str>,
    /// Stages `s`.
    pub s: usize,
    /// `a_ij` applied to the coordinates `q` (row-major, `s × s`).
    pub a_q: Vec<f64>,
    /// `ā_ij` applied to the momenta `p`; equal to `a_q` for an unpartitioned method.
    pub a_p: Vec<f64>,
    /// Weights `b_i`.
    pub b: Vec<f64>,
    /// Nodes `c_i`.
    pub c: Vec<f64>,
    /// Classical order `p` (the checked `B(p)`).
    pub order: usize,
    /// Stage order `q` (the checked `C(q)` of `a_q`).
    pub stage_order: usize,
}

impl Tableau {
    /// Check the shapes, row sums, `B(order)` and `C(stage_order)` (for `a_q`; `a_p` gets the
    /// row sums) to [`CHECK_TOLERANCE`].
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        name: impl Into<Cow<'static, str>>,
        a_q: Vec<f64>,
        a_p: Vec<f64>,
        b: Vec<f64>,
        c: Vec<f64>,
        order: usize,
        stage_order: usize,
    ) -> Result<Tableau, TableauError> {
        let (s, name) = (b.len(), name.into());
        for (what, got, expected) in [
            ("c", c.len(), s),
            ("a_q", a_q.len(), s * s),
            ("a_p", a_p.len(), s * s),
        ] {
            if got != expected {
                return Err(TableauError::Shape {
                    name: name.clone(),
                    what,
                    got,
                    expected,
                });
            }
        }
        let t = Tableau {
            name,
            s,
            a_q,
            a_p,
            b,
            c,
            order,
            stage_order,
        };
        t.check_c(&t.a_p, "row sums of a_p", 1)?;
        t.check_c(&t.a_q, "C(q)", stage_order.max(1))?;
        t.check_b()?;
        Ok(t)
    }

    /// `a_ij` of the coordinates.
    pub fn a(&self, i: usize, j: usize) -> f64 {
        self.a_q[i * self.s + j]
    }

    /// `ā_ij` of the momenta.
    pub fn a_bar(&self, i: usize, j: usize) -> f64 {
        self.a_p[i * self.s + j]
    }

    /// Whether `a_p ≠ a_q`.
    pub fn is_partitioned(&self) -> bool {
        self.a_q != self.a_p
    }

    /// Largest `|b_i a_ij + b_j ā_ji − b_i b_j|`: zero for a symplectic (partitioned) method
    /// (HLW, Theorems VI.4.3 and VI.4.6).
    pub fn symplecticity_defect(&self) -> f64 {
        let mut worst: f64 = 0.0;
        for i in 0..self.s {
            for j in 0..self.s {
                let d =
                    self.b[i] * self.a(i, j) + self.b[j] * self.a_bar(j, i) - self.b[i] * self.b[j];
                worst = worst.max(d.abs());
            }
        }
        worst
    }

    fn check_b(&self) -> Result<(), TableauError> {
        for k in 1..=self.order {
            let sum: f64 = (0..self.s)
                .map(|i| self.b[i] * self.c[i].powi(k as i32 - 1))
                .sum();
            let residual = sum - 1.0 / k as f64;
            if residual.abs() > CHECK_TOLERANCE {
                return Err(self.fail("B(p)", k, 0, residual));
            }
        }
        Ok(())
    }

    fn check_c(&self, a: &[f64], condition: &'static str, q: usize) -> Result<(), TableauError> {
        for k in 1..=q {
            for i in 0..self.s {
                let sum: f64 = (0..self.s)
                    .map(|j| a[i * self.s + j] * self.c[j].powi(k as i32 - 1))
                    .sum();
                let residual = sum - self.c[i].powi(k as i32) / k as f64;
                if residual.abs() > CHECK_TOLERANCE {
                    return Err(self.fail(condition, k, i, residual));
                }
            }
        }
        Ok(())
    }

    fn fail(&self, condition: &'static str, k: usize, row: usize, residual: f64) -> TableauError {
        TableauError::Condition {
            name: self.name.clone(),
            condition,
            k,
            row,
            residual,
        }
    }
}

/// The collocation tableau on the nodes `c`, checked for `B(order)` and `C(s)` (module doc).
pub fn collocation(name: &'static str, c: Vec<f64>, order: usize) -> Result<Tableau, TableauError> {
    let s = c.len();
    let (x, w) = gauss_legendre(10);
    let integral = |j: usize, upper: f64| -> f64 {
        upper
            * x.iter()
                .zip(&w)
                .map(|(xk, wk)| wk * lagrange(&c, j, upper * xk))
                .sum::<f64>()
    };
    let mut a = vec![0.0; s * s];
    for i in 0..s {
        for j in 0..s {
            a[i * s + j] = integral(j, c[i]);
        }
    }
    let b = (0..s).map(|j| integral(j, 1.0)).collect();
    Tableau::new(name, a.clone(), a, b, c, order, s)
}

/// Lagrange basis polynomial `ℓ_j(x) = Π_{k≠j} (x − c_k)/(c_j − c_k)`.
fn lagrange(c: &[f64], j: usize, x: f64) -> f64 {
    c.iter()
        .enumerate()
        .filter(|&(k, _)| k != j)
        .map(|(_, ck)| (x - ck) / (c[j] - ck))
        .product()
}

/// Legendre polynomial `P_n(x)` and its derivative, by the three-term recurrence.
fn legendre(n: usize, x: f64) -> (f64, f64) {
    let (mut p0, mut p1) = (1.0, x);
    if n == 0 {
        return (1.0, 0.0);
    }
    for k in 2..=n {
        let k = k as f64;
        let p2 = ((2.0 * k - 1.0) * x * p1 - (k - 1.0) * p0) / k;
        p0 = p1;
        p1 = p2;
    }
    let n = n as f64;
    (p1, n * (x * p1 - p0) / (x * x - 1.0))
}

/// The `n`-point Gauss–Legendre rule on `[0, 1]`: nodes (increasing) and weights. Nodes are the
/// roots of `P_n(2x − 1)` by Newton's method from `cos(π (i + 3/4)/(n + 1/2))`, weights
/// `1/((1 − ξ²) P_n'(ξ)²)` on `ξ ∈ [−1, 1]`, halved.
pub fn gauss_legendre(n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut nodes = Vec::with_capacity(n);
    let mut weights = Vec::with_capacity(n);
    for i in 0..n {
        let mut xi = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        for _ in 0..100 {
            let (p, dp) = legendre(n, xi);
            let dx = p / dp;
            xi -= dx;
            if dx.abs() <= 2.0 * f64::EPSILON {
                break;
            }
        }
        let (_, dp) = legendre(n, xi);
        nodes.push(0.5 * (1.0 - xi));
        weights.push(1.0 / ((1.0 - xi * xi) * dp * dp));
    }
    (nodes, weights)
}
