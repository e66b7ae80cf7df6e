//! `hydroring sweep`: a point equals the run of a scenario file written out with the point's
//! values; shards merged equal the unsharded run byte for byte apart from `wall_seconds`;
//! failed points are rows; bad sweep files exit 2 naming the file and key.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

fn tmp(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hydroring-sweep-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

fn hydroring(args: &[&std::ffi::OsStr]) -> (i32, String) {
    let o = Command::new(common::bin()).args(args).output().unwrap();
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// `points.csv` without its `wall_seconds` column.
fn without_wall(csv: &str) -> Vec<Vec<String>> {
    let mut lines = csv.lines();
    let header: Vec<String> =
        hydroring::harness::parameter_sweep::points::split(lines.next().unwrap());
    let w = header.iter().position(|h| h == "wall_seconds").unwrap();
    std::iter::once(header.clone())
        .chain(lines.map(hydroring::harness::parameter_sweep::points::split))
        .map(|mut f| {
            f.remove(w);
            f
        })
        .collect()
}

#[test]
fn smoke_shards_merge_into_the_unsharded_table() {
    let d = tmp("shards");
    let smoke = repo("validation/sweeps/smoke.toml");
    let whole = d.join("whole");
    let (code, err) = hydroring(&[
        "sweep".as_ref(),
        smoke.as_ref(),
        "--out".as_ref(),
        whole.as_ref(),
    ]);
    assert_eq!(code, 0, "{err}");
    let mut dirs = Vec::new();
    for k in 1..=3 {
        let dir = d.join(format!("shard{k}"));
        let shard = format!("{k}/3");
        let (code, err) = hydroring(&[
            "sweep".as_ref(),
            smoke.as_ref(),
            "--shard".as_ref(),
            shard.as_ref(),
            "--out".as_ref(),
            dir.as_ref(),
        ]);
        assert_eq!(code, 0, "{err}");
        dirs.push(dir);
    }
    let merged = d.join("merged");
    let mut args: Vec<&std::ffi::OsStr> = vec!["sweep".as_ref(), "merge".as_ref()];
    // Shards in any order.
    args.extend([&dirs[2], &dirs[0], &dirs[1]].map(|p| p.as_os_str()));
    args.extend(["--out".as_ref(), merged.as_os_str()]);
    let (code, err) = hydroring(&args);
    assert_eq!(code, 0, "{err}");
    let read = |p: &Path| std::fs::read_to_string(p.join("points.csv")).unwrap();
    let (a, b) = (read(&whole), read(&merged));
    assert_eq!(without_wall(&a), without_wall(&b));
    let rows = without_wall(&a);
    assert!((7..=21).contains(&rows.len()), "{} points", rows.len() - 1);
    // The smoke sweep has a point whose cylinders collide: a row, not an abort.
    assert!(a.contains(",collision,"), "{a}");
    for f in ["shape_displacement.svg", "summary.json"] {
        assert!(merged.join(f).exists() && whole.join(f).exists(), "{f}");
    }
    // Merging an incomplete set of shards is refused.
    let (code, err) = hydroring(&[
        "sweep".as_ref(),
        "merge".as_ref(),
        dirs[0].as_os_str(),
        "--out".as_ref(),
        d.join("bad").as_os_str(),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("missing shards 2/3, 3/3"), "{err}");
}

#[test]
fn a_point_equals_the_run_of_its_scenario_written_out() {
    let d = tmp("point");
    let scenario = d.join("base.toml");
    let text = std::fs::read_to_string(repo("validation/figures/fig05.toml")).unwrap();
    std::fs::write(&scenario, text.replace("t_end = 100", "t_end = 5")).unwrap();
    let sweep = d.join("sweep.toml");
    let methods = repo("methods/rk45.toml");
    std::fs::write(
        &sweep,
        format!(
            "scenario = \"base.toml\"\nmeasures = [\"shape_displacement\", \"max_energy_error\"]\n\
             [method]\nfile = {:?}\n[axes]\n\"system.springs[2]\" = [30, 12]\n\
             method.rtol = [1e-9]\n",
            methods.display().to_string()
        ),
    )
    .unwrap();
    let out = d.join("out");
    let (code, err) = hydroring(&[
        "sweep".as_ref(),
        sweep.as_ref(),
        "--out".as_ref(),
        out.as_ref(),
    ]);
    assert_eq!(code, 0, "{err}");
    let csv = std::fs::read_to_string(out.join("points.csv")).unwrap();
    let row = hydroring::harness::parameter_sweep::points::split(csv.lines().nth(2).unwrap());
    assert_eq!(&row[..4], ["1", "12", "1e-9", "ok"]);
    // The same point as a literal scenario file, coupled and locked, through `hydroring run`.
    let literal = d.join("literal.toml");
    std::fs::write(
        &literal,
        std::fs::read_to_string(&scenario)
            .unwrap()
            .replace("springs = [1, 30, 1]", "springs = [1, 12, 1]"),
    )
    .unwrap();
    let com = |variant: &str| -> (serde_json::Value, [f64; 2]) {
        let dir = d.join(variant);
        let (code, err) = hydroring(&[
            "run".as_ref(),
            literal.as_ref(),
            "--method".as_ref(),
            "rk45".as_ref(),
            "--methods-dir".as_ref(),
            repo("methods").as_ref(),
            "--rtol".as_ref(),
            "1e-9".as_ref(),
            "--variant".as_ref(),
            variant.as_ref(),
            "--out".as_ref(),
            dir.as_ref(),
        ]);
        assert_eq!(code, 0, "{err}");
        let s: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap())
                .unwrap();
        let c = &s["final"]["centre_of_mass"];
        let c = [c[0].as_f64().unwrap(), c[1].as_f64().unwrap()];
        (s, c)
    };
    let (coupled, a) = com("coupled");
    let (_, b) = com("locked");
    // serde_json's default float parser may be off by an ulp, hence the round-off tolerance.
    let same = |x: f64, y: f64| (x - y).abs() <= 4.0 * f64::EPSILON * y.abs();
    let shape: f64 = row[4].parse().unwrap();
    let expected = (a[0] - b[0]).hypot(a[1] - b[1]);
    assert!(same(shape, expected), "{shape} vs {expected}");
    let de: f64 = row[5].parse().unwrap();
    let expected = coupled["invariants"]["max_rel_drift"]["E"]
        .as_f64()
        .unwrap();
    assert!(same(de, expected), "{de} vs {expected}");
}

#[test]
fn bad_sweep_files_name_the_file_and_key() {
    let d = tmp("bad");
    std::fs::copy(repo("validation/figures/fig05.toml"), d.join("fig05.toml")).unwrap();
    let cases = [
        ("measures = [\"speed\"]\n[axes]\nsystem.epsilon = [0.5]", "measures: unknown measure \"speed\""),
        ("measures = [\"net_rotation\"]\n[axes]\nsytem.epsilon = [0.5]", "axes.sytem.epsilon: unknown section"),
        ("measures = [\"net_rotation\"]\n[axes]\nsystem.epsilon = { from = 0.3, to = 0.6, steps = 0 }", "steps must be in 1..="),
        ("measures = [\"net_rotation\"]\n[axes]\nsystem.epsilom = [0.5]", "every point is invalid"),
        ("measures = [\"net_rotation\"]\n[axes]\n\"system.springs[4]\" = [1]", "index 4 is past the end"),
        ("variant = \"rigid\"\nmeasures = [\"net_rotation\"]\n[axes]\nsystem.epsilon = [0.5]", "unknown variant `rigid`"),
        ("measures = [\"net_rotation\"]\n[method]\ndt = 0.1\n[axes]\nsystem.epsilon = [0.5]", "method.dt: does not apply to integrator rk45"),
    ];
    for (k, (body, want)) in cases.iter().enumerate() {
        let f = d.join(format!("s{k}.toml"));
        std::fs::write(&f, format!("scenario = \"fig05.toml\"\n{body}\n")).unwrap();
        let out = d.join(format!("out{k}"));
        let (code, err) =
            hydroring(&["sweep".as_ref(), f.as_ref(), "--out".as_ref(), out.as_ref()]);
        assert_eq!(code, 2, "{body}: {err}");
        assert!(
            err.contains(&f.display().to_string()) || err.contains("fig05.toml"),
            "{err}"
        );
        assert!(err.contains(want), "{body}: {err}");
        assert!(!out.join("points.csv").exists());
    }
}
