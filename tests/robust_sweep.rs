//! Hostile sweeps, shards and merges (issue 24, item 2), one test per class (`types_`, `memory_`,
//! `hang_`, `output_`): axes that set one value twice, shard counts beyond the points, shard
//! directories that are FIFOs, devices, lies or of other sweeps, cells with line breaks, output
//! directories holding other files, and a sweep killed with SIGKILL and resumed.

mod common;

use common::{hydroring, repo, tmp};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// A sweep over the fig. 5 ring (`t_end` as given) with `axes`, written as `dir/sweep.toml`.
fn sweep_file(dir: &Path, t_end: f64, axes: &str) -> String {
    let sc = std::fs::read_to_string(repo("validation/figures/fig05.toml")).unwrap();
    std::fs::write(
        dir.join("base.toml"),
        sc.replace("t_end = 100", &format!("t_end = {t_end}")),
    )
    .unwrap();
    let text = format!(
        "scenario = \"base.toml\"\nmeasures = [\"net_displacement\", \"max_energy_error\"]\n\
         [method]\nfile = {:?}\n[axes]\n{axes}\n",
        repo("methods/rk45.toml")
    );
    let f = dir.join("sweep.toml");
    std::fs::write(&f, text).unwrap();
    f.display().to_string()
}

fn sweep(file: &str, out: &Path, extra: &[&str]) -> (i32, String) {
    let mut args = vec!["sweep", file, "--out", out.to_str().unwrap()];
    args.extend(extra);
    common::status(&hydroring(&args))
}

/// `points.csv` records without the `wall_seconds` column.
fn table(dir: &Path) -> Vec<Vec<String>> {
    let text = std::fs::read_to_string(dir.join("points.csv")).unwrap();
    let recs = hydroring::harness::parameter_sweep::points::records(&text).unwrap();
    let w = recs[0].iter().position(|h| h == "wall_seconds").unwrap();
    recs.into_iter()
        .map(|mut r| {
            r.remove(w);
            r
        })
        .collect()
}

#[test]
fn types_axes_setting_one_value_are_refused_however_spelled() {
    let d = tmp("axes");
    for (axes, first, second) in [
        (
            "\"system.springs[2]\" = [10, 30]\n\"system.springs[02]\" = [100]",
            "system.springs[2]",
            "system.springs[02]",
        ),
        (
            "system.springs = [[1, 2, 1]]\n\"system.springs[2]\" = [100]",
            "system.springs",
            "system.springs[2]",
        ),
    ] {
        let f = sweep_file(&d, 1.0, axes);
        let (c, e) = sweep(&f, &d.join("out"), &[]);
        assert_eq!(c, 2, "{e}");
        assert!(
            e.contains(&format!("axes.{second}")) && e.contains(&format!("axes.{first} ")),
            "{e}"
        );
        assert!(!d.join("out").exists());
    }
}

#[test]
fn memory_shard_counts_beyond_the_points_exit_2() {
    let d = tmp("shard");
    let f = sweep_file(&d, 1.0, "system.epsilon = [0.4, 0.5, 0.6]");
    for s in [
        "1/18446744073709551615",
        "1/4",
        "0/3",
        "4/3",
        "1/18446744073709551616",
    ] {
        let (c, e) = sweep(&f, &d.join("out"), &["--shard", s]);
        assert_eq!(c, 2, "{s}: {e}");
        assert!(e.contains("--shard"), "{s}: {e}");
    }
    let (c, e) = sweep(&f, &d.join("out"), &["--shard", "3/3"]);
    assert_eq!(c, 0, "{e}");
}

/// Two complete shard directories of a three-point sweep, and the unsharded run.
fn shards(d: &Path, axes: &str) -> (String, Vec<PathBuf>, PathBuf) {
    let f = sweep_file(d, 1.0, axes);
    let whole = d.join("whole");
    assert_eq!(sweep(&f, &whole, &[]).0, 0);
    let dirs: Vec<PathBuf> = (1..=2).map(|k| d.join(format!("s{k}"))).collect();
    for (k, dir) in dirs.iter().enumerate() {
        let (c, e) = sweep(&f, dir, &["--shard", &format!("{}/2", k + 1)]);
        assert_eq!(c, 0, "{e}");
    }
    (f, dirs, whole)
}

fn merge(dirs: &[&Path], out: &Path) -> (i32, String) {
    let mut args = vec!["sweep", "merge"];
    args.extend(dirs.iter().map(|p| p.to_str().unwrap()));
    args.extend(["--out", out.to_str().unwrap()]);
    common::status(&hydroring(&args))
}

#[test]
fn hang_and_memory_merge_reads_only_bounded_regular_files() {
    let d = tmp("mergefifo");
    let (_, dirs, _) = shards(&d, "system.epsilon = [0.4, 0.5, 0.6]");
    let summary = dirs[0].join("summary.json");
    for (what, make) in [
        ("dev-zero", "ln -sf /dev/zero"),
        ("fifo", "rm -f {} && mkfifo"),
    ] {
        let cmd = format!(
            "{} {}",
            make.replace("{}", summary.to_str().unwrap()),
            summary.display()
        );
        let cmd = if what == "dev-zero" {
            format!("rm -f {0} && {cmd}", summary.display())
        } else {
            cmd
        };
        if !Command::new("sh")
            .args(["-c", &cmd])
            .status()
            .unwrap()
            .success()
        {
            continue;
        }
        let t0 = Instant::now();
        let (c, e) = merge(&[&dirs[0], &dirs[1]], &d.join("m"));
        assert_eq!(c, 2, "{what}: {e}");
        assert!(
            e.contains("summary.json") && e.contains("not a regular file"),
            "{what}: {e}"
        );
        assert!(t0.elapsed() < Duration::from_secs(20), "{what}");
    }
}

/// Rewrite `dir/summary.json` through `edit` of its JSON value.
fn edit_summary(dir: &Path, edit: impl Fn(&mut serde_json::Value)) {
    let p = dir.join("summary.json");
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
    edit(&mut v);
    std::fs::write(&p, serde_json::to_string(&v).unwrap()).unwrap();
}

#[test]
fn memory_and_types_merge_validates_every_shard_against_its_sweep() {
    let d = tmp("mergecheck");
    let (f, dirs, whole) = shards(&d, "system.epsilon = [0.4, 0.5, 0.6]");
    let copy = |tag: &str| {
        let c = d.join(tag);
        std::fs::create_dir_all(&c).unwrap();
        for n in ["summary.json", "points.csv"] {
            std::fs::copy(dirs[0].join(n), c.join(n)).unwrap();
        }
        c
    };
    // A summary claiming 10^18 points, or a shard count beyond them.
    let big = copy("big");
    edit_summary(&big, |v| {
        v["description"]["points"] = 1_000_000_000_000_000_000u64.into()
    });
    let (c, e) = merge(&[&big, &dirs[1]], &d.join("m"));
    assert!(
        c == 2 && e.contains("description.points") && e.contains("big"),
        "{e}"
    );
    let wide = copy("wide");
    edit_summary(&wide, |v| v["shard"] = "1/18446744073709551615".into());
    let (c, e) = merge(&[&wide, &dirs[1]], &d.join("m"));
    assert!(c == 2 && e.contains("wide") && e.contains("N <= 3"), "{e}");
    // The same shard twice; a shard of N = 3 among shards of 2.
    let (c, e) = merge(&[&dirs[0], &dirs[0], &dirs[1]], &d.join("m"));
    assert!(c == 2 && e.contains("given twice"), "{e}");
    let three = d.join("three");
    assert_eq!(sweep(&f, &three, &["--shard", "1/3"]).0, 0);
    let (c, e) = merge(&[&dirs[0], &three], &d.join("m"));
    assert!(
        c == 2 && e.contains("three") && e.contains("shard 1/3"),
        "{e}"
    );
    // A row dropped from points.csv: the rows disagree with the shard.
    let short = copy("short");
    let csv = std::fs::read_to_string(short.join("points.csv")).unwrap();
    let kept: Vec<&str> = csv.lines().take(2).collect();
    std::fs::write(short.join("points.csv"), kept.join("\n") + "\n").unwrap();
    let (c, e) = merge(&[&short, &dirs[1]], &d.join("m"));
    assert!(c == 2 && e.contains("short") && e.contains("rows"), "{e}");
    // A shard of the sweep after its scenario changed: another inputs hash.
    let base = d.join("base.toml");
    let sc = std::fs::read_to_string(&base).unwrap();
    std::fs::write(
        &base,
        sc.replace("springs = [1, 30, 1]", "springs = [1, 31, 1]"),
    )
    .unwrap();
    let edited = d.join("edited");
    assert_eq!(sweep(&f, &edited, &["--shard", "2/2"]).0, 0);
    let (c, e) = merge(&[&dirs[0], &edited], &d.join("m"));
    assert!(
        c == 2 && e.contains("edited") && e.contains("inputs hash"),
        "{e}"
    );
    assert!(!d.join("m").exists());
    // The genuine shards merge into the unsharded table.
    let (c, e) = merge(&[&dirs[1], &dirs[0]], &d.join("m"));
    assert_eq!(c, 0, "{e}");
    assert_eq!(table(&d.join("m")), table(&whole));
}

#[test]
fn output_cells_with_line_breaks_round_trip_through_merge() {
    let d = tmp("newline");
    let (_, dirs, whole) = shards(
        &d,
        "system.epsilon = [\"0.4 +\\n0.05\", \"0.5\", \"(0.6,\\n)\"]",
    );
    let (c, e) = merge(&[&dirs[0], &dirs[1]], &d.join("m"));
    assert_eq!(c, 0, "{e}");
    let t = table(&d.join("m"));
    assert_eq!(t, table(&whole));
    // The cell is the value as inline TOML, a multi-line string here: line breaks in one field.
    let want = toml::Value::String("0.4 +\n0.05".into()).to_string();
    assert!(want.contains('\n'));
    assert_eq!(t[1][1], want);
    assert_eq!(t[1][2], "ok");
    assert_eq!(t.len(), 4);
}

#[test]
fn output_own_earlier_output_is_replaced_and_other_files_refused_before_work() {
    let d = tmp("outdir");
    // One varying axis: a line chart, so MEASURE.csv beside MEASURE.svg.
    let f = sweep_file(&d, 1.0, "system.epsilon = [0.4, 0.5]");
    let out = d.join("out");
    assert_eq!(sweep(&f, &out, &[]).0, 0);
    assert!(out.join("net_displacement.csv").exists());
    let (c, e) = sweep(&f, &out, &[]);
    assert_eq!(c, 0, "a sweep's own earlier output is replaced: {e}");
    // A foreign file: refused before any point runs (a sweep of 10^4 long points would take
    // hours), nothing changed, no journal left.
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    let slow = sweep_file(
        &d,
        1e5,
        "system.epsilon = { from = 0.4, to = 0.5, steps = 10000 }",
    );
    let t0 = Instant::now();
    let (c, e) = sweep(&slow, &out, &[]);
    assert!(
        c == 2 && e.contains("notes.txt") && e.contains("nothing was run"),
        "{e}"
    );
    assert!(t0.elapsed() < Duration::from_secs(20));
    assert_eq!(
        std::fs::read_to_string(out.join("notes.txt")).unwrap(),
        "mine"
    );
    assert!(!d.join(".out.sweep-journal").exists());
}

/// Data lines of the journal of `out`.
fn journal_rows(out: &Path) -> Vec<Vec<String>> {
    let j = hydroring::harness::parameter_sweep::journal::path_for(out);
    let text = std::fs::read_to_string(j).unwrap_or_default();
    text.split_inclusive('\n')
        .skip(1)
        .filter(|l| l.ends_with('\n'))
        .filter_map(|l| serde_json::from_str(l).ok())
        .collect()
}

#[test]
fn output_a_sweep_killed_with_sigkill_resumes_with_only_the_missing_points() {
    let d = tmp("resume");
    let f = sweep_file(
        &d,
        400.0,
        "system.epsilon = { from = 0.4, to = 0.6, steps = 12 }",
    );
    let out = d.join("out");
    let mut child = Command::new(common::bin())
        .args(["sweep", &f, "--out", out.to_str().unwrap()])
        .env("RAYON_NUM_THREADS", "1")
        .stdin(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while journal_rows(&out).len() < 3 && t0.elapsed() < Duration::from_secs(120) {
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let before = journal_rows(&out);
    assert!(
        (3..12).contains(&before.len()),
        "{} points done before the kill",
        before.len()
    );
    assert!(!out.join("points.csv").exists());
    let (c, e) = sweep(&f, &out, &[]);
    assert_eq!(c, 0, "{e}");
    // The journal's rows are in the table as they were (wall_seconds included: not run again).
    let text = std::fs::read_to_string(out.join("points.csv")).unwrap();
    let recs = hydroring::harness::parameter_sweep::points::records(&text).unwrap();
    for r in &before {
        let p: usize = r[0].parse().unwrap();
        assert_eq!(&recs[p + 1], r, "point {p} was run again or changed");
    }
    assert!(!hydroring::harness::parameter_sweep::journal::path_for(&out).exists());
    // And the table equals an uninterrupted run's.
    let again = d.join("again");
    assert_eq!(sweep(&f, &again, &[]).0, 0);
    assert_eq!(table(&out), table(&again));
}
