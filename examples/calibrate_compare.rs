//! Computes the matched-accuracy settings of `benches/compare.rs` and writes
//! `benches/compare/settings.toml`: for fig. 5 and fig. 7 (coupled, far-field, t = 100) and every method
//! file, the largest step (fixed-step methods, searched down to 1e-3 by halving, then refined by
//! factors 2^(1/4)) or the loosest rtol (RK45, 10^(−k/2), atol = rtol/100) whose max-norm error of
//! the final coordinates against the reference is at most 1e-6, 1e-8, 1e-10. Reference: Gauss8
//! at dt = 0.01, whose own error (against dt = 0.02) is printed and written to the file.
//!
//! Run: `cargo run --release --example calibrate_compare` (6 min measured on a shared machine).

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
    for m in methods() {
        h = h.method(m);
    }
    let file = h.compare(&LEVELS, &gauss8, 0.01).expect("reference run");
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
