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
use hydroring::harness::Scenario;
use hydroring::integrators::MethodConfig;

/// Max-norm error of the final `q` (infinite if the run failed).
fn q_error(sc: &Scenario, m: MethodConfig, reference: &[f64]) -> f64 {
    let d = sc.ring.dof();
    match final_state(sc, m) {
        Some(y) => y[..d]
            .iter()
            .zip(reference)
            .fold(0.0, |e, (a, b)| e.max((a - b).abs())),
        None => f64::INFINITY,
    }
}

/// The largest `dt` (fixed-step) with error ≤ `level`, and that error.
fn search_dt(sc: &Scenario, m: &MethodConfig, level: f64, r: &[f64]) -> Option<(f64, f64)> {
    let err = |dt: f64| q_error(sc, with_setting(m, Some(dt), None), r);
    let mut dt = 0.5;
    let mut e = err(dt);
    while e > level {
        dt /= 2.0;
        if dt < DT_MIN {
            return None;
        }
        e = err(dt);
    }
    // Refine inside (dt, 2 dt] by factors 2^(1/4): the largest that still meets the level.
    let mut best = (dt, e);
    for k in [3, 2, 1] {
        let cand = dt * 2f64.powf(k as f64 / 4.0);
        if cand <= 0.5 {
            let ec = err(cand);
            if ec <= level {
                best = (cand, ec);
                break;
            }
        }
    }
    Some(best)
}

/// The loosest `rtol = 10^(−k/2)` with error ≤ `level`, and that error.
fn search_rtol(sc: &Scenario, m: &MethodConfig, level: f64, r: &[f64]) -> Option<(f64, f64)> {
    (6..=28)
        .map(|k| 10f64.powf(-(k as f64) / 2.0))
        .map(|rtol| (rtol, q_error(sc, with_setting(m, None, Some(rtol)), r)))
        .find(|&(_, e)| e <= level)
}

fn main() {
    let gauss8 = |dt| MethodConfig {
        name: "reference".into(),
        integrator: hydroring::integrators::Kind::Gauss8,
        dt: Some(dt),
        ..MethodConfig::default()
    };
    let mut entry = vec![];
    let mut notes = vec![];
    for name in SCENARIOS {
        let sc = scenario(name);
        let d = sc.ring.dof();
        let reference = final_state(&sc, gauss8(0.01)).expect("reference run");
        let own = q_error(&sc, gauss8(0.02), &reference[..d]);
        eprintln!("{name}: reference own error (gauss8 dt 0.02 vs 0.01) {own:.2e}");
        notes.push(format!("{name}: |q(dt 0.02) − q(dt 0.01)| = {own:.1e}"));
        for m in methods() {
            for level in LEVELS {
                let found = if m.dt.is_some() {
                    search_dt(&sc, &m, level, &reference[..d])
                } else {
                    search_rtol(&sc, &m, level, &reference[..d])
                };
                eprintln!("{name} {} {level:e}: {found:?}", m.name);
                let fixed = m.dt.is_some();
                entry.push(Entry {
                    scenario: name.into(),
                    method: m.name.clone(),
                    level,
                    dt: found.filter(|_| fixed).map(|f| f.0),
                    rtol: found.filter(|_| !fixed).map(|f| f.0),
                    error: found.map(|f| f.1),
                });
            }
        }
    }
    let file = CompareFile {
        reference: format!(
            "coupled, far-field, t = run.t_end; error = max |q − q_ref| at t_end; q_ref: gauss8 dt = 0.01 ({})",
            notes.join("; ")
        ),
        entry,
    };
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
