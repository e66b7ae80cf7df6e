//! Computes the matched-accuracy settings of `benches/compare.rs` and writes
//! `benches/compare/settings.toml`: for fig. 5 and fig. 7 (coupled, far-field, t = 100) and every method
//! file, the largest step (fixed-step methods, searched down to 1e-3 by halving, then refined by
//! factors 2^(1/4)) or the loosest rtol (RK45, 10^(−k/2), atol = rtol/100) whose max-norm error of
//! the final coordinates against the reference is at most 1e-6, 1e-8, 1e-10. Reference: Gauss8
//! at dt = 0.01, whose own error (against dt = 0.02) is printed and written to the file.
//!
//! Run: `cargo run --release --example calibrate_compare` (6 min measured on a shared machine).
//! `HYDRORING_COMPARE_METHODS=energy-momentum,adaptive-gauss4` calibrates only the methods named
//! (comma-separated method names) and keeps the file's entries of every other method.

#[path = "../benches/compare/data.rs"]
mod compare_data;

use compare_data::*;
use hydroring::harness::Harness;
use hydroring::integrators::{Kind, MethodConfig};
use std::sync::Arc;

fn main() {
    let gauss8 = |dt| -> Arc<dyn hydroring::integrators::Method> {
        Arc::new(MethodConfig {
            name: "reference".into(),
            integrator: Kind::Gauss8,
            dt: Some(dt),
            ..MethodConfig::default()
        })
    };
    let mut h = Harness::new().model(far_field());
    for name in SCENARIOS {
        h = h.scenario(scenario(name));
    }
    let only: Option<Vec<String>> = std::env::var("HYDRORING_COMPARE_METHODS")
        .ok()
        .map(|v| v.split(',').map(|s| s.trim().to_string()).collect());
    let chosen = |name: &str| only.as_ref().is_none_or(|o| o.iter().any(|n| n == name));
    for m in methods().into_iter().filter(|m| chosen(m.name())) {
        h = h.method(m);
    }
    let mut file = h.compare(&LEVELS, &gauss8, 0.01).expect("reference run");
    if only.is_some() {
        file = merged(file, &chosen);
    }
    for e in &file.entry {
        eprintln!(
            "{} {} {:e}: {:?} {:?} {:?}",
            e.scenario, e.method, e.level, e.dt, e.rtol, e.error
        );
    }
    let text = format!(
        "# Written by `cargo run --release --example calibrate_compare`; read by benches/compare.rs.\n\
         # Do not edit: rerun the program after changing a method or the model.\n\n{}",
        toml::to_string(&file).expect("serialise")
    );
    let tmp = data_path().with_extension("toml.tmp");
    std::fs::write(&tmp, text).expect("write");
    std::fs::rename(&tmp, data_path()).expect("rename");
    eprintln!("wrote {}", data_path().display());
}

/// The entries of `new` for the chosen methods, in the committed file's order with every other
/// method's entries and the reference note kept as they are (`new` holds only the chosen ones;
/// its reference is the same Gauss8 run, recomputed).
fn merged(new: CompareFile, chosen: &dyn Fn(&str) -> bool) -> CompareFile {
    let text = std::fs::read_to_string(data_path()).expect("benches/compare/settings.toml");
    let old: CompareFile = toml::from_str(&text).expect("benches/compare/settings.toml");
    let mut entry: Vec<Entry> = old
        .entry
        .into_iter()
        .filter(|e| !chosen(&e.method))
        .collect();
    entry.extend(new.entry);
    entry.sort_by(|a, b| {
        (&a.added_mass, &a.scenario, &a.method).cmp(&(&b.added_mass, &b.scenario, &b.method))
    });
    eprintln!("reference now: {}", new.reference);
    CompareFile {
        reference: old.reference,
        entry,
    }
}
