//! Invariants and observations of several rings in one fluid (docs/model.md §8), and the
//! [`VectorField`] and [`Mechanical`] implementations of [`Rings`].
//!
//! ```text
//! E   = ½ q̇ᵀ p + Σ_r U_r                         (E_r = ½ q̇_r·p_r + U_r: ring r's share, Σ_r E_r = E)
//! p_x = Σ_r p_{x_O,r},  p_y = Σ_r p_{y_O,r}        (every ring free; = Σ_i (GẊ)_i of bodies + fluid)
//! h   = Σ_i r_i × (GẊ)_i                          about the origin
//!     = Σ_r [ε_r⁻¹ Σ p_Θ + c_r × P_r]             c_r the ring's centre, P_r = Σ_{i∈r} (GẊ)_i
//! ```
//!
//! For a free ring `P_r = (p_{x_O}, p_{y_O})`, so `h` needs no matrix unless a fixed ring is
//! pinned away from the origin. `E` is conserved always; `p_x`, `p_y` when every ring is free;
//! `h` when every ring is free or pinned at the origin (a pin elsewhere exerts a moment).

use super::ring::RingKind;
use super::rings::{Rings, Workspace};
use crate::dynamics::{
    Invariants, Mechanical, MomentumMap, Observation, RingObservation, VectorField,
};
use crate::error::Result;
use nalgebra::DMatrix;

/// `(x, y)` cross `(u, v)`.
fn cross(r: [f64; 2], p: [f64; 2]) -> f64 {
    r[0] * p[1] - r[1] * p[0]
}

impl Rings {
    /// Ring `r`'s share of the momenta: `(P_r, ε⁻¹ Σ p_Θ)` given `ws.gxdot` when needed.
    fn ring_impulse(&self, r: usize, q: &[f64], p: &[f64], gxdot: Option<&[f64]>) -> [f64; 3] {
        let part = &self.parts[r];
        let (ring, o) = (&part.ring, part.ring.offset());
        let pr = part.slice(p);
        let spin = pr[o..].iter().sum::<f64>() / ring.epsilon;
        let lin = match (ring.kind, gxdot) {
            (RingKind::Free, _) => [pr[0], pr[1]],
            (RingKind::Fixed, Some(g)) => part
                .cylinders()
                .fold([0.0; 2], |a, i| [a[0] + g[2 * i], a[1] + g[2 * i + 1]]),
            (RingKind::Fixed, None) => [0.0, 0.0],
        };
        let c = part.centre(q);
        [lin[0], lin[1], spin + cross(c, lin)]
    }

    /// Whether `h` needs `GẊ` (a fixed ring pinned away from the origin).
    fn needs_impulse(&self) -> bool {
        self.parts
            .iter()
            .any(|p| p.ring.kind == RingKind::Fixed && p.pin != [0.0, 0.0])
    }

    /// Totals of `(q, p)` given the rates; `gxdot` = `GẊ` where [`Rings::needs_impulse`].
    fn totals(&self, q: &[f64], p: &[f64], qdot: &[f64], gxdot: Option<&[f64]>) -> Invariants {
        let kinetic = 0.5 * qdot.iter().zip(p).map(|(a, b)| a * b).sum::<f64>();
        let (mut px, mut py, mut h) = (0.0, 0.0, 0.0);
        for r in 0..self.parts.len() {
            let [x, y, hr] = self.ring_impulse(r, q, p, gxdot);
            px += x;
            py += y;
            h += hr;
        }
        let free = self.all_free();
        Invariants {
            energy: kinetic + self.potential(q),
            h,
            px: free.then_some(px),
            py: free.then_some(py),
        }
    }

    /// `GẊ` at `(q, q̇)` from the matrix (for [`Rings::totals`] with an off-origin pin).
    fn impulse(&self, ws: &mut Workspace, q: &[f64], qdot: &[f64]) -> Result<Vec<f64>> {
        self.prepare(ws, q)?;
        self.cartesian_velocity(qdot, &ws.tangents, &mut ws.xdot);
        let x = nalgebra::DVector::from_column_slice(&ws.xdot);
        let mut g = &ws.madd * &x;
        for (k, gk) in g.iter_mut().enumerate() {
            let a = self.radii[k / 2];
            *gk += a * a * ws.xdot[k];
        }
        Ok(g.as_slice().to_vec())
    }

    /// The total invariants of `y = (q, p)` (`qdot = M⁻¹p` when the caller has it).
    pub fn invariants(&self, y: &[f64], qdot: Option<&[f64]>) -> Result<Invariants> {
        let d = self.dof();
        let (q, p) = y.split_at(d);
        let qd = match qdot {
            Some(v) => v.to_vec(),
            None => {
                let mut v = vec![0.0; d];
                self.velocity(q, p, &mut v)?;
                v
            }
        };
        let g = match self.needs_impulse() {
            true => Some(self.impulse(&mut self.ws.borrow_mut(), q, &qd)?),
            false => None,
        };
        Ok(self.totals(q, p, &qd, g.as_deref()))
    }

    /// Ring `r`'s part of an observation at `(q, q̇, p)` (kinematics and `ws.xdot` at hand).
    fn ring_part(
        &self,
        ws: &Workspace,
        r: usize,
        q: &[f64],
        qd: &[f64],
        p: &[f64],
    ) -> RingObservation {
        let part = &self.parts[r];
        let (qr, qdr, pr) = (part.slice(q), part.slice(qd), part.slice(p));
        let u = part.ring.potential(qr);
        let (mut eb, mut pb, mut hb, mut mass, mut com) = (u, [0.0; 2], 0.0, 0.0, [0.0; 2]);
        for i in part.cylinders() {
            let a2 = self.radii[i] * self.radii[i];
            let (c, v) = (ws.centres[i], [ws.xdot[2 * i], ws.xdot[2 * i + 1]]);
            eb += 0.5 * a2 * (v[0] * v[0] + v[1] * v[1]);
            pb = [pb[0] + a2 * v[0], pb[1] + a2 * v[1]];
            hb += a2 * cross(c, v);
            mass += a2;
            com = [com[0] + a2 * c[0], com[1] + a2 * c[1]];
        }
        RingObservation {
            q: qr.to_vec(),
            qdot: qdr.to_vec(),
            p: pr.to_vec(),
            energy: 0.5 * qdr.iter().zip(pr).map(|(a, b)| a * b).sum::<f64>() + u,
            body: Invariants {
                energy: eb,
                h: hb,
                px: Some(pb[0]),
                py: Some(pb[1]),
            },
            centre_of_mass: [com[0] / mass, com[1] / mass],
            ring_centre: part.centre(q),
        }
    }

    /// Invariants, diagnostics and per-ring parts of the state `(q, p)` (docs/model.md §8).
    pub fn observe(&self, q: &[f64], p: &[f64]) -> Result<Observation> {
        let d = self.dof();
        let mut qd = vec![0.0; d];
        self.velocity(q, p, &mut qd)?;
        let ws = &mut *self.ws.borrow_mut();
        let g = match self.needs_impulse() {
            true => Some(self.impulse(ws, q, &qd)?),
            false => None,
        };
        let total = self.totals(q, p, &qd, g.as_deref());
        self.kinematics(q, &mut ws.centres, &mut ws.tangents);
        self.cartesian_velocity(&qd, &ws.tangents, &mut ws.xdot);
        let rings: Vec<RingObservation> = (0..self.parts.len())
            .map(|r| self.ring_part(ws, r, q, &qd, p))
            .collect();
        let free = self.all_free();
        let (mut body, mut mass, mut com, mut centre) =
            (Invariants::default(), 0.0, [0.0; 2], [0.0; 2]);
        for (ro, part) in rings.iter().zip(&self.parts) {
            let m: f64 = part
                .cylinders()
                .map(|i| self.radii[i] * self.radii[i])
                .sum();
            body.energy += ro.body.energy;
            body.h += ro.body.h;
            body.px = Some(body.px.unwrap_or(0.0) + ro.body.px.unwrap_or(0.0));
            body.py = Some(body.py.unwrap_or(0.0) + ro.body.py.unwrap_or(0.0));
            mass += m;
            com = [
                com[0] + m * ro.centre_of_mass[0],
                com[1] + m * ro.centre_of_mass[1],
            ];
            let k = rings.len() as f64;
            centre = [
                centre[0] + ro.ring_centre[0] / k,
                centre[1] + ro.ring_centre[1] / k,
            ];
        }
        if !free {
            (body.px, body.py) = (None, None);
        }
        Ok(Observation {
            q: q.to_vec(),
            qdot: qd,
            p: p.to_vec(),
            total,
            body,
            centre_of_mass: [com[0] / mass, com[1] / mass],
            ring_centre: centre,
            rings,
        })
    }
}

/// Several rings are autonomous: every method of the traits is the inherent one at any `t`.
impl VectorField for Rings {
    fn state_len(&self) -> usize {
        2 * Rings::dof(self)
    }

    fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) -> Result<()> {
        Rings::rhs(self, y, dy)
    }

    fn evaluations(&self) -> usize {
        Rings::evaluations(self)
    }
}

impl Mechanical for Rings {
    fn dof(&self) -> usize {
        Rings::dof(self)
    }

    fn velocity(&self, _t: f64, q: &[f64], p: &[f64], qdot: &mut [f64]) -> Result<()> {
        Rings::velocity(self, q, p, qdot)
    }

    fn momentum(&self, _t: f64, q: &[f64], qdot: &[f64]) -> Result<Vec<f64>> {
        Rings::momentum(self, q, qdot)
    }

    fn lagrangian_force(&self, _t: f64, q: &[f64], qdot: &[f64], f: &mut [f64]) -> Result<()> {
        Rings::lagrangian_force(self, q, qdot, f)
    }

    fn mass_matrix(&self, _t: f64, q: &[f64]) -> Result<DMatrix<f64>> {
        Rings::mass_matrix(self, q)
    }

    fn potential(&self, _t: f64, q: &[f64]) -> f64 {
        Rings::potential(self, q)
    }

    fn check_configuration(&self, _t: f64, q: &[f64]) -> Result<()> {
        Rings::check_configuration(self, q)
    }

    fn invariants(&self, _t: f64, y: &[f64], qdot: Option<&[f64]>) -> Result<Invariants> {
        Rings::invariants(self, y, qdot)
    }

    fn observe(&self, _t: f64, y: &[f64]) -> Result<Observation> {
        let (q, p) = y.split_at(Rings::dof(self));
        Rings::observe(self, q, p)
    }

    /// The totals of [`Rings::invariants`] that are invariants and linear or bilinear in
    /// `y = (q, p)`: `h = Σ_r [ε_r⁻¹ Σ p_Θ + x_O,r p_y,r − y_O,r p_x,r]` unless a fixed ring is
    /// pinned away from the origin (then `h` needs `GẊ` and is not conserved), and
    /// `p_x = Σ_r p_{x_O,r}`, `p_y = Σ_r p_{y_O,r}` when every ring is free.
    fn momentum_maps(&self) -> Vec<MomentumMap> {
        let d = Rings::dof(self);
        let mut maps = Vec::new();
        if !self.needs_impulse() {
            let mut h = MomentumMap {
                name: "h",
                linear: Vec::new(),
                bilinear: Vec::new(),
            };
            for part in &self.parts {
                let (q0, o, inv_eps) = (part.q0, part.ring.offset(), 1.0 / part.ring.epsilon);
                h.linear
                    .extend((q0 + o..q0 + part.ring.dof()).map(|i| (d + i, inv_eps)));
                if part.ring.kind == RingKind::Free {
                    h.bilinear
                        .extend([(q0, d + q0 + 1, 1.0), (q0 + 1, d + q0, -1.0)]);
                }
            }
            maps.push(h);
        }
        if self.all_free() {
            for (name, k) in [("p_x", 0), ("p_y", 1)] {
                maps.push(MomentumMap {
                    name,
                    linear: self.parts.iter().map(|p| (d + p.q0 + k, 1.0)).collect(),
                    bilinear: Vec::new(),
                });
            }
        }
        maps
    }
}
