//! The ring with a prescribed gait (docs/model.md §9): the shape `Γ_s = (Γ_2 … Γ_n)` follows
//! [`Gait`], the free coordinates `s` — `(x0, y0, Γ_1)` for a free ring, `(Γ_1)` for a fixed
//! one — follow the Euler–Lagrange equations of the whole kinetic energy with the fluid:
//!
//! ```text
//! Q(t, s) = B s + V_s Γ_s(t),      Q̇ = B ṡ + V_s Γ̇_s,      Bᵀ V_s = 0,  BᵀB = I
//! L_s(t, s, ṡ) = ½ Q̇ᵀ M(Q) Q̇ − U(Q)
//! p_s = ∂L_s/∂ṡ = Bᵀ M Q̇ = I ṡ + Bᵀ M V_s Γ̇_s,     I = BᵀMB (the locked inertia)
//! ṡ = I⁻¹ (p_s − Bᵀ M V_s Γ̇_s),   ṗ_s = ∂L_s/∂s = Bᵀ ∂L/∂Q (Q, Q̇)
//! Ẇ = λ · Γ̇_s,   λ = V_sᵀ (M Q̈ + Ṁ Q̇ − ∂L/∂Q),   Q̈ = B s̈ + V_s Γ̈_s,
//! s̈ = I⁻¹ Bᵀ (∂L/∂Q − Ṁ Q̇ − M V_s Γ̈_s),   Ṁ Q̇ = Σ_k Q̇_k (∂M/∂Q_k) Q̇
//! ```
//!
//! `B` holds the unit centre directions and the rigid mode `V_1 = (1, …, 1)/√n`, `V_s` the
//! other normal modes (docs/model.md §6). `p_s` are the physical momenta: `(p_x, p_y)` of
//! bodies + fluid and `p_Γ1 = ΣP_Θ/√n`, so `h = √n p_Γ1/ε + x0 p_y − y0 p_x`; they are
//! conserved because the actuation is internal (`L_s` is invariant under translations and
//! rotations). `λ` is the constraint force the actuators exert on the shape, `W = ∫ λ·Γ̇_s dt`
//! their work, and `E(t) − E(0) = W(t)` for the exact motion. The state is
//! `y = (s, p_s, W, W⁺)`, `Ẇ⁺ = max(P, 0)` the work the actuators put in (what a drive that
//! cannot recover energy spends).

use super::gait::{Gait, Shape};
use super::System;
use crate::dynamics::{Invariants, Mechanical, Observation, VectorField};
use crate::error::{Error, Result};
use nalgebra::{DMatrix, DVector};
use std::cell::Cell;

/// A deformable ring whose shape follows a gait.
#[derive(Debug, Clone)]
pub struct GaitSystem {
    sys: System,
    gait: Gait,
    /// `Q = B s + V_s Γ_s`: free directions (`dof_full × ns`).
    b: DMatrix<f64>,
    /// Shape directions (`dof_full × (n − 1)`).
    vs: DMatrix<f64>,
    evals: Cell<usize>,
}

/// The configuration and rates at one time, in full coordinates.
struct Frame {
    shape: Shape,
    q: Vec<f64>,
    m: DMatrix<f64>,
}

impl GaitSystem {
    /// The deformable ring `sys` (its added-mass model) driven by `gait` (`n − 1` expressions).
    pub fn new(sys: System, gait: Gait) -> Result<GaitSystem> {
        let ring = sys.ring();
        let (n, o, full) = (ring.n, ring.offset(), ring.dof());
        if sys.is_locked() || gait.len() + 1 != n {
            return Err(Error::input(
                "gait",
                "gamma",
                format!(
                    "a gait of {} shapes needs the deformable ring of {} cylinders",
                    gait.len(),
                    gait.len() + 1
                ),
            ));
        }
        let v = ring.modes();
        let mut b = DMatrix::zeros(full, o + 1);
        let mut vs = DMatrix::zeros(full, n - 1);
        for k in 0..o {
            b[(k, k)] = 1.0;
        }
        for i in 0..n {
            b[(o + i, o)] = v[(i, 0)];
            for j in 1..n {
                vs[(o + i, j - 1)] = v[(i, j)];
            }
        }
        Ok(GaitSystem {
            sys,
            gait,
            b,
            vs,
            evals: Cell::new(0),
        })
    }

    /// The ring system in full coordinates.
    pub fn ring_system(&self) -> &System {
        &self.sys
    }

    /// The gait.
    pub fn gait(&self) -> &Gait {
        &self.gait
    }

    /// Number of free coordinates `ns` (3 free, 1 fixed).
    pub fn free_dof(&self) -> usize {
        self.b.ncols()
    }

    /// `B` (free directions) and `V_s` (shape directions).
    pub fn directions(&self) -> (&DMatrix<f64>, &DMatrix<f64>) {
        (&self.b, &self.vs)
    }

    /// Full coordinates `Q = B s + V_s Γ_s`.
    pub fn full_configuration(&self, s: &[f64], gamma: &[f64]) -> Vec<f64> {
        let q =
            &self.b * DVector::from_column_slice(s) + &self.vs * DVector::from_column_slice(gamma);
        q.as_slice().to_vec()
    }

    fn full_rates(&self, sd: &[f64], shape: &Shape) -> Vec<f64> {
        self.full_configuration(sd, &shape.gd)
    }

    fn frame(&self, t: f64, s: &[f64]) -> Result<Frame> {
        let shape = self.gait.shape(t)?;
        let q = self.full_configuration(s, &shape.g);
        let m = self.sys.mass_matrix(&q)?;
        Ok(Frame { shape, q, m })
    }

    /// `I⁻¹ x` with `I = BᵀMB`; an error when `I` is not positive definite.
    fn solve_locked(&self, fr: &Frame, x: DVector<f64>) -> Result<DVector<f64>> {
        let inertia = self.b.transpose() * &fr.m * &self.b;
        match inertia.clone().cholesky() {
            Some(ch) => Ok(ch.solve(&x)),
            None => Err(Error::NotPositiveDefinite {
                t: None,
                which: "mass",
                model: self.sys.added_mass().name().to_string(),
                min_eigenvalue: inertia.symmetric_eigenvalues().min(),
                centres: self.sys.centres(&fr.q),
            }),
        }
    }

    /// `ṡ = I⁻¹ (p_s − Bᵀ M V_s Γ̇_s)`.
    fn rates(&self, fr: &Frame, p: &[f64]) -> Result<Vec<f64>> {
        let drive =
            self.b.transpose() * (&fr.m * (&self.vs * DVector::from_column_slice(&fr.shape.gd)));
        let sd = self.solve_locked(fr, DVector::from_column_slice(p) - drive)?;
        Ok(sd.as_slice().to_vec())
    }

    /// `∂L/∂Q` (full) at `(Q, Q̇)`.
    fn full_force(&self, q: &[f64], qd: &[f64]) -> Result<Vec<f64>> {
        let mut f = vec![0.0; q.len()];
        self.sys.lagrangian_force(q, qd, &mut f)?;
        Ok(f)
    }

    /// The actuator power `P = λ · Γ̇_s` (module doc) at `(Q, Q̇)` with `f = ∂L/∂Q`.
    fn power(&self, fr: &Frame, qd: &[f64], f: &[f64]) -> Result<f64> {
        let dm = self.sys.mass_matrix_derivatives(&fr.q)?;
        let qdv = DVector::from_column_slice(qd);
        let mut mdot_qd = DVector::zeros(qd.len());
        for (k, dmk) in dm.iter().enumerate() {
            if qd[k] != 0.0 {
                mdot_qd += dmk * &qdv * qd[k];
            }
        }
        let fv = DVector::from_column_slice(f);
        let shape_acc = &self.vs * DVector::from_column_slice(&fr.shape.gdd);
        let r = &fv - &mdot_qd - &fr.m * &shape_acc;
        let sdd = self.solve_locked(fr, self.b.transpose() * r)?;
        let qdd = &self.b * sdd + shape_acc;
        let lambda = self.vs.transpose() * (&fr.m * qdd + mdot_qd - fv);
        Ok(lambda.dot(&DVector::from_column_slice(&fr.shape.gd)))
    }

    /// The actuator power at the state `y` (time derivative of the work `W`).
    pub fn actuator_power(&self, t: f64, y: &[f64]) -> Result<f64> {
        let ns = self.free_dof();
        let fr = self.frame(t, &y[..ns])?;
        let sd = self.rates(&fr, &y[ns..2 * ns])?;
        let qd = self.full_rates(&sd, &fr.shape);
        let f = self.full_force(&fr.q, &qd)?;
        self.power(&fr, &qd, &f)
    }

    /// The initial state `(s, p_s, W = 0, W⁺ = 0)` from the free coordinates `s` (the shape is the
    /// gait's at t = 0) and their rates `sdot` (`None`: zero total momentum, `p_s = 0`).
    pub fn initial_state(&self, s: &[f64], sdot: Option<&[f64]>) -> Result<Vec<f64>> {
        let p = match sdot {
            None => vec![0.0; s.len()],
            Some(v) => Mechanical::momentum(self, 0.0, s, v)?,
        };
        Ok([s.to_vec(), p, vec![0.0, 0.0]].concat())
    }

    /// Full coordinates and momenta `(Q, M Q̇)` of the state `y` at `t`, and `Q̇`.
    fn full_state(&self, t: f64, y: &[f64]) -> Result<(Vec<f64>, Vec<f64>, Vec<f64>)> {
        let ns = self.free_dof();
        let fr = self.frame(t, &y[..ns])?;
        let sd = self.rates(&fr, &y[ns..2 * ns])?;
        let qd = self.full_rates(&sd, &fr.shape);
        let pf = (&fr.m * DVector::from_column_slice(&qd))
            .as_slice()
            .to_vec();
        Ok((fr.q, pf, qd))
    }

    fn count(&self) {
        self.evals.set(self.evals.get() + 1);
    }
}

impl VectorField for GaitSystem {
    fn state_len(&self) -> usize {
        2 * self.free_dof() + 2
    }

    /// `(ṡ, ṗ_s, Ẇ, Ẇ⁺)` (module doc).
    fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<()> {
        self.count();
        let ns = self.free_dof();
        let fr = self.frame(t, &y[..ns])?;
        let sd = self.rates(&fr, &y[ns..2 * ns])?;
        let qd = self.full_rates(&sd, &fr.shape);
        let f = self.full_force(&fr.q, &qd)?;
        let fs = self.b.transpose() * DVector::from_column_slice(&f);
        dy[..ns].copy_from_slice(&sd);
        dy[ns..2 * ns].copy_from_slice(fs.as_slice());
        let power = self.power(&fr, &qd, &f)?;
        dy[2 * ns] = power;
        dy[2 * ns + 1] = power.max(0.0);
        Ok(())
    }

    fn evaluations(&self) -> usize {
        self.evals.get()
    }
}

impl Mechanical for GaitSystem {
    fn dof(&self) -> usize {
        self.free_dof()
    }

    /// `ṡ = I⁻¹ (p_s − Bᵀ M V_s Γ̇_s)`; `p` may run on into the work `W` (only its first
    /// `ns` entries are read).
    fn velocity(&self, t: f64, q: &[f64], p: &[f64], qdot: &mut [f64]) -> Result<()> {
        let fr = self.frame(t, q)?;
        qdot.copy_from_slice(&self.rates(&fr, &p[..self.free_dof()])?);
        Ok(())
    }

    fn momentum(&self, t: f64, q: &[f64], qdot: &[f64]) -> Result<Vec<f64>> {
        let fr = self.frame(t, q)?;
        let qd = DVector::from_column_slice(&self.full_rates(qdot, &fr.shape));
        Ok((self.b.transpose() * (&fr.m * qd)).as_slice().to_vec())
    }

    fn lagrangian_force(&self, t: f64, q: &[f64], qdot: &[f64], f: &mut [f64]) -> Result<()> {
        self.count();
        let shape = self.gait.shape(t)?;
        let qf = self.full_configuration(q, &shape.g);
        let qd = self.full_rates(qdot, &shape);
        let ff = self.full_force(&qf, &qd)?;
        f.copy_from_slice((self.b.transpose() * DVector::from_column_slice(&ff)).as_slice());
        Ok(())
    }

    /// `∂²L_s/∂ṡ² = BᵀMB`.
    fn mass_matrix(&self, t: f64, q: &[f64]) -> Result<DMatrix<f64>> {
        let fr = self.frame(t, q)?;
        Ok(self.b.transpose() * &fr.m * &self.b)
    }

    /// The spring energy `U(Q(t, s))` (the kinetic energy is not quadratic in `ṡ`, so
    /// `H ≠ ½ ṡ·p_s + U`; the methods that assume it refuse gaits, see
    /// [`Mechanical::prescribed_motion`]).
    fn potential(&self, t: f64, q: &[f64]) -> f64 {
        match self.gait.shape(t) {
            Ok(sh) => self.sys.potential(&self.full_configuration(q, &sh.g)),
            Err(_) => f64::NAN,
        }
    }

    fn check_configuration(&self, t: f64, q: &[f64]) -> Result<()> {
        let sh = self.gait.shape(t)?;
        self.sys
            .check_configuration(&self.full_configuration(q, &sh.g))
    }

    /// `E = ½ Q̇ᵀMQ̇ + U`, `h`, `(p_x, p_y)` of bodies + fluid (docs/model.md §5), in full
    /// coordinates; `qdot` (the rates `ṡ`) is not needed.
    fn invariants(&self, t: f64, y: &[f64], _qdot: Option<&[f64]>) -> Result<Invariants> {
        let (q, pf, qd) = self.full_state(t, y)?;
        self.sys.invariants(&[q, pf].concat(), Some(&qd))
    }

    fn observe(&self, t: f64, y: &[f64]) -> Result<Observation> {
        let (q, pf, _) = self.full_state(t, y)?;
        self.sys.observe(&q, &pf)
    }

    fn prescribed_motion(&self) -> bool {
        true
    }

    /// `max(‖y‖∞, ‖Γ_s(t)‖∞, ‖Γ̇_s(t)‖∞)`, or 1 if all vanish: the state `(s, p_s, W)` starts at
    /// zero while the shape drives the motion, and the momentum residuals scale with `M Γ̇_s`.
    fn tolerance_scale(&self, t: f64, y: &[f64]) -> f64 {
        let shape = self.gait.shape(t).map_or(0.0, |sh| {
            crate::dynamics::sup_norm(&sh.g).max(crate::dynamics::sup_norm(&sh.gd))
        });
        let m = crate::dynamics::sup_norm(y).max(shape);
        if m > 0.0 {
            m
        } else {
            1.0
        }
    }
}
