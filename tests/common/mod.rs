//! Shared helpers for the integration tests.
#![allow(dead_code)]

use hydroring::added_mass::AddedMass;
use hydroring::added_mass::{Model, Order};
use hydroring::error::Result;
use hydroring::harness::{execute, RunResult, RunSpec, Scenario};
use hydroring::integrators::{Kind, MethodConfig};
use hydroring::model::{LockedMomentum, Ring, RingKind, System, Variant};
use nalgebra::DMatrix;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::sync::Arc;

pub fn figure(name: &str) -> Scenario {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("validation/figures")
        .join(format!("{name}.toml"));
    Scenario::load(&p).unwrap_or_else(|e| panic!("{e}"))
}

pub fn rk45(rtol: f64, atol: f64) -> MethodConfig {
    MethodConfig {
        name: "rk45".into(),
        integrator: Kind::Rk45,
        rtol: Some(rtol),
        atol: Some(atol),
        ..MethodConfig::default()
    }
}

pub fn run(
    sc: &Scenario,
    method: MethodConfig,
    variant: Variant,
    mapping: LockedMomentum,
    model: &str,
) -> RunResult {
    let mut spec = RunSpec::new(sc.clone(), method, variant);
    spec.locked_momentum = mapping;
    spec.added_mass = Model::parse(model)
        .expect("registered model")
        .build(Order::Auto);
    execute(&spec).unwrap_or_else(|e| panic!("{} {:?}: {e}", sc.name, variant))
}

/// Every sampled configuration of a run has a symmetric positive-definite mass matrix.
pub fn assert_mass_spd_along(r: &RunResult) {
    let sc = &r.spec.scenario;
    let model = hydroring::harness::run::fresh(&r.spec.added_mass);
    let sys = hydroring::model::System::new(sc.ring.clone(), model);
    for s in &r.output.samples {
        let m = sys.mass_matrix(&s.obs.q).unwrap();
        let asym = (&m - m.transpose()).amax();
        assert!(
            asym <= 1e-13 * m.amax(),
            "M not symmetric at t = {}: {asym:e}",
            s.t
        );
        let lmin = m.clone().symmetric_eigenvalues().min();
        assert!(
            lmin > 0.0,
            "M not positive definite at t = {}: λ_min = {lmin:e}",
            s.t
        );
    }
}

/// A random non-overlapping ring: n cylinders, unequal radii, jittered angles.
pub fn random_ring(rng: &mut ChaCha8Rng, n: usize, kind: RingKind) -> (Ring, Vec<f64>) {
    loop {
        let epsilon = rng.random_range(0.1..0.35);
        let radii: Vec<f64> = (0..n).map(|_| rng.random_range(0.5..1.0)).collect();
        let alpha: Vec<f64> = (0..n)
            .map(|i| {
                2.0 * std::f64::consts::PI * (i as f64 + rng.random_range(-0.15..0.15)) / n as f64
            })
            .collect();
        let springs: Vec<f64> = (0..n).map(|_| rng.random_range(0.5..5.0)).collect();
        let ring = Ring::new(epsilon, radii, alpha, springs, kind).unwrap();
        let mut q: Vec<f64> = (0..ring.dof())
            .map(|_| rng.random_range(-0.5..0.5))
            .collect();
        if kind == RingKind::Free {
            q[0] = rng.random_range(-3.0..3.0);
            q[1] = rng.random_range(-3.0..3.0);
        }
        let c = ring.centres(&q);
        let ok = (0..n).all(|i| {
            (i + 1..n).all(|j| {
                let d = ((c[i][0] - c[j][0]).powi(2) + (c[i][1] - c[j][1]).powi(2)).sqrt();
                d > 1.3 * (ring.radii[i] + ring.radii[j])
            })
        });
        if ok {
            return (ring, q);
        }
    }
}

pub fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

pub fn bin() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_hydroring"))
}

/// A fresh, empty directory `hydroring-CRATE-TAG-PID` in the temporary directory (CRATE: the
/// test file, so that test files running side by side never share one).
pub fn tmp(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "hydroring-{}-{tag}-{}",
        env!("CARGO_CRATE_NAME"),
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A path of the repository, as text.
pub fn repo(p: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join(p)
        .display()
        .to_string()
}

/// `hydroring ARGS`, run in the repository's root with standard input closed.
pub fn hydroring<S: AsRef<OsStr>>(args: &[S]) -> Output {
    Command::new(bin())
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdin(Stdio::null())
        .output()
        .expect("binary runs")
}

/// Standard error of a finished process, as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Exit status and standard error, after checking that the process neither panicked, nor
/// overflowed, nor was killed by a signal.
pub fn status(o: &Output) -> (i32, String) {
    let e = stderr(o);
    assert!(!e.contains("panicked") && !e.contains("overflow"), "{e}");
    (o.status.code().expect("exited, not killed by a signal"), e)
}

/// Make a FIFO at `p` (false where `mkfifo` is missing or fails).
pub fn mkfifo(p: &Path) -> bool {
    Command::new("mkfifo")
        .arg(p)
        .status()
        .is_ok_and(|s| s.success())
}

/// Central-difference Jacobian of the one-step map `y0 ↦ y1` (one step of `h` through the
/// public integrator) and the defect `max |Jᵀ Ω J − Ω|`.
pub fn symplectic_defect(map: &dyn Fn(&[f64]) -> Vec<f64>, y0: &[f64]) -> f64 {
    let m = y0.len();
    let d = m / 2;
    let delta = 1e-5;
    let mut jac = nalgebra::DMatrix::zeros(m, m);
    for j in 0..m {
        let (mut yp, mut ym) = (y0.to_vec(), y0.to_vec());
        yp[j] += delta;
        ym[j] -= delta;
        let (fp, fm) = (map(&yp), map(&ym));
        for i in 0..m {
            jac[(i, j)] = (fp[i] - fm[i]) / (2.0 * delta);
        }
    }
    let mut omega = nalgebra::DMatrix::zeros(m, m);
    for i in 0..d {
        omega[(i, d + i)] = 1.0;
        omega[(d + i, i)] = -1.0;
    }
    (jac.transpose() * &omega * &jac - omega).amax()
}

/// The system of a scenario and its initial state (far-field model).
pub fn system(sc: &Scenario, variant: Variant) -> (System, Vec<f64>) {
    let model = Model::FarField.build(Order::Auto);
    let sys = variant.system(&sc.ring, &model);
    let deformable = System::new(sc.ring.clone(), model.clone());
    let init = sc.initial_for(variant, &model).unwrap();
    let y0 = init
        .state(&sys, &deformable, LockedMomentum::Total)
        .unwrap();
    (sys, y0)
}

/// A far-field run of `method` to `t_end` with `samples` output samples.
pub fn run_until(
    sc: &Scenario,
    method: MethodConfig,
    variant: Variant,
    t_end: f64,
    samples: usize,
) -> RunResult {
    let mut spec = RunSpec::new(sc.clone(), method.clone(), variant);
    spec.t_end = t_end;
    spec.samples = samples;
    execute(&spec).unwrap_or_else(|e| panic!("{} {}: {e}", sc.name, method.name))
}

/// Least-squares slope of `log y` against `log x`.
pub fn slope(x: &[f64], y: &[f64]) -> f64 {
    let lx: Vec<f64> = x.iter().map(|v| v.ln()).collect();
    let ly: Vec<f64> = y.iter().map(|v| v.ln()).collect();
    let n = lx.len() as f64;
    let (mx, my) = (lx.iter().sum::<f64>() / n, ly.iter().sum::<f64>() / n);
    let sxy: f64 = lx.iter().zip(&ly).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = lx.iter().map(|a| (a - mx) * (a - mx)).sum();
    sxy / sxx
}

/// `hydroring report --quick` of the scenario files in `sc` with the method files in `me`
/// (reference `rk45-loose`, runs to `t_end`, no conservation plots, no work–precision study),
/// written into `dir/out`; the process output and that directory.
pub fn quick_report(dir: &Path, sc: &Path, me: &Path, t_end: f64) -> (Output, PathBuf) {
    let settings = dir.join("report.toml");
    std::fs::write(
        &settings,
        format!(
            "reference_method = \"rk45-loose\"\nconservation_plots = []\n[quick]\nt_end = {t_end}\n\
             [work_precision]\nscenarios = []\n"
        ),
    )
    .unwrap();
    let out = dir.join("out");
    let path = |p: &Path| p.to_str().unwrap().to_string();
    let o = Command::new(bin())
        .args([
            "report",
            "--quick",
            "--scenarios",
            &path(sc),
            "--methods",
            &path(me),
        ])
        .args(["--settings", &path(&settings), "--out", &path(&out)])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("binary runs");
    (o, out)
}

/// Delegates to a model without declaring `pairwise()`: forces the general path of `System` and `Rings`.
#[derive(Debug)]
pub struct Opaque(pub Arc<dyn AddedMass>);

impl AddedMass for Opaque {
    fn name(&self) -> &str {
        self.0.name()
    }
    fn matrix(&self, c: &[[f64; 2]], r: &[f64], m: &mut DMatrix<f64>) -> Result<()> {
        self.0.matrix(c, r, m)
    }
    fn matrix_and_derivatives(
        &self,
        c: &[[f64; 2]],
        r: &[f64],
        m: &mut DMatrix<f64>,
        dm: &mut Vec<DMatrix<f64>>,
    ) -> Result<()> {
        self.0.matrix_and_derivatives(c, r, m, dm)
    }
    fn kinetic_gradient(&self, c: &[[f64; 2]], r: &[f64], v: &[f64], g: &mut [f64]) -> Result<()> {
        self.0.kinetic_gradient(c, r, v, g)
    }
}

/// A ring of `n` cylinders with random radii, angles and springs, neighbours 3.5–5 radii apart.
pub fn spaced_ring(rng: &mut ChaCha8Rng, n: usize, kind: RingKind) -> Ring {
    let spacing = rng.random_range(3.5..5.0);
    let eps = 2.0 * (std::f64::consts::PI / n as f64).sin() / spacing;
    let radii = (0..n).map(|_| rng.random_range(0.6..1.4)).collect();
    let alpha = (0..n)
        .map(|i| 2.0 * std::f64::consts::PI * (i as f64 + rng.random_range(-0.1..0.1)) / n as f64)
        .collect();
    let springs = (0..n).map(|_| rng.random_range(0.5..30.0)).collect();
    Ring::new(eps, radii, alpha, springs, kind).unwrap()
}
