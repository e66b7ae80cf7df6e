//! Scenario files (`validation/figures/*.toml`, INTERFACE.md): the paper's figures as data.
//!
//! Every number may be a TOML number or a string with an arithmetic expression ([`super::expr`]).
//! Unknown keys, wrong lengths, non-finite values, n < 2, ε ≤ 0 and overlapping cylinders are
//! errors naming the file, the key and the reason.
//!
//! Extensions over INTERFACE.md:
//! - `base = "fig02.toml"` (path relative to this file): start from that scenario's tables and
//!   override key by key (a figure that reuses another's run);
//! - `[initial] energy_from = "fig04a.toml"`: scale the initial displacement (the ring must start
//!   at rest) so that E(0) equals that scenario's E(0) under the same variant and added-mass model
//!   (fig. 4b: "U(0) = E of 4a");
//! - `[system] added_mass`, `order`: the scenario's default added-mass model;
//! - `[compare] locked_momentum = ["total", "bodies"]`: which locked mappings the report shows.

use super::expr;
use crate::added_mass::Order;
use crate::error::{Error, Result};
use crate::model::{InitialCondition, LockedMomentum, Ring, RingKind, Variant};
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// Largest number of output samples of a run (each holds a full observation in memory).
pub const MAX_SAMPLES: usize = 10_000_000;

/// A number or an expression string.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum Num {
    Int(i64),
    Float(f64),
    Expr(String),
}

impl Num {
    /// The value; `key` and `file` name the place in error messages.
    pub fn value(&self, file: &str, key: &str) -> Result<f64> {
        Ctx { file }.num(key, self)
    }
}

/// One number or a list (for `springs`).
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum NumOrList {
    One(Num),
    List(Vec<Num>),
}

/// `order = 16` or `order = "auto"`.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum OrderSpec {
    Fixed(i64),
    Named(String),
}

#[derive(Debug, Clone, Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawScenario {
    name: Option<String>,
    title: Option<String>,
    claim: Option<String>,
    base: Option<String>,
    system: Option<RawSystem>,
    initial: Option<RawInitial>,
    run: Option<RawRun>,
    compare: Option<RawCompare>,
}

#[derive(Debug, Clone, Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawSystem {
    n: Option<Num>,
    epsilon: Option<Num>,
    radii: Option<Vec<Num>>,
    alpha: Option<Vec<Num>>,
    springs: Option<NumOrList>,
    ring: Option<String>,
    added_mass: Option<String>,
    order: Option<OrderSpec>,
}

#[derive(Debug, Clone, Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawInitial {
    theta: Option<Vec<Num>>,
    theta_dot: Option<Vec<Num>>,
    center: Option<Vec<Num>>,
    center_dot: Option<Vec<Num>>,
    gamma: Option<Vec<Num>>,
    gamma_dot: Option<Vec<Num>>,
    energy_from: Option<String>,
}

#[derive(Debug, Clone, Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawRun {
    t_end: Option<Num>,
    samples: Option<Num>,
}

#[derive(Debug, Clone, Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawCompare {
    variants: Option<Vec<String>>,
    locked_momentum: Option<Vec<String>>,
}

/// A validated scenario.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// `name`, default the file stem.
    pub name: String,
    pub title: String,
    /// The caption's claim, tested by the report.
    pub claim: String,
    /// Where it was read from.
    pub path: PathBuf,
    /// The `base` scenario this one extends, if any.
    pub base: Option<PathBuf>,
    pub ring: Ring,
    /// Default added-mass model of the scenario (`far-field` unless given).
    pub added_mass: String,
    pub order: Order,
    /// Initial state in the full coordinates (before any `energy_from` scaling).
    pub initial: InitialCondition,
    /// Scenario whose E(0) this one matches (see the module docs).
    pub energy_from: Option<PathBuf>,
    pub t_end: f64,
    pub samples: usize,
    pub variants: Vec<Variant>,
    pub locked_momentum: Vec<LockedMomentum>,
}

fn read_table(path: &Path, depth: usize) -> Result<toml::Table> {
    let file = path.display().to_string();
    if depth > 8 {
        return Err(Error::input(
            &file,
            "base",
            "chain of `base` files is too deep (cycle?)",
        ));
    }
    merge_base(read_raw(path)?, path, depth)
}

/// The TOML table of a scenario file with its `base` chain merged in (what [`Scenario::load`]
/// validates).
pub fn read_resolved(path: &Path) -> Result<toml::Table> {
    read_table(path, 0)
}

/// The TOML table of one scenario file as written (its `base`, if any, not yet merged).
pub fn read_raw(path: &Path) -> Result<toml::Table> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| Error::Io {
        path: file.clone(),
        reason: e.to_string(),
    })?;
    toml::from_str(&text)
        .map_err(|e| Error::input(&file, "toml", e.to_string().trim_end().to_string()))
}

/// Check `table`'s own keys, then merge it over its `base` file (relative to `path`'s directory).
fn merge_base(table: toml::Table, path: &Path, depth: usize) -> Result<toml::Table> {
    let file = path.display().to_string();
    // Check this file's own keys before merging, so the error names the right file.
    RawScenario::deserialize(toml::Value::Table(table.clone()))
        .map_err(|e| Error::input(&file, "toml", e.to_string().trim_end().to_string()))?;
    let Some(base) = table.get("base").and_then(|b| b.as_str()) else {
        return Ok(table);
    };
    let base_path = path.parent().unwrap_or(Path::new(".")).join(base);
    let mut merged = read_table(&base_path, depth + 1).map_err(|e| match e {
        Error::Io { path: p, reason } => {
            Error::input(&file, "base", format!("cannot read {p}: {reason}"))
        }
        e => e,
    })?;
    merged.remove("name");
    for (k, v) in table {
        match (merged.get_mut(&k), v) {
            (Some(toml::Value::Table(dst)), toml::Value::Table(src)) => {
                for (kk, vv) in src {
                    dst.insert(kk, vv);
                }
            }
            (_, v) => {
                merged.insert(k, v);
            }
        }
    }
    Ok(merged)
}

/// Evaluation context: the file name for error messages.
struct Ctx<'a> {
    file: &'a str,
}

impl Ctx<'_> {
    fn err(&self, key: &str, reason: impl Into<String>) -> Error {
        Error::input(self.file, key, reason)
    }

    fn num(&self, key: &str, v: &Num) -> Result<f64> {
        let x = match v {
            Num::Int(i) => *i as f64,
            Num::Float(f) => *f,
            Num::Expr(s) => expr::eval(s).map_err(|e| self.err(key, e))?,
        };
        if !x.is_finite() {
            return Err(self.err(key, format!("value is not finite ({x})")));
        }
        Ok(x)
    }

    fn list(&self, key: &str, v: &[Num], len: usize) -> Result<Vec<f64>> {
        if v.len() != len {
            return Err(self.err(key, format!("expected {len} values, got {}", v.len())));
        }
        v.iter()
            .enumerate()
            .map(|(i, x)| self.num(&format!("{key}[{}]", i + 1), x))
            .collect()
    }

    fn opt_list(&self, key: &str, v: &Option<Vec<Num>>, len: usize) -> Result<Vec<f64>> {
        match v {
            Some(v) => self.list(key, v, len),
            None => Ok(vec![0.0; len]),
        }
    }

    fn count(&self, key: &str, v: &Num) -> Result<usize> {
        let x = self.num(key, v)?;
        if x < 0.0 || x.fract() != 0.0 || x > 1e9 {
            return Err(self.err(key, format!("must be a non-negative integer, got {x}")));
        }
        Ok(x as usize)
    }
}

impl Scenario {
    /// Read and validate a scenario file.
    pub fn load(path: impl AsRef<Path>) -> Result<Scenario> {
        let path = path.as_ref();
        Scenario::validate(read_table(path, 0)?, path)
    }

    /// A scenario from a table with the file's structure (a parameter-sweep point, a Python
    /// dict). `path` names it in error messages, gives the default `name` (its stem) and the
    /// directory that `base` and `energy_from` are relative to.
    pub fn from_table(table: toml::Table, path: impl AsRef<Path>) -> Result<Scenario> {
        let path = path.as_ref();
        Scenario::validate(merge_base(table, path, 0)?, path)
    }

    fn validate(table: toml::Table, path: &Path) -> Result<Scenario> {
        let file = path.display().to_string();
        let raw = RawScenario::deserialize(toml::Value::Table(table))
            .map_err(|e| Error::input(&file, "toml", e.to_string().trim_end().to_string()))?;
        let cx = Ctx { file: &file };
        let sys = raw.system.unwrap_or_default();
        let n = cx.count(
            "system.n",
            sys.n
                .as_ref()
                .ok_or_else(|| cx.err("system.n", "missing"))?,
        )?;
        if n < 2 {
            return Err(cx.err("system.n", format!("need at least 2 cylinders, got {n}")));
        }
        let epsilon = cx.num(
            "system.epsilon",
            sys.epsilon
                .as_ref()
                .ok_or_else(|| cx.err("system.epsilon", "missing"))?,
        )?;
        if epsilon <= 0.0 {
            return Err(cx.err("system.epsilon", format!("must be > 0, got {epsilon}")));
        }
        let radii = match &sys.radii {
            Some(r) => cx.list("system.radii", r, n)?,
            None => vec![1.0; n],
        };
        let alpha = match &sys.alpha {
            Some(a) => cx.list("system.alpha", a, n)?,
            None => (0..n)
                .map(|i| 2.0 * std::f64::consts::PI * i as f64 / n as f64)
                .collect(),
        };
        let springs = match &sys.springs {
            Some(NumOrList::One(k)) => vec![cx.num("system.springs", k)?; n],
            Some(NumOrList::List(k)) => cx.list("system.springs", k, n)?,
            None => return Err(cx.err("system.springs", "missing")),
        };
        let kind = match sys.ring.as_deref() {
            Some("free") | None => RingKind::Free,
            Some("fixed") => RingKind::Fixed,
            Some(other) => {
                return Err(cx.err(
                    "system.ring",
                    format!("expected \"free\" or \"fixed\", got {other:?}"),
                ))
            }
        };
        let ring = Ring::new(epsilon, radii, alpha, springs, kind).map_err(|e| match e {
            Error::Input { key, reason, .. } => cx.err(&format!("system.{key}"), reason),
            e => e,
        })?;
        let added_mass = sys.added_mass.clone().unwrap_or_else(|| "far-field".into());
        if !crate::added_mass::NAMES.contains(&added_mass.as_str()) {
            return Err(cx.err(
                "system.added_mass",
                format!(
                    "unknown model {added_mass:?} (known: {})",
                    crate::added_mass::NAMES.join(", ")
                ),
            ));
        }
        let order = match &sys.order {
            None => Order::Auto,
            Some(OrderSpec::Named(s)) if s == "auto" => Order::Auto,
            Some(OrderSpec::Fixed(k))
                if (1..=crate::added_mass::multipole::MAX_ORDER as i64).contains(k) =>
            {
                Order::Fixed(*k as usize)
            }
            Some(o) => {
                return Err(cx.err(
                    "system.order",
                    format!(
                        "expected \"auto\" or an integer in 1..={}, got {o:?}",
                        crate::added_mass::multipole::MAX_ORDER
                    ),
                ))
            }
        };

        let ini = raw.initial.unwrap_or_default();
        let o = ring.offset();
        let mut q = vec![0.0; ring.dof()];
        let mut qdot = vec![0.0; ring.dof()];
        if kind == RingKind::Fixed && (ini.center.is_some() || ini.center_dot.is_some()) {
            return Err(cx.err("initial.center", "a fixed ring has no centre coordinates"));
        }
        if kind == RingKind::Free {
            q[..2].copy_from_slice(&cx.opt_list("initial.center", &ini.center, 2)?);
            qdot[..2].copy_from_slice(&cx.opt_list("initial.center_dot", &ini.center_dot, 2)?);
        }
        let uses_gamma = ini.gamma.is_some() || ini.gamma_dot.is_some();
        if uses_gamma {
            if kind == RingKind::Free {
                return Err(cx.err(
                    "initial.gamma",
                    "normal-mode coordinates are only for a fixed ring",
                ));
            }
            if ini.theta.is_some() || ini.theta_dot.is_some() {
                return Err(cx.err(
                    "initial.gamma",
                    "give either theta/theta_dot or gamma/gamma_dot",
                ));
            }
            let v = ring.modes();
            let g = nalgebra::DVector::from_vec(cx.opt_list("initial.gamma", &ini.gamma, n)?);
            let gd =
                nalgebra::DVector::from_vec(cx.opt_list("initial.gamma_dot", &ini.gamma_dot, n)?);
            q[o..].copy_from_slice((&v * g).as_slice());
            qdot[o..].copy_from_slice((&v * gd).as_slice());
        } else {
            q[o..].copy_from_slice(&cx.opt_list("initial.theta", &ini.theta, n)?);
            qdot[o..].copy_from_slice(&cx.opt_list("initial.theta_dot", &ini.theta_dot, n)?);
        }
        ring.check_overlap(&q)
            .map_err(|e| cx.err("initial", format!("at t = 0: {e}")))?;
        let energy_from = ini
            .energy_from
            .as_ref()
            .map(|p| path.parent().unwrap_or(Path::new(".")).join(p));
        if energy_from.is_some() && qdot.iter().any(|&v| v != 0.0) {
            return Err(cx.err(
                "initial.energy_from",
                "the ring must start at rest (zero velocities) to match an energy",
            ));
        }

        let run = raw.run.unwrap_or_default();
        let t_end = cx.num(
            "run.t_end",
            run.t_end
                .as_ref()
                .ok_or_else(|| cx.err("run.t_end", "missing"))?,
        )?;
        if t_end <= 0.0 {
            return Err(cx.err("run.t_end", format!("must be > 0, got {t_end}")));
        }
        let samples = match &run.samples {
            Some(s) => cx.count("run.samples", s)?,
            None => 1001,
        };
        if !(2..=MAX_SAMPLES).contains(&samples) {
            return Err(cx.err(
                "run.samples",
                format!("need 2 to {MAX_SAMPLES}, got {samples}"),
            ));
        }
        let cmp = raw.compare.unwrap_or_default();
        let variants = match &cmp.variants {
            None => vec![Variant::Coupled],
            Some(v) => v
                .iter()
                .map(|s| {
                    Variant::parse(s).ok_or_else(|| {
                        cx.err(
                            "compare.variants",
                            format!("unknown variant {s:?} (known: coupled, decoupled, locked)"),
                        )
                    })
                })
                .collect::<Result<_>>()?,
        };
        let locked_momentum = match &cmp.locked_momentum {
            None => vec![LockedMomentum::Total, LockedMomentum::Bodies],
            Some(v) => v
                .iter()
                .map(|s| {
                    LockedMomentum::parse(s).ok_or_else(|| {
                        cx.err(
                            "compare.locked_momentum",
                            format!("unknown mapping {s:?} (known: total, bodies)"),
                        )
                    })
                })
                .collect::<Result<_>>()?,
        };
        let stem = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        Ok(Scenario {
            name: raw.name.unwrap_or(stem),
            title: raw.title.unwrap_or_default(),
            claim: raw.claim.unwrap_or_default(),
            path: path.to_path_buf(),
            base: raw
                .base
                .map(|b| path.parent().unwrap_or(Path::new(".")).join(b)),
            ring,
            added_mass,
            order,
            initial: InitialCondition { q, qdot },
            energy_from,
            t_end,
            samples,
            variants,
            locked_momentum,
        })
    }

    /// The initial condition for a run of `variant` with the coupled model `added_mass`, after
    /// `energy_from` scaling: the displacement is multiplied by `√(E_target / U(q0))`.
    pub fn initial_for(
        &self,
        variant: Variant,
        added_mass: &std::sync::Arc<dyn crate::added_mass::AddedMass>,
    ) -> Result<InitialCondition> {
        let Some(other) = &self.energy_from else {
            return Ok(self.initial.clone());
        };
        let file = self.path.display().to_string();
        let src = Scenario::load(other).map_err(|e| {
            Error::input(
                &file,
                "initial.energy_from",
                format!("cannot use {}: {e}", other.display()),
            )
        })?;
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
            return Err(Error::input(
                &file,
                "initial.energy_from",
                format!("cannot match E = {target} with a displacement of spring energy {u0}"),
            ));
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
            .map_err(|e| Error::input(&file, "initial.energy_from", format!("at t = 0: {e}")))?;
        Ok(init)
    }
}
