//! Every method file on fig. 5 and fig. 7 (coupled, far-field, t = 100) at matched accuracy:
//! for each level (final-position error ≤ 1e-6, 1e-8, 1e-10 against a tight reference) the run
//! uses the step or tolerance that `examples/calibrate_compare.rs` found and wrote to
//! `benches/compare/settings.toml`. Criterion reports the time per whole run; a method that cannot reach
//! a level with dt ≥ 1e-3 is listed as unreachable and not run. See README, "Comparing methods".

#[path = "compare/data.rs"]
mod compare_data;

use compare_data::*;
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use std::time::Duration;

fn compare(c: &mut Criterion) {
    let text = std::fs::read_to_string(data_path())
        .expect("benches/compare/settings.toml (run the calibration)");
    let file: CompareFile = toml::from_str(&text).expect("benches/compare/settings.toml");
    let methods = methods();
    let model = far_field();
    for name in SCENARIOS {
        let sc = scenario(name);
        for level in LEVELS {
            let mut g = c.benchmark_group(format!("compare/{name}/{level:e}"));
            g.sample_size(10).measurement_time(Duration::from_secs(3));
            for e in file
                .entry
                .iter()
                .filter(|e| e.scenario == name && e.level == level)
            {
                let Some(m) = methods.iter().find(|m| m.name() == e.method) else {
                    eprintln!("{}: no such method file (rerun the calibration)", e.method);
                    continue;
                };
                if e.error.is_none() {
                    eprintln!(
                        "compare/{name}/{level:e}/{}: unreachable with dt >= {DT_MIN}",
                        e.method
                    );
                    continue;
                }
                let setting =
                    e.dt.map(|d| format!("dt={d:.3e}"))
                        .or(e.rtol.map(|r| format!("rtol={r:.0e}")));
                let id = BenchmarkId::new(&e.method, setting.unwrap_or_default());
                let m = with_setting(m, e.dt, e.rtol);
                g.bench_function(id, |b| {
                    b.iter(|| final_state(&sc, m.clone(), &model).expect("calibrated run"))
                });
            }
            g.finish();
        }
    }
}

criterion_group!(benches, compare);
criterion_main!(benches);
