//! Sweep axes: a dotted key of the scenario or method file and the values it takes.
//!
//! `[axes]` of a sweep file holds one entry per axis, in file order (the first axis varies
//! slowest):
//! - a range `system.epsilon = { from = 0.3, to = 0.6, steps = 7 }`: `steps` evenly spaced
//!   numbers, both ends included (`from + (to − from) k / (steps − 1)`);
//! - a list `initial.theta_dot = [[0, 1, -1], [0, 2, -2]]` or `method.dt = [0.02, 0.01]`: any
//!   TOML values the key accepts (numbers, expression strings, lists).
//!
//! Keys start with `system.`, `initial.`, `run.` or `gait.` (scenario file) or `method.` (method fields);
//! a segment may index a list, 1-based: `"system.springs[2]"` is the second spring constant.

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// Largest number of values of one range.
pub const MAX_STEPS: usize = 100_000;

/// One segment of a dotted key: a table key and, optionally, a 1-based list index.
#[derive(Debug, Clone, PartialEq)]
struct Segment {
    key: String,
    index: Option<usize>,
}

/// One step of a resolved key: a table key or a 0-based list position.
#[derive(Debug, PartialEq)]
enum Step<'a> {
    Key(&'a str),
    Index(usize),
}

/// Which file an axis key belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Target {
    /// A key of the base scenario (`system.`, `initial.`, `run.`, `gait.`).
    Scenario,
    /// A field of the method (`method.`).
    Method,
}

/// A parsed dotted key.
#[derive(Debug, Clone, PartialEq)]
pub struct KeyPath {
    /// As written, e.g. `system.springs[2]`.
    pub text: String,
    /// The file it belongs to.
    pub target: Target,
    /// The segments below the target (for `method.dt`: `dt`).
    segments: Vec<Segment>,
}

impl KeyPath {
    /// Parse `key`; `file` names the sweep file in errors.
    pub fn parse(key: &str, file: &str) -> Result<KeyPath> {
        let bad = |reason: String| Error::input(file, format!("axes.{key}"), reason);
        let mut segments = Vec::new();
        for part in key.split('.') {
            let (name, index) = match part.split_once('[') {
                None => (part, None),
                Some((name, rest)) => {
                    let i = rest
                        .strip_suffix(']')
                        .and_then(|s| s.parse::<usize>().ok())
                        .filter(|&i| i >= 1)
                        .ok_or_else(|| {
                            bad(format!("bad index in {part:?} (want NAME[k], k ≥ 1)"))
                        })?;
                    (name, Some(i))
                }
            };
            if name.is_empty() {
                return Err(bad("empty segment in the key".into()));
            }
            segments.push(Segment {
                key: name.to_string(),
                index,
            });
        }
        let target = match segments[0].key.as_str() {
            "system" | "initial" | "run" | "gait" | "fluid" | "rings" => Target::Scenario,
            "method" => Target::Method,
            other => {
                return Err(bad(format!(
                    "unknown section {other:?} (known: system, initial, run, fluid, rings, method)"
                )))
            }
        };
        // `rings[k]` is the one indexed section (an entry of `[[rings]]`).
        let indexed = segments[0].key == "rings";
        if segments.len() < 2 || segments[0].index.is_some() != indexed {
            return Err(bad(
                "need SECTION.KEY (an entry of [[rings]]: rings[k].KEY)".into(),
            ));
        }
        if target == Target::Method {
            segments.remove(0);
        }
        Ok(KeyPath {
            text: key.to_string(),
            target,
            segments,
        })
    }

    /// What the key resolves to: the file and the path of table keys and 0-based list
    /// positions it sets (`system.springs[02]` and `system.springs[2]` are one value).
    fn steps(&self) -> (Target, Vec<Step<'_>>) {
        let mut v = Vec::new();
        for s in &self.segments {
            v.push(Step::Key(&s.key));
            if let Some(i) = s.index {
                v.push(Step::Index(i - 1));
            }
        }
        (self.target, v)
    }

    /// Whether the values this key and `other` set overlap: the same value, or one inside
    /// the other (`system.springs` holds `system.springs[2]`).
    pub fn overlaps(&self, other: &KeyPath) -> bool {
        let ((ta, a), (tb, b)) = (self.steps(), other.steps());
        let n = a.len().min(b.len());
        ta == tb && a[..n] == b[..n]
    }

    /// Set this key to `value` in `table` (missing tables are created; an indexed list must
    /// exist and be long enough). `file` names the scenario or method in errors.
    pub fn set(&self, table: &mut toml::Table, value: toml::Value, file: &str) -> Result<()> {
        let bad = |reason: String| Error::input(file, &self.text, reason);
        let mut cur = table;
        let last = self.segments.len() - 1;
        for (k, seg) in self.segments.iter().enumerate() {
            let slot = if k == last && seg.index.is_none() {
                cur.insert(seg.key.clone(), value);
                return Ok(());
            } else if seg.index.is_none() {
                cur.entry(seg.key.clone())
                    .or_insert_with(|| toml::Value::Table(toml::Table::new()))
            } else {
                cur.get_mut(&seg.key).ok_or_else(|| {
                    bad(format!("{} is not set, so it cannot be indexed", seg.key))
                })?
            };
            let slot = match seg.index {
                None => slot,
                Some(i) => {
                    let list = slot
                        .as_array_mut()
                        .ok_or_else(|| bad(format!("{} is not a list", seg.key)))?;
                    let len = list.len();
                    list.get_mut(i - 1).ok_or_else(|| {
                        bad(format!(
                            "index {i} is past the end of {} ({len} values)",
                            seg.key
                        ))
                    })?
                }
            };
            if k == last {
                *slot = value;
                return Ok(());
            }
            cur = slot
                .as_table_mut()
                .ok_or_else(|| bad(format!("{} is not a table", seg.key)))?;
        }
        Ok(())
    }
}

/// One axis: a key and its values.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// The dotted key.
    pub key: KeyPath,
    /// Its values, in order.
    pub values: Vec<toml::Value>,
}

/// How an axis is shown in `points.csv`, `summary.json` and the plots.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AxisInfo {
    /// The dotted key as written.
    pub key: String,
    /// Each value as its `points.csv` cell.
    pub cells: Vec<String>,
    /// Each value as a number when every value is a plain number (else the plots use the index).
    pub numeric: Option<Vec<f64>>,
}

impl Axis {
    /// The axes of an `[axes]` table, in file order; nested tables (`system.epsilon = …`
    /// written unquoted) are walked down to a list or a `{from, to, steps}` table.
    pub fn parse_all(axes: &toml::Table, file: &str) -> Result<Vec<Axis>> {
        let mut out = Vec::new();
        walk(axes, "", file, &mut out)?;
        if out.is_empty() {
            return Err(Error::input(file, "axes", "need at least one axis"));
        }
        for (j, b) in out.iter().enumerate() {
            if let Some(a) = out[..j].iter().find(|a| a.key.overlaps(&b.key)) {
                let how = if a.key.steps() == b.key.steps() {
                    "sets the same value as"
                } else {
                    "sets a value inside, or around, the one of"
                };
                return Err(Error::input(
                    file,
                    format!("axes.{}", b.key.text),
                    format!(
                        "{how} axes.{} (one point would overwrite the other's value)",
                        a.key.text
                    ),
                ));
            }
        }
        Ok(out)
    }

    /// How it is shown in the outputs.
    pub fn info(&self) -> AxisInfo {
        let numeric: Option<Vec<f64>> = self.values.iter().map(number).collect();
        AxisInfo {
            key: self.key.text.clone(),
            cells: self.values.iter().map(cell).collect(),
            numeric,
        }
    }
}

fn number(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Integer(i) => Some(*i as f64),
        toml::Value::Float(f) => Some(*f),
        _ => None,
    }
}

/// The `points.csv` cell of an axis value: numbers in Rust's shortest round-trip form
/// (scientific outside 1e-4 ≤ |x| < 1e15), other values as inline TOML.
fn cell(v: &toml::Value) -> String {
    match v {
        toml::Value::Integer(i) => i.to_string(),
        toml::Value::Float(f) if *f == 0.0 || (1e-4..1e15).contains(&f.abs()) => format!("{f}"),
        toml::Value::Float(f) => format!("{f:e}"),
        other => other.to_string(),
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Range {
    from: f64,
    to: f64,
    steps: usize,
}

fn walk(t: &toml::Table, prefix: &str, file: &str, out: &mut Vec<Axis>) -> Result<()> {
    for (k, v) in t {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        let bad = |reason: String| Error::input(file, format!("axes.{key}"), reason);
        let values = match v {
            toml::Value::Array(a) if a.is_empty() => return Err(bad("empty list".into())),
            toml::Value::Array(a) => a.clone(),
            toml::Value::Table(r) if r.contains_key("from") || r.contains_key("steps") => {
                let r = Range::deserialize(toml::Value::Table(r.clone()))
                    .map_err(|e| bad(e.to_string().trim_end().to_string()))?;
                range(&r).map_err(bad)?
            }
            toml::Value::Table(sub) => {
                walk(sub, &key, file, out)?;
                continue;
            }
            other => {
                return Err(bad(format!(
                    "expected a list or {{ from, to, steps }}, got {other}"
                )))
            }
        };
        out.push(Axis {
            key: KeyPath::parse(&key, file)?,
            values,
        });
    }
    Ok(())
}

fn range(r: &Range) -> std::result::Result<Vec<toml::Value>, String> {
    if !(r.from.is_finite() && r.to.is_finite()) {
        return Err(format!(
            "from and to must be finite, got {} and {}",
            r.from, r.to
        ));
    }
    if !(1..=MAX_STEPS).contains(&r.steps) {
        return Err(format!("steps must be in 1..={MAX_STEPS}, got {}", r.steps));
    }
    if r.steps == 1 {
        return Ok(vec![toml::Value::Float(r.from)]);
    }
    let last = (r.steps - 1) as f64;
    Ok((0..r.steps)
        .map(|k| {
            let x = if k == r.steps - 1 {
                r.to
            } else {
                // 15 significant digits: 0.4, not 0.39999999999999997.
                let x = r.from + (r.to - r.from) * k as f64 / last;
                format!("{x:.14e}")
                    .parse()
                    .expect("a formatted float parses")
            };
            toml::Value::Float(x)
        })
        .collect())
}

/// The value index on every axis of point `i` (the first axis varies slowest).
pub fn coordinates(lens: &[usize], mut i: usize) -> Vec<usize> {
    let mut c = vec![0; lens.len()];
    for (k, &n) in lens.iter().enumerate().rev() {
        c[k] = i % n;
        i /= n;
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_include_both_ends_and_lists_keep_their_order() {
        let t: toml::Table = toml::from_str(
            "system.epsilon = { from = 0.3, to = 0.6, steps = 4 }\n\"method.dt\" = [0.02, 0.01]",
        )
        .unwrap();
        let a = Axis::parse_all(&t, "s.toml").unwrap();
        assert_eq!(a[0].key.text, "system.epsilon");
        let x: Vec<f64> = a[0].values.iter().map(|v| v.as_float().unwrap()).collect();
        assert_eq!(x[0], 0.3);
        assert_eq!(x[3], 0.6);
        assert_eq!((x[1], x[2]), (0.4, 0.5));
        assert_eq!(a[1].key.target, Target::Method);
        assert_eq!(a[1].info().cells, vec!["0.02", "0.01"]);
    }

    #[test]
    fn indexed_keys_replace_one_list_entry() {
        let mut t: toml::Table = toml::from_str("[system]\nsprings = [1, 30, 1]").unwrap();
        let k = KeyPath::parse("system.springs[2]", "s.toml").unwrap();
        k.set(&mut t, toml::Value::Integer(7), "f.toml").unwrap();
        assert_eq!(
            t["system"]["springs"].as_array().unwrap()[1].as_integer(),
            Some(7)
        );
        let k = KeyPath::parse("system.springs[4]", "s.toml").unwrap();
        let e = k
            .set(&mut t, toml::Value::Integer(7), "f.toml")
            .unwrap_err();
        assert!(e.to_string().contains("index 4 is past the end"), "{e}");
        let e = KeyPath::parse("sytem.n", "s.toml").unwrap_err();
        assert!(
            e.to_string()
                .starts_with("s.toml: axes.sytem.n: unknown section"),
            "{e}"
        );
    }

    #[test]
    fn axes_setting_one_value_are_refused_however_spelled() {
        let cases = [
            (
                "\"system.springs[2]\" = [10]\n\"system.springs[02]\" = [30]",
                "same value",
            ),
            (
                "system.springs = [[1, 2, 3]]\n\"system.springs[2]\" = [30]",
                "inside",
            ),
            (
                "\"system.springs[3]\" = [1]\nsystem.springs = [[1, 2, 3]]",
                "inside",
            ),
            (
                "\"method.rtol\" = [1e-6]\nmethod.rtol = [1e-7]",
                "same value",
            ),
        ];
        for (text, want) in cases {
            let t: toml::Table = toml::from_str(text).unwrap_or_else(|e| panic!("{text}: {e}"));
            let e = Axis::parse_all(&t, "s.toml").unwrap_err().to_string();
            assert!(
                e.contains(want) && e.starts_with("s.toml: axes."),
                "{text}: {e}"
            );
        }
        let ok: toml::Table = toml::from_str(
            "\"system.springs[2]\" = [1]\n\"system.springs[3]\" = [1]\n\
                            system.epsilon = [0.5]\ninitial.theta = [[0, 0, 0]]",
        )
        .unwrap();
        assert_eq!(Axis::parse_all(&ok, "s.toml").unwrap().len(), 4);
    }

    #[test]
    fn the_first_axis_varies_slowest() {
        assert_eq!(coordinates(&[2, 3], 0), vec![0, 0]);
        assert_eq!(coordinates(&[2, 3], 2), vec![0, 2]);
        assert_eq!(coordinates(&[2, 3], 3), vec![1, 0]);
        assert_eq!(coordinates(&[2, 3], 5), vec![1, 2]);
    }
}
