//! Swimming by shape change (docs/model.md §9) against the geometric-phase theory: a reciprocal
//! stroke gives no net motion, a small loop gives the curvature of the mechanical connection
//! times its signed area (∝ amplitude²), running the loop backwards reverses the rotation, under
//! the far-field and the exact (multipole) added mass; the conservation laws under actuation.

use hydroring::added_mass::{Model, Order};
use hydroring::harness::run::gait::GaitSummary;
use hydroring::harness::{execute, RunResult, RunSpec, Scenario};
use hydroring::integrators::{Kind, MethodConfig};
use hydroring::model::{connection, GaitSystem, Variant};

/// The fig. 5 ring (free, ε = 0.5, α = 0, 19π/24, 29π/24, k = 1, 30, 1) or a fixed ring of
/// equal spacing, with the gait `gamma` of period 2π over `cycles` cycles.
fn scenario(ring: &str, gamma: [&str; 2], cycles: usize) -> Scenario {
    let alpha = if ring == "free" {
        r#"[0, "19*pi/24", "29*pi/24"]"#
    } else {
        r#"[0, "2*pi/3", "4*pi/3"]"#
    };
    let text = format!(
        r#"
        [system]
        n = 3
        epsilon = 0.5
        alpha = {alpha}
        springs = [1, 30, 1]
        ring = "{ring}"
        [gait]
        gamma = ["{}", "{}"]
        period = "2*pi"
        [run]
        t_end = "{cycles}*2*pi"
        samples = 11
        "#,
        gamma[0], gamma[1]
    );
    let table: toml::Table = toml::from_str(&text).unwrap();
    Scenario::from_table(table, "gait-test.toml").unwrap_or_else(|e| panic!("{e}"))
}

fn method(kind: Kind, tol: Option<f64>, dt: Option<f64>) -> MethodConfig {
    MethodConfig {
        name: format!("{kind:?}"),
        integrator: kind,
        rtol: tol,
        atol: tol.map(|t| t * 1e-2),
        dt,
        ..MethodConfig::of_kind(kind)
    }
}

fn tight() -> MethodConfig {
    method(Kind::Rk45, Some(1e-12), None)
}

fn run(sc: &Scenario, m: MethodConfig, model: Model) -> RunResult {
    let mut spec = RunSpec::new(sc.clone(), m, Variant::Coupled);
    spec.added_mass = model.build(Order::Auto);
    execute(&spec).unwrap_or_else(|e| panic!("{e}"))
}

fn gait(r: &RunResult) -> &GaitSummary {
    r.summary
        .gait
        .as_ref()
        .expect("a gait run has a gait summary")
}

const MODELS: [Model; 2] = [Model::FarField, Model::Multipole];

/// (a) A reciprocal stroke (a one-dimensional path in shape space) moves the ring nowhere: the
/// connection integrates to a function of the shape, which returns (the scallop theorem).
#[test]
fn reciprocal_stroke_gives_no_net_motion() {
    for model in MODELS {
        for ring in ["free", "fixed"] {
            let sc = scenario(ring, ["0.2*sin(t)", "0.1*sin(t)"], 2);
            let g = gait(&run(&sc, tight(), model)).clone();
            let d = g.displacement_per_cycle.unwrap();
            let rot = g.rotation_per_cycle.unwrap();
            assert!(d[0].hypot(d[1]) < 1e-11, "{model:?} {ring}: {d:?}");
            assert!(rot.abs() < 1e-11, "{model:?} {ring}: rotation {rot:e}");
        }
    }
}

/// The predicted ring-centre step and rotation per cycle from the connection's curvature.
fn predicted(sc: &Scenario, model: Model) -> ([f64; 2], f64) {
    let g = sc.gait.as_ref().unwrap();
    let sys = hydroring::model::System::new(sc.ring.clone(), model.build(Order::Auto));
    let gs = GaitSystem::new(sys, g.gait.clone()).unwrap();
    let ds = connection::predicted_step(&gs, &g.free).unwrap();
    let n = sc.ring.n as f64;
    let rot = sc.ring.epsilon * ds[ds.len() - 1] / n.sqrt();
    if ds.len() == 3 {
        ([ds[0], ds[1]], rot)
    } else {
        ([0.0, 0.0], rot)
    }
}

/// (b) At small amplitude the motion per cycle of a loop is the curvature of the mechanical
/// connection times the loop's signed area, so it grows as amplitude². The next terms: the
/// rotation's is O(a²) relative (it depends on the loop alone, and the circle is symmetric about
/// its mean shape), the step's O(a) (the orientation changes within the cycle, and the start
/// point breaks the symmetry), so halving a halves the step's relative error and quarters the
/// rotation's, and the Richardson limit a → 0 of the step per unit area is the prediction.
#[test]
fn small_loops_follow_the_curvature_times_the_area() {
    for model in MODELS {
        let (mut e_step, mut e_rot, mut per_area) = (Vec::new(), Vec::new(), Vec::new());
        let mut pred_area = [0.0; 2];
        for a in [0.2, 0.1, 0.05] {
            let gamma = [format!("{a}*sin(t)"), format!("{a}*cos(t)")];
            let sc = scenario("free", [&gamma[0], &gamma[1]], 1);
            let g = gait(&run(&sc, tight(), model)).clone();
            let (d_pred, r_pred) = predicted(&sc, model);
            let d = g.ring_displacement_per_cycle.unwrap();
            let r = g.rotation_per_cycle.unwrap();
            let e_d = (d[0] - d_pred[0]).hypot(d[1] - d_pred[1]) / d_pred[0].hypot(d_pred[1]);
            let e_r = (r - r_pred).abs() / r_pred.abs();
            println!(
                "{model:?} a = {a}: step {d:?} predicted {d_pred:?} ({e_d:.2e}); rotation {r:e} \
                 predicted {r_pred:e} ({e_r:.2e})"
            );
            e_step.push(e_d);
            e_rot.push(e_r);
            per_area.push([d[0] / (a * a), d[1] / (a * a)]);
            pred_area = [d_pred[0] / (a * a), d_pred[1] / (a * a)];
        }
        for k in 0..2 {
            let q = e_step[k + 1] / e_step[k];
            assert!((0.4..0.6).contains(&q), "{model:?}: step errors {e_step:?}");
            assert!(
                e_rot[k + 1] < 0.3 * e_rot[k],
                "{model:?}: rotation errors {e_rot:?}"
            );
        }
        assert!(e_rot[2] < 1e-4, "{model:?}: rotation errors {e_rot:?}");
        let lim = [
            2.0 * per_area[2][0] - per_area[1][0],
            2.0 * per_area[2][1] - per_area[1][1],
        ];
        let e_lim =
            (lim[0] - pred_area[0]).hypot(lim[1] - pred_area[1]) / pred_area[0].hypot(pred_area[1]);
        println!("{model:?}: a → 0 step per a² {lim:?}, predicted {pred_area:?} ({e_lim:.2e})");
        assert!(e_lim < 0.01, "{model:?}: {e_lim:e}");
    }
}

/// (c) Running the loop backwards inverts the holonomy: the rotation per cycle changes sign
/// exactly (to the integration tolerance), on the free and on the fixed ring.
#[test]
fn reversed_loop_reverses_the_rotation() {
    for model in MODELS {
        for ring in ["free", "fixed"] {
            let fwd = scenario(ring, ["0.2*sin(t)", "0.2*cos(t)"], 2);
            let rev = scenario(ring, ["0.2*sin(-t)", "0.2*cos(-t)"], 2);
            let rf = gait(&run(&fwd, tight(), model)).rotation_per_cycle.unwrap();
            let rr = gait(&run(&rev, tight(), model)).rotation_per_cycle.unwrap();
            println!("{model:?} {ring}: forward {rf:e}, backward {rr:e}");
            assert!(
                rf.abs() > 1e-6,
                "{model:?} {ring}: no rotation to reverse ({rf:e})"
            );
            assert!(
                (rf + rr).abs() < 1e-9 * rf.abs().max(1e-3),
                "{model:?} {ring}: {rf:e} {rr:e}"
            );
        }
    }
}

/// The conservation laws under the actuation: bodies + fluid keep p_x, p_y, h (to round-off
/// for the symplectic methods, to the tolerance for RK), and E − E0 = W.
#[test]
fn momenta_are_conserved_and_work_balances_energy() {
    let sc = scenario("free", ["0.2*sin(t)", "0.2*cos(t)"], 2);
    let cases = [
        (
            method(Kind::VariationalMidpoint, None, Some(0.01)),
            1e-13,
            1e-4,
        ),
        (method(Kind::Variational, None, Some(0.01)), 1e-13, 1e-4),
        (method(Kind::Rk45, Some(1e-12), None), 1e-11, 1e-9),
        (method(Kind::Dop853, Some(1e-10), None), 1e-11, 1e-9),
    ];
    for (m, momentum_tol, balance_tol) in cases {
        let name = m.name.clone();
        let r = run(&sc, m, Model::FarField);
        let drift = r.summary.invariants.max_abs_drift;
        let g = gait(&r);
        println!(
            "{name}: drift h {:e} px {:e} py {:e}; balance {:e}",
            drift.h,
            drift.px.unwrap(),
            drift.py.unwrap(),
            g.energy_balance_error
        );
        assert!(drift.h < momentum_tol, "{name}: h drift {:e}", drift.h);
        assert!(drift.px.unwrap() < momentum_tol && drift.py.unwrap() < momentum_tol);
        assert!(
            g.energy_balance_error < balance_tol,
            "{name}: {:e}",
            g.energy_balance_error
        );
        // The energy is not conserved: the actuators do work within the cycle.
        assert!(drift.energy > 1e-3, "{name}: E drift {:e}", drift.energy);
    }
}

/// The discrete gradient method conserves an energy a gait does not: it refuses.
#[test]
fn discrete_gradient_refuses_a_gait() {
    let sc = scenario("free", ["0.2*sin(t)", "0.2*cos(t)"], 1);
    let spec = RunSpec::new(
        sc,
        method(Kind::DiscreteGradient, None, Some(0.01)),
        Variant::Coupled,
    );
    let e = execute(&spec).unwrap_err().to_string();
    assert!(e.contains("discrete") && e.contains("gait"), "{e}");
}

/// Bad gait input is an input error naming `gait.…`.
#[test]
fn bad_gaits_name_the_key() {
    let base = |gait: &str, initial: &str| {
        format!(
            "[system]\nn = 3\nepsilon = 0.5\nsprings = 1\n[gait]\n{gait}\n{initial}\n[run]\nt_end = 1\n"
        )
    };
    let cases = [
        (
            base("gamma = [\"sin(t)\"]\nperiod = \"2*pi\"", ""),
            "gait.gamma",
        ),
        (
            base("gamma = [\"sin(t)\", \"t\"]\nperiod = \"2*pi\"", ""),
            "gait.gamma[2]",
        ),
        (
            base("gamma = [\"sin(t)\", \"ln(t)\"]\nperiod = \"2*pi\"", ""),
            "gait.gamma[2]",
        ),
        (
            base("gamma = [\"sin(t)\", \"0\"]\nperiod = 0", ""),
            "gait.period",
        ),
        (base("gamma = [\"sin(t)\", \"0\"]", ""), "gait.period"),
        (
            base(
                "gamma = [\"0.1\", \"0\"]\nperiod = 1",
                "[initial]\ntheta = [0.3, 0, 0]",
            ),
            "gait.gamma",
        ),
        (
            base(
                "gamma = [\"sin(t)\", \"0\"]\nperiod = \"2*pi\"",
                "[initial]\ntheta_dot = [0, 0, 0]",
            ),
            "gait.gamma",
        ),
    ];
    for (text, key) in cases {
        let table: toml::Table = toml::from_str(&text).unwrap();
        let e = Scenario::from_table(table, "bad.toml").unwrap_err();
        assert_eq!(e.exit_code(), 2, "{e}");
        assert!(e.to_string().contains(&format!("{key}:")), "{key}: {e}");
    }
}
