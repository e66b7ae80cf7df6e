//! A loaded sweep as one text ([`Sweep::ship`], [`Sweep::unship`]): the sweep file's
//! description, the base scenario's table (its `base` chain merged), the method table, every
//! axis' values and the `energy_from` files' tables ([`super::sources`]), as read once on the
//! client. `hydroring.dask.sweep` sends it to the workers, so
//! that a sweep file, scenario or method edited while the sweep runs changes nothing of it (each
//! task once re-read the files, and a table mixed rows of the old and the new file). JSON, with
//! the TOML tables and values as TOML text (TOML round-trips every TOML value, JSON does not:
//! integers against floats, `nan`).

use super::axes::{Axis, KeyPath};
use super::{Description, Sweep};
use crate::error::{Error, Result};
use crate::harness::scenario::Sources;
use crate::model::Variant;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

#[derive(Serialize, Deserialize)]
struct Shipped {
    path: String,
    description: Description,
    variant: Variant,
    scenario_path: String,
    scenario: String,
    method: String,
    axes: Vec<(String, String)>,
    /// The `energy_from` files' tables as TOML text (or the error of reading one).
    #[serde(default)]
    energy_sources: Vec<(String, std::result::Result<String, String>)>,
}

/// The values of an axis as TOML text (`v = [...]`) and back.
fn values_text(values: &[toml::Value]) -> String {
    let mut t = toml::Table::new();
    t.insert("v".into(), toml::Value::Array(values.to_vec()));
    t.to_string()
}

impl Sweep {
    /// The sweep as one text, to be read back by [`Sweep::unship`] on another machine.
    pub fn ship(&self) -> String {
        let s = Shipped {
            path: self.path.display().to_string(),
            description: self.description.clone(),
            variant: self.variant,
            scenario_path: self.scenario_path.display().to_string(),
            scenario: self.scenario.to_string(),
            method: self.method.to_string(),
            axes: self
                .axes
                .iter()
                .map(|a| (a.key.text.clone(), values_text(&a.values)))
                .collect(),
            energy_sources: self
                .energy_sources
                .iter()
                .map(|(k, v)| {
                    (
                        k.clone(),
                        v.as_ref().map(|t| t.to_string()).map_err(Clone::clone),
                    )
                })
                .collect(),
        };
        serde_json::to_string(&s).expect("a sweep serialises")
    }

    /// The sweep of a text written by [`Sweep::ship`]; bad input (exit 2) if it is not one.
    pub fn unship(text: &str) -> Result<Sweep> {
        let bad = |reason: String| Error::input("shipped sweep", "text", reason);
        let s: Shipped = serde_json::from_str(text).map_err(|e| bad(e.to_string()))?;
        let table =
            |t: &str| -> Result<toml::Table> { toml::from_str(t).map_err(|e| bad(e.to_string())) };
        let file = &s.description.sweep;
        let axes = s
            .axes
            .iter()
            .map(|(key, values)| {
                let v = table(values)?
                    .remove("v")
                    .and_then(|v| v.as_array().cloned())
                    .filter(|v| !v.is_empty())
                    .ok_or_else(|| bad(format!("axis {key}: no values")))?;
                Ok(Axis {
                    key: KeyPath::parse(key, file)?,
                    values: v,
                })
            })
            .collect::<Result<Vec<Axis>>>()?;
        let points = axes
            .iter()
            .try_fold(1usize, |n, a| n.checked_mul(a.values.len()));
        if points != Some(s.description.points) {
            return Err(bad("the axes do not make the described points".into()));
        }
        let energy_sources = s
            .energy_sources
            .into_iter()
            .map(|(k, v)| match v {
                Ok(t) => Ok((k, Ok(table(&t)?))),
                Err(e) => Ok((k, Err(e))),
            })
            .collect::<Result<Sources>>()?;
        Ok(Sweep {
            path: PathBuf::from(s.path),
            variant: s.variant,
            axes,
            scenario_path: PathBuf::from(s.scenario_path),
            scenario: table(&s.scenario)?,
            method: table(&s.method)?,
            energy_sources,
            description: s.description,
            cancel: None,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_shipped_sweep_runs_the_same_points() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let s = Sweep::load(root.join("validation/sweeps/smoke.toml")).unwrap();
        let u = Sweep::unship(&s.ship()).unwrap();
        assert_eq!(u.description, s.description);
        assert_eq!(u.header(), s.header());
        for i in [0, s.len() - 1] {
            let (a, b) = (s.spec(i).unwrap(), u.spec(i).unwrap());
            assert_eq!(format!("{:?}", a.scenario), format!("{:?}", b.scenario));
            assert_eq!(format!("{:?}", a.method), format!("{:?}", b.method));
        }
        assert!(Sweep::unship("{}").is_err());
    }

    /// The `energy_from` files (of the scenario and of an axis' values, with a `base` chain of
    /// their own) travel with the sweep: with every file of it deleted, the shipped sweep
    /// still makes the same points.
    #[test]
    fn a_shipped_sweep_carries_its_energy_from_files() {
        let d = std::env::temp_dir().join(format!("hydroring-ship-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        let ring = "[system]\nn = 3\nepsilon = 0.1\nsprings = 1\nring = \"fixed\"\n\
                    [run]\nt_end = 1\nsamples = 3\n";
        let write = |name: &str, text: String| std::fs::write(d.join(name), text).unwrap();
        write(
            "energy1.toml",
            format!("{ring}[initial]\ntheta = [0, 0, 0]\ntheta_dot = [0, 1, -1]\n"),
        );
        write(
            "energy2.toml",
            "base = \"energy1.toml\"\n[initial]\ntheta_dot = [0, 2, -2]\n".into(),
        );
        write(
            "base.toml",
            format!("{ring}[initial]\ngamma = [0, 1, 0]\nenergy_from = \"energy1.toml\"\n"),
        );
        write(
            "sweep.toml",
            "scenario = \"base.toml\"\nmeasures = [\"max_energy_error\"]\n[axes]\n\
             \"initial.energy_from\" = [\"energy1.toml\", \"energy2.toml\"]\n"
                .into(),
        );
        let s = Sweep::load(d.join("sweep.toml")).unwrap();
        assert_eq!(s.energy_sources.len(), 2);
        let specs: Vec<String> = (0..2)
            .map(|i| format!("{:?}", s.spec(i).unwrap().scenario))
            .collect();
        assert_ne!(specs[0], specs[1], "the axis sets the energy source");
        let text = s.ship();
        std::fs::remove_dir_all(&d).unwrap();
        let u = Sweep::unship(&text).unwrap();
        for (i, a) in specs.iter().enumerate() {
            assert_eq!(
                a,
                &format!("{:?}", u.spec(i).unwrap().scenario),
                "point {i}"
            );
        }
    }
}
