//! Several rings in one fluid (docs/model.md §8): the rings' own generalised coordinates,
//! concatenated in the order of the rings, and one added-mass evaluation over all their
//! cylinders, so that the far field couples every pair of cylinders whichever ring they belong
//! to and the multipole series treats the whole array.
//!
//! ```text
//! q = (q_1, …, q_R),   q_r = (x_O, y_O, Θ_1 … Θ_n) (free, centre absolute) or (Θ_1 … Θ_n) (fixed)
//! X = (r_1 … r_N)      all N = Σ n_r cylinder centres; a fixed ring turns about its pin c_r
//! M(q) = Jᵀ (M_cyl + M_add(X)) J,   J = diag(J_1, …, J_R)     (J_r: docs/model.md §2)
//! U = Σ_r U_r                        (springs join cylinders of one ring only)
//! ∂L/∂x_O = Σ_{i∈r} ½ Ẋᵀ (∂M_add/∂x_i) Ẋ                   (the fluid's force on ring r)
//! ∂L/∂Θ_m = (GẊ)_m·(−ε_r n_m Θ̇_m) + ½ Ẋᵀ (∂M_add/∂r_m · t_m) Ẋ − ∂U/∂Θ_m
//! ```
//!
//! A single ring's terms are these with `R = 1`, where the fluid force on the ring centre sums to
//! zero by translation invariance (`model::system` sets it to zero). Invariants, observations
//! and per-ring parts: [`super::rings_observe`]. Units: lengths `a`, masses `ρπa²`, time `1/ω_n`.

use super::ring::{Ring, RingKind};
use super::small_rings::SmallRings;
use crate::added_mass::{AddedMass, VelocityOutput, VelocityProblem};
use crate::error::{Error, Result};
use nalgebra::{Cholesky, DMatrix, DVector, Dyn};
use std::cell::{Cell, RefCell};
use std::sync::Arc;

/// One ring of the system and where its coordinates and cylinders sit.
#[derive(Debug, Clone, PartialEq)]
pub struct Placed {
    /// The ring (its kind: free or fixed).
    pub ring: Ring,
    /// A fixed ring's pinned centre (units a); a free ring's centre is in its coordinates, and
    /// this field is ignored.
    pub pin: [f64; 2],
    /// Index of the ring's first coordinate in `q`.
    pub(crate) q0: usize,
    /// Index of the ring's first cylinder in `X`.
    pub(crate) c0: usize,
}

impl Placed {
    /// The ring's coordinates `q_r` in the system's `q`.
    pub fn slice<'a>(&self, q: &'a [f64]) -> &'a [f64] {
        &q[self.q0..self.q0 + self.ring.dof()]
    }

    /// The ring's centre at the system coordinates `q`.
    pub fn centre(&self, q: &[f64]) -> [f64; 2] {
        match self.ring.kind {
            RingKind::Free => [q[self.q0], q[self.q0 + 1]],
            RingKind::Fixed => self.pin,
        }
    }

    /// The ring's cylinders, as a range of indices into `X`.
    pub fn cylinders(&self) -> std::ops::Range<usize> {
        self.c0..self.c0 + self.ring.n
    }
}

/// The nonzero entries `(column, ∂r_i/∂q_column)` of one cylinder's block row of `J` (at most
/// 3: a free ring's `x_O`, `y_O` and the cylinder's `Θ`) and how many there are.
type JacobianRow = ([(usize, [f64; 2]); 3], usize);

/// Scratch space of one evaluation.
#[derive(Debug, Clone)]
pub(crate) struct Workspace {
    pub(crate) centres: Vec<[f64; 2]>,
    pub(crate) tangents: Vec<[f64; 2]>,
    pub(crate) madd: DMatrix<f64>,
    /// Nonzero entries of each cylinder's block row of `J` (at most 3: free ring).
    cols: Vec<JacobianRow>,
    pub(crate) jac: DMatrix<f64>,
    /// Cholesky factor of `M` (column-major, lower triangle used).
    chol: Vec<f64>,
    pub(crate) mfull: DMatrix<f64>,
    pub(crate) xdot: Vec<f64>,
    pub(crate) gxdot: Vec<f64>,
    grad: Vec<f64>,
    du: Vec<f64>,
    pub(crate) v: DVector<f64>,
}

/// Several rings in one fluid with one added-mass model.
#[derive(Debug)]
pub struct Rings {
    pub(crate) parts: Vec<Placed>,
    pub(crate) radii: Vec<f64>,
    pub(crate) added_mass: Arc<dyn AddedMass>,
    pub(crate) ws: RefCell<Workspace>,
    /// Fixed-capacity path for a pairwise model (`model::small_rings`), else `None`.
    small: Option<SmallRings>,
    evals: Cell<usize>,
}

impl Clone for Rings {
    fn clone(&self) -> Self {
        Rings {
            parts: self.parts.clone(),
            radii: self.radii.clone(),
            added_mass: self.added_mass.clone(),
            ws: RefCell::new(self.ws.borrow().clone()),
            small: self.small.clone(),
            evals: Cell::new(0),
        }
    }
}

impl Rings {
    /// The rings (each with its pin, used by a fixed ring) in one fluid of model `added_mass`.
    pub fn new(rings: Vec<(Ring, [f64; 2])>, added_mass: Arc<dyn AddedMass>) -> Rings {
        let (mut q0, mut c0) = (0, 0);
        let mut parts = Vec::with_capacity(rings.len());
        let mut radii = Vec::new();
        for (ring, pin) in rings {
            radii.extend_from_slice(&ring.radii);
            let (d, n) = (ring.dof(), ring.n);
            parts.push(Placed { ring, pin, q0, c0 });
            q0 += d;
            c0 += n;
        }
        let (d, n) = (q0, c0);
        let ws = Workspace {
            centres: vec![[0.0; 2]; n],
            tangents: vec![[0.0; 2]; n],
            madd: DMatrix::zeros(2 * n, 2 * n),
            cols: vec![([(0, [0.0; 2]); 3], 0); n],
            jac: DMatrix::zeros(2 * n, d),
            chol: vec![0.0; d * d],
            mfull: DMatrix::zeros(d, d),
            xdot: vec![0.0; 2 * n],
            gxdot: vec![0.0; 2 * n],
            grad: vec![0.0; 2 * n],
            du: vec![0.0; d],
            v: DVector::zeros(d),
        };
        Rings {
            small: SmallRings::new(&parts, added_mass.pairwise()),
            parts,
            radii,
            added_mass,
            ws: RefCell::new(ws),
            evals: Cell::new(0),
        }
    }

    /// The rings, in order.
    pub fn parts(&self) -> &[Placed] {
        &self.parts
    }

    /// The added-mass model.
    pub fn added_mass(&self) -> &Arc<dyn AddedMass> {
        &self.added_mass
    }

    /// Radii of all cylinders, ring by ring.
    pub fn radii(&self) -> &[f64] {
        &self.radii
    }

    /// Number of generalised coordinates, `Σ_r dof_r`.
    pub fn dof(&self) -> usize {
        self.parts.iter().map(|p| p.ring.dof()).sum()
    }

    /// Whether every ring is free (then the total linear momentum is an invariant).
    pub fn all_free(&self) -> bool {
        self.parts.iter().all(|p| p.ring.kind == RingKind::Free)
    }

    /// Ring (0-based) and cylinder within it (0-based) of cylinder `k` of `X`.
    pub fn owner(&self, k: usize) -> (usize, usize) {
        let r = self
            .parts
            .iter()
            .rposition(|p| p.c0 <= k)
            .expect("cylinder index in range");
        (r, k - self.parts[r].c0)
    }

    /// Centres `r_i` and tangents `t_i` of every cylinder at `q`.
    pub(crate) fn kinematics(
        &self,
        q: &[f64],
        centres: &mut [[f64; 2]],
        tangents: &mut [[f64; 2]],
    ) {
        for p in &self.parts {
            let cyl = p.cylinders();
            let (c, t) = (&mut centres[cyl.clone()], &mut tangents[cyl]);
            p.ring.kinematics(p.slice(q), c, t);
            if p.ring.kind == RingKind::Fixed {
                for ci in c.iter_mut() {
                    ci[0] += p.pin[0];
                    ci[1] += p.pin[1];
                }
            }
        }
    }

    /// Centres of every cylinder at `q` (ring by ring).
    pub fn centres(&self, q: &[f64]) -> Vec<[f64; 2]> {
        let n = self.radii.len();
        let (mut c, mut t) = (vec![[0.0; 2]; n], vec![[0.0; 2]; n]);
        self.kinematics(q, &mut c, &mut t);
        c
    }

    /// `Ẋ = J q̇` given the tangents at `q`.
    pub(crate) fn cartesian_velocity(&self, qdot: &[f64], tangents: &[[f64; 2]], v: &mut [f64]) {
        for p in &self.parts {
            let cyl = p.cylinders();
            let vr = &mut v[2 * cyl.start..2 * cyl.end];
            p.ring.cartesian_velocity(p.slice(qdot), &tangents[cyl], vr);
        }
    }

    /// Block-diagonal `J = ∂X/∂q` into `ws.jac` from `ws.tangents`.
    fn jacobian(&self, ws: &mut Workspace) {
        ws.jac.fill(0.0);
        for p in &self.parts {
            let cyl = p.cylinders();
            let block = p.ring.jacobian_from_tangents(&ws.tangents[cyl.clone()]);
            let (r0, d) = (2 * cyl.start, p.ring.dof());
            ws.jac
                .view_mut((r0, p.q0), (2 * p.ring.n, d))
                .copy_from(&block);
        }
    }

    /// The nonzero entries of `J`'s block row of every cylinder, `(column, ∂r_i/∂q_column)`:
    /// `(x_O, e_x)`, `(y_O, e_y)` (free ring) and `(Θ_m, t_m)`, from `ws.tangents`.
    fn columns(&self, ws: &mut Workspace) {
        for p in &self.parts {
            let o = p.ring.offset();
            for m in 0..p.ring.n {
                let k = p.c0 + m;
                let c = &mut ws.cols[k];
                c.1 = 0;
                if o == 2 {
                    c.0[0] = (p.q0, [1.0, 0.0]);
                    c.0[1] = (p.q0 + 1, [0.0, 1.0]);
                    c.1 = 2;
                }
                c.0[c.1] = (p.q0 + o + m, ws.tangents[k]);
                c.1 += 1;
            }
        }
    }

    /// `ws.mfull = Jᵀ G J` with `G = M_cyl + M_add` (`fluid = false`: `M_cyl` alone), summed
    /// over the 2 × 2 blocks `G_ij`, `i ≤ j` (`G_ji = G_ijᵀ` gives the mirrored entries), and the
    /// nonzero entries of `J` ([`Rings::columns`]).
    fn assemble(&self, ws: &mut Workspace, fluid: bool) {
        self.columns(ws);
        let (n, d) = (self.radii.len(), ws.mfull.nrows());
        let m = ws.mfull.as_mut_slice();
        m.fill(0.0);
        for j in 0..n {
            let (cj, lj) = ws.cols[j];
            for i in 0..=j {
                let mut b = match fluid {
                    true => [
                        [ws.madd[(2 * i, 2 * j)], ws.madd[(2 * i, 2 * j + 1)]],
                        [ws.madd[(2 * i + 1, 2 * j)], ws.madd[(2 * i + 1, 2 * j + 1)]],
                    ],
                    false => [[0.0; 2]; 2],
                };
                if i == j {
                    let a2 = self.radii[i] * self.radii[i];
                    b[0][0] += a2;
                    b[1][1] += a2;
                }
                let (ci, li) = ws.cols[i];
                for &(col, u) in &cj[..lj] {
                    let bu = [
                        b[0][0] * u[0] + b[0][1] * u[1],
                        b[1][0] * u[0] + b[1][1] * u[1],
                    ];
                    for &(row, w) in &ci[..li] {
                        let x = w[0] * bu[0] + w[1] * bu[1];
                        m[row + col * d] += x;
                        if i != j {
                            m[col + row * d] += x;
                        }
                    }
                }
            }
        }
    }

    /// Kinematics, `J`, `M_add` and `M` at `q` into the workspace.
    pub(crate) fn prepare(&self, ws: &mut Workspace, q: &[f64]) -> Result<()> {
        self.kinematics(q, &mut ws.centres, &mut ws.tangents);
        self.added_mass
            .matrix(&ws.centres, &self.radii, &mut ws.madd)?;
        self.assemble(ws, true);
        Ok(())
    }

    /// The mass matrix `M(q)` (dof × dof, units ρπa²).
    pub fn mass_matrix(&self, q: &[f64]) -> Result<DMatrix<f64>> {
        let ws = &mut *self.ws.borrow_mut();
        self.prepare(ws, q)?;
        Ok(ws.mfull.clone())
    }

    /// The body-only mass matrix `Jᵀ M_cyl J`.
    pub fn body_mass_matrix(&self, q: &[f64]) -> DMatrix<f64> {
        let ws = &mut *self.ws.borrow_mut();
        self.kinematics(q, &mut ws.centres, &mut ws.tangents);
        self.assemble(ws, false);
        ws.mfull.clone()
    }

    /// The Cartesian added mass `M_add(X(q))` of all cylinders (2N × 2N).
    pub fn added_mass_matrix(&self, q: &[f64]) -> Result<DMatrix<f64>> {
        let mut m = DMatrix::zeros(0, 0);
        self.added_mass
            .matrix(&self.centres(q), &self.radii, &mut m)?;
        Ok(m)
    }

    /// Spring energy `U = Σ_r U_r`.
    pub fn potential(&self, q: &[f64]) -> f64 {
        self.parts
            .iter()
            .map(|p| p.ring.potential(p.slice(q)))
            .sum()
    }

    /// Cholesky solve `M ws.v = ws.v` of the assembled `ws.mfull` (`M = L Lᵀ` in a reused
    /// buffer, column-major lower triangle; dense, d ≤ a few tens).
    fn solve_mass(&self, ws: &mut Workspace) -> Result<()> {
        let d = ws.mfull.nrows();
        ws.chol.clear();
        ws.chol.extend_from_slice(ws.mfull.as_slice());
        if !cholesky_in_place(&mut ws.chol, d) {
            return Err(Error::NotPositiveDefinite {
                t: None,
                which: "mass",
                model: self.added_mass.name().to_string(),
                min_eigenvalue: ws.mfull.clone().symmetric_eigenvalues().min(),
                centres: ws.centres.clone(),
            });
        }
        let (l, x) = (&ws.chol, ws.v.as_mut_slice());
        for k in 0..d {
            let s: f64 = (0..k).map(|c| l[k + c * d] * x[c]).sum();
            x[k] = (x[k] - s) / l[k + k * d];
        }
        for k in (0..d).rev() {
            let s: f64 = (k + 1..d).map(|r| l[r + k * d] * x[r]).sum();
            x[k] = (x[k] - s) / l[k + k * d];
        }
        Ok(())
    }

    /// `ws.v = q̇ = M⁻¹p` at `q`, with `ws.xdot = Ẋ`, `ws.gxdot = GẊ` and (if `gradient`)
    /// `ws.grad = ½ Ẋᵀ ∂M_add Ẋ`: the model's own velocity solve where it has one, else `M`
    /// formed and factorised.
    fn solve_velocity(
        &self,
        ws: &mut Workspace,
        q: &[f64],
        p: &[f64],
        gradient: bool,
    ) -> Result<()> {
        if self.added_mass.solves_velocity() && self.model_velocity(ws, q, p, gradient)? {
            return Ok(());
        }
        self.prepare(ws, q)?;
        ws.v.copy_from_slice(p);
        self.solve_mass(ws)?;
        let v = std::mem::take(&mut ws.v);
        self.products_from_matrix(ws, v.as_slice(), gradient)?;
        ws.v = v;
        Ok(())
    }

    /// The model's own solve ([`AddedMass::solve_velocity`]); `Ok(false)` if it has none.
    fn model_velocity(
        &self,
        ws: &mut Workspace,
        q: &[f64],
        p: &[f64],
        gradient: bool,
    ) -> Result<bool> {
        self.kinematics(q, &mut ws.centres, &mut ws.tangents);
        self.jacobian(ws);
        self.assemble(ws, false);
        let problem = VelocityProblem {
            jacobian: &ws.jac,
            base: &ws.mfull,
            p,
        };
        let out = VelocityOutput {
            v: ws.v.as_mut_slice(),
            madd_v: &mut ws.gxdot,
            gradient: gradient.then_some(&mut ws.grad[..]),
        };
        match self
            .added_mass
            .solve_velocity(&ws.centres, &self.radii, &problem, out)
        {
            None => return Ok(false),
            Some(r) => r?,
        }
        let v = std::mem::take(&mut ws.v);
        self.cartesian_velocity(v.as_slice(), &ws.tangents, &mut ws.xdot);
        ws.v = v;
        self.add_body_momenta(ws);
        Ok(true)
    }

    /// `ws.xdot = J q̇`, `ws.gxdot = G Ẋ` from `ws.madd` and (if `gradient`) `ws.grad`.
    fn products_from_matrix(&self, ws: &mut Workspace, qdot: &[f64], gradient: bool) -> Result<()> {
        self.cartesian_velocity(qdot, &ws.tangents, &mut ws.xdot);
        for (r, g) in ws.gxdot.iter_mut().enumerate() {
            *g = ws
                .xdot
                .iter()
                .enumerate()
                .map(|(c, x)| ws.madd[(r, c)] * x)
                .sum();
        }
        self.add_body_momenta(ws);
        if gradient {
            self.added_mass
                .kinetic_gradient(&ws.centres, &self.radii, &ws.xdot, &mut ws.grad)?;
        }
        Ok(())
    }

    /// `ws.gxdot += M_cyl Ẋ`.
    fn add_body_momenta(&self, ws: &mut Workspace) {
        for (r, g) in ws.gxdot.iter_mut().enumerate() {
            let a = self.radii[r / 2];
            *g += a * a * ws.xdot[r];
        }
    }

    /// `∂L/∂q` into `f` from `ws.gxdot`, `ws.grad`, the tangents and the rates `qdot`.
    fn force(&self, ws: &mut Workspace, q: &[f64], qdot: &[f64], f: &mut [f64]) {
        for p in &self.parts {
            let (ring, o) = (&p.ring, p.ring.offset());
            let du = &mut ws.du[p.q0..p.q0 + ring.dof()];
            ring.potential_gradient(p.slice(q), du);
            let fr = &mut f[p.q0..p.q0 + ring.dof()];
            if o == 2 {
                let cyl = p.cylinders();
                fr[0] = cyl.clone().map(|i| ws.grad[2 * i]).sum();
                fr[1] = cyl.map(|i| ws.grad[2 * i + 1]).sum();
            }
            for m in 0..ring.n {
                let k = p.c0 + m;
                let t = ws.tangents[k];
                let nm = [t[1], -t[0]];
                let th_dot = qdot[p.q0 + o + m];
                let centripetal = -ring.epsilon
                    * th_dot
                    * (ws.gxdot[2 * k] * nm[0] + ws.gxdot[2 * k + 1] * nm[1]);
                let fluid = ws.grad[2 * k] * t[0] + ws.grad[2 * k + 1] * t[1];
                fr[o + m] = centripetal + fluid - du[o + m];
            }
        }
    }

    /// `q̇ = M(q)⁻¹ p`.
    pub fn velocity(&self, q: &[f64], p: &[f64], qdot: &mut [f64]) -> Result<()> {
        if let Some(()) = self.small.as_ref().and_then(|s| s.velocity(q, p, qdot)) {
            return Ok(());
        }
        let ws = &mut *self.ws.borrow_mut();
        self.solve_velocity(ws, q, p, false)?;
        qdot.copy_from_slice(ws.v.as_slice());
        Ok(())
    }

    /// `p = M(q) q̇`.
    pub fn momentum(&self, q: &[f64], qdot: &[f64]) -> Result<Vec<f64>> {
        let m = self.mass_matrix(q)?;
        Ok((m * DVector::from_column_slice(qdot)).as_slice().to_vec())
    }

    /// `∂L/∂q (q, q̇)`. Counts one evaluation.
    pub fn lagrangian_force(&self, q: &[f64], qdot: &[f64], f: &mut [f64]) -> Result<()> {
        self.evals.set(self.evals.get() + 1);
        if let Some(()) = self
            .small
            .as_ref()
            .and_then(|s| s.lagrangian_force(q, qdot, f))
        {
            return Ok(());
        }
        let ws = &mut *self.ws.borrow_mut();
        if self.added_mass.solves_velocity() {
            self.kinematics(q, &mut ws.centres, &mut ws.tangents);
            self.cartesian_velocity(qdot, &ws.tangents, &mut ws.xdot);
            let products = self.added_mass.velocity_products(
                &ws.centres,
                &self.radii,
                &ws.xdot,
                &mut ws.gxdot,
                Some(&mut ws.grad[..]),
            );
            if let Some(r) = products {
                r?;
                self.add_body_momenta(ws);
                self.force(ws, q, qdot, f);
                return Ok(());
            }
        }
        self.prepare(ws, q)?;
        self.products_from_matrix(ws, qdot, true)?;
        self.force(ws, q, qdot, f);
        Ok(())
    }

    /// Hamilton's equations `dy = (M⁻¹p, ∂L/∂q)`. Counts one evaluation.
    pub fn rhs(&self, y: &[f64], dy: &mut [f64]) -> Result<()> {
        self.evals.set(self.evals.get() + 1);
        if let Some(()) = self.small.as_ref().and_then(|s| s.rhs(y, dy)) {
            return Ok(());
        }
        let d = self.dof();
        let (q, p) = y.split_at(d);
        let (dq, dp) = dy.split_at_mut(d);
        let ws = &mut *self.ws.borrow_mut();
        self.solve_velocity(ws, q, p, true)?;
        dq.copy_from_slice(ws.v.as_slice());
        self.force(ws, q, dq, dp);
        Ok(())
    }

    /// Evaluations so far (right-hand sides and Lagrangian forces).
    pub fn evaluations(&self) -> usize {
        self.evals.get()
    }

    /// No two cylinders (of one ring or of two) overlap or touch: else [`Error::Contact`]
    /// naming both rings and cylinders (1-based).
    pub fn check_contact(&self, centres: &[[f64; 2]]) -> Result<()> {
        let n = centres.len();
        for i in 0..n {
            for j in i + 1..n {
                let d = (centres[j][0] - centres[i][0]).hypot(centres[j][1] - centres[i][1]);
                let s = self.radii[i] + self.radii[j];
                if d <= s || d.is_nan() {
                    let ((ri, ci), (rj, cj)) = (self.owner(i), self.owner(j));
                    return Err(Error::Contact {
                        t: None,
                        ring_i: ri + 1,
                        i: ci + 1,
                        ring_j: rj + 1,
                        j: cj + 1,
                        distance: d,
                        sum_radii: s,
                    });
                }
            }
        }
        Ok(())
    }

    /// No contact, and `M_add` positive definite (certified by the model, else factorised).
    pub fn check_configuration(&self, q: &[f64]) -> Result<()> {
        if let Some(()) = self.small.as_ref().and_then(|s| s.configuration_ok(q)) {
            return Ok(());
        }
        let ws = &mut *self.ws.borrow_mut();
        self.kinematics(q, &mut ws.centres, &mut ws.tangents);
        self.check_contact(&ws.centres)?;
        if self.added_mass.certifies_positive(&ws.centres, &self.radii) {
            return Ok(());
        }
        self.added_mass
            .matrix(&ws.centres, &self.radii, &mut ws.madd)?;
        if Cholesky::<f64, Dyn>::new(ws.madd.clone()).is_some() {
            return Ok(());
        }
        Err(Error::NotPositiveDefinite {
            t: None,
            which: "added-mass",
            model: self.added_mass.name().to_string(),
            min_eigenvalue: ws.madd.clone().symmetric_eigenvalues().min(),
            centres: ws.centres.clone(),
        })
    }
}

/// `a = L Lᵀ` in place (column-major `d × d`, the lower triangle becomes `L`); `false` when a
/// pivot is not positive (or not finite): `a` is not positive definite.
fn cholesky_in_place(a: &mut [f64], d: usize) -> bool {
    for k in 0..d {
        let mut p = a[k + k * d];
        for c in 0..k {
            p -= a[k + c * d] * a[k + c * d];
        }
        if !(p > 0.0 && p.is_finite()) {
            return false;
        }
        let lkk = p.sqrt();
        a[k + k * d] = lkk;
        for r in k + 1..d {
            let mut s = a[r + k * d];
            for c in 0..k {
                s -= a[r + c * d] * a[k + c * d];
            }
            a[r + k * d] = s / lkk;
        }
    }
    true
}
