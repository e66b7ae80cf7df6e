//! Added-mass models: the Cartesian `2n × 2n` matrix `M_add(X)` of n circular cylinders in an
//! ideal fluid (units ρπa², docs/model.md §3) and its exact derivatives with respect to the centre
//! coordinates `X = (x_1, y_1, …, x_n, y_n)`.
//!
//! Models work for arbitrary non-overlapping centres, not only rings. The registry
//! ([`Model`], [`by_name`]) is how the CLI and the harness find them.

mod decoupled;
pub(crate) mod far_field;
pub mod multipole;

pub use decoupled::Decoupled;
pub use far_field::FarField;
pub use multipole::Multipole;

use crate::error::{Error, Result};
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// Truncation order of a series model (ignored by models without one).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Order {
    /// Picked per configuration and cylinder from the cylinder's slowest pair (target: 1e-12
    /// relative truncation error).
    #[default]
    Auto,
    /// A fixed number of terms.
    Fixed(usize),
}

/// An added-mass model. Implementations must be cheap to call repeatedly: the right-hand side
/// calls [`AddedMass::kinetic_gradient`] once per evaluation.
pub trait AddedMass: Send + Sync + std::fmt::Debug {
    /// Name of the model: what run keys, labels, file names and `summary.json` show
    /// (`"far-field"`, `"decoupled"`, … for the built-in models). Two models run side by side
    /// need different names.
    fn name(&self) -> &str;

    /// Default work budget of a run under this model, in accepted steps (`run.max_steps`).
    /// Default [`crate::dynamics::DEFAULT_MAX_STEPS`]: the closed forms cost a few µs a step
    /// (10⁷ steps: 20 s with RK45, about 90 s with the implicit fixed-step methods on the paper's
    /// three-cylinder rings); costlier models override it ([`Multipole`]).
    fn default_max_steps(&self) -> usize {
        crate::dynamics::DEFAULT_MAX_STEPS
    }

    /// A copy with fresh evaluation state for one run, for models that keep state between
    /// calls (the multipole series reuses factorisations between nearby configurations, so its
    /// numbers depend on the sequence of calls made on one instance). `None` (the default): the
    /// model is stateless and one instance serves every run, on any thread.
    fn fresh(&self) -> Option<Arc<dyn AddedMass>> {
        None
    }

    /// The model truncated at `order`, for series models (a scenario's `[system] order`, the
    /// command line's `--order`); `None` (the default): the model has no truncation order.
    fn with_order(&self, _order: Order) -> Option<Arc<dyn AddedMass>> {
        None
    }

    /// `M_add(X)` into `m` (resized to `2n × 2n`). Symmetric; units ρπa².
    fn matrix(&self, centres: &[[f64; 2]], radii: &[f64], m: &mut DMatrix<f64>) -> Result<()>;

    /// `M_add(X)` into `m` and `∂M_add/∂X_c` into `dm[c]` for `c = 2i` (x_i) and `2i + 1` (y_i).
    fn matrix_and_derivatives(
        &self,
        centres: &[[f64; 2]],
        radii: &[f64],
        m: &mut DMatrix<f64>,
        dm: &mut Vec<DMatrix<f64>>,
    ) -> Result<()>;

    /// The gradient `g_c = ½ Vᵀ (∂M_add/∂X_c) V` (length 2n) at Cartesian velocity `V`: the
    /// configuration force of the fluid kinetic energy. The default goes through
    /// [`AddedMass::matrix_and_derivatives`]; models override it when a direct formula is cheaper.
    fn kinetic_gradient(
        &self,
        centres: &[[f64; 2]],
        radii: &[f64],
        v: &[f64],
        g: &mut [f64],
    ) -> Result<()> {
        let (mut m, mut dm) = (DMatrix::zeros(0, 0), Vec::new());
        self.matrix_and_derivatives(centres, radii, &mut m, &mut dm)?;
        let v = nalgebra::DVectorView::from_slice(v, v.len());
        for (gc, d) in g.iter_mut().zip(&dm) {
            *gc = 0.5 * v.dot(&(d * v));
        }
        Ok(())
    }

    /// A cheap sufficient condition for `M_add(X) ≻ 0`: `true` when the model certifies it at
    /// this configuration without forming `M_add`, `false` when it cannot tell (the caller then
    /// factorises [`AddedMass::matrix`]). Default `false`. Does not check overlap.
    fn certifies_positive(&self, _centres: &[[f64; 2]], _radii: &[f64]) -> bool {
        false
    }

    /// Whether [`AddedMass::solve_velocity`] and [`AddedMass::velocity_products`] are
    /// implemented (callers then prepare their problems).
    fn solves_velocity(&self) -> bool {
        false
    }

    /// The velocity solve of the equations of motion without forming `M_add`: the `v` with
    /// `(base + Jᵀ M_add(X) J) v = p` ([`VelocityProblem`]) and, at `V = J v`, `M_add V` and
    /// (when asked) the kinetic gradient `½ Vᵀ (∂M_add/∂X) V` ([`VelocityOutput`]). `None` (the
    /// default): the model has no cheaper way than [`AddedMass::matrix`], which the caller then
    /// uses. The multipole series overrides it (one bordered system instead of `2n` columns,
    /// `docs/added_mass.md` §2b).
    fn solve_velocity(
        &self,
        _centres: &[[f64; 2]],
        _radii: &[f64],
        _problem: &VelocityProblem<'_>,
        _out: VelocityOutput<'_>,
    ) -> Option<Result<()>> {
        None
    }

    /// `M_add V` and (if `gradient` is given) the kinetic gradient `½ Vᵀ (∂M_add/∂X) V` at a
    /// given Cartesian velocity `V` without forming `M_add` (the Lagrangian form of the
    /// equations: momenta and forces at `(q, q̇)`). `None` (the default): not implemented; the
    /// caller forms [`AddedMass::matrix`]. Implemented together with
    /// [`AddedMass::solve_velocity`] (see [`AddedMass::solves_velocity`]).
    fn velocity_products(
        &self,
        _centres: &[[f64; 2]],
        _radii: &[f64],
        _v: &[f64],
        _madd_v: &mut [f64],
        _gradient: Option<&mut [f64]>,
    ) -> Option<Result<()>> {
        None
    }

    /// Truncation order used at this configuration, for series models.
    fn order_used(&self, _centres: &[[f64; 2]], _radii: &[f64]) -> Option<usize> {
        None
    }

    /// The closed-form pairwise structure of this model, if it has one. `model::System` then
    /// evaluates small rings (n ≤ 8) on its fixed-size path, which calls the same pair formulas
    /// (`far_field::pair_terms`, …). `None` (the default): the general path above.
    fn pairwise(&self) -> Option<Pairwise> {
        None
    }
}

/// The linear system of [`AddedMass::solve_velocity`]: `(base + Jᵀ M_add(X) J) v = p`.
#[derive(Debug, Clone, Copy)]
pub struct VelocityProblem<'a> {
    /// `J = ∂X/∂q` (`2n × d`): Cartesian centre velocities `V = J v`.
    pub jacobian: &'a DMatrix<f64>,
    /// The part of the mass matrix without added mass (`d × d`, symmetric positive definite).
    pub base: &'a DMatrix<f64>,
    /// Momenta (length d).
    pub p: &'a [f64],
}

/// Where [`AddedMass::solve_velocity`] writes: `v` (length d), `M_add V` (length 2n) and, if
/// given, the kinetic gradient `½ Vᵀ (∂M_add/∂X_c) V` (length 2n).
#[derive(Debug)]
pub struct VelocityOutput<'a> {
    /// Generalised velocities `v`.
    pub v: &'a mut [f64],
    /// `M_add V`, `V = J v`.
    pub madd_v: &'a mut [f64],
    /// The kinetic gradient at `V`, if wanted.
    pub gradient: Option<&'a mut [f64]>,
}

/// Pairwise models with a closed form, see [`AddedMass::pairwise`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pairwise {
    /// Self blocks `a_i² I₂` only ([`Decoupled`]).
    SelfOnly,
    /// Self blocks plus the far-field pair blocks, eqs. (4.1)–(4.3) ([`FarField`]).
    FarField,
}

/// The registered added-mass models: one typed key shared by the scenario, method and gate files
/// (serde) and the command line (clap), so every list of names and every help text is this enum.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Hash,
    PartialOrd,
    Ord,
    Serialize,
    Deserialize,
    clap::ValueEnum,
)]
#[serde(rename_all = "kebab-case")]
pub enum Model {
    /// Far-field pairwise closed form, the paper's eqs. 4.1–4.3 (`FarField`).
    FarField,
    /// Self blocks `a_i² I₂` only: no hydrodynamic coupling (`Decoupled`).
    Decoupled,
    /// The exact potential-flow added mass, multipole series truncated at an order (`Multipole`).
    Multipole,
}

impl Model {
    /// Every model, in the order the harness reports them.
    pub const ALL: [Model; 3] = [Model::FarField, Model::Decoupled, Model::Multipole];

    /// The name in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Model::FarField => "far-field",
            Model::Decoupled => "decoupled",
            Model::Multipole => "multipole",
        }
    }

    /// The model with truncation `order` (ignored by models without a series).
    pub fn build(self, order: Order) -> Arc<dyn AddedMass> {
        match self {
            Model::FarField => Arc::new(FarField),
            Model::Decoupled => Arc::new(Decoupled),
            Model::Multipole => Arc::new(Multipole::new(order)),
        }
    }

    /// The model named `name`.
    pub fn parse(name: &str) -> Option<Model> {
        Model::ALL.into_iter().find(|m| m.name() == name)
    }

    /// `far-field, decoupled, multipole` (for error messages).
    pub fn known() -> String {
        Model::ALL.map(Model::name).join(", ")
    }
}

impl std::fmt::Display for Model {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The added-mass model registered under `name`.
pub fn by_name(name: &str, order: Order) -> Result<Arc<dyn AddedMass>> {
    Model::parse(name).map(|m| m.build(order)).ok_or_else(|| {
        Error::input(
            "added-mass",
            name,
            format!("unknown added-mass model (known: {})", Model::known()),
        )
    })
}

/// Reject touching or overlapping circles: `|r_i − r_j| ≤ a_i + a_j` (indices in the error are
/// 1-based, as in the paper).
pub fn check_overlap(centres: &[[f64; 2]], radii: &[f64]) -> Result<()> {
    for i in 0..centres.len() {
        for j in i + 1..centres.len() {
            let d = ((centres[j][0] - centres[i][0]).powi(2)
                + (centres[j][1] - centres[i][1]).powi(2))
            .sqrt();
            let s = radii[i] + radii[j];
            if d <= s || d.is_nan() {
                return Err(Error::Overlap {
                    t: None,
                    i: i + 1,
                    j: j + 1,
                    distance: d,
                    sum_radii: s,
                    centres: centres.to_vec(),
                });
            }
        }
    }
    Ok(())
}

/// Resize `dm` to `count` zero matrices of size `dim × dim`, reusing storage.
pub(crate) fn zeroed(dm: &mut Vec<DMatrix<f64>>, count: usize, dim: usize) {
    dm.resize_with(count, || DMatrix::zeros(dim, dim));
    for d in dm.iter_mut() {
        if d.nrows() != dim || d.ncols() != dim {
            *d = DMatrix::zeros(dim, dim);
        } else {
            d.fill(0.0);
        }
    }
}

/// Self blocks `a_i² I₂` (the isolated-cylinder added mass), everything else zero.
pub(crate) fn fill_self_blocks(radii: &[f64], m: &mut DMatrix<f64>) {
    let dim = 2 * radii.len();
    if m.nrows() != dim || m.ncols() != dim {
        *m = DMatrix::zeros(dim, dim);
    } else {
        m.fill(0.0);
    }
    for (i, a) in radii.iter().enumerate() {
        m[(2 * i, 2 * i)] = a * a;
        m[(2 * i + 1, 2 * i + 1)] = a * a;
    }
}
