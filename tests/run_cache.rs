//! Issue 25, item 3: the run cache. A cache hit is bit-identical to the run that filled it and,
//! but for the wall time, to a fresh computation; a corrupt, truncated or foreign entry is
//! ignored (the run is recomputed); a changed input misses; a report read back from the cache
//! equals the computed report but for wall times.

mod common;

use hydroring::harness::cache::RunCache;
use hydroring::harness::{execute, RunResult, RunSpec};
use hydroring::model::Variant;
use std::path::{Path, PathBuf};
use std::process::Command;

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "hydroring-cache-test-{name}-{}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn spec(name: &str, variant: Variant, t_end: f64) -> RunSpec {
    let mut s = RunSpec::new(common::figure(name), common::rk45(1e-8, 1e-10), variant);
    s.t_end = t_end;
    s.samples = 51;
    s
}

/// Everything but the wall time.
fn same_numbers(a: &RunResult, b: &RunResult) -> bool {
    let (oa, ob) = (&a.output, &b.output);
    let mut sa = oa.stats;
    sa.wall_seconds = ob.stats.wall_seconds;
    oa.samples == ob.samples
        && oa.initial == ob.initial
        && oa.last == ob.last
        && oa.final_state == ob.final_state
        && oa.drift == ob.drift
        && oa.drift.energy_rel.to_bits() == ob.drift.energy_rel.to_bits()
        && sa == ob.stats
        && a.summary.order == b.summary.order
}

fn entries(dir: &Path) -> Vec<PathBuf> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "run"))
        .collect()
}

#[test]
fn a_hit_is_bit_identical_to_the_run_and_to_a_fresh_one() {
    let dir = temp_dir("hit");
    let cache = RunCache::open(&dir).unwrap();
    for (name, variant) in [("fig05", Variant::Coupled), ("fig03", Variant::Locked)] {
        let s = spec(name, variant, 5.0);
        assert!(cache.get(&s).is_none(), "{name}: empty cache");
        let run = execute(&s).unwrap();
        cache.put(&s, &run);
        let hit = cache.get(&s).expect("stored");
        assert!(same_numbers(&hit, &run), "{name}: hit differs from its run");
        assert_eq!(hit.output.stats, run.output.stats, "{name}: statistics");
        assert_eq!(hit.summary, run.summary, "{name}: summary.json");
        let fresh = execute(&s).unwrap();
        assert!(
            same_numbers(&hit, &fresh),
            "{name}: hit differs from a fresh run"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A run with a `[gait]` (two cycles of the loop on the fig. 5 ring, far field and multipole):
/// the hit carries the gait's work at every sample and its swimming measures, bit for bit those
/// of the run that filled it and of a fresh computation, and so the same `trajectory.csv` (its
/// `W` column) and `summary.json` (its `gait` object).
#[test]
fn a_gait_run_is_cached_with_its_work_and_measures() {
    use hydroring::added_mass::{Model, Order};
    use hydroring::harness::run::{summary_json, trajectory_csv};
    let dir = temp_dir("gait");
    let cache = RunCache::open(&dir).unwrap();
    let sc =
        hydroring::harness::Scenario::load(Path::new("validation/gaits/loop-free.toml")).unwrap();
    for model in [Model::FarField, Model::Multipole] {
        let mut s = RunSpec::new(sc.clone(), common::rk45(1e-8, 1e-10), Variant::Coupled);
        s.added_mass = model.build(Order::Auto);
        s.t_end = 4.0 * std::f64::consts::PI;
        s.samples = 41;
        assert!(cache.get(&s).is_none(), "{model:?}: empty cache");
        let run = execute(&s).unwrap();
        assert!(run.gait.is_some(), "{model:?}: a gait run");
        cache.put(&s, &run);
        let hit = cache.get(&s).expect("a gait run is stored");
        assert!(
            same_numbers(&hit, &run),
            "{model:?}: hit differs from its run"
        );
        assert_eq!(hit.gait, run.gait, "{model:?}: work and measures");
        assert_eq!(hit.summary, run.summary, "{model:?}: summary.json");
        assert_eq!(
            trajectory_csv(&hit),
            trajectory_csv(&run),
            "{model:?}: W column"
        );
        assert_eq!(summary_json(&hit.summary), summary_json(&run.summary));
        let fresh = execute(&s).unwrap();
        assert!(same_numbers(&hit, &fresh), "{model:?}: hit vs a fresh run");
        assert_eq!(hit.gait, fresh.gait, "{model:?}: measures vs a fresh run");
        let bits = |r: &RunResult| {
            let g = &r.gait.as_ref().unwrap().summary;
            (
                g.rotation_per_cycle.unwrap().to_bits(),
                g.energy_balance_error.to_bits(),
            )
        };
        assert_eq!(bits(&hit), bits(&fresh), "{model:?}: bit for bit");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_changed_input_misses_and_leaves_the_others() {
    let dir = temp_dir("change");
    let cache = RunCache::open(&dir).unwrap();
    let s = spec("fig05", Variant::Coupled, 5.0);
    cache.put(&s, &execute(&s).unwrap());
    let mut longer = s.clone();
    longer.t_end = 5.5;
    assert!(cache.get(&longer).is_none(), "t_end changed");
    let mut sc = s.clone();
    sc.scenario.ring.springs[1] += 1.0;
    assert!(cache.get(&sc).is_none(), "a spring changed");
    let other = spec("fig05", Variant::Decoupled, 5.0);
    assert!(cache.get(&other).is_none(), "variant changed");
    let tighter = RunSpec {
        method: std::sync::Arc::new(common::rk45(1e-9, 1e-10)),
        ..s.clone()
    };
    assert!(cache.get(&tighter).is_none(), "method tolerance changed");
    assert!(cache.get(&s).is_some(), "the unchanged run still hits");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn corrupt_truncated_and_foreign_entries_are_recomputed() {
    let dir = temp_dir("corrupt");
    let cache = RunCache::open(&dir).unwrap();
    let s = spec("fig05", Variant::Coupled, 5.0);
    let run = execute(&s).unwrap();
    cache.put(&s, &run);
    let [path] = entries(&dir).try_into().unwrap();
    let good = std::fs::read(&path).unwrap();
    let flip = |at: usize| {
        let mut b = good.clone();
        b[at] ^= 0x10;
        b
    };
    let n = good.len();
    let cases: Vec<(&str, Vec<u8>)> = vec![
        ("a payload bit flipped", flip(n - 100)),
        ("the magic changed", flip(3)),
        ("another build", flip(24)),
        ("another fingerprint", flip(40)),
        ("truncated", good[..n - 8].to_vec()),
        ("empty", Vec::new()),
        ("trailing bytes", [good.as_slice(), &[0u8; 8]].concat()),
    ];
    for (what, bytes) in cases {
        std::fs::write(&path, &bytes).unwrap();
        assert!(cache.get(&s).is_none(), "{what}: must not be trusted");
    }
    // Recomputed and stored again: the entry is whole once more.
    cache.put(&s, &execute(&s).unwrap());
    assert!(same_numbers(&cache.get(&s).unwrap(), &run));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `report --quick` on one scenario, computed and then read back: the same report but for the
/// wall-time cells, and the second run computes nothing (no new entries).
#[test]
fn a_cached_report_equals_the_computed_one() {
    let dir = temp_dir("report");
    let scenarios = dir.join("scenarios");
    std::fs::create_dir_all(&scenarios).unwrap();
    std::fs::copy(
        "validation/figures/fig05.toml",
        scenarios.join("fig05.toml"),
    )
    .unwrap();
    let cache = dir.join("cache");
    let report = |out: &str, cache: &Path, extra: &[&str]| {
        let st = Command::new(common::bin())
            .args(["report", "--quick", "--scenarios"])
            .arg(&scenarios)
            .arg("--out")
            .arg(dir.join(out))
            .arg("--cache-dir")
            .arg(cache)
            .args(extra)
            .output()
            .unwrap();
        assert!(
            st.status.success(),
            "{}",
            String::from_utf8_lossy(&st.stderr)
        );
        let md = std::fs::read_to_string(dir.join(out).join("index.md")).unwrap();
        // The report's own wall time (fig. 5 has no long-time predictions, which are not cached).
        md.lines()
            .filter(|l| !l.contains("wall time"))
            .map(String::from)
            .collect::<Vec<_>>()
    };
    let computed = report("a", &cache, &[]);
    let stored = entries(&cache).len();
    assert!(stored > 10, "{stored} entries");
    let cached = report("b", &cache, &[]);
    assert_eq!(
        entries(&cache).len(),
        stored,
        "a rerun computes nothing new"
    );
    assert_eq!(computed, cached);
    let unused = dir.join("unused");
    let uncached = report("c", &unused, &["--no-cache"]);
    assert!(!unused.exists(), "--no-cache writes no cache");
    assert_eq!(uncached.len(), computed.len());
    std::fs::remove_dir_all(&dir).unwrap();
}
