//! The per-instance state of a [`super::Multipole`]: the structure of the last configuration,
//! the reference factorisation, the solutions and all scratch; the cache key and the layout of
//! the right-hand sides.

use super::bordered::Bordered;
use super::coupling::Coupling;
use super::reuse::ReuseStats;
use super::solve::Columns;
use super::velocity::Warm;
use crate::added_mass::Order;
use faer::dyn_stack::{MemBuffer, StackReq};
use faer::{c64, Mat};
use nalgebra::DMatrix;

/// Which block of columns [`Workspace::refine`] iterates: the `2n` unit-velocity systems, or
/// the one system of the current velocity (kinetic gradient).
#[derive(Clone, Copy, PartialEq)]
pub(super) enum Block {
    All,
    One,
}

/// Per-instance state: the structure of the last configuration, the reference factorisation
/// (explicit inverse of `B`) and the solutions.
pub(super) struct Workspace {
    /// `[order spec, n, centres bits…, radii bits…]` of the solutions below; empty = none.
    pub(super) key: Vec<u64>,
    /// Orders at the configuration being solved (scratch of the order rule).
    pub(super) orders: Vec<usize>,
    pub(super) coupling: Coupling,
    /// Cholesky factor scratch, and `B⁻¹` at the reference configuration (both triangles).
    pub(super) chol: Mat<f64>,
    pub(super) inv: Mat<f64>,
    /// The velocity solve's preconditioner: the inverse of `B_ref` on its first `pre_orders[k]`
    /// modes per cylinder ([`PRECONDITIONER_TOLERANCE`](super::PRECONDITIONER_TOLERANCE)), in single precision (the iteration
    /// corrects in double precision, so it still converges to the double-precision floor).
    pub(super) pre32: Mat<f32>,
    pub(super) pre_orders: Vec<usize>,
    /// Factorisation scratch.
    pub(super) mem: MemBuffer,
    /// Centres, radii and orders of the reference factorisation; empty = none.
    pub(super) reference: Vec<[f64; 2]>,
    pub(super) ref_radii: Vec<f64>,
    pub(super) ref_orders: Vec<usize>,
    /// Orders at the last factorisation (`ref_orders` follows [`Workspace::rebase`]).
    pub(super) fact_orders: Vec<usize>,
    /// `‖B‖∞` and `‖B⁻¹‖∞` at the reference configuration (scales of the residual tests).
    pub(super) ref_norm: f64,
    pub(super) inv_norm: f64,
    /// Iterations the last solve of the `2n` systems, and the last velocity solve, needed.
    pub(super) last_iterations: usize,
    pub(super) last_velocity_iterations: usize,
    /// Scaled solutions `B_ref⁻¹ R` of the `2n` unit-velocity systems at the reference, and
    /// `M_add` there (`2n × 2n`, column-major).
    pub(super) w_ref: Mat<f64>,
    pub(super) m_ref: Vec<f64>,
    /// Pair powers of the reference configuration (as `Coupling::powers`), for
    /// [`Workspace::certify`].
    pub(super) ref_powers: Vec<c64>,
    /// Recent velocity solves, oldest first (cleared when the orders change).
    pub(super) warm: std::collections::VecDeque<Warm>,
    /// Velocity-solve scratch ([`Workspace::bordered`]).
    pub(super) bordered: Bordered,
    /// `e^(i p φ)`, `p = 1..=nmax`: the rotation `φ` from the reference configuration to the
    /// current one (`B(R_φ X) = D_φ B(X) D_φᵀ`, module doc).
    pub(super) rot: Vec<c64>,
    /// Recent configurations and their scaled solutions, oldest first (same orders as `coupling`;
    /// cleared when they change).
    pub(super) recent: std::collections::VecDeque<(Vec<[f64; 2]>, Mat<f64>)>,
    /// The `2n` unit-velocity systems (`x`: scaled solutions `Ŝ^½ c`, the initial guess of the
    /// next configuration) and the one system of the velocity `V` of a kinetic gradient.
    pub(super) all: Columns,
    pub(super) one: Columns,
    /// Whether `all.x` is at the round-off floor (fresh solve or finished refinement); else it
    /// is converged only as far as the stationary matrix needs (module doc, "Solve").
    pub(super) at_floor: bool,
    /// `M_add` at this configuration (`2n × 2n`, column-major).
    pub(super) madd: Vec<f64>,
    /// Unscaled solutions `c` of the `2n` systems (interleaved re/im rows), for derivatives.
    pub(super) sol: Mat<f64>,
    /// Scratch of [`Coupling::add_coupled`].
    pub(super) t: Vec<f64>,
    pub(super) s: Vec<f64>,
    /// Derivative scratch: `G` (`ΣN × ΣN`), `C` (`ΣN × 2n`), `Y = G C`, `W_p` (`2n × 2n`).
    pub(super) g: Mat<c64>,
    pub(super) c: Mat<c64>,
    pub(super) y: Mat<c64>,
    pub(super) w: Mat<c64>,
    /// Kinetic-gradient scratch: `c(V)`, length `ΣN`, and `pj[m] c_jm` of one pair.
    pub(super) cv: Vec<c64>,
    pub(super) q: Vec<c64>,
    /// The last [`RECENT_PRODUCTS`] velocity products, inputs and outputs, oldest first
    /// ([`Workspace::repeat_products`]).
    pub(super) last_products: std::collections::VecDeque<LastProducts>,
    pub(super) stats: ReuseStats,
}

/// Velocity products remembered for repeats: two, since the trapezoidal variational rule
/// alternates `M(q1) v` and `F(q0, v)` and then asks for `F(q1, v)`.
pub(super) const RECENT_PRODUCTS: usize = 2;

/// The inputs (centres, radii, `V`) and outputs (`M_add V`, kinetic gradient) of one velocity
/// products call.
pub(super) struct LastProducts {
    pub(super) centres: Vec<[f64; 2]>,
    pub(super) radii: Vec<f64>,
    pub(super) v: Vec<f64>,
    /// The orders per cylinder and the solution `y` of `B y = R V` in the true frame.
    pub(super) orders: Vec<usize>,
    pub(super) y: Mat<f64>,
    pub(super) madd_v: Vec<f64>,
    pub(super) gradient: Vec<f64>,
}

impl std::fmt::Debug for Workspace {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Workspace")
            .field("orders", &self.coupling.orders)
            .field("stats", &self.stats)
            .finish_non_exhaustive()
    }
}

impl Default for LastProducts {
    fn default() -> Self {
        LastProducts {
            centres: Vec::new(),
            radii: Vec::new(),
            v: Vec::new(),
            orders: Vec::new(),
            y: Mat::zeros(0, 0),
            madd_v: Vec::new(),
            gradient: Vec::new(),
        }
    }
}

/// Number of recent configurations whose solutions serve as initial guesses (the stages of
/// a step and the iterates of a Newton solve revisit nearby configurations out of order).
pub(super) const RECENT: usize = 4;
impl Default for Workspace {
    fn default() -> Self {
        let z = || Mat::zeros(0, 0);
        Workspace {
            key: Vec::new(),
            orders: Vec::new(),
            coupling: Coupling::default(),
            chol: z(),
            inv: z(),
            pre32: Mat::zeros(0, 0),
            pre_orders: Vec::new(),
            mem: MemBuffer::new(StackReq::empty()),
            reference: Vec::new(),
            ref_radii: Vec::new(),
            ref_orders: Vec::new(),
            fact_orders: Vec::new(),
            ref_norm: 0.0,
            inv_norm: 0.0,
            last_iterations: 0,
            last_velocity_iterations: 0,
            w_ref: z(),
            m_ref: Vec::new(),
            bordered: Bordered::default(),
            warm: Default::default(),
            ref_powers: Vec::new(),
            rot: Vec::new(),
            recent: Default::default(),
            all: Columns::new(),
            one: Columns::new(),
            at_floor: false,
            madd: Vec::new(),
            sol: z(),
            t: Vec::new(),
            s: Vec::new(),
            g: Mat::zeros(0, 0),
            c: Mat::zeros(0, 0),
            y: Mat::zeros(0, 0),
            w: Mat::zeros(0, 0),
            cv: Vec::new(),
            q: Vec::new(),
            last_products: Default::default(),
            stats: ReuseStats::default(),
        }
    }
}

/// The key of a configuration: `order` (0 for automatic), `n`, the bits of centres and radii.
pub(super) fn key_of(order: Order, centres: &[[f64; 2]], radii: &[f64], key: &mut Vec<u64>) {
    key.clear();
    key.push(match order {
        Order::Auto => 0,
        Order::Fixed(n) => n as u64,
    });
    key.push(centres.len() as u64);
    key.extend(centres.iter().flat_map(|c| c.iter()).map(|v| v.to_bits()));
    key.extend(radii.iter().map(|r| r.to_bits()));
}

impl Workspace {
    pub(super) fn is_for(&self, order: Order, centres: &[[f64; 2]], radii: &[f64]) -> bool {
        let n = centres.len();
        let spec = match order {
            Order::Auto => 0,
            Order::Fixed(n) => n as u64,
        };
        if self.key.len() != 2 + 3 * n || self.key[0] != spec || self.key[1] != n as u64 {
            return false;
        }
        let cs = centres.iter().flat_map(|c| c.iter());
        cs.chain(radii.iter())
            .zip(&self.key[2..])
            .all(|(v, k)| v.to_bits() == *k)
    }

    /// The structure at this configuration and the right-hand sides `−a_l U_l` in mode 1; buffers
    /// are zeroed, and the recent solutions dropped, when the orders change (the reference
    /// keeps its own orders, checked by [`Self::near_reference`]).
    pub(super) fn layout(&mut self, centres: &[[f64; 2]], radii: &[f64]) {
        let n = centres.len();
        let same = self.coupling.orders == self.orders && self.coupling.n == n;
        self.coupling.set(&self.orders, centres, radii);
        let dim = 2 * self.coupling.modes();
        if !same || self.all.x.nrows() != dim || self.all.x.ncols() != 2 * n {
            self.all.shape(dim, 2 * n, true);
            self.one.shape(dim, 1, true);
            self.sol = Mat::zeros(dim, 2 * n);
            self.recent.clear();
            self.warm.clear();
        }
        for (l, a) in radii.iter().enumerate() {
            let r = 2 * self.coupling.offsets[l];
            self.all.rhs[(r, 2 * l)] = -a;
            self.all.rhs[(r + 1, 2 * l + 1)] = -a;
        }
    }

    /// `M_add` from the cached solve.
    pub(super) fn matrix(&self, m: &mut DMatrix<f64>) {
        let n2 = 2 * self.coupling.n;
        if m.nrows() != n2 || m.ncols() != n2 {
            *m = DMatrix::zeros(n2, n2);
        }
        m.as_mut_slice().copy_from_slice(&self.madd);
    }
}
