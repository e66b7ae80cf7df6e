//! Scenario files (`validation/figures/*.toml`, `docs/interface.md`): a ring, its initial state,
//! the run, the variants compared, the claim as a list of checks and the panels drawn.
//!
//! Every number may be a TOML number or a string with an arithmetic expression ([`expr`]).
//! Unknown keys, wrong lengths, non-finite values, n < 2, ε ≤ 0, overlapping cylinders and
//! malformed checks or panels are errors naming the file, the key and the reason.
//!
//! - `base = "fig02.toml"` (path relative to this file): start from that scenario's tables and
//!   override key by key ([`file`]);
//! - `[initial] energy_from = "fig04a.toml"`: scale the initial displacement (the ring must start
//!   at rest) so that E(0) equals that scenario's E(0) under the same variant and added-mass model;
//!   the file is read and validated when this one loads;
//! - `[initial] zero_momentum = true` (free ring): replace the ring-centre velocity by the one
//!   that makes the total linear momentum (bodies + fluid) zero under the run's added-mass model
//!   ([`zero_momentum_velocity`]);
//! - `[system] added_mass`, `order`: the scenario's default added-mass model;
//! - `[compare] locked_momentum = ["total", "bodies"]`: which locked mappings the report shows;
//! - `[gait]`: the shape prescribed in time, `gamma = ["…", …]` (Γ2 … Γn) and `period`
//!   ([`gait`]);
//! - `[[check]]`: the claim ([`checks`], with [`measures`]); `panels = [...]`: the figure's panels
//!   ([`panels::Panel`]); the claims and the plots evaluate and draw these declarations.

pub mod checks;
pub mod energy;
mod file;
pub mod gait;
pub mod measures;
pub mod panels;
pub mod rings;
pub mod values;

pub use energy::Sources;
pub use file::read_raw;

/// The TOML table of a scenario file with its `base` chain merged in (what [`Scenario::load`]
/// validates).
pub fn read_resolved(path: &Path) -> Result<toml::Table> {
    file::read_table(path, 0)
}

use crate::added_mass::{AddedMass, Model, Order};
use crate::error::{Error, Result};
use crate::model::{InitialCondition, LockedMomentum, Ring, RingKind, Variant};
use checks::{parse_checks, Check, Place};
use file::{RawInitial, RawScenario, RawSystem};
use panels::Panel;
use serde::Deserialize;
use std::path::{Path, PathBuf};
use std::sync::Arc;
pub use values::{FileValues, Num, NumOrList, OrderSpec};

/// Largest number of output samples of a run (each holds a full observation in memory).
pub const MAX_SAMPLES: usize = 1_000_000;

/// Largest number of values of a run's output, samples × `trajectory.csv` columns (held in
/// memory as observations and as CSV text: about 35 bytes each, so at most about 1 GB).
pub const MAX_SAMPLE_VALUES: usize = 30_000_000;

/// Largest number of cylinders of a ring or a layout (the dense matrices are 2n × 2n).
pub const MAX_CYLINDERS: usize = 1000;

/// A validated scenario.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// `name`, default the file stem.
    pub name: String,
    /// Title shown in the report.
    pub title: String,
    /// The caption's claim in words.
    pub claim: String,
    /// Where it was read from.
    pub path: PathBuf,
    /// The `base` scenario this one extends, if any.
    pub base: Option<PathBuf>,
    /// The ring.
    pub ring: Ring,
    /// Default added-mass model of the scenario (`far-field` unless given).
    pub added_mass: Model,
    /// Truncation order of series models.
    pub order: Order,
    /// Initial state in the full coordinates (before any `energy_from` scaling).
    pub initial: InitialCondition,
    /// Scenario whose E(0) this one matches (see the module docs), loaded.
    pub energy_from: Option<Box<Scenario>>,
    /// `[initial] zero_momentum`: the ring-centre velocity is solved for zero total linear
    /// momentum under the run's added-mass model (free ring only; default false).
    pub zero_momentum: bool,
    /// Final time (scaled).
    pub t_end: f64,
    /// Output samples, 0 and `t_end` included.
    pub samples: usize,
    /// `[run] max_steps`: the work budget of a run in accepted steps (default: the added-mass
    /// model's, [`AddedMass::default_max_steps`]).
    pub max_steps: Option<usize>,
    /// `[run] long_t_end`: horizon of the long-time study ([`crate::harness::long_time`]),
    /// beyond `t_end`.
    pub long_t_end: Option<f64>,
    /// Variants the report runs.
    pub variants: Vec<Variant>,
    /// Locked mappings the report runs.
    pub locked_momentum: Vec<LockedMomentum>,
    /// The claim as checks (empty: "no rule").
    pub checks: Vec<Check>,
    /// Panels of the figure.
    pub panels: Vec<Panel>,
    /// Several rings in one fluid (`[[rings]]`, docs/interface.md): every ring with its
    /// centre and initial state, in the file's order. Empty for a scenario of one ring
    /// (`[system]`). When not empty, `ring` is the first ring, `initial` the rings' initial
    /// states concatenated (the coordinates of [`crate::model::Rings`]) and the model
    /// `[fluid]`'s.
    pub rings: Vec<rings::RingSetup>,
    /// `[gait]`: the shape prescribed in time ([`gait`]), `None` for a free oscillation.
    pub gait: Option<gait::ScenarioGait>,
}

/// The ring of a `[system]` table (`pre = "system"`) or a `[[rings]]` entry (`pre =
/// "rings[k]"`): keys in errors are `pre.n`, `pre.epsilon`, ….
fn ring_of(v: &FileValues, sys: &RawSystem, pre: &str) -> Result<Ring> {
    let key = |k: &str| format!("{pre}.{k}");
    let n = v.count(
        &key("n"),
        sys.n.as_ref().ok_or_else(|| v.err(&key("n"), "missing"))?,
    )?;
    if n < 2 {
        return Err(v.err(&key("n"), format!("need at least 2 cylinders, got {n}")));
    }
    if n > MAX_CYLINDERS {
        let reason = format!("at most {MAX_CYLINDERS} cylinders (Limits), got {n}");
        return Err(v.err(&key("n"), reason));
    }
    let epsilon = v.required(&key("epsilon"), &sys.epsilon)?;
    if epsilon <= 0.0 {
        return Err(v.err(&key("epsilon"), format!("must be > 0, got {epsilon}")));
    }
    let radii = match &sys.radii {
        Some(r) => v.list(&key("radii"), r, n)?,
        None => vec![1.0; n],
    };
    let alpha = match &sys.alpha {
        Some(a) => v.list(&key("alpha"), a, n)?,
        None => (0..n)
            .map(|i| 2.0 * std::f64::consts::PI * i as f64 / n as f64)
            .collect(),
    };
    let springs = match &sys.springs {
        Some(NumOrList::One(k)) => vec![v.num(&key("springs"), k)?; n],
        Some(NumOrList::List(k)) => v.list(&key("springs"), k, n)?,
        None => return Err(v.err(&key("springs"), "missing")),
    };
    let kind = match sys.ring.as_deref() {
        Some("free") | None => RingKind::Free,
        Some("fixed") => RingKind::Fixed,
        Some(other) => {
            return Err(v.err(
                &key("ring"),
                format!("expected \"free\" or \"fixed\", got {other:?}"),
            ))
        }
    };
    Ring::new(epsilon, radii, alpha, springs, kind).map_err(|e| match e {
        Error::Input { key, reason, .. } => v.err(&format!("{pre}.{key}"), reason),
        e => e,
    })
}

/// The added-mass model and order of `[system]` (`pre = "system"`) or `[fluid]`.
fn model_of(
    v: &FileValues,
    added_mass: &Option<String>,
    order: &Option<OrderSpec>,
    pre: &str,
) -> Result<(Model, Order)> {
    let key = |k: &str| format!("{pre}.{k}");
    let model = match added_mass {
        None => Model::FarField,
        Some(name) => Model::parse(name).ok_or_else(|| {
            v.err(
                &key("added_mass"),
                format!("unknown model {name:?} (known: {})", Model::known()),
            )
        })?,
    };
    let max = crate::added_mass::multipole::MAX_ORDER;
    let order = match order {
        None => Order::Auto,
        Some(OrderSpec::Named(s)) if s == "auto" => Order::Auto,
        Some(OrderSpec::Fixed(k)) if (1..=max as i64).contains(k) => Order::Fixed(*k as usize),
        Some(o) => {
            return Err(v.err(
                &key("order"),
                format!("expected \"auto\" or an integer in 1..={max}, got {o:?}"),
            ))
        }
    };
    Ok((model, order))
}

/// The initial state of `[initial]` (`pre = "initial"`) or `[rings.initial]` (`pre =
/// "rings[k].initial"`), in the ring's full coordinates.
fn initial_of(
    v: &FileValues,
    ini: &RawInitial,
    ring: &Ring,
    pre: &str,
) -> Result<InitialCondition> {
    let key = |k: &str| format!("{pre}.{k}");
    let (n, o, kind) = (ring.n, ring.offset(), ring.kind);
    let mut q = vec![0.0; ring.dof()];
    let mut qdot = vec![0.0; ring.dof()];
    if kind == RingKind::Fixed && (ini.center.is_some() || ini.center_dot.is_some()) {
        return Err(v.err(&key("center"), "a fixed ring has no centre coordinates"));
    }
    if kind == RingKind::Free {
        q[..2].copy_from_slice(&v.opt_list(&key("center"), &ini.center, 2)?);
        qdot[..2].copy_from_slice(&v.opt_list(&key("center_dot"), &ini.center_dot, 2)?);
    }
    if ini.gamma.is_some() || ini.gamma_dot.is_some() {
        if kind == RingKind::Free {
            return Err(v.err(
                &key("gamma"),
                "normal-mode coordinates are only for a fixed ring",
            ));
        }
        if ini.theta.is_some() || ini.theta_dot.is_some() {
            return Err(v.err(
                &key("gamma"),
                "give either theta/theta_dot or gamma/gamma_dot",
            ));
        }
        let g = nalgebra::DVector::from_vec(v.opt_list(&key("gamma"), &ini.gamma, n)?);
        let gd = nalgebra::DVector::from_vec(v.opt_list(&key("gamma_dot"), &ini.gamma_dot, n)?);
        let modes = ring.modes();
        q[o..].copy_from_slice((&modes * g).as_slice());
        qdot[o..].copy_from_slice((&modes * gd).as_slice());
    } else {
        q[o..].copy_from_slice(&v.opt_list(&key("theta"), &ini.theta, n)?);
        qdot[o..].copy_from_slice(&v.opt_list(&key("theta_dot"), &ini.theta_dot, n)?);
    }
    ring.check_overlap(&q)
        .map_err(|e| v.err(pre, format!("at t = 0: {e}")))?;
    Ok(InitialCondition { q, qdot })
}

/// `[run]`: `t_end`, `samples`, `max_steps` and the optional `long_t_end`.
fn run_of(v: &FileValues, raw: &RawScenario) -> Result<(f64, usize, Option<usize>, Option<f64>)> {
    let run = raw.run.clone().unwrap_or_default();
    let t_end = v.required("run.t_end", &run.t_end)?;
    if t_end <= 0.0 {
        return Err(v.err("run.t_end", format!("must be > 0, got {t_end}")));
    }
    let samples = match &run.samples {
        Some(s) => v.count("run.samples", s)?,
        None => 1001,
    };
    if !(2..=MAX_SAMPLES).contains(&samples) {
        return Err(v.err(
            "run.samples",
            format!("need 2 to {MAX_SAMPLES}, got {samples}"),
        ));
    }
    let long_t_end = match &run.long_t_end {
        Some(x) => Some(v.num("run.long_t_end", x)?),
        None => None,
    };
    if let Some(t) = long_t_end.filter(|t| *t <= t_end) {
        return Err(v.err(
            "run.long_t_end",
            format!("must exceed run.t_end = {t_end}, got {t}"),
        ));
    }
    let max_steps = match &run.max_steps {
        Some(s) => Some(v.count("run.max_steps", s)?.max(1)),
        None => None,
    };
    Ok((t_end, samples, max_steps, long_t_end))
}

/// The scenario's name: `name`, else the file's stem; checked ([`check_scenario_name`]).
fn name_of(v: &FileValues, name: Option<String>, path: &Path) -> Result<String> {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let name = name.unwrap_or(stem);
    check_scenario_name(v, &name)?;
    Ok(name)
}

/// Check `name` (it names output files and directories): a plain file name.
fn check_scenario_name(v: &FileValues, name: &str) -> Result<()> {
    crate::harness::files::check_name(v.file, "name", name)
}

impl Scenario {
    /// Read and validate a scenario file.
    pub fn load(path: impl AsRef<Path>) -> Result<Scenario> {
        Scenario::load_at(path.as_ref(), &[])
    }

    /// A scenario from a table with the file's structure (a parameter-sweep point, a Python
    /// dict). `path` names it in error messages, gives the default `name` (its stem) and the
    /// directory that `base` and `energy_from` are relative to.
    pub fn from_table(table: toml::Table, path: impl AsRef<Path>) -> Result<Scenario> {
        let path = path.as_ref();
        Scenario::validate(file::merge_base(table, path, 0)?, path, &[], None)
    }

    /// [`Scenario::from_table`] with its `energy_from` files (and theirs) taken from `sources`
    /// ([`energy::read_sources`]) instead of read: a file not in them is an error.
    pub fn from_table_with(
        table: toml::Table,
        path: impl AsRef<Path>,
        sources: &Sources,
    ) -> Result<Scenario> {
        let path = path.as_ref();
        Scenario::validate(file::merge_base(table, path, 0)?, path, &[], Some(sources))
    }

    /// Load `path`, reached through the `energy_from` files of `chain`.
    fn load_at(path: &Path, chain: &[PathBuf]) -> Result<Scenario> {
        Scenario::validate(file::read_table(path, 0)?, path, chain, None)
    }

    fn validate(
        table: toml::Table,
        path: &Path,
        chain: &[PathBuf],
        sources: Option<&Sources>,
    ) -> Result<Scenario> {
        let file = path.display().to_string();
        let raw = RawScenario::deserialize(toml::Value::Table(table))
            .map_err(|e| crate::harness::files::toml_error(&file, e))?;
        let v = FileValues { file: &file };
        let sys = raw.system.clone().unwrap_or_default();
        if raw.rings.is_some() {
            return Scenario::validate_rings(raw, path, &v);
        }
        let ring = ring_of(&v, &sys, "system")?;
        let (added_mass, order) = model_of(&v, &sys.added_mass, &sys.order, "system")?;
        let ini = raw.initial.clone().unwrap_or_default();
        let mut initial = initial_of(&v, &ini, &ring, "initial")?;
        let energy_from = energy::energy_source(&v, path, &ini, &initial.qdot, chain, sources)?;
        let zero_momentum = ini.zero_momentum.unwrap_or(false);
        if zero_momentum && ring.kind == RingKind::Fixed {
            return Err(v.err(
                "initial.zero_momentum",
                "a fixed ring has no linear momentum to set",
            ));
        }
        let (t_end, samples, max_steps, long_t_end) = run_of(&v, &raw)?;
        let cmp = raw.compare.clone().unwrap_or_default();
        let variants = cmp.variants.unwrap_or_else(|| vec![Variant::Coupled]);
        let gait = match &raw.gait {
            Some(g) => Some(gait::gait_of(&v, g, &ini, &ring, &mut initial, &variants)?),
            None => None,
        };
        let locked_momentum = cmp
            .locked_momentum
            .unwrap_or_else(|| vec![LockedMomentum::Total, LockedMomentum::Bodies]);
        let place = Place {
            file: &file,
            variants: &variants,
            n: ring.n,
            rings: 0,
        };
        let checks = parse_checks(&place, raw.check.as_deref())?;
        let panels = match &raw.panels {
            Some(list) => Panel::parse_list(&v, list, &ring)?,
            None => Panel::defaults(&ring, &variants),
        };
        Ok(Scenario {
            name: name_of(&v, raw.name, path)?,
            title: raw.title.unwrap_or_default(),
            claim: raw.claim.unwrap_or_default(),
            path: path.to_path_buf(),
            base: raw
                .base
                .map(|b| path.parent().unwrap_or(Path::new(".")).join(b)),
            ring,
            added_mass,
            order,
            initial,
            energy_from,
            zero_momentum,
            t_end,
            samples,
            max_steps,
            long_t_end,
            variants,
            locked_momentum,
            checks,
            panels,
            rings: Vec::new(),
            gait,
        })
    }

    /// The initial condition for a run of `variant` with the coupled model `added_mass`, after
    /// `energy_from` scaling (the displacement is multiplied by `√(E_target / U(q0))`) and the
    /// `zero_momentum` correction of the ring-centre velocity (under the system the variant
    /// runs; the locked variant starts from the coupled state, so under the coupled system).
    pub fn initial_for(
        &self,
        variant: Variant,
        added_mass: &Arc<dyn AddedMass>,
    ) -> Result<InitialCondition> {
        let mut init = self.energy_scaled(variant, added_mass)?;
        if self.zero_momentum {
            let v = if variant == Variant::Locked {
                Variant::Coupled
            } else {
                variant
            };
            let sys = v.system(&self.ring, added_mass);
            let vc = zero_momentum_velocity(&sys, &init.q, &init.qdot).map_err(|e| {
                Error::input(self.path.display().to_string(), "initial.zero_momentum", e)
            })?;
            init.qdot[..2].copy_from_slice(&vc);
        }
        Ok(init)
    }

    /// The scenario's default added-mass model (`[system] added_mass`, at its `order`).
    pub fn default_model(&self) -> Arc<dyn AddedMass> {
        self.added_mass.build(self.order)
    }

    /// `model` as this scenario runs it: at the scenario's truncation order when the file fixes
    /// one (`[system] order = k`, series models: [`AddedMass::with_order`]), else unchanged.
    pub fn model_for(&self, model: &Arc<dyn AddedMass>) -> Arc<dyn AddedMass> {
        match self.order {
            Order::Auto => model.clone(),
            order => model.with_order(order).unwrap_or_else(|| model.clone()),
        }
    }

    /// [`Scenario::initial_for`] before the `zero_momentum` correction.
    fn energy_scaled(
        &self,
        variant: Variant,
        added_mass: &Arc<dyn AddedMass>,
    ) -> Result<InitialCondition> {
        let Some(src) = &self.energy_from else {
            return Ok(self.initial.clone());
        };
        let err = |reason: String| {
            Error::input(
                self.path.display().to_string(),
                "initial.energy_from",
                reason,
            )
        };
        // The deformable system of the same kind: locked runs start from the coupled state.
        let v = if variant == Variant::Locked {
            Variant::Coupled
        } else {
            variant
        };
        let sys_src = v.system(&src.ring, added_mass);
        let init_src = src.initial_for(v, added_mass)?;
        let y = init_src.state(&sys_src, &sys_src, LockedMomentum::Total)?;
        let d = sys_src.dof();
        let target = sys_src.observe(&y[..d], &y[d..])?.total.energy;
        let u0 = self.ring.potential(&self.initial.q);
        if u0.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater)
            || target.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater)
        {
            return Err(err(format!(
                "cannot match E = {target} with a displacement of spring energy {u0}"
            )));
        }
        let s = (target / u0).sqrt();
        let o = self.ring.offset();
        let mut q = self.initial.q.clone();
        for th in &mut q[o..] {
            *th *= s;
        }
        let init = InitialCondition {
            q,
            qdot: self.initial.qdot.clone(),
        };
        self.ring
            .check_overlap(&init.q)
            .map_err(|e| err(format!("at t = 0: {e}")))?;
        Ok(init)
    }
}

/// The ring-centre velocity `(ẋ0, ẏ0)` that makes the total linear momentum of a free ring zero
/// at `(q, q̇)`. The momentum `(p_x, p_y) = (M q̇)_{0,1}` is linear in the centre velocity
/// (docs/model.md §5): with `M_cc` the 2 × 2 centre block and `M_cΘ` the centre–angle block of
/// `M(q)`, `M_cc ẋ_c + M_cΘ Θ̇ = 0` gives `ẋ_c = −M_cc⁻¹ M_cΘ Θ̇` (units a ω_n).
pub fn zero_momentum_velocity(
    sys: &crate::model::System,
    q: &[f64],
    qdot: &[f64],
) -> std::result::Result<[f64; 2], String> {
    let m = sys.mass_matrix(q).map_err(|e| e.to_string())?;
    let d = m.nrows();
    let mut rhs = nalgebra::Vector2::zeros();
    for r in 0..2 {
        rhs[r] = -(2..d).map(|c| m[(r, c)] * qdot[c]).sum::<f64>();
    }
    let mcc = nalgebra::Matrix2::new(m[(0, 0)], m[(0, 1)], m[(1, 0)], m[(1, 1)]);
    let v = mcc
        .lu()
        .solve(&rhs)
        .ok_or("singular centre block of M(q) at t = 0")?;
    Ok([v[0], v[1]])
}
