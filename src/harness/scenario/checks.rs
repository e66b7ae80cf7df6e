//! Checks as data: a scenario's `[[check]]` list, parsed and validated when the scenario loads,
//! and the text of each check generated from the same data that evaluates it.
//!
//! ```toml
//! [[check]]
//! says = "the coupled ring translates"   # shown in the report
//! measure = "displacement"               # a measure (see measures.rs and docs/interface.md)
//! variant = "coupled"                    # coupled (default) | decoupled | locked
//! point = "com"                          # parameters of the measure: point, mode, window, ...
//! at_least = 1.0                         # one bound: at_least, at_most, above, below, or
//! # at_most_times = 1e-2, of = { measure = "gamma_last" }   (relative to another measure;
//! # within_times = 1e-9 means |x − ref| ≤ 1e-9 |ref|)
//!
//! [[check]]                              # several conditions that must all hold, and
//!                                        # numbers shown beside them (not compared)
//! says = "the path is curved"
//! all = [{ measure = "displacement", at_least = 0.5 }, { measure = "turning", at_least = 15 }]
//! show = [{ measure = "turning", variant = "locked" }]
//! ```
//!
//! `of` may name another scenario (`scenario = "fig04a"`): its run under the same method, model
//! and mapping.

use super::measures::{Measure, MeasureArgs, Param, PathPoint, Quantity, Scope};
use super::Num;
use crate::error::{Error, Result};
use crate::model::{LockedMomentum, Variant};
use serde::Deserialize;

/// Which number: a measure with its parameters, of one variant of one scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct Selector {
    /// The measure.
    pub measure: Measure,
    /// The run it reads.
    pub variant: Variant,
    /// Another scenario (by name); `None` for the scenario being judged.
    pub scenario: Option<String>,
    /// Its parameters.
    pub args: MeasureArgs,
}

/// How a value is compared.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Relation {
    /// `x ≥ t`.
    AtLeast,
    /// `x ≤ t`.
    AtMost,
    /// `x > t`.
    Above,
    /// `x < t`.
    Below,
    /// `|x − ref| ≤ k |ref|` (relative bounds only).
    Within,
}

impl Relation {
    fn symbol(self) -> &'static str {
        match self {
            Relation::AtLeast => "≥",
            Relation::AtMost => "≤",
            Relation::Above => ">",
            Relation::Below => "<",
            Relation::Within => "within",
        }
    }

    /// `x` against the threshold `t` (for `Within`: `t = k` and `reference`).
    fn holds(self, x: f64, t: f64, reference: f64) -> bool {
        match self {
            Relation::AtLeast => x >= t,
            Relation::AtMost => x <= t,
            Relation::Above => x > t,
            Relation::Below => x < t,
            Relation::Within => (x - reference).abs() <= t * reference.abs(),
        }
    }
}

/// The bound of a condition.
#[derive(Debug, Clone, PartialEq)]
pub enum Bound {
    /// Against a number.
    Absolute(Relation, f64),
    /// Against `factor ×` another measure.
    Relative(Relation, f64, Selector),
}

/// One comparison.
#[derive(Debug, Clone, PartialEq)]
pub struct Condition {
    /// The number compared.
    pub selector: Selector,
    /// What it is compared with.
    pub bound: Bound,
}

/// One check of a claim: every condition must hold.
#[derive(Debug, Clone, PartialEq)]
pub struct Check {
    /// What the caption asserts, in words.
    pub says: String,
    /// The comparisons.
    pub conditions: Vec<Condition>,
    /// Numbers shown beside the check (`show = [{ measure = … }]`), not compared.
    pub show: Vec<Selector>,
}

const BOUNDS: [(&str, Relation, bool); 9] = [
    ("at_least", Relation::AtLeast, false),
    ("at_most", Relation::AtMost, false),
    ("above", Relation::Above, false),
    ("below", Relation::Below, false),
    ("at_least_times", Relation::AtLeast, true),
    ("at_most_times", Relation::AtMost, true),
    ("above_times", Relation::Above, true),
    ("below_times", Relation::Below, true),
    ("within_times", Relation::Within, true),
];

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSelector {
    measure: String,
    variant: Option<Variant>,
    scenario: Option<String>,
    point: Option<PathPoint>,
    mode: Option<usize>,
    window: Option<Num>,
    quantity: Option<Quantity>,
    against: Option<Variant>,
    rings: Option<Vec<usize>>,
}

/// Where a check is read from, for error messages.
pub struct Place<'a> {
    /// The file (or `command line`).
    pub file: &'a str,
    /// Variants the scenario runs.
    pub variants: &'a [Variant],
    /// Number of cylinders (largest mode; of the first ring for `[[rings]]`).
    pub n: usize,
    /// Number of rings of a `[[rings]]` scenario, 0 for a scenario of one ring (`[system]`).
    pub rings: usize,
}

impl Place<'_> {
    fn err(&self, key: &str, reason: impl Into<String>) -> Error {
        Error::input(self.file, key, reason)
    }
}

fn deserialize<T: serde::de::DeserializeOwned>(
    place: &Place,
    key: &str,
    t: toml::Table,
) -> Result<T> {
    T::deserialize(toml::Value::Table(t))
        .map_err(|e| place.err(key, e.to_string().trim_end().to_string()))
}

/// A parameter the measure does not read, or a required one missing, is an error.
fn check_params(place: &Place, key: &str, measure: Measure, raw: &RawSelector) -> Result<()> {
    let given = [
        (Param::Point, raw.point.is_some()),
        (Param::Mode, raw.mode.is_some()),
        (Param::Window, raw.window.is_some()),
        (Param::Quantity, raw.quantity.is_some()),
        (Param::Against, raw.against.is_some()),
        (Param::Rings, raw.rings.is_some()),
    ];
    for (p, set) in given {
        let uses = measure.params().contains(&p);
        let required = matches!(p, Param::Window | Param::Quantity | Param::Against);
        if set && !uses {
            return Err(place.err(
                &format!("{key}.{}", p.key()),
                format!("measure {:?} takes no {}", measure.name(), p.key()),
            ));
        }
        if uses && required && !set {
            return Err(place.err(
                &format!("{key}.{}", p.key()),
                format!("measure {:?} needs {}", measure.name(), p.key()),
            ));
        }
    }
    Ok(())
}

fn selector(place: &Place, key: &str, t: toml::Table, own: bool) -> Result<Selector> {
    let raw: RawSelector = deserialize(place, key, t)?;
    let measure = Measure::parse(&raw.measure).ok_or_else(|| {
        let known: Vec<String> = Measure::all().iter().map(|m| m.name()).collect();
        place.err(
            &format!("{key}.measure"),
            format!(
                "unknown measure {:?} (known: {})",
                raw.measure,
                known.join(", ")
            ),
        )
    })?;
    check_params(place, key, measure, &raw)?;
    let rings = ring_pair(place, key, measure, raw.rings.as_deref())?;
    let mode = raw.mode.unwrap_or(1);
    if mode < 1 || mode > place.n {
        return Err(place.err(
            &format!("{key}.mode"),
            format!("need 1 to {}, got {mode}", place.n),
        ));
    }
    let window = match &raw.window {
        Some(w) => {
            let w = w.value(place.file, &format!("{key}.window"))?;
            if w <= 0.0 {
                return Err(place.err(&format!("{key}.window"), format!("must be > 0, got {w}")));
            }
            Some(w)
        }
        None => None,
    };
    let variant = raw.variant.unwrap_or(Variant::Coupled);
    if own || raw.scenario.is_none() {
        for (k, v) in [("variant", Some(variant)), ("against", raw.against)] {
            if let Some(v) = v.filter(|v| !place.variants.contains(v)) {
                return Err(place.err(
                    &format!("{key}.{k}"),
                    format!(
                        "the scenario runs no {} variant (compare.variants)",
                        v.name()
                    ),
                ));
            }
        }
    }
    Ok(Selector {
        measure,
        variant,
        scenario: raw.scenario,
        args: MeasureArgs {
            point: raw.point.unwrap_or(PathPoint::CentreOfMass),
            mode,
            window,
            quantity: raw.quantity,
            against: raw.against,
            rings,
        },
    })
}

/// The measure fits the scenario ([`Scope`]: one ring or `[[rings]]`) and its `rings = [a, b]`
/// (default `[1, 2]`) names two distinct rings of the scenario; 0-based.
fn ring_pair(
    place: &Place,
    key: &str,
    measure: Measure,
    rings: Option<&[usize]>,
) -> Result<[usize; 2]> {
    let name = measure.name();
    match (measure.scope(), place.rings) {
        (Scope::Rings, 0) => {
            let reason = format!("measure {name:?} needs a scenario with [[rings]]");
            return Err(place.err(&format!("{key}.measure"), reason));
        }
        (Scope::OneRing, n) if n > 0 => {
            let reason = format!(
                "measure {name:?} reads one ring; a [[rings]] scenario takes the measures of \
                 several rings and the totals (docs/interface.md)"
            );
            return Err(place.err(&format!("{key}.measure"), reason));
        }
        _ => {}
    }
    let Some(list) = rings else {
        return Ok([0, 1]);
    };
    let rkey = format!("{key}.rings");
    let n = place.rings;
    match list {
        [a, b] if a != b && (1..=n).contains(a) && (1..=n).contains(b) => Ok([a - 1, b - 1]),
        _ => Err(place.err(
            &rkey,
            format!("need two distinct rings of 1 to {n}, got {list:?}"),
        )),
    }
}

fn condition(place: &Place, key: &str, mut t: toml::Table) -> Result<Condition> {
    let present: Vec<&(&str, Relation, bool)> =
        BOUNDS.iter().filter(|b| t.contains_key(b.0)).collect();
    let [(name, rel, relative)] = present.as_slice() else {
        let names: Vec<&str> = BOUNDS.iter().map(|b| b.0).collect();
        return Err(place.err(
            key,
            format!(
                "need exactly one bound of {}, got {}",
                names.join(", "),
                present.len()
            ),
        ));
    };
    let bkey = format!("{key}.{name}");
    let value: Num = deserialize_value(place, &bkey, t.remove(*name))?;
    let value = value.value(place.file, &bkey)?;
    let of = t.remove("of");
    let bound = match (relative, of) {
        (false, None) => Bound::Absolute(*rel, value),
        (true, Some(toml::Value::Table(of))) => Bound::Relative(
            *rel,
            value,
            selector(place, &format!("{key}.of"), of, false)?,
        ),
        (true, _) => {
            return Err(place.err(&format!("{key}.of"), format!("{name} needs a table `of`")))
        }
        (false, Some(_)) => {
            return Err(place.err(&format!("{key}.of"), format!("{name} takes no `of`")))
        }
    };
    Ok(Condition {
        selector: selector(place, key, t, true)?,
        bound,
    })
}

fn deserialize_value<T: serde::de::DeserializeOwned>(
    place: &Place,
    key: &str,
    v: Option<toml::Value>,
) -> Result<T> {
    let v = v.ok_or_else(|| place.err(key, "missing"))?;
    T::deserialize(v).map_err(|e| place.err(key, e.to_string().trim_end().to_string()))
}

/// The `[[check]]` tables of a scenario file, in order.
pub fn parse_checks(place: &Place, tables: Option<&[toml::Table]>) -> Result<Vec<Check>> {
    let tables = tables.unwrap_or_default().iter().cloned();
    tables
        .enumerate()
        .map(|(k, t)| parse_check(place, k, t))
        .collect()
}

/// Parse `check[k]` of a scenario file.
pub fn parse_check(place: &Place, k: usize, mut t: toml::Table) -> Result<Check> {
    let key = format!("check[{}]", k + 1);
    let says: String = deserialize_value(place, &format!("{key}.says"), t.remove("says"))?;
    let show = match t.remove("show") {
        None => Vec::new(),
        Some(toml::Value::Array(list)) => list
            .into_iter()
            .enumerate()
            .map(|(i, c)| {
                let sk = format!("{key}.show[{}]", i + 1);
                match c {
                    toml::Value::Table(c) => selector(place, &sk, c, true),
                    _ => Err(place.err(&sk, "expected a table")),
                }
            })
            .collect::<Result<_>>()?,
        Some(_) => return Err(place.err(&format!("{key}.show"), "expected a list of measures")),
    };
    let conditions = match t.remove("all") {
        None => vec![condition(place, &key, t)?],
        Some(toml::Value::Array(list)) if t.is_empty() && !list.is_empty() => list
            .into_iter()
            .enumerate()
            .map(|(i, c)| {
                let ck = format!("{key}.all[{}]", i + 1);
                match c {
                    toml::Value::Table(c) => condition(place, &ck, c),
                    _ => Err(place.err(&ck, "expected a table")),
                }
            })
            .collect::<Result<_>>()?,
        Some(_) => {
            return Err(place.err(
                &format!("{key}.all"),
                "expected a non-empty list of conditions, and no measure beside it",
            ))
        }
    };
    Ok(Check {
        says,
        conditions,
        show,
    })
}

impl Selector {
    /// Whether this selector reads the locked variant.
    pub fn uses_locked(&self) -> bool {
        self.variant == Variant::Locked || self.args.against == Some(Variant::Locked)
    }

    /// `D(centre of mass, coupled)`.
    pub fn label(&self, mapping: Option<LockedMomentum>) -> String {
        let a = &self.args;
        let mut parts = Vec::new();
        if self.measure.params().contains(&Param::Point) {
            parts.push(a.point.label().to_string());
        }
        if self.measure.params().contains(&Param::Rings) {
            parts.push(format!("rings {}→{}", a.rings[0] + 1, a.rings[1] + 1));
        }
        if let Some(w) = a.window {
            parts.push(format!("T = {w}"));
        }
        let variant = |v: Variant| match (v, mapping) {
            (Variant::Locked, Some(m)) => format!("locked {}", m.name()),
            (v, _) => v.name().to_string(),
        };
        parts.push(match a.against {
            Some(o) => format!("{} vs {}", variant(self.variant), variant(o)),
            None => variant(self.variant),
        });
        if let Some(s) = &self.scenario {
            parts.push(s.clone());
        }
        format!(
            "{}({})",
            self.measure.symbol(a.mode, a.quantity),
            parts.join(", ")
        )
    }
}

impl Condition {
    /// The measure of a relative bound's reference.
    pub fn reference_measure(&self) -> Option<Measure> {
        match &self.bound {
            Bound::Relative(_, _, of) => Some(of.measure),
            Bound::Absolute(..) => None,
        }
    }

    /// The threshold in words, e.g. `≥ 1` or `≤ 0.01 × max |Γ1|(decoupled)`.
    pub fn threshold(&self, mapping: Option<LockedMomentum>) -> String {
        match &self.bound {
            Bound::Absolute(r, t) => format!("{} {}", r.symbol(), num(*t)),
            Bound::Relative(Relation::Within, k, of) => {
                format!("within {} relative of {}", num(*k), of.label(mapping))
            }
            Bound::Relative(r, k, of) => {
                format!("{} {} × {}", r.symbol(), num(*k), of.label(mapping))
            }
        }
    }

    /// The condition in words.
    pub fn describe(&self, mapping: Option<LockedMomentum>) -> String {
        format!(
            "{} {}",
            self.selector.label(mapping),
            self.threshold(mapping)
        )
    }

    /// Whether `x` (and the reference value, for a relative bound) passes.
    pub fn passes(&self, x: f64, reference: Option<f64>) -> bool {
        match (&self.bound, reference) {
            (Bound::Absolute(r, t), _) => r.holds(x, *t, 0.0),
            (Bound::Relative(Relation::Within, k, _), Some(y)) => Relation::Within.holds(x, *k, y),
            (Bound::Relative(r, k, _), Some(y)) => r.holds(x, k * y, y),
            (Bound::Relative(..), None) => false,
        }
    }
}

impl Check {
    /// Whether any condition reads the locked variant.
    pub fn uses_locked(&self) -> bool {
        self.show.iter().any(Selector::uses_locked)
            || self.conditions.iter().any(|c| {
                c.selector.uses_locked()
                    || matches!(&c.bound, Bound::Relative(_, _, o) if o.uses_locked())
            })
    }

    /// `says: condition and condition` (the rule text of the report).
    pub fn describe(&self) -> String {
        let c: Vec<String> = self.conditions.iter().map(|c| c.describe(None)).collect();
        format!("{}: {}", self.says, c.join(" and "))
    }
}

/// Format a number for a verdict line: 4 significant digits, exponent when small or large;
/// `undefined` for NaN.
pub fn num(x: f64) -> String {
    if x == 0.0 {
        "0".into()
    } else if x.is_nan() {
        "undefined".into()
    } else if !x.is_finite() {
        format!("{x}")
    } else if x.abs() >= 1e-3 && x.abs() < 1e5 {
        let digits = (3 - x.abs().log10().floor() as i32).max(0) as usize;
        unsigned_zero(format!("{x:.digits$}"))
    } else {
        format!("{x:.3e}")
    }
}

/// `-0`, `-0.000` → without the sign (a negative number that rounds to zero).
fn unsigned_zero(s: String) -> String {
    match s.strip_prefix('-') {
        Some(rest) if rest.chars().all(|c| c == '0' || c == '.') => rest.to_string(),
        _ => s,
    }
}
