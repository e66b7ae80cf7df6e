//! Issue 5: the report and the regression gate, driven through the binary as a user would.
//!
//! - the gate passes on the committed baselines, fails (exit 1) on a degraded method file and on a
//!   perturbed or missing baseline, rejects unknown methods (exit 2), and `--bless` rewrites only
//!   the baselines;
//! - `report --quick` writes SVGs that parse as XML and hold the plotted series (point counts
//!   from `plots.json`), and is deterministic apart from wall-clock times;
//! - a run that fails is reported, not fatal.

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_hydroring");

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn run(args: &[&str]) -> Output {
    Command::new(BIN)
        .args(args)
        .current_dir(root())
        .output()
        .expect("binary runs")
}

fn code(o: &Output) -> i32 {
    o.status.code().expect("exit code")
}

fn text(o: &Output) -> String {
    format!(
        "stdout:\n{}\nstderr:\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// A fresh temporary directory for one test.
fn temp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hydroring-report-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn copy_methods(to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(root().join("methods")).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "toml") {
            std::fs::copy(&p, to.join(p.file_name().unwrap())).unwrap();
        }
    }
}

/// Rows of the gate table for one gate id: `(metric, verdict)`.
fn gate_rows(out: &str, id: &str) -> Vec<(String, String)> {
    out.lines()
        .filter(|l| l.split_whitespace().next() == Some(id))
        .map(|l| {
            let cols: Vec<&str> = l.split_whitespace().collect();
            (cols[1].to_string(), cols[6..].join(" "))
        })
        .collect()
}

#[test]
fn gate_passes_on_the_committed_baselines() {
    let o = run(&["gate"]);
    assert_eq!(code(&o), 0, "{}", text(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("0 violations"), "{out}");
    let rows = gate_rows(&out, "fig07-rk45");
    assert!(
        rows.iter().any(|r| r.0 == "energy_rel" && r.1 == "ok"),
        "{out}"
    );
}

#[test]
fn gate_fails_on_a_degraded_method_file() {
    // RK45 at rtol = 1e-3 against the thresholds written for rtol = 1e-10.
    let dir = temp("degraded");
    let methods = dir.join("methods");
    copy_methods(&methods);
    std::fs::write(
        methods.join("rk45.toml"),
        "name = \"rk45\"\nintegrator = \"rk45\"\nrtol = 1e-3\natol = 1e-5\n",
    )
    .unwrap();
    let o = run(&["gate", "--methods", methods.to_str().unwrap()]);
    assert_eq!(code(&o), 1, "{}", text(&o));
    let out = String::from_utf8_lossy(&o.stdout).to_string();
    let rows = gate_rows(&out, "fig07-rk45");
    let energy = rows
        .iter()
        .find(|r| r.0 == "energy_rel")
        .expect("energy row");
    assert!(energy.1.starts_with("VIOLATION"), "{out}");
    // The other methods' gates are untouched by the degraded file.
    assert!(
        gate_rows(&out, "fig07-gauss4").iter().all(|r| r.1 == "ok"),
        "{out}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn gate_fails_on_a_perturbed_or_missing_baseline() {
    let dir = temp("perturbed");
    let text_b = std::fs::read_to_string(root().join("validation/baselines.toml")).unwrap();
    let mut b: BTreeMap<String, BTreeMap<String, f64>> = toml::from_str(&text_b).unwrap();
    let e = b
        .get_mut("fig07-rk45")
        .and_then(|g| g.get_mut("energy_rel"))
        .expect("fig07-rk45 energy_rel baseline");
    *e /= 1e4; // the code now looks 10⁴ times worse than its baseline
    let path = dir.join("baselines.toml");
    std::fs::write(&path, toml::to_string(&b).unwrap()).unwrap();
    let o = run(&["gate", "--baselines", path.to_str().unwrap()]);
    assert_eq!(code(&o), 1, "{}", text(&o));
    let out = String::from_utf8_lossy(&o.stdout).to_string();
    let rows = gate_rows(&out, "fig07-rk45");
    let energy = rows.iter().find(|r| r.0 == "energy_rel").unwrap();
    assert!(energy.1.starts_with("REGRESSION"), "{out}");
    assert!(
        out.contains("1 violations"),
        "only the perturbed metric fails:\n{out}"
    );

    // A gate without a baseline is a violation, not a skip.
    b.remove("fig07-rk45");
    std::fs::write(&path, toml::to_string(&b).unwrap()).unwrap();
    let o = run(&["gate", "--baselines", path.to_str().unwrap()]);
    assert_eq!(code(&o), 1, "{}", text(&o));
    let out = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(
        gate_rows(&out, "fig07-rk45")
            .iter()
            .all(|r| r.1.starts_with("NO BASELINE")),
        "{out}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn gate_rejects_unknown_methods_and_bless_keeps_thresholds() {
    let dir = temp("unknown");
    let fig07 = root().join("validation/figures/fig07.toml");
    let gates = |method: &str| {
        format!(
            "[regression]\nfactor = 2.0\nfloor = 1e-13\ncost_factor = 1.25\n\n[[gate]]\nid = \"g\"\n\
             scenario = {:?}\nmethod = \"{method}\"\nt_end = 1\n[gate.max]\nenergy_rel = 1e-8\npx = 1e-12\n",
            fig07.to_str().unwrap()
        )
    };
    let gpath = dir.join("gates.toml");
    std::fs::write(&gpath, gates("gauss10")).unwrap();
    let o = run(&["gate", "--gates", gpath.to_str().unwrap()]);
    assert_eq!(code(&o), 2, "{}", text(&o));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("gauss10"),
        "{}",
        text(&o)
    );

    // --bless writes the baselines beside the gates file and leaves the thresholds alone.
    std::fs::write(&gpath, gates("rk45")).unwrap();
    let before = std::fs::read(&gpath).unwrap();
    let o = run(&["gate", "--gates", gpath.to_str().unwrap()]);
    assert_eq!(code(&o), 1, "no baseline yet: {}", text(&o));
    let o = run(&["gate", "--gates", gpath.to_str().unwrap(), "--bless"]);
    assert_eq!(code(&o), 0, "{}", text(&o));
    assert_eq!(
        std::fs::read(&gpath).unwrap(),
        before,
        "thresholds untouched"
    );
    let b: BTreeMap<String, BTreeMap<String, f64>> =
        toml::from_str(&std::fs::read_to_string(dir.join("baselines.toml")).unwrap()).unwrap();
    assert!(
        b["g"]["energy_rel"] > 0.0 && b["g"].contains_key("px"),
        "{b:?}"
    );
    let o = run(&["gate", "--gates", gpath.to_str().unwrap()]);
    assert_eq!(code(&o), 0, "{}", text(&o));

    // A metric that does not exist is bad input too.
    std::fs::write(&gpath, gates("rk45").replace("px = 1e-12", "pz = 1e-12")).unwrap();
    let o = run(&["gate", "--gates", gpath.to_str().unwrap()]);
    assert_eq!(code(&o), 2, "{}", text(&o));
    let _ = std::fs::remove_dir_all(&dir);
}

/// Mask the wall-clock times of a Markdown report: lines stating a wall time, and the cells of
/// table columns headed "wall (s)".
fn mask_md(s: &str) -> String {
    let mut out = Vec::new();
    let mut col: Option<usize> = None;
    let mut in_table = false;
    for line in s.lines() {
        if line.contains("wall time") {
            out.push("<wall>".to_string());
            continue;
        }
        if line.starts_with('|') {
            let cells: Vec<&str> = line.split(" | ").collect();
            if !in_table {
                in_table = true;
                col = cells
                    .iter()
                    .position(|c| c.trim_matches('|').trim() == "wall (s)");
                out.push(line.to_string());
                continue;
            }
            if let Some(k) = col {
                let mut cells: Vec<String> = cells.iter().map(|c| c.to_string()).collect();
                if k < cells.len() && !line.starts_with("|---") {
                    cells[k] = "<wall>".into();
                }
                out.push(cells.join(" | "));
                continue;
            }
        } else {
            in_table = false;
            col = None;
        }
        out.push(line.to_string());
    }
    out.join("\n")
}

/// Mask `class="wall">…<` in HTML, and a whole `<figure class="wall">` (an inline chart
/// against wall-clock time).
fn mask_html(s: &str) -> String {
    let mut out = String::new();
    let mut rest = s;
    while let Some(i) = rest.find("class=\"wall\">") {
        let j = i + "class=\"wall\">".len();
        out.push_str(&rest[..j]);
        out.push_str("<wall>");
        let end = if rest[..i].ends_with("<figure ") {
            "</figure>"
        } else {
            "<"
        };
        let k = rest[j..].find(end).map(|k| j + k).unwrap_or(rest.len());
        rest = &rest[k..];
    }
    out.push_str(rest);
    out
}

fn mask_json(v: &mut serde_json::Value) {
    match v {
        serde_json::Value::Object(m) => {
            for (k, x) in m.iter_mut() {
                if k.contains("wall") {
                    *x = serde_json::Value::Null;
                } else {
                    mask_json(x);
                }
            }
        }
        serde_json::Value::Array(a) => a.iter_mut().for_each(mask_json),
        _ => {}
    }
}

fn svgs(dir: &Path, base: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            svgs(&p, base, out);
        } else if p.extension().is_some_and(|x| x == "svg") {
            out.push(p.strip_prefix(base).unwrap().to_path_buf());
        }
    }
}

/// Point counts of every `<polyline>` of an SVG (parsed as XML).
fn polylines(svg: &str, file: &Path) -> Vec<usize> {
    let doc = roxmltree::Document::parse(svg)
        .unwrap_or_else(|e| panic!("{} is not well-formed XML: {e}", file.display()));
    assert_eq!(
        doc.root_element().tag_name().name(),
        "svg",
        "{}",
        file.display()
    );
    doc.descendants()
        .filter(|n| n.tag_name().name() == "polyline")
        .map(|n| {
            n.attribute("points")
                .unwrap_or("")
                .split_whitespace()
                .count()
        })
        .collect()
}

#[test]
fn quick_report_parses_holds_its_series_and_is_deterministic() {
    let dir = temp("quick");
    let (a, b) = (dir.join("a"), dir.join("b"));
    for d in [&a, &b] {
        let t = std::time::Instant::now();
        let o = run(&["report", "--quick", "--out", d.to_str().unwrap()]);
        assert_eq!(code(&o), 0, "{}", text(&o));
        assert!(
            t.elapsed().as_secs() < 90, // about 15 s alone on 2 cores; other tests run beside it
            "quick report took {:?}",
            t.elapsed()
        );
    }
    let md = std::fs::read_to_string(a.join("index.md")).unwrap();
    for f in ["2", "3", "4", "5", "6", "7", "8", "9", "10", "11", "12"] {
        assert!(
            md.contains(&format!("\n## Figure {f}\n")),
            "section for figure {f}"
        );
    }
    assert!(md.contains("## Conservation and cost") && md.contains("## Work–precision"));
    assert!(md.contains("QUICK MODE"));

    // Every SVG parses and holds the series plots.json says it holds.
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(a.join("plots.json")).unwrap()).unwrap();
    let entries = manifest.as_array().unwrap();
    let mut files = Vec::new();
    svgs(&a, &a, &mut files);
    assert_eq!(files.len(), entries.len(), "plots.json lists every SVG");
    assert!(files.len() > 40, "{} SVGs", files.len());
    for e in entries {
        let rel = e["file"].as_str().unwrap();
        let svg = std::fs::read_to_string(a.join(rel)).unwrap();
        assert!(svg.contains("<text"), "{rel}: labels are SVG text");
        let mut have = polylines(&svg, Path::new(rel));
        for s in e["series"].as_array().unwrap() {
            let n = s[1].as_u64().unwrap() as usize;
            let k = have
                .iter()
                .position(|&m| m == n)
                .unwrap_or_else(|| panic!("{rel}: no polyline with {n} points for {:?}", s[0]));
            have.remove(k);
        }
        assert!(md.contains(&format!("]({rel})")), "index.md shows {rel}");
    }
    // A trajectory panel holds the whole sampled path (quick mode keeps the output spacing).
    let fig05 = entries
        .iter()
        .find(|e| e["file"] == "fig05/far-field-snapshots-coupled.svg")
        .expect("fig05 coupled snapshot panel");
    let path_points = fig05["series"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s[0] == "centre of mass path")
        .unwrap()[1]
        .as_u64()
        .unwrap();
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(a.join("report.json")).unwrap()).unwrap();
    let run05 = report["runs"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| {
            r["scenario"] == "fig05"
                && r["method"] == "rk45"
                && r["added_mass"] == "far-field"
                && r["variant"] == "coupled"
        })
        .expect("fig05 coupled run");
    assert_eq!(
        path_points,
        run05["samples"].as_u64().unwrap(),
        "every sample of the path"
    );
    assert!(path_points > 10);

    // Deterministic apart from wall-clock times.
    assert_eq!(
        mask_md(&md),
        mask_md(&std::fs::read_to_string(b.join("index.md")).unwrap())
    );
    assert_eq!(
        mask_html(&std::fs::read_to_string(a.join("index.html")).unwrap()),
        mask_html(&std::fs::read_to_string(b.join("index.html")).unwrap())
    );
    let json = |d: &Path| {
        let mut v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(d.join("report.json")).unwrap()).unwrap();
        mask_json(&mut v);
        v
    };
    assert_eq!(json(&a), json(&b));
    assert_eq!(
        std::fs::read(a.join("plots.json")).unwrap(),
        std::fs::read(b.join("plots.json")).unwrap()
    );
    for f in &files {
        if f.to_string_lossy().contains("wall") {
            continue; // positions follow the measured wall times
        }
        assert!(
            std::fs::read(a.join(f)).unwrap() == std::fs::read(b.join(f)).unwrap(),
            "{} differs between two runs",
            f.display()
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Empty `dir/scenarios` and `dir/methods` for a report of chosen files.
fn input_dirs(dir: &Path) -> (PathBuf, PathBuf) {
    let (sc, me) = (dir.join("scenarios"), dir.join("methods"));
    std::fs::create_dir_all(&sc).unwrap();
    std::fs::create_dir_all(&me).unwrap();
    (sc, me)
}

#[test]
fn a_failing_run_is_reported_not_fatal() {
    let dir = temp("failing");
    let (sc, me) = input_dirs(&dir);
    // Two cylinders driven towards each other collide within t = 1.
    std::fs::write(
        sc.join("crash.toml"),
        "title = \"collision\"\nclaim = \"none\"\n[system]\nn = 2\nepsilon = 0.45\nalpha = [0, \"pi/2\"]\n\
         springs = 0.1\nring = \"free\"\n[initial]\ntheta_dot = [3, -3]\n[run]\nt_end = 5\nsamples = 51\n\
         [compare]\nvariants = [\"coupled\", \"decoupled\"]\n",
    )
    .unwrap();
    std::fs::copy(
        root().join("validation/figures/fig07.toml"),
        sc.join("fig07.toml"),
    )
    .unwrap();
    std::fs::copy(
        root().join("methods/rk45-loose.toml"),
        me.join("rk45-loose.toml"),
    )
    .unwrap();
    let (o, out) = common::quick_report(&dir, &sc, &me, 5.0);
    assert_eq!(code(&o), 0, "{}", text(&o));
    let md = std::fs::read_to_string(out.join("index.md")).unwrap();
    assert!(md.contains("FAILED"), "{md}");
    assert!(
        md.contains("overlap"),
        "the collision's message is in the report"
    );
    assert!(
        md.contains("no rule"),
        "a scenario without a rule is not judged"
    );
    assert!(
        md.contains("### fig07"),
        "the other scenario is still reported"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The number after `dash ` in a `plots.json` style (`None` for solid lines).
fn dash_of(style: &str) -> Option<String> {
    let d = style.strip_prefix("dash ")?.split(',').next()?.to_string();
    (d != "solid").then_some(d)
}

/// Issue 12: the HTML is self-contained, paths keep sub-pixel coordinates, the series of a chart
/// are told apart by their styles, every panel has its data beside it, and the shape-driven
/// displacement of fig. 5 is the distance between the final centres of mass of its coupled and
/// locked (`total`) runs, recomputed here from their final coordinates.
#[test]
fn report_panels_are_legible_self_contained_and_carry_their_data() {
    let dir = temp("legible");
    let (sc, me) = input_dirs(&dir);
    for f in ["fig05", "fig10"] {
        let name = format!("{f}.toml");
        std::fs::copy(
            root().join("validation/figures").join(&name),
            sc.join(&name),
        )
        .unwrap();
    }
    let loose = root().join("methods/rk45-loose.toml");
    std::fs::copy(&loose, me.join("rk45-loose.toml")).unwrap();
    let (o, out) = common::quick_report(&dir, &sc, &me, 100.0);
    assert_eq!(code(&o), 0, "{}", text(&o));
    let html = std::fs::read_to_string(out.join("index.html")).unwrap();
    let md = std::fs::read_to_string(out.join("index.md")).unwrap();
    assert!(
        !html.contains("<img") && !html.contains("src="),
        "no external images"
    );
    assert!(!html.contains(".svg\""), "no links to SVG files");
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("plots.json")).unwrap()).unwrap();
    let entries = manifest.as_array().unwrap();
    assert_eq!(html.matches("<svg class=\"plot\"").count(), entries.len());

    for e in entries {
        let rel = e["file"].as_str().unwrap();
        let svg = std::fs::read_to_string(out.join(rel)).unwrap();
        // The data beside the plot: one row per plotted point, linked from both documents.
        let data = e["data"].as_str().unwrap();
        let csv = std::fs::read_to_string(out.join(data)).unwrap();
        let series: Vec<&serde_json::Value> = e["series"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|s| s[2] != "outline")
            .collect();
        let points: u64 = series.iter().map(|s| s[1].as_u64().unwrap()).sum();
        assert!(csv.starts_with("series,x,y\n"), "{data}");
        assert_eq!(csv.lines().count() as u64, points + 1, "{data}");
        assert!(md.contains(&format!("]({data})")) && html.contains(&format!("href=\"{data}\"")));
        // Every series of a multi-series chart has its own style, drawn in the SVG.
        let styles: std::collections::HashSet<&str> =
            series.iter().map(|s| s[2].as_str().unwrap()).collect();
        assert_eq!(styles.len(), series.len(), "{rel}: styles {styles:?}");
        for d in styles.iter().filter_map(|s| dash_of(s)) {
            assert!(
                svg.contains(&format!("stroke-dasharray=\"{d}\"")),
                "{rel}: dash {d}"
            );
        }
    }

    // Fig. 10's coupled path keeps its curvature: sub-pixel y coordinates.
    let svg = std::fs::read_to_string(out.join("fig10/far-field-path-com.svg")).unwrap();
    let doc = roxmltree::Document::parse(&svg).unwrap();
    let coupled = doc
        .descendants()
        .filter(|n| n.tag_name().name() == "polyline" && n.attribute("stroke") == Some("#1F77B4"))
        .map(|n| n.attribute("points").unwrap().split_whitespace().count())
        .max()
        .unwrap();
    assert!(
        coupled > 500,
        "the coupled path holds its samples ({coupled})"
    );
    let ys: std::collections::BTreeSet<String> = doc
        .descendants()
        .filter(|n| n.tag_name().name() == "polyline" && n.attribute("stroke") == Some("#1F77B4"))
        .flat_map(|n| {
            n.attribute("points")
                .unwrap()
                .split_whitespace()
                .map(|p| p.split(',').nth(1).unwrap().to_string())
                .collect::<Vec<_>>()
        })
        .collect();
    assert!(ys.len() >= 100, "{} distinct y coordinates", ys.len());

    // Shape-driven displacement of fig. 5, against the two runs' final configurations.
    assert!(md.contains("shape-driven displacement"));
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let row = report["locomotion"]
        .as_array()
        .unwrap()
        .iter()
        .find(|l| l["scenario"] == "fig05" && l["added_mass"] == "far-field")
        .expect("fig05 far-field locomotion");
    let method = hydroring::harness::report::matrix::quick_method(
        &hydroring::harness::load_method(&loose).unwrap(),
        &hydroring::harness::report::matrix::QuickSettings::default(),
    );
    let fig05 = common::figure("fig05");
    let com = |v, mapping| {
        let r = common::run(&fig05, method.clone(), v, mapping, "far-field");
        let q = &r.summary.final_state.q;
        let (ring, mut c, mut m) = (&fig05.ring, [0.0, 0.0], 0.0);
        for (x, a) in ring.centres(q).iter().zip(&ring.radii) {
            c = [c[0] + a * a * x[0], c[1] + a * a * x[1]];
            m += a * a;
        }
        [c[0] / m, c[1] / m]
    };
    use hydroring::model::{LockedMomentum, Variant};
    let a = com(Variant::Coupled, LockedMomentum::Total);
    let b = com(Variant::Locked, LockedMomentum::Total);
    let expected = (a[0] - b[0]).hypot(a[1] - b[1]);
    let got = row["shape_driven_displacement"].as_f64().unwrap();
    assert!(
        (got - expected).abs() <= 1e-12,
        "report {got}, recomputed {expected}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 12: `zero_momentum = true` makes the total linear momentum zero at t = 0 under both
/// added-mass models; under the exact added mass fig. 11 then needs a ring-centre velocity near
/// (−0.0314, 0.0038), where the caption gives (−0.03, 0).
#[test]
fn zero_momentum_initial_data_have_no_linear_momentum() {
    use hydroring::added_mass::{Model, Order};
    use hydroring::model::{System, Variant};
    for name in ["fig11-zero-p", "fig12-zero-p"] {
        let sc = common::figure(name);
        assert!(sc.zero_momentum, "{name}");
        for model in [Model::FarField, Model::Multipole] {
            let am = model.build(Order::Auto);
            for v in [Variant::Coupled, Variant::Decoupled] {
                let sys = v.system(&sc.ring, &am);
                let init = sc.initial_for(v, &am).unwrap();
                let p = sys.momentum(&init.q, &init.qdot).unwrap();
                let norm = p[0].hypot(p[1]);
                assert!(norm < 1e-12, "{name} {model} {v:?}: |p(0)| = {norm:e}");
            }
        }
    }
    let sc = common::figure("fig11-zero-p");
    let am = Model::Multipole.build(Order::Auto);
    let init = sc.initial_for(Variant::Coupled, &am).unwrap();
    assert!(
        (init.qdot[0] + 0.0314).abs() < 5e-4 && (init.qdot[1] - 0.0038).abs() < 5e-4,
        "centre velocity {:?}",
        &init.qdot[..2]
    );
    let caption = common::figure("fig11");
    let sys = System::new(caption.ring.clone(), am.clone());
    let c = caption.initial_for(Variant::Coupled, &am).unwrap();
    let p = sys.momentum(&c.q, &c.qdot).unwrap();
    assert!(p[0].hypot(p[1]) > 1e-2, "the caption's data carry momentum");
}

/// Issue 15: the long-time study of a (non-quick) report on figs. 2, 4a and 4b, far-field only
/// and to t = 12000 to stay cheap: the fitted growth rate of fig. 4b's window means agrees with
/// the Floquet rate of its periodic orbit within 10 %, the two methods agree, report.json
/// carries the study and fig. 4b's verdict names both windows.
#[test]
fn long_time_study_fits_the_floquet_rate_and_names_both_windows() {
    let dir = temp("long");
    let (sc, me) = (dir.join("scenarios"), dir.join("methods"));
    std::fs::create_dir_all(&sc).unwrap();
    std::fs::create_dir_all(&me).unwrap();
    for f in ["fig02", "fig04a", "fig04b"] {
        let name = format!("{f}.toml");
        std::fs::copy(
            root().join("validation/figures").join(&name),
            sc.join(&name),
        )
        .unwrap();
    }
    std::fs::copy(root().join("methods/rk45.toml"), me.join("rk45.toml")).unwrap();
    let settings = dir.join("report.toml");
    std::fs::write(
        &settings,
        "conservation_plots = []\n[work_precision]\nscenarios = []\n\
         [[cap]]\nadded_mass = [\"multipole\"]\nt_end = 5\nreason = \"test budget\"\n\
         [long_time]\nfloquet = [\"far-field\"]\n\
         [[long_time.method]]\nname = \"g6\"\nintegrator = \"gauss6\"\ndt = 0.3\n\
         [[long_time.runs]]\nadded_mass = \"far-field\"\nmethods = [\"g6\", \"rk45\"]\nt_end = 12000\n",
    )
    .unwrap();
    let out = dir.join("out");
    let p = |p: &Path| p.to_str().unwrap().to_string();
    let o = run(&[
        "report",
        "--scenarios",
        &p(&sc),
        "--methods",
        &p(&me),
        "--settings",
        &p(&settings),
        "--out",
        &p(&out),
    ]);
    assert_eq!(code(&o), 0, "{}", text(&o));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let lt = &json["long_time"];
    let runs = lt["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 6, "3 scenarios x 2 methods");
    assert!(
        runs.iter().any(|r| r["reused"] == true),
        "fig04a's long runs are fig02's"
    );
    let rate = |r: &serde_json::Value| r["series"]["fit"]["rate"].as_f64();
    let fig04b: Vec<&serde_json::Value> =
        runs.iter().filter(|r| r["scenario"] == "fig04b").collect();
    let pred = lt["predictions"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["scenario"] == "fig04b")
        .expect("a Floquet prediction for fig04b");
    let floquet = pred["rate"].as_f64().expect("an orbit");
    for r in &fig04b {
        let fitted = rate(r).expect("an exponential regime");
        assert!(
            (fitted - floquet).abs() < 0.1 * floquet,
            "{}: fitted {fitted:e} vs Floquet {floquet:e}",
            r["method"]
        );
    }
    let dev = fig04b[1]["max_deviation_from_primary"].as_f64().unwrap();
    let top = fig04b[0]["series"]["mean_gamma1"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap().abs())
        .fold(0.0, f64::max);
    assert!(dev < 1e-3 * top, "rk45 vs Gauss6: {dev:e} of {top:e}");
    let v = lt["verdicts"]
        .as_array()
        .unwrap()
        .iter()
        .find(|v| v["scenario"] == "fig04b")
        .unwrap();
    assert_eq!(v["paper_window"], "reproduced", "{v}");
    assert_eq!(v["beyond"], "unstable", "{v}");
    let t = v["text"].as_str().unwrap();
    assert!(
        t.contains("reproduced over the paper's window (t ≤ 2500)")
            && t.contains("unstable beyond it")
            && t.contains("doubling time"),
        "{t}"
    );
    let md = std::fs::read_to_string(out.join("index.md")).unwrap();
    assert!(
        md.contains("## Long-time dynamics") && md.contains(t),
        "{md}"
    );
    for f in ["fig04b-linear.svg", "fig04b-log.svg"] {
        assert!(out.join("long_time").join(f).exists(), "{f}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_bad_long_time_setting_names_the_key() {
    let dir = temp("long-bad");
    let settings = dir.join("report.toml");
    std::fs::write(&settings, "[long_time]\nwindow = 0\n").unwrap();
    let o = run(&[
        "report",
        "--quick",
        "--settings",
        settings.to_str().unwrap(),
    ]);
    assert_eq!(code(&o), 2, "{}", text(&o));
    assert!(text(&o).contains("long_time.window"), "{}", text(&o));
    let _ = std::fs::remove_dir_all(&dir);
}
