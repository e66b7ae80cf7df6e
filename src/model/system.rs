//! The mechanical system: a [`Ring`], an added-mass model and an optional rigid lock
//! (docs/model.md §3–6). Everything an integrator needs goes through here:
//!
//! ```text
//! M(q) = Jᵀ (M_cyl + M_add(X)) J                  mass matrix (units ρπa²)
//! L(q, q̇) = ½ q̇ᵀ M(q) q̇ − U(q)                     Lagrangian
//! q̇ = M(q)⁻¹ p,   ṗ = ∂L/∂q (q, q̇)                 Hamilton's equations (docs/model.md §4)
//! ∂L/∂Θ_m = (GẊ)_m·(−ε n_m Θ̇_m) + ½ Ẋᵀ (∂M_add/∂r_m · t_m) Ẋ − ∂U/∂Θ_m,   ∂L/∂x0 = ∂L/∂y0 = 0
//! ```
//!
//! with `G = M_cyl + M_add`, `n_m = (cos φ_m, sin φ_m)`. The locked variant (k → ∞) uses the
//! reduced coordinates `q_r = (x0, y0, Θ)` (or `Θ` for a fixed ring) and `Q = B q_r`; then
//! `M_r = Bᵀ M(Bq) B` and `∂L_r/∂q_r = Bᵀ ∂L/∂Q`. The system's own coordinates are the reduced
//! ones; observations ([`Observation`]) are always in the full coordinates of the ring.

use super::ring::{Ring, RingKind};
use super::small::Small;
use crate::added_mass::{check_overlap, AddedMass, VelocityOutput, VelocityProblem};
use crate::dynamics::{Invariants, Mechanical, MomentumMap, Observation, VectorField};
use crate::error::{Error, Result};
use nalgebra::{Cholesky, DMatrix, DVector, Dyn};
use std::cell::{Cell, RefCell};
use std::sync::Arc;

/// Scratch space reused by every evaluation (no allocation in the right-hand side).
#[derive(Debug, Clone)]
struct Workspace {
    centres: Vec<[f64; 2]>,
    tangents: Vec<[f64; 2]>,
    madd: DMatrix<f64>,
    mfull: DMatrix<f64>,
    chol: Option<DMatrix<f64>>,
    /// Cholesky buffer of the positive-definiteness check of `M_add`.
    pd: Option<DMatrix<f64>>,
    qfull: Vec<f64>,
    qdot_full: Vec<f64>,
    force_full: Vec<f64>,
    xdot: Vec<f64>,
    gxdot: Vec<f64>,
    grad: Vec<f64>,
    du: Vec<f64>,
    rhs: DVector<f64>,
}

/// A ring with an added-mass model, deformable or locked.
#[derive(Debug)]
pub struct System {
    ring: Ring,
    added_mass: Arc<dyn AddedMass>,
    /// `Q = B q` for the locked ring (`dof_full × dof`), `None` for the deformable ring.
    lock: Option<DMatrix<f64>>,
    /// Fixed-size path for small rings with a pairwise model (`model::small`), else `None`.
    small: Option<Small>,
    ws: RefCell<Workspace>,
    rhs_evals: Cell<usize>,
}

impl Clone for System {
    fn clone(&self) -> Self {
        System {
            ring: self.ring.clone(),
            added_mass: self.added_mass.clone(),
            lock: self.lock.clone(),
            small: self.small.clone(),
            ws: RefCell::new(self.ws.borrow().clone()),
            rhs_evals: Cell::new(0),
        }
    }
}

impl System {
    /// The deformable ring with the given added-mass model (`coupled` or `decoupled` variant).
    pub fn new(ring: Ring, added_mass: Arc<dyn AddedMass>) -> System {
        let n = ring.n;
        let dof = ring.dof();
        let ws = Workspace {
            centres: vec![[0.0; 2]; n],
            tangents: vec![[0.0; 2]; n],
            madd: DMatrix::zeros(2 * n, 2 * n),
            mfull: DMatrix::zeros(dof, dof),
            chol: Some(DMatrix::zeros(dof, dof)),
            pd: Some(DMatrix::zeros(2 * n, 2 * n)),
            qfull: vec![0.0; dof],
            qdot_full: vec![0.0; dof],
            force_full: vec![0.0; dof],
            xdot: vec![0.0; 2 * n],
            gxdot: vec![0.0; 2 * n],
            grad: vec![0.0; 2 * n],
            du: vec![0.0; dof],
            rhs: DVector::zeros(dof),
        };
        System {
            small: Small::new(&ring, added_mass.pairwise(), false),
            ring,
            added_mass,
            lock: None,
            ws: RefCell::new(ws),
            rhs_evals: Cell::new(0),
        }
    }

    /// The locked ring (all `Θ_i` equal, docs/model.md §6): coordinates `(x0, y0, Θ)` or `(Θ)`.
    pub fn locked(ring: Ring, added_mass: Arc<dyn AddedMass>) -> System {
        let o = ring.offset();
        let mut b = DMatrix::zeros(ring.dof(), o + 1);
        for k in 0..o {
            b[(k, k)] = 1.0;
        }
        for i in 0..ring.n {
            b[(o + i, o)] = 1.0;
        }
        let small = Small::new(&ring, added_mass.pairwise(), true);
        let mut s = System::new(ring, added_mass);
        s.small = small;
        s.ws.get_mut().chol = Some(DMatrix::zeros(o + 1, o + 1));
        s.ws.get_mut().rhs = DVector::zeros(o + 1);
        s.lock = Some(b);
        s
    }

    /// The ring.
    pub fn ring(&self) -> &Ring {
        &self.ring
    }

    /// The added-mass model.
    pub fn added_mass(&self) -> &Arc<dyn AddedMass> {
        &self.added_mass
    }

    /// Whether this is the locked (rigid) ring.
    pub fn is_locked(&self) -> bool {
        self.lock.is_some()
    }

    /// Number of the system's own coordinates (reduced when locked).
    pub fn dof(&self) -> usize {
        self.lock.as_ref().map_or(self.ring.dof(), |b| b.ncols())
    }

    /// Length of the state `y = (q, p)`.
    pub fn state_len(&self) -> usize {
        2 * self.dof()
    }

    /// Vector-field evaluations so far: calls of [`System::rhs`] and of
    /// [`System::lagrangian_force`] (each costs about one right-hand side), so that explicit,
    /// implicit and variational methods are compared on one work measure.
    pub fn rhs_evals(&self) -> usize {
        self.rhs_evals.get()
    }

    /// Reset the evaluation counter.
    pub fn reset_rhs_evals(&self) {
        self.rhs_evals.set(0);
    }

    /// Full coordinates `Q = B q` (a copy of `q` for the deformable ring).
    pub fn expand(&self, q: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; self.ring.dof()];
        self.expand_into(q, &mut out);
        out
    }

    fn expand_into(&self, q: &[f64], out: &mut [f64]) {
        match &self.lock {
            None => out.copy_from_slice(q),
            Some(b) => {
                for (r, o) in out.iter_mut().enumerate() {
                    *o = (0..b.ncols()).map(|c| b[(r, c)] * q[c]).sum();
                }
            }
        }
    }

    /// `Bᵀ f` (a copy of `f` for the deformable ring).
    fn reduce_into(&self, f: &[f64], out: &mut [f64]) {
        match &self.lock {
            None => out.copy_from_slice(f),
            Some(b) => {
                for (c, o) in out.iter_mut().enumerate() {
                    *o = (0..b.nrows()).map(|r| b[(r, c)] * f[r]).sum();
                }
            }
        }
    }

    /// Reduced coordinates of a full configuration: the locked ring takes `Θ = mean Θ_i`.
    pub fn restrict(&self, qfull: &[f64]) -> Vec<f64> {
        match &self.lock {
            None => qfull.to_vec(),
            Some(_) => {
                let o = self.ring.offset();
                let mut q = qfull[..o].to_vec();
                q.push(qfull[o..].iter().sum::<f64>() / self.ring.n as f64);
                q
            }
        }
    }

    fn reduce_matrix(&self, m: &DMatrix<f64>) -> DMatrix<f64> {
        match &self.lock {
            None => m.clone(),
            Some(b) => b.transpose() * m * b,
        }
    }

    /// `M_full = Jᵀ G J` with `G = M_cyl + madd` (pass `madd = None` for `M_cyl` alone), using
    /// the block structure of `J` (docs/model.md §2).
    fn assemble(
        ring: &Ring,
        tangents: &[[f64; 2]],
        madd: Option<&DMatrix<f64>>,
        m: &mut DMatrix<f64>,
    ) {
        let n = ring.n;
        let o = ring.offset();
        let g = |i: usize, j: usize, r: usize, c: usize| -> f64 {
            let a = madd.map_or(0.0, |ma| ma[(2 * i + r, 2 * j + c)]);
            if i == j && r == c {
                a + ring.radii[i] * ring.radii[i]
            } else {
                a
            }
        };
        m.fill(0.0);
        for j in 0..n {
            let tj = tangents[j];
            let mut colsum = [[0.0; 2]; 2];
            for i in 0..n {
                let ti = tangents[i];
                let b = [
                    [g(i, j, 0, 0), g(i, j, 0, 1)],
                    [g(i, j, 1, 0), g(i, j, 1, 1)],
                ];
                let btj = [
                    b[0][0] * tj[0] + b[0][1] * tj[1],
                    b[1][0] * tj[0] + b[1][1] * tj[1],
                ];
                m[(o + i, o + j)] = ti[0] * btj[0] + ti[1] * btj[1];
                if o == 2 {
                    for r in 0..2 {
                        for c in 0..2 {
                            colsum[r][c] += b[r][c];
                        }
                    }
                }
            }
            if o == 2 {
                for r in 0..2 {
                    for c in 0..2 {
                        m[(r, c)] += colsum[r][c];
                    }
                    let v = colsum[r][0] * tj[0] + colsum[r][1] * tj[1];
                    m[(r, o + j)] = v;
                    m[(o + j, r)] = v;
                }
            }
        }
    }

    /// Cartesian centres at the system coordinates `q`.
    pub fn centres(&self, q: &[f64]) -> Vec<[f64; 2]> {
        self.ring.centres(&self.expand(q))
    }

    /// Cartesian added-mass matrix `M_add(X(q))` (2n × 2n).
    pub fn added_mass_matrix(&self, q: &[f64]) -> Result<DMatrix<f64>> {
        let mut m = DMatrix::zeros(0, 0);
        self.added_mass
            .matrix(&self.centres(q), &self.ring.radii, &mut m)?;
        Ok(m)
    }

    /// The mass matrix `M(q)` in the system's coordinates.
    pub fn mass_matrix(&self, q: &[f64]) -> Result<DMatrix<f64>> {
        let qf = self.expand(q);
        let dof = self.ring.dof();
        let (mut c, mut t) = (vec![[0.0; 2]; self.ring.n], vec![[0.0; 2]; self.ring.n]);
        self.ring.kinematics(&qf, &mut c, &mut t);
        let mut madd = DMatrix::zeros(0, 0);
        self.added_mass.matrix(&c, &self.ring.radii, &mut madd)?;
        let mut m = DMatrix::zeros(dof, dof);
        Self::assemble(&self.ring, &t, Some(&madd), &mut m);
        Ok(self.reduce_matrix(&m))
    }

    /// The body-only mass matrix `Jᵀ M_cyl J` in the system's coordinates.
    pub fn body_mass_matrix(&self, q: &[f64]) -> DMatrix<f64> {
        let qf = self.expand(q);
        let dof = self.ring.dof();
        let (mut c, mut t) = (vec![[0.0; 2]; self.ring.n], vec![[0.0; 2]; self.ring.n]);
        self.ring.kinematics(&qf, &mut c, &mut t);
        let mut m = DMatrix::zeros(dof, dof);
        Self::assemble(&self.ring, &t, None, &mut m);
        self.reduce_matrix(&m)
    }

    /// Exact `∂M/∂q_k` for every system coordinate k (docs/model.md §4):
    /// `∂M/∂Θ_m = ∂Jᵀ G J + Jᵀ G ∂J + Jᵀ (∂G/∂Θ_m) J`, `∂J/∂Θ_m` = `−ε n_m` in block row m,
    /// `∂G/∂Θ_m = t_m · ∂M_add/∂r_m`; `∂M/∂x0 = ∂M/∂y0 = 0`. Locked: `Σ_l B_lk Bᵀ ∂M/∂Q_l B`.
    pub fn mass_matrix_derivatives(&self, q: &[f64]) -> Result<Vec<DMatrix<f64>>> {
        let ring = &self.ring;
        let (n, o, dof) = (ring.n, ring.offset(), ring.dof());
        let qf = self.expand(q);
        let (mut c, mut t) = (vec![[0.0; 2]; n], vec![[0.0; 2]; n]);
        ring.kinematics(&qf, &mut c, &mut t);
        let (mut madd, mut dadd) = (DMatrix::zeros(0, 0), Vec::new());
        self.added_mass
            .matrix_and_derivatives(&c, &ring.radii, &mut madd, &mut dadd)?;
        let mut g = madd.clone();
        for i in 0..n {
            let a2 = ring.radii[i] * ring.radii[i];
            g[(2 * i, 2 * i)] += a2;
            g[(2 * i + 1, 2 * i + 1)] += a2;
        }
        let jac = ring.jacobian_from_tangents(&t);
        let mut full = vec![DMatrix::zeros(dof, dof); dof];
        for m in 0..n {
            let mut dj = DMatrix::zeros(2 * n, dof);
            // n_m = (cos φ, sin φ) = (t_y, −t_x)
            dj[(2 * m, o + m)] = -ring.epsilon * t[m][1];
            dj[(2 * m + 1, o + m)] = ring.epsilon * t[m][0];
            let dg = &dadd[2 * m] * t[m][0] + &dadd[2 * m + 1] * t[m][1];
            let gj = &g * &jac;
            let term = dj.transpose() * &gj;
            full[o + m] = &term + term.transpose() + jac.transpose() * dg * &jac;
        }
        Ok(match &self.lock {
            None => full,
            Some(b) => (0..b.ncols())
                .map(|k| {
                    let mut acc = DMatrix::zeros(dof, dof);
                    for (l, dm) in full.iter().enumerate() {
                        if b[(l, k)] != 0.0 {
                            acc += dm * b[(l, k)];
                        }
                    }
                    b.transpose() * acc * b
                })
                .collect(),
        })
    }

    /// Spring energy `U(q)`.
    pub fn potential(&self, q: &[f64]) -> f64 {
        self.ring.potential(&self.expand(q))
    }

    /// Lagrangian `L = ½ q̇ᵀ M q̇ − U`.
    pub fn lagrangian(&self, q: &[f64], qdot: &[f64]) -> Result<f64> {
        let m = self.mass_matrix(q)?;
        let v = DVector::from_column_slice(qdot);
        Ok(0.5 * v.dot(&(&m * &v)) - self.potential(q))
    }

    /// `ws.qfull`, `ws.centres` and `ws.tangents` at the system coordinates `q`.
    fn locate(&self, ws: &mut Workspace, q: &[f64]) {
        self.expand_into(q, &mut ws.qfull);
        self.ring
            .kinematics(&ws.qfull, &mut ws.centres, &mut ws.tangents);
    }

    /// Fill `ws.centres`, `ws.tangents`, `ws.madd` and the full mass matrix at `q`.
    fn prepare(&self, ws: &mut Workspace, q: &[f64]) -> Result<()> {
        self.locate(ws, q);
        self.added_mass
            .matrix(&ws.centres, &self.ring.radii, &mut ws.madd)?;
        Self::assemble(&self.ring, &ws.tangents, Some(&ws.madd), &mut ws.mfull);
        Ok(())
    }

    /// Factor the (reduced) mass matrix held in the workspace and solve `M x = ws.rhs` in place.
    fn solve_mass(&self, ws: &mut Workspace) -> Result<()> {
        // A failed factorisation consumed the buffer: allocate one of the right shape (the
        // integrator may evaluate again after an error, e.g. in the next stage of a step).
        let mut buf = ws.chol.take().unwrap_or_else(|| DMatrix::zeros(0, 0));
        match &self.lock {
            None if buf.shape() == ws.mfull.shape() => buf.copy_from(&ws.mfull),
            None => buf = ws.mfull.clone(),
            Some(b) => buf = b.transpose() * &ws.mfull * b,
        }
        match Cholesky::<f64, Dyn>::new(buf) {
            Some(ch) => {
                ch.solve_mut(&mut ws.rhs);
                ws.chol = Some(ch.unpack_dirty());
                Ok(())
            }
            None => {
                let m = self.reduce_matrix(&ws.mfull);
                Err(Error::NotPositiveDefinite {
                    t: None,
                    which: "mass",
                    model: self.added_mass.name().to_string(),
                    min_eigenvalue: m.symmetric_eigenvalues().min(),
                    centres: ws.centres.clone(),
                })
            }
        }
    }

    /// `∂L/∂Q` in full coordinates into `ws.force_full`, given `ws.qfull`, kinematics, `ws.madd`
    /// and `ws.qdot_full`.
    fn force_full(&self, ws: &mut Workspace) -> Result<()> {
        let ring = &self.ring;
        let n = ring.n;
        ring.cartesian_velocity(&ws.qdot_full, &ws.tangents, &mut ws.xdot);
        for r in 0..2 * n {
            let i = r / 2;
            let mut s = ring.radii[i] * ring.radii[i] * ws.xdot[r];
            for c in 0..2 * n {
                s += ws.madd[(r, c)] * ws.xdot[c];
            }
            ws.gxdot[r] = s;
        }
        self.added_mass
            .kinetic_gradient(&ws.centres, &ring.radii, &ws.xdot, &mut ws.grad)?;
        self.force_from_products(ws);
        Ok(())
    }

    /// `∂L/∂Q` into `ws.force_full` from `ws.gxdot = G Ẋ` and `ws.grad = ½ Ẋᵀ ∂M_add Ẋ`.
    fn force_from_products(&self, ws: &mut Workspace) {
        let ring = &self.ring;
        let (n, o, eps) = (ring.n, ring.offset(), ring.epsilon);
        ring.potential_gradient(&ws.qfull, &mut ws.du);
        ws.force_full[..o].fill(0.0);
        for m in 0..n {
            let t = ws.tangents[m];
            let nm = [t[1], -t[0]];
            let th_dot = ws.qdot_full[o + m];
            let centripetal =
                -eps * th_dot * (ws.gxdot[2 * m] * nm[0] + ws.gxdot[2 * m + 1] * nm[1]);
            let fluid = ws.grad[2 * m] * t[0] + ws.grad[2 * m + 1] * t[1];
            ws.force_full[o + m] = centripetal + fluid - ws.du[o + m];
        }
    }

    /// The model's own velocity solve ([`AddedMass::solve_velocity`]) at `q`: `ws.rhs = q̇`,
    /// `ws.qfull`, kinematics, `ws.qdot_full`, `ws.xdot = Ẋ`, `ws.gxdot = G Ẋ` and (if
    /// `gradient`) `ws.grad`. `Ok(false)` when the model has none (the caller forms `M`).
    fn model_velocity(
        &self,
        ws: &mut Workspace,
        q: &[f64],
        p: &[f64],
        gradient: bool,
    ) -> Result<bool> {
        if !self.added_mass.solves_velocity() {
            return Ok(false);
        }
        let ring = &self.ring;
        self.locate(ws, q);
        let jfull = ring.jacobian_from_tangents(&ws.tangents);
        Self::assemble(ring, &ws.tangents, None, &mut ws.mfull);
        let locked;
        let (jacobian, base) = match &self.lock {
            None => (jfull, &ws.mfull),
            Some(b) => {
                locked = b.transpose() * &ws.mfull * b;
                (jfull * b, &locked)
            }
        };
        let problem = VelocityProblem {
            jacobian: &jacobian,
            base,
            p,
        };
        let out = VelocityOutput {
            v: ws.rhs.as_mut_slice(),
            madd_v: &mut ws.gxdot,
            gradient: gradient.then_some(&mut ws.grad[..]),
        };
        match self
            .added_mass
            .solve_velocity(&ws.centres, &ring.radii, &problem, out)
        {
            None => return Ok(false),
            Some(r) => r?,
        }
        let v = std::mem::take(&mut ws.rhs);
        self.set_rates(ws, v.as_slice());
        ws.rhs = v;
        self.add_body_momenta(ws);
        Ok(true)
    }

    /// `ws.qdot_full` and `ws.xdot = Ẋ` from the system's rates (kinematics at hand).
    fn set_rates(&self, ws: &mut Workspace, qdot: &[f64]) {
        let mut qd = std::mem::take(&mut ws.qdot_full);
        self.expand_into(qdot, &mut qd);
        ws.qdot_full = qd;
        self.ring
            .cartesian_velocity(&ws.qdot_full, &ws.tangents, &mut ws.xdot);
    }

    /// `ws.gxdot += M_cyl Ẋ` (from `M_add Ẋ` to `G Ẋ`).
    fn add_body_momenta(&self, ws: &mut Workspace) {
        for (r, g) in ws.gxdot.iter_mut().enumerate() {
            let a = self.ring.radii[r / 2];
            *g += a * a * ws.xdot[r];
        }
    }

    /// `q̇ = M(q)⁻¹ p`.
    pub fn velocity(&self, q: &[f64], p: &[f64], qdot: &mut [f64]) -> Result<()> {
        if let Some(()) = self.small.as_ref().and_then(|s| s.velocity(q, p, qdot)) {
            return Ok(());
        }
        let ws = &mut *self.ws.borrow_mut();
        if !self.model_velocity(ws, q, p, false)? {
            self.prepare(ws, q)?;
            ws.rhs.copy_from_slice(p);
            self.solve_mass(ws)?;
        }
        qdot.copy_from_slice(ws.rhs.as_slice());
        Ok(())
    }

    /// `p = M(q) q̇`.
    pub fn momentum(&self, q: &[f64], qdot: &[f64]) -> Result<Vec<f64>> {
        {
            let ws = &mut *self.ws.borrow_mut();
            if self.model_products(ws, q, qdot, false)? {
                // p = Bᵀ Jᵀ G Ẋ.
                let jac = self.ring.jacobian_from_tangents(&ws.tangents);
                let pf = jac.tr_mul(&DVector::from_column_slice(&ws.gxdot));
                let mut p = vec![0.0; self.dof()];
                self.reduce_into(pf.as_slice(), &mut p);
                return Ok(p);
            }
        }
        let m = self.mass_matrix(q)?;
        Ok((m * DVector::from_column_slice(qdot)).as_slice().to_vec())
    }

    /// `∂L/∂q (q, q̇)` in the system's coordinates (the generalised force, docs/model.md §4). Counts
    /// one evaluation (see [`System::rhs_evals`]).
    pub fn lagrangian_force(&self, q: &[f64], qdot: &[f64], f: &mut [f64]) -> Result<()> {
        self.rhs_evals.set(self.rhs_evals.get() + 1);
        if let Some(()) = self
            .small
            .as_ref()
            .and_then(|s| s.lagrangian_force(q, qdot, f))
        {
            return Ok(());
        }
        let ws = &mut *self.ws.borrow_mut();
        if self.model_products(ws, q, qdot, true)? {
            self.force_from_products(ws);
        } else {
            self.prepare(ws, q)?;
            let mut qd = std::mem::take(&mut ws.qdot_full);
            self.expand_into(qdot, &mut qd);
            ws.qdot_full = qd;
            self.force_full(ws)?;
        }
        self.reduce_into(&ws.force_full, f);
        Ok(())
    }

    /// The model's own products at `(q, q̇)` ([`AddedMass::velocity_products`]): `ws.qfull`,
    /// kinematics, `ws.qdot_full`, `ws.xdot = Ẋ`, `ws.gxdot = G Ẋ` and (if `gradient`)
    /// `ws.grad`. `Ok(false)` when the model has none (the caller forms `M`).
    fn model_products(
        &self,
        ws: &mut Workspace,
        q: &[f64],
        qdot: &[f64],
        gradient: bool,
    ) -> Result<bool> {
        if !self.added_mass.solves_velocity() {
            return Ok(false);
        }
        let ring = &self.ring;
        self.locate(ws, q);
        self.set_rates(ws, qdot);
        let grad = gradient.then_some(&mut ws.grad[..]);
        let products = self.added_mass.velocity_products(
            &ws.centres,
            &ring.radii,
            &ws.xdot,
            &mut ws.gxdot,
            grad,
        );
        match products {
            None => return Ok(false),
            Some(r) => r?,
        }
        self.add_body_momenta(ws);
        Ok(true)
    }

    /// Hamilton's equations: `y = (q, p)`, `dy = (M⁻¹p, ∂L/∂q)`. Counts one evaluation.
    pub fn rhs(&self, y: &[f64], dy: &mut [f64]) -> Result<()> {
        self.rhs_evals.set(self.rhs_evals.get() + 1);
        if let Some(()) = self.small.as_ref().and_then(|s| s.rhs(y, dy)) {
            return Ok(());
        }
        let d = self.dof();
        let (q, p) = y.split_at(d);
        let ws = &mut *self.ws.borrow_mut();
        let (dq, dp) = dy.split_at_mut(d);
        if self.model_velocity(ws, q, p, true)? {
            dq.copy_from_slice(ws.rhs.as_slice());
            self.force_from_products(ws);
        } else {
            self.prepare(ws, q)?;
            ws.rhs.copy_from_slice(p);
            self.solve_mass(ws)?;
            dq.copy_from_slice(ws.rhs.as_slice());
            let mut qd = std::mem::take(&mut ws.qdot_full);
            self.expand_into(dq, &mut qd);
            ws.qdot_full = qd;
            self.force_full(ws)?;
        }
        self.reduce_into(&ws.force_full, dp);
        Ok(())
    }

    /// Configuration checks done at every accepted step: no overlap, and the Cartesian added-mass
    /// matrix positive definite (the fluid kinetic energy ½ẊᵀM_addẊ must be positive; the
    /// far-field formula can violate this before the cylinders touch). On the fast path a cheap
    /// sufficient condition decides first (`model::small`, docs/monitoring.md); only when it is
    /// inconclusive is `M_add` factorised.
    pub fn check_configuration(&self, q: &[f64]) -> Result<()> {
        if let Some(()) = self.small.as_ref().and_then(|s| s.configuration_ok(q)) {
            return Ok(());
        }
        let ws = &mut *self.ws.borrow_mut();
        self.locate(ws, q);
        check_overlap(&ws.centres, &self.ring.radii)?;
        if self
            .added_mass
            .certifies_positive(&ws.centres, &self.ring.radii)
        {
            return Ok(());
        }
        self.added_mass
            .matrix(&ws.centres, &self.ring.radii, &mut ws.madd)?;
        let mut buf = ws.pd.take().unwrap_or_else(|| DMatrix::zeros(0, 0));
        if buf.shape() == ws.madd.shape() {
            buf.copy_from(&ws.madd);
        } else {
            buf = ws.madd.clone();
        }
        match Cholesky::<f64, Dyn>::new(buf) {
            Some(ch) => {
                ws.pd = Some(ch.unpack_dirty());
                Ok(())
            }
            None => Err(Error::NotPositiveDefinite {
                t: None,
                which: "added-mass",
                model: self.added_mass.name().to_string(),
                min_eigenvalue: ws.madd.clone().symmetric_eigenvalues().min(),
                centres: ws.centres.clone(),
            }),
        }
    }

    /// The total invariants of `y = (q, p)` (docs/model.md §5) without a second factorisation when the
    /// caller has the rates `q̇ = M⁻¹p` (e.g. the first-same-as-last stage of an explicit step):
    /// `E = ½ q̇·p + U(q)`, `h = ε⁻¹ Σ p_Θ + x0 p_y − y0 p_x`, `(p_x, p_y) = (p_0, p_1)` (free ring).
    /// The same quantities as [`System::observe`]`.total`, which goes through `M q̇`.
    pub fn invariants(&self, y: &[f64], qdot: Option<&[f64]>) -> Result<Invariants> {
        let d = self.dof();
        let (q, p) = y.split_at(d);
        let tmp;
        let qd = match qdot {
            Some(v) => v,
            None => {
                let mut v = vec![0.0; d];
                self.velocity(q, p, &mut v)?;
                tmp = v;
                &tmp
            }
        };
        let o = self.ring.offset();
        // Locked: all Θ_i equal, the springs are unstretched.
        let u = if self.is_locked() {
            0.0
        } else {
            self.ring.potential(q)
        };
        let kinetic = 0.5 * qd.iter().zip(p).map(|(a, b)| a * b).sum::<f64>();
        let free = self.ring.kind == RingKind::Free;
        let (px, py) = if free { (p[0], p[1]) } else { (0.0, 0.0) };
        let r0 = self.ring.centre(q);
        let h = p[o..].iter().sum::<f64>() / self.ring.epsilon + r0[0] * py - r0[1] * px;
        Ok(Invariants {
            energy: kinetic + u,
            h,
            px: free.then_some(px),
            py: free.then_some(py),
        })
    }

    /// Invariants and diagnostics of the state `(q, p)` (system coordinates), docs/model.md §5.
    pub fn observe(&self, q: &[f64], p: &[f64]) -> Result<Observation> {
        let mut qd = vec![0.0; self.dof()];
        // The fast path gives the kinematics with the rates, from one frame.
        let fast = self.small.as_ref().and_then(|s| {
            let ws = &mut *self.ws.borrow_mut();
            s.velocity_kinematics(q, p, &mut qd, &mut ws.centres, &mut ws.tangents)
        });
        if fast.is_none() {
            self.velocity(q, p, &mut qd)?;
        }
        let ws = &mut *self.ws.borrow_mut();
        let ring = &self.ring;
        let (n, o, full) = (ring.n, ring.offset(), ring.dof());
        let qdf = if self.is_locked() {
            let mut v = vec![0.0; full];
            self.expand_into(&qd, &mut v);
            v
        } else {
            qd
        };
        // The deformable ring's momenta are the state's own; the locked ring's full momenta are
        // `M(Q) Q̇` (its state holds only `Bᵀ p`).
        let pf: Vec<f64> = if self.is_locked() {
            self.prepare(ws, q)?;
            (0..full)
                .map(|r| (0..full).map(|c| ws.mfull[(r, c)] * qdf[c]).sum())
                .collect()
        } else {
            self.expand_into(q, &mut ws.qfull);
            if fast.is_none() {
                ring.kinematics(&ws.qfull, &mut ws.centres, &mut ws.tangents);
            }
            p.to_vec()
        };
        ring.cartesian_velocity(&qdf, &ws.tangents, &mut ws.xdot);
        let (c, v) = (&ws.centres, &ws.xdot);
        let u = ring.potential(&ws.qfull);
        let r0 = ring.centre(&ws.qfull);
        let free = ring.kind == RingKind::Free;
        let energy = 0.5 * qdf.iter().zip(&pf).map(|(a, b)| a * b).sum::<f64>() + u;
        let sum_ptheta: f64 = pf[o..].iter().sum();
        let (px, py) = if free { (pf[0], pf[1]) } else { (0.0, 0.0) };
        let h = sum_ptheta / ring.epsilon + r0[0] * py - r0[1] * px;
        let (mut eb, mut pbx, mut pby, mut hb, mut mass, mut cx, mut cy) =
            (u, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        for i in 0..n {
            let a2 = ring.radii[i] * ring.radii[i];
            let (vx, vy) = (v[2 * i], v[2 * i + 1]);
            eb += 0.5 * a2 * (vx * vx + vy * vy);
            pbx += a2 * vx;
            pby += a2 * vy;
            hb += a2 * (c[i][0] * vy - c[i][1] * vx);
            mass += a2;
            cx += a2 * c[i][0];
            cy += a2 * c[i][1];
        }
        let opt = |x: f64| if free { Some(x) } else { None };
        Ok(Observation {
            q: ws.qfull.clone(),
            qdot: qdf,
            p: pf,
            total: Invariants {
                energy,
                h,
                px: opt(px),
                py: opt(py),
            },
            body: Invariants {
                energy: eb,
                h: hb,
                px: opt(pbx),
                py: opt(pby),
            },
            centre_of_mass: [cx / mass, cy / mass],
            ring_centre: r0,
            rings: Vec::new(),
        })
    }
}

/// The ring is autonomous: every method of the traits is the inherent one at any `t`.
impl VectorField for System {
    fn state_len(&self) -> usize {
        System::state_len(self)
    }

    fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) -> Result<()> {
        System::rhs(self, y, dy)
    }

    fn evaluations(&self) -> usize {
        self.rhs_evals()
    }
}

impl Mechanical for System {
    fn dof(&self) -> usize {
        System::dof(self)
    }

    fn velocity(&self, _t: f64, q: &[f64], p: &[f64], qdot: &mut [f64]) -> Result<()> {
        System::velocity(self, q, p, qdot)
    }

    fn momentum(&self, _t: f64, q: &[f64], qdot: &[f64]) -> Result<Vec<f64>> {
        System::momentum(self, q, qdot)
    }

    fn lagrangian_force(&self, _t: f64, q: &[f64], qdot: &[f64], f: &mut [f64]) -> Result<()> {
        System::lagrangian_force(self, q, qdot, f)
    }

    fn mass_matrix(&self, _t: f64, q: &[f64]) -> Result<DMatrix<f64>> {
        System::mass_matrix(self, q)
    }

    fn potential(&self, _t: f64, q: &[f64]) -> f64 {
        System::potential(self, q)
    }

    fn check_configuration(&self, _t: f64, q: &[f64]) -> Result<()> {
        System::check_configuration(self, q)
    }

    fn invariants(&self, _t: f64, y: &[f64], qdot: Option<&[f64]>) -> Result<Invariants> {
        System::invariants(self, y, qdot)
    }

    fn observe(&self, _t: f64, y: &[f64]) -> Result<Observation> {
        let (q, p) = y.split_at(System::dof(self));
        System::observe(self, q, p)
    }

    /// The locked ring's body-frame formula (`model::locked_energy`); `None` when deformable.
    fn energy_difference(&self, _t: f64, _h: f64, y0: &[f64], d: &[f64]) -> Option<Result<f64>> {
        self.locked_energy_difference(y0, d)
    }

    /// `h = ε⁻¹ Σ p_Θ + x0 p_y − y0 p_x` and, free ring, `p_x = p_0`, `p_y = p_1` (the terms of
    /// [`System::invariants`]).
    fn momentum_maps(&self) -> Vec<MomentumMap> {
        let (d, o) = (System::dof(self), self.ring.offset());
        let inv_eps = 1.0 / self.ring.epsilon;
        let mut h = MomentumMap {
            name: "h",
            linear: (d + o..2 * d).map(|i| (i, inv_eps)).collect(),
            bilinear: Vec::new(),
        };
        if self.ring.kind != RingKind::Free {
            return vec![h];
        }
        h.bilinear = vec![(0, d + 1, 1.0), (1, d, -1.0)];
        let p = |name, i| MomentumMap {
            name,
            linear: vec![(i, 1.0)],
            bilinear: Vec::new(),
        };
        vec![h, p("p_x", d), p("p_y", d + 1)]
    }
}
