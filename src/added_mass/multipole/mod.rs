//! Exact added mass of n circular cylinders by the multipole series (docs/model.md §3, "Added mass,
//! exact: multipole series"), truncated at `N` modes per cylinder, with the exact derivatives of
//! the **truncated** matrix with respect to every centre coordinate. Units ρπa² (radii in units
//! of the reference radius). Formulas and the auto-order rule: `docs/added_mass.md`.
//!
//! # The linear system
//!
//! Potential `w(z) = Σ_j Σ_{m=1..N} c_jm a_j^m (z − z_j)^(−m)`. The boundary condition on cylinder
//! k, matched mode by mode (`n = 1..N`), reads
//!
//! `c_kn − Σ_{j≠k} Σ_m K_{(k,n),(j,m)} conj(c_jm) = −U_k a_k δ_n1`,
//! `K_{(k,n),(j,m)} = (−1)^n C(m+n−1, n) a_j^m a_k^n / conj(d_kj)^(m+n)`, `d_kj = z_k − z_j`.
//!
//! With `c = x + iy` this is the real system `A [x; y] = rhs`, `A = I − K̂`,
//! `K̂ = [[Kr, Ki], [Ki, −Kr]]` (unknowns interleaved `(x_kn, y_kn)` in the code), solved for the
//! `2n` unit-velocity right-hand sides. The impulse
//! `P_k = −a_k (2 c_k1 + a_k U_k)` gives `M_(kα),(lβ) = −2 a_k [c_k1^(lβ)]_α − a_k² δ_kl δ_αβ`.
//!
//! # Derivatives
//!
//! `K_{(k,n),(j,m)} = (m/n) K_{(j,m),(k,n)}`, so with `S = diag(n)` the matrix `SK` is (complex)
//! symmetric and `Aᵀ = Ŝ A Ŝ⁻¹`: the adjoint solutions are the forward solutions rescaled, and
//! no extra solve is needed. Differentiating `A c = rhs` (`∂c = −A⁻¹ (∂A) c`) and contracting with
//! the adjoint gives, for the `nN × 2n` complex solution matrix `C`,
//!
//! `∂M/∂X = 2 Re(Cᵀ S conj(∂K) C)`.
//!
//! Only the blocks `(p, j)` and `(j, p)` of `K` depend on `z_p`, and holomorphically
//! (`conj(K_pj) ∝ d_pj^−(m+n)`), so with `G_pj = S ∂conj(K_pj)/∂x_p`
//! (`(G_pj)_nm = −n (m+n) conj(K_pj)_nm / d_pj`, and `G_jp = −G_pjᵀ`):
//!
//! `Y_p = Σ_{j≠p} G_pj C_j`, `Z_p = C_pᵀ Y_p + (C_pᵀ Y_p)ᵀ`,
//! `∂M/∂x_p = 2 Re Z_p`, `∂M/∂y_p = −2 Im Z_p`.
//!
//! The kinetic gradient `g = ½ Vᵀ (∂M/∂X) V` contracts with `c(V) = C V` first:
//! `t_pj = 2 c_pᵀ G_pj c_j`, `g_(x_p) = Σ_j Re t_pj`, `g_(y_p) = −Σ_j Im t_pj` (`t_jp = −t_pj`).
//!
//! # Structure
//!
//! Cylinder `k` carries `N_k` modes ([`auto_orders`]: from its own slowest pair; all equal for a
//! fixed order); the derivation above holds for any such truncation. With
//! `H_pm = C(m+p−1, p) √(p/m)` (a fixed real symmetric matrix), `P = (−a_k u)^p`,
//! `Q = (a_j u)^m`, `u = 1/d_kj`, the symmetrised coupling block is
//! `(K̃ x)_k = Σ_{j≠k} conj(P ∘ H (Q ∘ x_j))`: one real `N_k × N_j` by `N_j × 4n` product per
//! ordered pair, no dense matrix.
//!
//! # Solve, reuse and cost
//!
//! The code solves the symmetrised system `B = Ŝ^½ A Ŝ^−½ = I − K̃` (real symmetric positive
//! definite, eigenvalues `1 ± λ(K̂)`) by Cholesky, and keeps the explicit inverse of the last
//! factorised configuration. A nearby configuration (up to a rotation `φ`, under which
//! `B(R_φ X) = D_φ B(X) D_φᵀ` exactly) is solved by iterative refinement
//! `x ← x + D_φ B_ref⁻¹ D_φᵀ (rhs − B x)` from an affine combination of the recent solutions, to
//! the residual floor of a fresh solve, the residual by the structured product above; otherwise,
//! or if that does not converge quickly, `B` is assembled and factorised afresh ([`Reuse`],
//! `docs/added_mass.md` §2a). The state belongs to the instance (no thread-local or global
//! cache), so a run's numbers depend only on its own evaluations.
//!
//! [`AddedMass::matrix`] stops refining the `2n` columns once the stationary estimate
//! `M_add = 2 (Rᵀ x + xᵀ r) − a²` (`r = R − B x`, error `2 rᵀ B⁻¹ r`) is at round-off, about
//! the square root of the floor; [`AddedMass::kinetic_gradient`] then finishes only the one
//! column `x V` to the floor, and the derivatives finish all `2n`.
//!
//! # Velocity solve
//!
//! The equations of motion need `M_add` only through `(base + Jᵀ M_add J) v = p` and, at
//! `V = J v`, `M_add V` and the kinetic gradient ([`AddedMass::solve_velocity`]). With
//! `y = B⁻¹ R V` the unknowns `(v, y)` solve the bordered system
//! `B y − R J v = 0`, `(base − Jᵀ a² J) v + 2 Jᵀ Rᵀ y = p`, whose Schur complement in `v` is the
//! mass matrix. Rotated onto the reference (`X' = R_−φ X`, `J' = Rot_−φ J`: `v` unchanged,
//! `M_add V` and the gradient rotate back), it is solved by defect correction with the exact
//! block factorisation of the same system with `B_ref` in place of `B(X')`: `z = B_ref⁻¹ r₁`,
//! `δv = S̃⁻¹ (r₂ − 2 J'ᵀ Rᵀ z)` with `S̃ = base + J'ᵀ M_ref J'`, `δy = z + W J' δv`,
//! `W = B_ref⁻¹ R`, until both residuals reach their round-off floors. It contracts like the
//! refinement above but on one column: per iteration one structured residual and one `D × D`
//! product with a vector (in single precision: a preconditioner; the correction is accumulated
//! in double precision, so the floor is the double one). The Newton iterates of implicit
//! methods start from a recent solve that is closer than the reference.
//!
//! # Positive definiteness
//!
//! The eigenvalues of `B` are `1 ± λ` (`docs/added_mass.md` §2a), so
//! `λmax(B) < 2` makes `B` positive definite and `M_add = 2 Rᵀ B⁻¹ R − a² ⪰ (2/λmax − 1) a²`
//! positive definite. [`AddedMass::certifies_positive`] bounds
//! `λmax(B(X)) ≤ 2 − 1/‖B_ref⁻¹‖∞ + ‖K̃(X') − K̃_ref‖_F` from the pair powers, so the per-step
//! check forms no matrix.
//!
//! With `D = 2 Σ N_k`: a residual costs `4n Σ_{k≠j} N_k N_j` flops per column, a refinement
//! iteration one more `D²` product per column, a factorisation with inverse `≈ D³/2`
//! multiply-adds plus the `O(D²)` assembly, the derivatives one complex `ΣN × ΣN` by `ΣN × 2n`
//! product, the kinetic gradient `O(Σ N_k N_j)`. A change of the automatic orders along a run
//! re-indexes the reference inverse instead of refactorising (`Workspace::rebase`).
//!
//! # Files
//!
//! One concern per file: `orders` (the convergence ratio of a pair, the automatic orders, the
//! size limit), `coupling` (the interaction matrices: `K̃ x` and the assembled `B`), `workspace`
//! (the per-instance state and the cache key), `frames` (rotations between configurations),
//! `reuse` (the policy, the reference test, initial guesses, re-indexing after an order change),
//! `solve` (refinement, factorisation, the stationary `M_add`), `derivatives` (`∂M/∂X` and the
//! kinetic gradient), `certificate` (positive definiteness), `velocity` (the velocity solve and
//! products, warm starts), `bordered` (its bordered iteration and preconditioner) and `lanes`
//! (the one-column products of both, bit for bit faer's without its per-call work). This file
//! holds the model and its [`AddedMass`] implementation, which delegates to the workspace.

mod bordered;
mod certificate;
mod coupling;
mod derivatives;
mod frames;
mod lanes;
mod orders;
mod reuse;
mod solve;
mod velocity;
mod workspace;

pub use orders::{
    auto_order, auto_orders, pair_ratio, slowest_pair, AUTO_PREFACTOR, AUTO_TOLERANCE,
    MAX_MATRIX_BYTES, MAX_ORDER, PRECONDITIONER_TOLERANCE,
};
pub use reuse::{Reuse, ReuseStats};

use super::{check_overlap, AddedMass, Order, VelocityOutput, VelocityProblem};
use crate::error::{Error, Result};
use nalgebra::DMatrix;
use orders::{check_orders, check_size};
use std::sync::Mutex;
use workspace::Workspace;

/// Exact added mass by the multipole series, truncated at `order` modes per cylinder.
///
/// Works for any number of non-overlapping circles of any radii at any positions. Touching or
/// overlapping circles give [`Error::Overlap`]; a fixed order outside `1..=MAX_ORDER`, or an
/// automatic order that would exceed [`MAX_ORDER`] (cylinders nearly touching), gives
/// [`Error::Input`] with key `order`.
///
/// Each instance owns its evaluation state (the factorisation reused between nearby
/// configurations, see [`Reuse`]): results depend only on the sequence of calls made on this
/// instance, never on other instances or on threads. [`Clone`] gives a copy with fresh state;
/// [`super::by_name`] returns a new instance per call (one per run).
///
/// Reference: docs/model.md §3; `docs/added_mass.md`.
#[derive(Default)]
pub struct Multipole {
    /// Truncation order; default [`Order::Auto`] (error below [`AUTO_TOLERANCE`]).
    pub order: Order,
    /// Reuse of factorisations between evaluations; default [`Reuse::default`].
    pub reuse: Reuse,
    state: Mutex<Workspace>,
}

/// The parameters only (order, reuse), not the evaluation state: what identifies the model's
/// numbers (the harness deduplicates runs by it).
impl std::fmt::Debug for Multipole {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Multipole")
            .field("order", &self.order)
            .field("reuse", &self.reuse)
            .finish()
    }
}

impl Clone for Multipole {
    fn clone(&self) -> Self {
        Multipole::with_reuse(self.order, self.reuse)
    }
}

impl PartialEq for Multipole {
    fn eq(&self, other: &Self) -> bool {
        self.order == other.order && self.reuse == other.reuse
    }
}

impl Multipole {
    /// The multipole model with the given truncation order (default reuse).
    pub fn new(order: Order) -> Self {
        Multipole::with_reuse(order, Reuse::default())
    }

    /// The multipole model with the given order and reuse policy.
    pub fn with_reuse(order: Order, reuse: Reuse) -> Self {
        Multipole {
            order,
            reuse,
            state: Mutex::new(Workspace::default()),
        }
    }

    /// Counters since construction.
    pub fn stats(&self) -> ReuseStats {
        self.lock().stats
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Workspace> {
        // A panic while holding the lock leaves at worst a stale cache key: clear it.
        self.state.lock().unwrap_or_else(|p| {
            let mut g = p.into_inner();
            g.key.clear();
            g.reference.clear();
            g
        })
    }

    /// Largest truncation order over the cylinders at this configuration (checks overlap first).
    pub fn order_for(&self, centres: &[[f64; 2]], radii: &[f64]) -> Result<usize> {
        check_overlap(centres, radii)?;
        match self.order {
            Order::Fixed(n) if (1..=MAX_ORDER).contains(&n) => Ok(n),
            Order::Fixed(n) => Err(Error::input(
                "added-mass",
                "order",
                format!("multipole order {n} outside 1..={MAX_ORDER}"),
            )),
            Order::Auto => auto_order(centres, radii),
        }
        .and_then(|order| check_size(centres.len(), order))
    }
}

impl Multipole {
    /// Orders per cylinder at this configuration into `out` (fixed: all equal; automatic:
    /// [`auto_orders`]). Does not check overlap.
    fn orders_into(&self, centres: &[[f64; 2]], radii: &[f64], out: &mut Vec<usize>) -> Result<()> {
        match self.order {
            Order::Fixed(n) if (1..=MAX_ORDER).contains(&n) => {
                out.clear();
                out.resize(centres.len(), n);
                Ok(())
            }
            Order::Fixed(n) => Err(Error::input(
                "added-mass",
                "order",
                format!("multipole order {n} outside 1..={MAX_ORDER}"),
            )),
            Order::Auto => auto_orders(centres, radii, out),
        }
    }

    /// The orders at this configuration into `ws.orders`, checked against the size limit.
    fn set_orders(&self, ws: &mut Workspace, centres: &[[f64; 2]], radii: &[f64]) -> Result<()> {
        let mut orders = std::mem::take(&mut ws.orders);
        let found = self
            .orders_into(centres, radii, &mut orders)
            .and_then(|()| check_orders(&orders));
        ws.orders = orders;
        found
    }

    /// `f` on the workspace after the overlap check and with the orders of this configuration
    /// set ([`Self::set_orders`]): the entry of the velocity solves.
    fn with_orders<T>(
        &self,
        centres: &[[f64; 2]],
        radii: &[f64],
        f: impl FnOnce(&mut Workspace) -> Result<T>,
    ) -> Result<T> {
        check_overlap(centres, radii)?;
        let mut ws = self.lock();
        self.set_orders(&mut ws, centres, radii)?;
        f(&mut ws)
    }

    /// The workspace holding the solutions at this configuration (solved unless cached).
    fn evaluate(
        &self,
        centres: &[[f64; 2]],
        radii: &[f64],
    ) -> Result<std::sync::MutexGuard<'_, Workspace>> {
        check_overlap(centres, radii)?;
        let mut ws = self.lock();
        if ws.is_for(self.order, centres, radii) {
            return Ok(ws);
        }
        self.set_orders(&mut ws, centres, radii)?;
        ws.solve(self.order, &self.reuse, centres, radii)?;
        Ok(ws)
    }
}

impl AddedMass for Multipole {
    fn name(&self) -> &str {
        "multipole"
    }

    /// 5·10⁵ steps: the series (velocity solve) costs about 0.1 ms a step with RK45 on fig. 7
    /// and up to about 1 ms with the implicit methods on the closest pairs (about a minute with
    /// RK45, minutes on fig. 5's implicit runs), above the 250 000 steps of the report's longest
    /// multipole runs (fig. 4, dt = 0.01 to t = 2500).
    fn default_max_steps(&self) -> usize {
        500_000
    }

    /// A copy with the same order and reuse and fresh evaluation state ([`Clone`]).
    fn fresh(&self) -> Option<std::sync::Arc<dyn AddedMass>> {
        Some(std::sync::Arc::new(self.clone()))
    }

    fn with_order(&self, order: Order) -> Option<std::sync::Arc<dyn AddedMass>> {
        Some(std::sync::Arc::new(Multipole::with_reuse(
            order, self.reuse,
        )))
    }

    fn matrix(&self, centres: &[[f64; 2]], radii: &[f64], m: &mut DMatrix<f64>) -> Result<()> {
        self.evaluate(centres, radii)?.matrix(m);
        Ok(())
    }

    fn matrix_and_derivatives(
        &self,
        centres: &[[f64; 2]],
        radii: &[f64],
        m: &mut DMatrix<f64>,
        dm: &mut Vec<DMatrix<f64>>,
    ) -> Result<()> {
        let mut ws = self.evaluate(centres, radii)?;
        ws.matrix(m);
        ws.finish(self.reuse.max_iterations, centres, radii)?;
        ws.derivatives(dm);
        Ok(())
    }

    fn kinetic_gradient(
        &self,
        centres: &[[f64; 2]],
        radii: &[f64],
        v: &[f64],
        g: &mut [f64],
    ) -> Result<()> {
        let mut ws = self.evaluate(centres, radii)?;
        ws.velocity_solution(v, self.reuse.max_iterations, centres, radii)?;
        ws.kinetic_gradient(g);
        Ok(())
    }

    fn solves_velocity(&self) -> bool {
        true
    }

    fn certifies_positive(&self, centres: &[[f64; 2]], radii: &[f64]) -> bool {
        let mut ws = self.lock();
        let found = self.set_orders(&mut ws, centres, radii).is_ok();
        found && self.reuse.enabled && ws.certify(&self.reuse, centres, radii)
    }

    fn solve_velocity(
        &self,
        centres: &[[f64; 2]],
        radii: &[f64],
        problem: &VelocityProblem<'_>,
        out: VelocityOutput<'_>,
    ) -> Option<Result<()>> {
        Some(self.with_orders(centres, radii, |ws| {
            ws.velocity_solve(&self.reuse, centres, radii, problem, out)
        }))
    }

    fn velocity_products(
        &self,
        centres: &[[f64; 2]],
        radii: &[f64],
        v: &[f64],
        madd_v: &mut [f64],
        mut gradient: Option<&mut [f64]>,
    ) -> Option<Result<()>> {
        Some(self.with_orders(centres, radii, |ws| {
            if ws.repeat_products(centres, radii, v, madd_v, gradient.as_deref_mut()) {
                return Ok(());
            }
            ws.products(&self.reuse, centres, radii, v, madd_v, gradient)
        }))
    }

    fn order_used(&self, centres: &[[f64; 2]], radii: &[f64]) -> Option<usize> {
        self.order_for(centres, radii).ok()
    }
}
