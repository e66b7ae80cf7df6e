//! The energy–momentum method on the locked ring (issue 23, docs/methods.md "The locked
//! ring"): the configuration space is the symmetry group, and theory says the rigid ring in the
//! fluid keeps `E`, `h`, `p_x`, `p_y` (Kirchhoff's equations); the method must keep all four to
//! round-off there too, on every locked run of the report, including the ones whose linear
//! momentum is zero or tiny, where the discrete gradient's correction is badly conditioned
//! (`κ' ∝ 1/|p|`). Also: the body-frame energy difference of the locked ring against the plain
//! difference of two energies, and the closed-form motion at `p_x = p_y = 0` (a uniform rotation,
//! `Θ̇` constant).

use hydroring::added_mass::{Model, Order};
use hydroring::dynamics::Mechanical;
use hydroring::harness::{execute, RunResult, RunSpec, Scenario};
use hydroring::integrators::driver::RunConfig;
use hydroring::integrators::energy_momentum::EnergyMomentum;
use hydroring::integrators::newton::NewtonOptions;
use hydroring::integrators::{Integrator, Kind, MethodConfig};
use hydroring::model::{LockedMomentum, System, Variant};

mod common;
use common::figure;

fn locked(sc: &Scenario, model: Model, mapping: LockedMomentum, t_end: f64) -> RunResult {
    let mut spec = RunSpec::new(
        sc.clone(),
        MethodConfig {
            dt: Some(0.01),
            ..MethodConfig::of_kind(Kind::EnergyMomentum)
        },
        Variant::Locked,
    );
    spec.added_mass = model.build(Order::Auto);
    spec.locked_momentum = mapping;
    spec.t_end = t_end;
    spec.samples = 11;
    execute(&spec).unwrap_or_else(|e| panic!("{} {mapping:?} {}: {e}", sc.name, model.name()))
}

/// The locked system of `sc` under `model` and its initial state for `mapping`.
fn locked_state(sc: &Scenario, model: Model, mapping: LockedMomentum) -> (System, Vec<f64>) {
    let am = model.build(Order::Auto);
    let sys = System::locked(sc.ring.clone(), am.clone());
    let deformable = System::new(sc.ring.clone(), am.clone());
    let init = sc.initial_for(Variant::Locked, &am).unwrap();
    let y0 = init.state(&sys, &deformable, mapping).unwrap();
    (sys, y0)
}

/// Largest deviations `(|ΔE|/E, |Δh|/max(1, |h|), |Δp_x|, |Δp_y|)` over every step.
fn deviations(inv: &hydroring::harness::run::InvariantSummary) -> [f64; 4] {
    let d = &inv.max_abs_drift;
    [
        inv.max_rel_drift.energy,
        d.h / inv.initial.h.abs().max(1.0),
        d.px.unwrap_or(0.0),
        d.py.unwrap_or(0.0),
    ]
}

/// The ten locked runs that failed before (Newton residual stalling or diverging: fig. 5/6
/// far-field total at t = 9.21, fig. 5/6 multipole bodies at 0.85, fig. 11 and 11-zero-p total,
/// fig. 12-zero-p total, fig. 12 far-field bodies at 0.01 … 0.42), to t = 20 (past every failure
/// time): all four invariants within 1e-13 (relative for E, h) of their initial values, as theory
/// says for the rigid ring (E ~ 1e-3 … 2.5, |h| up to 12.6 here).
#[test]
fn locked_runs_keep_all_four_invariants() {
    use LockedMomentum::{Bodies, Total};
    let runs = [
        ("fig05", Model::FarField, Total),
        ("fig05", Model::Multipole, Bodies),
        ("fig11", Model::FarField, Total),
        ("fig11-zero-p", Model::FarField, Total),
        ("fig11-zero-p", Model::Multipole, Total),
        ("fig12-zero-p", Model::FarField, Total),
        ("fig12-zero-p", Model::Multipole, Total),
        ("fig12", Model::FarField, Bodies),
    ];
    for (fig, model, mapping) in runs {
        let r = locked(&figure(fig), model, mapping, 20.0);
        let dev = deviations(&r.summary.invariants);
        eprintln!("{fig} {} {mapping:?}: {dev:?}", model.name());
        assert!(dev.iter().all(|&d| d <= 1e-13), "{fig}: {dev:?}");
    }
}

/// Theory at `p_x = p_y = 0`: the rigid ring's energy `½ Πᵀ M(0)⁻¹ Π` does not depend on `Θ`
/// when the body-frame linear momentum vanishes, so `p_Θ` and `Θ̇ = (M(0)⁻¹)_ΘΘ p_Θ` are
/// constant: `Θ(t) = Θ(0) + Θ̇(0) t` exactly. Fig. 12 with `zero_momentum` (total mapping:
/// `p = 0` up to rounding, 2e-16), t = 40 (4000 steps): `Θ` on the line within 1e-12 relative to
/// the angle turned, under both models.
#[test]
fn zero_momentum_locked_ring_rotates_uniformly() {
    let sc = figure("fig12-zero-p");
    for model in [Model::FarField, Model::Multipole] {
        let (sys, y0) = locked_state(&sc, model, LockedMomentum::Total);
        let mut v = vec![0.0; 3];
        sys.velocity(&y0[..3], &y0[3..], &mut v).unwrap();
        let r = locked(&sc, model, LockedMomentum::Total, 40.0);
        let theta = r.output.final_state[2];
        let expected = y0[2] + v[2] * 40.0;
        let err = (theta - expected).abs() / (v[2] * 40.0).abs();
        eprintln!(
            "{}: |p(0)| = {:.1e}, Θ(40) = {theta}, line {expected}, relative {err:.1e}",
            model.name(),
            y0[3].hypot(y0[4])
        );
        assert!(y0[3].hypot(y0[4]) <= 1e-14 && err <= 1e-12, "{err:e}");
    }
}

/// The body-frame energy difference (`Mechanical::energy_difference` of the locked ring,
/// src/model/locked_energy.rs) equals `H(y0 + d) − H(y0)` from two energies where that
/// difference is large against their rounding (a step of 0.3 in `Θ`, momenta changed by 10 %):
/// within 1e-12 relative, free ring under both models.
#[test]
fn body_frame_energy_difference_matches_two_energies() {
    let sc = figure("fig11");
    for model in [Model::FarField, Model::Multipole] {
        let (sys, y0) = locked_state(&sc, model, LockedMomentum::Bodies);
        let d = [0.2, -0.1, 0.3, 0.1 * y0[3], -0.1 * y0[4], 0.1 * y0[5]];
        let y1: Vec<f64> = y0.iter().zip(&d).map(|(a, b)| a + b).collect();
        let e = |y: &[f64]| sys.invariants(y, None).unwrap().energy;
        let plain = e(&y1) - e(&y0);
        let body = sys.energy_difference(0.0, 0.01, &y0, &d).unwrap().unwrap();
        eprintln!(
            "{}: two energies {plain:e}, body frame {body:e}",
            model.name()
        );
        assert!(
            (plain - body).abs() <= 1e-12 * plain.abs(),
            "{plain} {body}"
        );
        let deformable = System::new(sc.ring.clone(), model.build(Order::Auto));
        assert!(deformable.energy_difference(0.0, 0.01, &y0, &d).is_none());
    }
}

/// The locked ring with a small but nonzero linear momentum, `p_xy` of fig. 11's bodies mapping
/// scaled by `s` = 1e-3 … 1e-12 (where `κ'` of the discrete gradient grows like `1/|p|` and its
/// bound takes over): every run converges (t = 20, 2000 steps, far-field), `h`, `p_x`, `p_y`
/// within 1e-13 and the energy within 1e-13 relative.
#[test]
fn small_momentum_locked_ring_keeps_the_invariants() {
    let sc = figure("fig11");
    let (sys, y0) = locked_state(&sc, Model::FarField, LockedMomentum::Bodies);
    let em = EnergyMomentum {
        dt: 0.01,
        newton: NewtonOptions::default(),
    };
    for s in [1e-3, 1e-6, 1e-9, 1e-12] {
        let mut y = y0.clone();
        y[3] *= s;
        y[4] *= s;
        let out = em
            .integrate(&sys, &y, &RunConfig::new(20.0, 11))
            .unwrap_or_else(|e| panic!("s = {s}: {e}"));
        let e0 = sys.invariants(&y, None).unwrap().energy;
        let dr = &out.drift;
        let dev = [
            dr.energy / e0,
            dr.h,
            dr.px.unwrap_or(0.0),
            dr.py.unwrap_or(0.0),
        ];
        eprintln!("s = {s:e}: {dev:?}");
        assert!(dev.iter().all(|&d| d <= 1e-13), "s = {s}: {dev:?}");
    }
}
