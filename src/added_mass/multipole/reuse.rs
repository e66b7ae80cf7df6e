//! Reuse of factorisations between evaluations: the policy ([`Reuse`]) and its counters, the
//! test whether the reference may serve a configuration, the initial guess from recent
//! solutions and the re-indexing of the reference when the orders change.

use super::frames::{rotate_modes, rotation_between, rotation_powers};
use super::workspace::{Workspace, RECENT};
use faer::{c64, Mat};
use nalgebra::DMatrix;

/// When an evaluation reuses the factorisation of an earlier configuration (module doc,
/// "Reuse between evaluations"). Every field documents its default; `Default` matches.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reuse {
    /// Reuse at all (default true). `false`: a fresh factorisation at every new configuration.
    pub enabled: bool,
    /// Largest configuration change `N · max_kj |d_kj − e^(iφ) d_kj,ref| / |d_kj,ref|` (after
    /// the best rotation `φ`) at which the reference factorisation is tried (default 0.5; the
    /// refinement's contraction per iteration is about this change / 17, measured on fig. 7;
    /// with the velocity solve and its low-order preconditioner 0.5 beats 0.25 by 5–9 % on
    /// figs. 5 and 7, RK45 and Gauss4).
    pub max_change: f64,
    /// Refinement iterations allowed before refactorising at the current configuration
    /// (default 8).
    pub max_iterations: usize,
    /// An evaluation that needed more than this many iterations makes the next one refactorise
    /// (default 4; an iteration costs about a sixth of a factorisation with its inverse, measured
    /// on fig. 7).
    pub refactor_iterations: usize,
    /// A velocity solve ([`AddedMass::solve_velocity`](crate::added_mass::AddedMass::solve_velocity)) that needed more than this many
    /// iterations makes the next one refactorise (default 8; the bordered iteration goes to
    /// round-off from a zeroth-order start).
    pub refactor_velocity_iterations: usize,
}

impl Default for Reuse {
    fn default() -> Self {
        Reuse {
            enabled: true,
            max_change: 0.5,
            max_iterations: 8,
            refactor_iterations: 4,
            refactor_velocity_iterations: 8,
        }
    }
}

/// Counters of one instance (for benchmarks and reports): evaluations at a new configuration,
/// fresh factorisations among them, refinement iterations in total.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ReuseStats {
    /// Evaluations at a new configuration.
    pub solves: usize,
    /// Fresh factorisations among them.
    pub factorisations: usize,
    /// Refinement iterations of the `2n` unit-velocity systems in total.
    pub iterations: usize,
    /// Refinement iterations of the velocity column of a kinetic gradient after
    /// [`AddedMass::matrix`](crate::added_mass::AddedMass::matrix) in total.
    pub vector_iterations: usize,
    /// Velocity solves: calls of [`AddedMass::solve_velocity`](crate::added_mass::AddedMass::solve_velocity) and
    /// [`AddedMass::velocity_products`](crate::added_mass::AddedMass::velocity_products).
    pub velocity_solves: usize,
    /// Their iterations in total (bordered, and single-column).
    pub velocity_iterations: usize,
}

/// Directions of the affine fit kept: eigenvalues of `AᵀA` above this fraction of the largest
/// (singular values above 1e-4 of the largest).
const WELL_DETERMINED: f64 = 1e-6;

/// Affine weights `w` (`Σ w_i = 1`) of the recent configurations whose rotated pair vectors
/// `u_i d_kj,i` (`fits[i] = (u_i, change_i)`, [`rotation_between`]) best match the pair vectors
/// `d_kj` of `centres`, in the relative least-squares sense (`|Δd_kj| / |d_kj|`). Falls back to the
/// nearest configuration alone when the fit extrapolates far (`|w_i| > 4`) or is not finite.
fn affine_weights(
    centres: &[[f64; 2]],
    recent: &std::collections::VecDeque<(Vec<[f64; 2]>, Mat<f64>)>,
    fits: &[(c64, f64)],
) -> Vec<f64> {
    let nearest = (0..fits.len())
        .min_by(|&a, &b| fits[a].1.total_cmp(&fits[b].1))
        .expect("non-empty");
    let mut w = vec![0.0; fits.len()];
    w[nearest] = 1.0;
    let others: Vec<usize> = (0..fits.len()).filter(|&i| i != nearest).collect();
    if others.is_empty() {
        return w;
    }
    let pair = |c: &[[f64; 2]], k: usize, j: usize| c64::new(c[k][0] - c[j][0], c[k][1] - c[j][1]);
    // Columns a_i = g_i − g_nearest, target b = d − g_nearest, g_i = u_i d_i (relative units).
    let n = centres.len();
    let rows: Vec<(usize, usize)> = (0..n)
        .flat_map(|k| (k + 1..n).map(move |j| (k, j)))
        .collect();
    let m = others.len();
    let mut ata = DMatrix::<f64>::zeros(m, m);
    let mut atb = nalgebra::DVector::<f64>::zeros(m);
    for &(k, j) in &rows {
        let d = pair(centres, k, j);
        let scale = 1.0 / (d.re * d.re + d.im * d.im).sqrt();
        let g = |i: usize| fits[i].0 * pair(&recent[i].0, k, j) * scale;
        let (gb, b) = (g(nearest), d * scale - g(nearest));
        let cols: Vec<c64> = others.iter().map(|&i| g(i) - gb).collect();
        for (r, cr) in cols.iter().enumerate() {
            atb[r] += cr.re * b.re + cr.im * b.im;
            for (c, cc) in cols.iter().enumerate() {
                ata[(r, c)] += cr.re * cc.re + cr.im * cc.im;
            }
        }
    }
    // Least squares restricted to the well-determined directions: nearly coincident
    // configurations (the stages of a step that share a time, the last Newton iterates) make
    // `AᵀA` nearly singular, and the full solution would extrapolate along their tiny difference.
    let eig = nalgebra::SymmetricEigen::new(ata);
    let top = eig.eigenvalues.iter().fold(0.0_f64, |a, l| a.max(*l));
    let mut sol = nalgebra::DVector::<f64>::zeros(m);
    for (i, &l) in eig.eigenvalues.iter().enumerate() {
        if l > WELL_DETERMINED * top {
            let v = eig.eigenvectors.column(i);
            sol += v * (v.dot(&atb) / l);
        }
    }
    if sol.iter().any(|v| !v.is_finite() || v.abs() > 4.0) {
        return w;
    }
    for (r, &i) in others.iter().enumerate() {
        w[i] = sol[r];
    }
    w[nearest] = 1.0 - sol.sum();
    w
}

impl Workspace {
    /// Whether the reference factorisation may serve this configuration: same size and radii,
    /// and `N · max |Δd_kj| / |d_kj| ≤ reuse.max_change` after the best rotation `u = e^(iφ)`;
    /// sets `rot` (its powers) and returns `u`. Orders that differ from the reference's are
    /// served by [`Self::rebase`].
    pub(super) fn near_reference(
        &mut self,
        reuse: &Reuse,
        centres: &[[f64; 2]],
        radii: &[f64],
    ) -> Option<c64> {
        if self.reference.len() != centres.len() || self.ref_radii != radii {
            return None;
        }
        if self.ref_orders != self.orders {
            self.rebase();
        }
        let nmax = self.orders.iter().copied().max().unwrap_or(1);
        let (u, change) = rotation_between(centres, &self.reference);
        rotation_powers(u, nmax, &mut self.rot);
        (nmax as f64 * change <= reuse.max_change).then_some(u)
    }

    /// Initial guess `Σ_i w_i D_i x_i` from the recent solutions `x_i`, each rotated onto this
    /// configuration (`D_i`), with the affine weights of [`affine_weights`]: first order in the
    /// configuration change where the nearest solution alone is zeroth order (fewer refinement
    /// iterations). The last solution if there is none.
    pub(super) fn initial_guess(&mut self, centres: &[[f64; 2]]) {
        let fits: Vec<(c64, f64)> = self
            .recent
            .iter()
            .map(|(c, _)| rotation_between(centres, c))
            .collect();
        if fits.is_empty() {
            return;
        }
        let weights = affine_weights(centres, &self.recent, &fits);
        let mut rot = Vec::with_capacity(self.coupling.nmax);
        let (xs, tmp) = (&mut self.all.x, &mut self.all.tmp);
        xs.fill(0.0);
        for (i, w) in weights.iter().enumerate().filter(|(_, w)| **w != 0.0) {
            tmp.copy_from(&self.recent[i].1);
            rotation_powers(fits[i].0, self.coupling.nmax, &mut rot);
            rotate_modes(&self.coupling, &rot, tmp, false);
            for col in 0..xs.ncols() {
                let (x, t) = (xs.col_as_slice_mut(col), tmp.col_as_slice(col));
                x.iter_mut().zip(t).for_each(|(x, t)| *x += w * t);
            }
        }
    }

    /// Remember this configuration and its solution (the oldest of [`RECENT`] is dropped).
    pub(super) fn remember(&mut self, centres: &[[f64; 2]]) {
        let mut entry = if self.recent.len() >= RECENT {
            self.recent.pop_front().expect("non-empty")
        } else {
            (Vec::new(), Mat::zeros(0, 0))
        };
        entry.0.clear();
        entry.0.extend_from_slice(centres);
        let xs = &self.all.x;
        if entry.1.nrows() != xs.nrows() || entry.1.ncols() != xs.ncols() {
            entry.1 = xs.clone();
        } else {
            entry.1.copy_from(xs);
        }
        self.recent.push_back(entry);
    }

    /// Re-index the reference inverse and `W = B_ref⁻¹ R` from the reference's orders to
    /// `self.orders` (same cylinders): a mode both have keeps its entries, a mode only the new
    /// orders have gets the identity (and no `W`), a mode they drop is dropped. This serves only
    /// as a preconditioner, off by the coupling of the modes in between (`|K̃_(k,p),(j,1)| ≈
    /// (a/d)^(p+1)`, about 1e-7 at the closest pairs of figs. 5–11 against the geometric change
    /// of ~1e-3 it already absorbs), so a change of the auto orders along a run no longer forces
    /// a factorisation.
    pub(super) fn rebase(&mut self) {
        let offsets = |orders: &[usize]| {
            let mut o = vec![0];
            orders.iter().for_each(|n| o.push(o[o.len() - 1] + n));
            o
        };
        let (old, new) = (offsets(&self.ref_orders), offsets(&self.orders));
        let mut map = Vec::with_capacity(2 * new[new.len() - 1]);
        for (k, &nk) in self.orders.iter().enumerate() {
            for p in 0..nk {
                let from = (p < self.ref_orders[k]).then_some(old[k] + p);
                map.push(from.map(|o| 2 * o));
                map.push(from.map(|o| 2 * o + 1));
            }
        }
        let dim = map.len();
        let inv = &self.inv;
        self.inv = Mat::from_fn(dim, dim, |i, j| match (map[i], map[j]) {
            (Some(a), Some(b)) => inv[(a, b)],
            _ => f64::from(u8::from(i == j)),
        });
        let w = &self.w_ref;
        self.w_ref = Mat::from_fn(dim, w.ncols(), |i, c| map[i].map_or(0.0, |a| w[(a, c)]));
        self.ref_orders.clone_from(&self.orders);
    }
}
