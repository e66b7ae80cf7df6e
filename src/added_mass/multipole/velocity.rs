//! The velocity solve `(base + Jᵀ M_add J) v = p` and the velocity products `M_add V` and the
//! kinetic gradient, rotated onto the reference (module doc of `multipole`, "Velocity solve"),
//! with warm starts from recent solves.

use super::bordered::Bordered;
use super::coupling::Coupling;
use super::frames::{pair_change, rotate_modes, rotate_pairs, rotation_powers};
use super::lanes;
use super::reuse::Reuse;
use super::solve::unscale;
use super::workspace::{LastProducts, Workspace, RECENT, RECENT_PRODUCTS};
use crate::added_mass::{VelocityOutput, VelocityProblem};
use crate::error::{Error, Result};
use faer::{c64, Mat};
use nalgebra::{DMatrix, DVector};

/// A recent velocity solve: configuration, momenta, `v` and `y` in the true frame.
pub(super) struct Warm {
    pub(super) centres: Vec<[f64; 2]>,
    pub(super) p: Vec<f64>,
    pub(super) v: DVector<f64>,
    pub(super) y: Mat<f64>,
    pub(super) rot: Vec<c64>,
}

impl Default for Warm {
    fn default() -> Self {
        Warm {
            centres: Vec::new(),
            p: Vec::new(),
            v: DVector::zeros(0),
            y: Mat::zeros(0, 0),
            rot: Vec::new(),
        }
    }
}

/// Estimated relative error below which a recent velocity solve is a better start than zero
/// (the zeroth-order start reaches about 1e-4 after its first correction, measured on fig. 7).
const WARM: f64 = 1e-6;

/// Whether two slices hold the same numbers bit for bit.
fn same_bits(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

/// `to = from`, reusing `to`'s allocation when the shapes match (faer's `clone_from` allocates
/// a new matrix on every call: 0.9k instructions and a malloc/free a velocity solve at fig. 4a).
fn copy_into(to: &mut Mat<f64>, from: &Mat<f64>) {
    if to.nrows() == from.nrows() && to.ncols() == from.ncols() {
        for c in 0..from.ncols() {
            to.col_as_slice_mut(c).copy_from_slice(from.col_as_slice(c));
        }
    } else {
        *to = from.clone();
    }
}

/// `out_(lβ) = (Rᵀ y)_(lβ) = −a_l y_(l,1,β)`: the mode-1 entries of one column, scaled.
pub(super) fn mode1_dot(cp: &Coupling, radii: &[f64], y: &[f64], out: &mut [f64]) {
    for (l, a) in radii.iter().enumerate() {
        let r = 2 * cp.offsets[l];
        out[2 * l] = -a * y[r];
        out[2 * l + 1] = -a * y[r + 1];
    }
}

/// `col = R V`: `−a_l V_l` in mode 1 of cylinder l, zero elsewhere.
pub(super) fn set_mode1(cp: &Coupling, radii: &[f64], v: &[f64], col: &mut [f64]) {
    col.fill(0.0);
    for (l, a) in radii.iter().enumerate() {
        let r = 2 * cp.offsets[l];
        col[r] = -a * v[2 * l];
        col[r + 1] = -a * v[2 * l + 1];
    }
}

impl Workspace {
    /// [`AddedMass::solve_velocity`](crate::added_mass::AddedMass::solve_velocity) at this configuration (module doc, "Velocity solve"). Near
    /// the reference the problem is rotated onto it (`X' = R_−φ X`, `J' = Rot_−φ J`; `v` is
    /// unchanged, `M_add V` and the gradient rotate back by `φ`) and solved by the bordered
    /// iteration; otherwise, or when that does not converge, `B` is factorised afresh here.
    pub(super) fn velocity_solve(
        &mut self,
        reuse: &Reuse,
        centres: &[[f64; 2]],
        radii: &[f64],
        prob: &VelocityProblem<'_>,
        out: VelocityOutput<'_>,
    ) -> Result<()> {
        let mut bd = std::mem::take(&mut self.bordered);
        let near = self.reference_frame(reuse, centres, radii, &mut bd.centres);
        let u = near.unwrap_or(c64::new(1.0, 0.0));
        bd.jacobian.clone_from(prob.jacobian);
        for mut col in bd.jacobian.column_iter_mut() {
            rotate_pairs(u, col.as_mut_slice(), true);
        }
        let fresh = |ws: &mut Workspace, bd: &Bordered| ws.factorise(&bd.centres, radii);
        let mut result = if near.is_none() {
            fresh(self, &bd)
        } else {
            Ok(())
        };
        let limit = 2 * reuse.max_iterations;
        let mut done = None;
        if result.is_ok() {
            let start = self.warm_start(centres, prob.p);
            done = self.bordered(&mut bd, prob, radii, limit, start);
            if done.is_none() && near.is_some() {
                result = fresh(self, &bd);
                if result.is_ok() {
                    done = self.bordered(&mut bd, prob, radii, limit, None);
                }
            }
        }
        self.bordered = bd;
        result?;
        let Some(it) = done else {
            return Err(self.velocity_failure(prob, centres));
        };
        self.last_velocity_iterations = it;
        self.stats.velocity_iterations += it;
        self.remember_velocity(u, centres, prob.p);
        let bd = &self.bordered;
        out.v.copy_from_slice(bd.v.as_slice());
        out.madd_v.copy_from_slice(bd.u.as_slice());
        rotate_pairs(u, out.madd_v, false);
        if let Some(g) = out.gradient {
            self.one_gradient(u, g);
        }
        Ok(())
    }

    /// The frame of the velocity solves: the key cleared (the coupling is about to change), the
    /// reference tried ([`Self::near_reference`]), `rotated = R_−φ X` (`φ = 0` when it is not
    /// near) and the layout at it. Returns the rotation `e^(iφ)` if the reference is near.
    fn reference_frame(
        &mut self,
        reuse: &Reuse,
        centres: &[[f64; 2]],
        radii: &[f64],
        rotated: &mut Vec<[f64; 2]>,
    ) -> Option<c64> {
        self.key.clear();
        self.stats.velocity_solves += 1;
        let near = (reuse.enabled
            && self.last_velocity_iterations <= reuse.refactor_velocity_iterations)
            .then(|| self.near_reference(reuse, centres, radii))
            .flatten();
        let u = near.unwrap_or(c64::new(1.0, 0.0));
        rotated.clear();
        rotated.extend(centres.iter().map(|c| {
            let z = u.conj() * c64::new(c[0], c[1]);
            [z.re, z.im]
        }));
        self.layout(rotated, radii);
        near
    }

    /// `c = Ŝ^−½ y` of the one-column system (`one.x`) into `cv`.
    pub(super) fn cv_from_one(&mut self) {
        let (y, c) = (self.one.x.col_as_slice(0), self.one.tmp.col_as_slice_mut(0));
        unscale(&self.coupling, y, c);
        self.cv.clear();
        self.cv
            .extend(c.chunks_exact(2).map(|z| c64::new(z[0], z[1])));
    }

    /// The kinetic gradient from the one-column system in the frame rotated by `−φ`, rotated
    /// back by `u = e^(iφ)`, into `g`.
    fn one_gradient(&mut self, u: c64, g: &mut [f64]) {
        self.cv_from_one();
        self.kinetic_gradient(g);
        rotate_pairs(u, g, false);
    }

    /// [`AddedMass::velocity_products`](crate::added_mass::AddedMass::velocity_products) at this configuration: the one system `B y = R V`,
    /// rotated onto the reference like [`Self::velocity_solve`], refined from `W V'` to the
    /// round-off floor (a fresh factorisation when the reference is far or that fails); then
    /// `M_add V = 2 Rᵀ y − a² V` and the kinetic gradient from `c(V) = Ŝ^−½ y`.
    pub(super) fn products(
        &mut self,
        reuse: &Reuse,
        centres: &[[f64; 2]],
        radii: &[f64],
        v: &[f64],
        madd_v: &mut [f64],
        gradient: Option<&mut [f64]>,
    ) -> Result<()> {
        let mut rotated = Vec::with_capacity(centres.len());
        let near = self.reference_frame(reuse, centres, radii, &mut rotated);
        let u = near.unwrap_or(c64::new(1.0, 0.0));
        if near.is_none() {
            self.factorise(&rotated, radii)?;
        }
        let nmax = self.coupling.nmax;
        self.rot.clear();
        self.rot.resize(nmax, c64::new(1.0, 0.0));
        let mut vr = v.to_vec();
        rotate_pairs(u, &mut vr, true);
        set_mode1(&self.coupling, radii, &vr, self.one.rhs.col_as_slice_mut(0));
        self.products_start(centres, radii, u, &vr);
        let limit = 2 * reuse.max_iterations;
        let mut done = self.refine_low(limit);
        if done.is_none() && near.is_some() {
            self.factorise(&rotated, radii)?;
            self.products_start(centres, radii, u, &vr);
            done = self.refine_low(limit);
        }
        let it = done.ok_or_else(|| Error::Model {
            t: None,
            model: "multipole".into(),
            reason: format!(
                "the velocity system (order {}, {} cylinders) did not converge after a fresh \
                 factorisation",
                self.coupling.nmax, self.coupling.n
            ),
        })?;
        self.last_velocity_iterations = it;
        self.stats.velocity_iterations += it;
        mode1_dot(&self.coupling, radii, self.one.x.col_as_slice(0), madd_v);
        for (i, m) in madd_v.iter_mut().enumerate() {
            let a = radii[i / 2];
            *m = 2.0 * *m - a * a * vr[i];
        }
        rotate_pairs(u, madd_v, false);
        let mut last = if self.last_products.len() >= RECENT_PRODUCTS {
            self.last_products.pop_front().expect("non-empty")
        } else {
            LastProducts::default()
        };
        last.gradient.resize(v.len(), 0.0);
        self.one_gradient(u, &mut last.gradient);
        if let Some(g) = gradient {
            g.copy_from_slice(&last.gradient);
        }
        let outputs = [
            (&mut last.madd_v, &*madd_v),
            (&mut last.radii, radii),
            (&mut last.v, v),
        ];
        for (to, from) in outputs {
            to.clear();
            to.extend_from_slice(from);
        }
        last.orders.clone_from(&self.coupling.orders);
        copy_into(&mut last.y, &self.one.x);
        let mut rot = Vec::with_capacity(self.coupling.nmax);
        rotation_powers(u, self.coupling.nmax, &mut rot);
        rotate_modes(&self.coupling, &rot, &mut last.y, false);
        last.centres.clear();
        last.centres.extend_from_slice(centres);
        self.last_products.push_back(last);
        Ok(())
    }

    /// The start of [`Self::products`]' refinement: `x = W V'` (`V'` = `vr`, the velocity in
    /// the frame `u` of the reference), or, when a recent products call had the same radii and
    /// orders and centres closer than [`WARM`] (`N · max |Δd_kj| / |d_kj|`), its solution `y_old`
    /// (kept in the true frame) rotated into this frame, `D_−φ y_old + W (V' − R_−φ V_old)`:
    /// first order in the change of configuration and exact in the change of `V` (the system
    /// is linear in `V`). The Newton iterates of the variational rules ask at nearly the same
    /// `(q, q̇)` again and again (docs/added_mass.md §4e).
    fn products_start(&mut self, centres: &[[f64; 2]], radii: &[f64], u: c64, vr: &[f64]) {
        let nmax = self.coupling.nmax;
        let Workspace {
            last_products,
            one,
            w_ref,
            coupling,
            ..
        } = self;
        let warm = last_products.iter().rev().find(|l| {
            l.orders == coupling.orders
                && same_bits(&l.radii, radii)
                && nmax as f64 * pair_change(centres, &l.centres) < WARM
        });
        let mut dv = vr.to_vec();
        if let Some(l) = warm {
            let mut old = l.v.clone();
            rotate_pairs(u, &mut old, true);
            dv.iter_mut().zip(&old).for_each(|(d, o)| *d -= o);
        }
        lanes::matvec(one.x.col_as_slice_mut(0), w_ref.as_ref(), &dv);
        if let Some(l) = warm {
            let mut y = l.y.clone();
            let mut rot = Vec::with_capacity(nmax);
            rotation_powers(u, nmax, &mut rot);
            rotate_modes(coupling, &rot, &mut y, true);
            let x = one.x.col_as_slice_mut(0);
            x.iter_mut()
                .zip(y.col_as_slice(0))
                .for_each(|(x, y)| *x += y);
        }
    }

    /// The outputs of a recent velocity products call if this one repeats its inputs bit for bit
    /// (the Lagrangian methods ask for `M_add V` and then for the kinetic gradient at the same
    /// `(q, q̇)`: docs/added_mass.md §4e); `false` otherwise. The gradient is always kept,
    /// since it costs a small part of a solve (the contraction of §2).
    pub(super) fn repeat_products(
        &self,
        centres: &[[f64; 2]],
        radii: &[f64],
        v: &[f64],
        madd_v: &mut [f64],
        gradient: Option<&mut [f64]>,
    ) -> bool {
        let hit = self.last_products.iter().rev().find(|last| {
            last.centres.len() == centres.len()
                && last
                    .centres
                    .iter()
                    .zip(centres)
                    .all(|(a, b)| same_bits(a, b))
                && same_bits(&last.radii, radii)
                && same_bits(&last.v, v)
        });
        let Some(last) = hit else {
            return false;
        };
        madd_v.copy_from_slice(&last.madd_v);
        if let Some(g) = gradient {
            g.copy_from_slice(&last.gradient);
        }
        true
    }

    /// The recent velocity solve to start from, if one is so close (configuration change
    /// `N · max |Δd_kj| / |d_kj|` and relative momentum change both below [`WARM`]) that it
    /// beats the zeroth-order start (the iterates of a Newton solve); `None` otherwise.
    fn warm_start(&self, centres: &[[f64; 2]], p: &[f64]) -> Option<usize> {
        let nmax = self.coupling.nmax as f64;
        let pmax = p.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        let distance = |w: &Warm| {
            let dp =
                w.p.iter()
                    .zip(p)
                    .fold(0.0_f64, |m, (a, b)| m.max((a - b).abs()));
            (nmax * pair_change(centres, &w.centres)).max(dp / pmax)
        };
        let (i, d) = self
            .warm
            .iter()
            .map(distance)
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(&b.1))?;
        (d < WARM).then_some(i)
    }

    /// Remember this velocity solve (its `y` rotated back to the true frame by `u`) as a warm
    /// start; the oldest of [`RECENT`] is dropped.
    fn remember_velocity(&mut self, u: c64, centres: &[[f64; 2]], p: &[f64]) {
        let mut w = if self.warm.len() >= RECENT {
            self.warm.pop_front().expect("non-empty")
        } else {
            Warm::default()
        };
        w.centres.clear();
        w.centres.extend_from_slice(centres);
        w.p.clear();
        w.p.extend_from_slice(p);
        w.v.clone_from(&self.bordered.v);
        copy_into(&mut w.y, &self.one.x);
        rotation_powers(u, self.coupling.nmax, &mut w.rot);
        rotate_modes(&self.coupling, &w.rot, &mut w.y, false);
        self.warm.push_back(w);
    }

    /// The error of a velocity solve that failed after a fresh factorisation: the mass matrix
    /// (from the fresh `M_add`) is not positive definite, or the iteration did not converge.
    fn velocity_failure(&self, prob: &VelocityProblem<'_>, centres: &[[f64; 2]]) -> Error {
        let n2 = 2 * self.coupling.n;
        let m = DMatrix::from_column_slice(n2, n2, &self.m_ref);
        let j = &self.bordered.jacobian;
        let mass = prob.base + j.transpose() * m * j;
        let min = mass.symmetric_eigenvalues().min();
        if min <= 0.0 || !min.is_finite() {
            return Error::NotPositiveDefinite {
                t: None,
                which: "mass",
                model: "multipole".into(),
                min_eigenvalue: min,
                centres: centres.to_vec(),
            };
        }
        Error::Model {
            t: None,
            model: "multipole".into(),
            reason: format!(
                "the velocity solve (order {}, {} cylinders) did not converge after a fresh \
                 factorisation",
                self.coupling.nmax, self.coupling.n
            ),
        }
    }
}
