//! Derived quantities of a run, shared by the claims ([`super::claims`]) and the plots
//! ([`super::plots`]). Units are the scaled ones of docs/model.md §1 (lengths in `a`, time in `1/ω_n`).
//!
//! - normal-mode projections `Γ = Vᵀ Θ`, `Γ̇ = Vᵀ Θ̇` (docs/model.md §6, the paper's eq. 6.1);
//! - the fig. 3 split of the angular momentum `h_Γ = ∂L/∂Γ̇1 = (Vᵀ p_Θ)₁` into the rotational part
//!   `h_rot = (VᵀMV)₁₁ Γ̇1` and the rest (paper eq. 6.3; note `h_Γ = ε h / √n` with docs/model.md's `h`);
//! - the forward running mean `h̄(t) = (1/T) ∫_t^{t+T} h(s) ds` of the paper's fig. 3;
//! - window means, least-squares lines, and the path statistics the verdicts rest on: the net
//!   displacement and the turning angle of a path smoothed over windows of a tenth of the run.

use super::run::RunResult;
#[cfg(doc)]
use super::run::RunSpec;
use super::scenario::measures::PathPoint;
use crate::error::Result;
use crate::model::System;
use nalgebra::DVector;

/// Output times of a run.
pub fn times(r: &RunResult) -> Vec<f64> {
    r.output.samples.iter().map(|s| s.t).collect()
}

/// `Γ_i(t_k)` as `g[i][k]` (mode i + 1 of [`crate::model::Ring::modes`]).
pub fn gamma(r: &RunResult) -> Vec<Vec<f64>> {
    project(r, |o| &o.q)
}

/// `Γ̇_i(t_k)` as `g[i][k]`.
pub fn gamma_dot(r: &RunResult) -> Vec<Vec<f64>> {
    project(r, |o| &o.qdot)
}

fn project(r: &RunResult, pick: impl Fn(&crate::model::Observation) -> &Vec<f64>) -> Vec<Vec<f64>> {
    let ring = &r.spec.scenario.ring;
    let (n, o) = (ring.n, ring.offset());
    let v = ring.modes();
    let mut g = vec![Vec::with_capacity(r.output.samples.len()); n];
    for s in &r.output.samples {
        let th = DVector::from_column_slice(&pick(&s.obs)[o..o + n]);
        let p = v.transpose() * th;
        for (gi, x) in g.iter_mut().zip(p.iter()) {
            gi.push(*x);
        }
    }
    g
}

/// Mean cylinder arc displacement `Θ̄ = Σ Θ_i / n` at every sample; the ring's rotation angle is
/// `ε Θ̄` radians.
pub fn mean_theta(r: &RunResult) -> Vec<f64> {
    let ring = &r.spec.scenario.ring;
    let o = ring.offset();
    r.output
        .samples
        .iter()
        .map(|s| s.obs.q[o..].iter().sum::<f64>() / ring.n as f64)
        .collect()
}

/// The fig. 3 angular momenta of a fixed ring at every sample: `(h_Γ, h_rot)` with
/// `h_Γ = (Vᵀ p_Θ)₁ = ∂L/∂Γ̇1` and `h_rot = (VᵀMV)₁₁ Γ̇1`. `M` is the coupled mass matrix of the
/// run's own added-mass model (a fresh copy of [`RunSpec::model_used`]: the decoupled model for
/// the decoupled variant), never one rebuilt from its name.
pub fn angular_momentum_split(r: &RunResult) -> Result<(Vec<f64>, Vec<f64>)> {
    let ring = &r.spec.scenario.ring;
    let (n, o) = (ring.n, ring.offset());
    let sys = System::new(ring.clone(), super::run::fresh(&r.spec.model_used()));
    let v = ring.modes();
    let v1 = v.column(0).into_owned();
    let (mut hg, mut hr) = (Vec::new(), Vec::new());
    for s in &r.output.samples {
        let m = sys.mass_matrix(&s.obs.q)?;
        let mt = m.view((o, o), (n, n)).into_owned();
        let m11 = v1.dot(&(&mt * &v1));
        let gd1 = v1.dot(&DVector::from_column_slice(&s.obs.qdot[o..]));
        hr.push(m11 * gd1);
        hg.push(v1.dot(&DVector::from_column_slice(&s.obs.p[o..])));
    }
    Ok((hg, hr))
}

/// Forward running mean `(1/T) ∫_t^{t+T} y ds` (trapezoidal rule on the samples) for every sample
/// time with `t + T ≤ t_end`; returns `(t, mean)` pairs.
pub fn running_mean(t: &[f64], y: &[f64], window: f64) -> Vec<(f64, f64)> {
    let n = t.len();
    if n < 2 {
        return Vec::new();
    }
    let mut cum = vec![0.0; n];
    for k in 1..n {
        cum[k] = cum[k - 1] + 0.5 * (y[k] + y[k - 1]) * (t[k] - t[k - 1]);
    }
    let integral_to = |s: f64| -> f64 {
        // Linear interpolation of the cumulative integral (exact for the trapezoid rule).
        let j = t.partition_point(|&x| x <= s).clamp(1, n - 1);
        let (t0, t1) = (t[j - 1], t[j]);
        let f = if t1 > t0 { (s - t0) / (t1 - t0) } else { 0.0 };
        let yi = y[j - 1] + f * (y[j] - y[j - 1]);
        cum[j - 1] + 0.5 * (y[j - 1] + yi) * (s - t0)
    };
    let t_end = t[n - 1];
    (0..n)
        .take_while(|&k| t[k] + window <= t_end * (1.0 + 1e-12))
        .map(|k| (t[k], (integral_to(t[k] + window) - cum[k]) / window))
        .collect()
}

/// Mean of `y` over the samples with `t ∈ [a, b]`.
pub fn window_mean(t: &[f64], y: &[f64], a: f64, b: f64) -> f64 {
    let (mut s, mut c) = (0.0, 0usize);
    for (ti, yi) in t.iter().zip(y) {
        if *ti >= a - 1e-12 && *ti <= b + 1e-12 {
            s += yi;
            c += 1;
        }
    }
    if c == 0 {
        f64::NAN
    } else {
        s / c as f64
    }
}

/// Least-squares line `y ≈ a + b t`: `(slope b, intercept a, R²)`.
pub fn linear_fit(t: &[f64], y: &[f64]) -> (f64, f64, f64) {
    let n = t.len() as f64;
    let mt = t.iter().sum::<f64>() / n;
    let my = y.iter().sum::<f64>() / n;
    let (mut stt, mut sty, mut syy) = (0.0, 0.0, 0.0);
    for (ti, yi) in t.iter().zip(y) {
        stt += (ti - mt) * (ti - mt);
        sty += (ti - mt) * (yi - my);
        syy += (yi - my) * (yi - my);
    }
    let b = if stt > 0.0 { sty / stt } else { 0.0 };
    let r2 = if syy > 0.0 && stt > 0.0 {
        sty * sty / (stt * syy)
    } else {
        0.0
    };
    (b, my - b * mt, r2)
}

/// The path `(x, y)` of `point` at every sample.
pub fn path(r: &RunResult, point: PathPoint) -> Vec<[f64; 2]> {
    r.output
        .samples
        .iter()
        .map(|s| match point {
            PathPoint::CentreOfMass => s.obs.centre_of_mass,
            PathPoint::RingCentre => s.obs.ring_centre,
        })
        .collect()
}

/// Number of smoothed points of [`PathStats`].
pub const PATH_POINTS: usize = 10;

/// A path smoothed by averaging over windows of a tenth of the run, and what the verdicts read
/// from it.
#[derive(Debug, Clone, PartialEq)]
pub struct PathStats {
    /// `P_k`, k = 0..9: mean position over the window of length `t_end/10` centred at
    /// `t_end/20 + k · (9/10) t_end / 9` (so `P_0` averages the first tenth, `P_9` the last).
    pub smoothed: Vec<[f64; 2]>,
    /// Net displacement `|P_9 − P_0|` (units a).
    pub displacement: f64,
    /// Length of the smoothed polygon `Σ |P_{k+1} − P_k|`.
    pub length: f64,
    /// Signed angle (degrees) between the chords `P_0 → P_3` and `P_6 → P_9`; `None` when either
    /// chord is shorter than 1e-9.
    pub turning_deg: Option<f64>,
}

/// [`PathStats`] of a sampled path.
pub fn path_stats(t: &[f64], p: &[[f64; 2]]) -> PathStats {
    let t_end = *t.last().unwrap_or(&0.0);
    let w = t_end / PATH_POINTS as f64;
    let xs: Vec<f64> = p.iter().map(|v| v[0]).collect();
    let ys: Vec<f64> = p.iter().map(|v| v[1]).collect();
    let smoothed: Vec<[f64; 2]> = (0..PATH_POINTS)
        .map(|k| {
            let c = w / 2.0 + k as f64 * (t_end - w) / (PATH_POINTS - 1) as f64;
            [
                window_mean(t, &xs, c - w / 2.0, c + w / 2.0),
                window_mean(t, &ys, c - w / 2.0, c + w / 2.0),
            ]
        })
        .collect();
    let d = |a: [f64; 2], b: [f64; 2]| (b[0] - a[0]).hypot(b[1] - a[1]);
    let last = PATH_POINTS - 1;
    let displacement = d(smoothed[0], smoothed[last]);
    let length = smoothed.windows(2).map(|w| d(w[0], w[1])).sum();
    let c1 = [
        smoothed[3][0] - smoothed[0][0],
        smoothed[3][1] - smoothed[0][1],
    ];
    let c2 = [
        smoothed[last][0] - smoothed[6][0],
        smoothed[last][1] - smoothed[6][1],
    ];
    let turning_deg = (c1[0].hypot(c1[1]) > 1e-9 && c2[0].hypot(c2[1]) > 1e-9).then(|| {
        (c1[0] * c2[1] - c1[1] * c2[0])
            .atan2(c1[0] * c2[0] + c1[1] * c2[1])
            .to_degrees()
    });
    PathStats {
        smoothed,
        displacement,
        length,
        turning_deg,
    }
}

/// `|X_com(t_end) − X_com(0)|` of a run: how far its centre of mass ends from its start
/// (units a; the endpoints, not the smoothed path of [`PathStats`]).
pub fn end_to_end_displacement(r: &RunResult) -> f64 {
    let (a, b) = (
        r.output.initial.centre_of_mass,
        r.output.last.centre_of_mass,
    );
    (b[0] - a[0]).hypot(b[1] - a[1])
}

/// Shape-driven displacement `|X_com,coupled(t_end) − X_com,locked(t_end)|` (units a): how far
/// the deformable ring ends up from the rigid ring (locked variant, `total` momentum mapping)
/// started from the same positions with the same total momentum of bodies + fluid, so what the
/// shape changes add to coasting. NaN when the final times differ.
pub fn shape_driven_displacement(coupled: &RunResult, locked: &RunResult) -> f64 {
    if coupled.spec.t_end != locked.spec.t_end {
        return f64::NAN;
    }
    let (a, b) = (
        coupled.output.last.centre_of_mass,
        locked.output.last.centre_of_mass,
    );
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// Largest distance between two paths at equal sample index (over the common samples).
pub fn path_difference(a: &[[f64; 2]], b: &[[f64; 2]]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(p, q)| (p[0] - q[0]).hypot(p[1] - q[1]))
        .fold(0.0, f64::max)
}

/// Largest `|y|`.
pub fn max_abs(y: &[f64]) -> f64 {
    y.iter().fold(0.0, |m, v| m.max(v.abs()))
}

/// `max y − min y`.
pub fn range(y: &[f64]) -> f64 {
    let (lo, hi) = y
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        });
    if hi >= lo {
        hi - lo
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn running_mean_of_a_line_is_its_midpoint_value() {
        let t: Vec<f64> = (0..101).map(|k| k as f64 * 0.1).collect();
        let y: Vec<f64> = t.iter().map(|x| 2.0 * x + 1.0).collect();
        let m = running_mean(&t, &y, 2.05);
        assert_eq!(m.len(), 80);
        for (ti, mi) in m {
            assert!((mi - (2.0 * (ti + 1.025) + 1.0)).abs() < 1e-12, "{ti} {mi}");
        }
    }

    #[test]
    fn straight_and_turning_paths() {
        let t: Vec<f64> = (0..1001).map(|k| k as f64 * 0.1).collect();
        let line: Vec<[f64; 2]> = t.iter().map(|&x| [x * 0.05, 0.0]).collect();
        let s = path_stats(&t, &line);
        assert!((s.displacement - 0.05 * 90.0).abs() < 1e-9);
        assert!(s.turning_deg.unwrap().abs() < 1e-9);
        // A quarter circle: the smoothed points sit at 4.5°, 13.5°, …, 85.5°, so the chords
        // P0→P3 and P6→P9 point 18° + 90° and 72° + 90°: they differ by 54°.
        let arc: Vec<[f64; 2]> = t
            .iter()
            .map(|&x| {
                let a = x / 100.0 * std::f64::consts::FRAC_PI_2;
                [a.sin(), 1.0 - a.cos()]
            })
            .collect();
        let s = path_stats(&t, &arc);
        assert!((s.turning_deg.unwrap() - 54.0).abs() < 1e-6, "{s:?}");
    }

    #[test]
    fn linear_fit_recovers_a_line() {
        let t = [0.0, 1.0, 2.0, 3.0];
        let (b, a, r2) = linear_fit(&t, &[1.0, 3.0, 5.0, 7.0]);
        assert!((b - 2.0).abs() < 1e-14 && (a - 1.0).abs() < 1e-14 && (r2 - 1.0).abs() < 1e-14);
    }
}
