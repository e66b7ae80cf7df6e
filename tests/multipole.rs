//! The multipole added-mass model (`src/added_mass/multipole/`, docs/model.md §3) against
//! independent expectations: the isolated cylinder, the closed-form two-cylinder series and the
//! docs/model.md table, the far-field asymptotics (fitted exponents), a much higher truncation order,
//! symmetry / positive definiteness / invariance identities, central finite differences, the
//! far-field positive-definiteness threshold on rings (`docs/added_mass.md`), and whole runs of
//! figs. 5 and 7 with the multipole model (conservation, docs/model.md §5).
//!
//! Run `cargo test --release --test multipole -- --nocapture` to see the measured numbers.

use hydroring::added_mass::multipole::{
    auto_order, auto_orders, pair_ratio, AUTO_TOLERANCE, MAX_ORDER,
};
use hydroring::added_mass::{
    by_name, AddedMass, FarField, Model, Multipole, Order, VelocityOutput, VelocityProblem,
};
use hydroring::integrators::Kind;
use hydroring::Error;
use nalgebra::DMatrix;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;

// ---------------------------------------------------------------------------------------------
// Helpers (independent of the code under test)
// ---------------------------------------------------------------------------------------------

/// Closed-form two-cylinder added mass (docs/model.md §3, "Exact values for two cylinders"): the
/// bipolar-coordinate image series, summed until the terms are below 1e-18 of the sum.
fn exact_two(a1: f64, a2: f64, d: f64, beta: f64) -> DMatrix<f64> {
    let c2 = (d * d - (a1 + a2).powi(2)) * (d * d - (a1 - a2).powi(2)) / (4.0 * d * d);
    let c = c2.sqrt();
    let (x1, x2) = ((c / a1).asinh(), (c / a2).asinh());
    let s = x1 + x2;
    let csch2 = |x: f64| 1.0 / x.sinh().powi(2);
    let sum = |f: &dyn Fn(f64) -> f64| {
        let mut acc = 0.0;
        for k in 1..1_000_000 {
            let t = f(k as f64);
            acc += t;
            if t < 1e-18 * acc {
                break;
            }
        }
        acc
    };
    let m11 = a1 * a1 + 2.0 * c2 * sum(&|k| csch2(x1 + k * s));
    let m22 = a2 * a2 + 2.0 * c2 * sum(&|k| csch2(x2 + k * s));
    let m12 = -2.0 * c2 * sum(&|k| csch2(k * s));
    let (cb, sb) = ((2.0 * beta).cos(), (2.0 * beta).sin());
    let b = [[cb, sb], [sb, -cb]];
    let mut m = DMatrix::zeros(4, 4);
    for r in 0..2 {
        m[(r, r)] = m11;
        m[(2 + r, 2 + r)] = m22;
        for s in 0..2 {
            m[(r, 2 + s)] = m12 * b[r][s];
            m[(2 + s, r)] = m12 * b[r][s];
        }
    }
    m
}

/// Two cylinders, the first at `p`, the second at distance `d` in direction `beta`.
fn pair(p: [f64; 2], d: f64, beta: f64) -> Vec<[f64; 2]> {
    vec![p, [p[0] + d * beta.cos(), p[1] + d * beta.sin()]]
}

/// `n` equal cylinders of radius `a` equally spaced on a ring of radius `r`, rotated by `phase`.
fn ring(n: usize, r: f64, phase: f64) -> Vec<[f64; 2]> {
    (0..n)
        .map(|i| {
            let t = 2.0 * PI * i as f64 / n as f64 + phase;
            [r * t.cos(), r * t.sin()]
        })
        .collect()
}

/// Ring radius at which neighbours of an `n`-ring are at centre distance `d`.
fn ring_radius(n: usize, d: f64) -> f64 {
    d / (2.0 * (PI / n as f64).sin())
}

/// A named layout: (name, centres, radii).
type Layout = (&'static str, Vec<[f64; 2]>, Vec<f64>);

fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

/// Random layout: radii in [0.3, 1], every pair at `d ≥ (a_i + a_j)(1 + gap)`, packed in a box.
fn random_layout(r: &mut ChaCha8Rng, n: usize, gap: f64) -> (Vec<[f64; 2]>, Vec<f64>) {
    let radii: Vec<f64> = (0..n).map(|_| r.random_range(0.3..1.0)).collect();
    let side = (2.5 * (n as f64).sqrt() + 1.0) * (1.0 + gap);
    let mut centres: Vec<[f64; 2]> = Vec::new();
    let mut tries = 0;
    while centres.len() < n {
        tries += 1;
        assert!(
            tries < 1_000_000,
            "random_layout: cannot place {n} cylinders with gap {gap}"
        );
        let k = centres.len();
        let c = [r.random_range(0.0..side), r.random_range(0.0..side)];
        let ok = centres
            .iter()
            .enumerate()
            .all(|(j, p)| (c[0] - p[0]).hypot(c[1] - p[1]) >= (radii[k] + radii[j]) * (1.0 + gap));
        if ok {
            centres.push(c);
        }
    }
    (centres, radii)
}

fn matrix(model: &dyn AddedMass, c: &[[f64; 2]], a: &[f64]) -> DMatrix<f64> {
    let mut m = DMatrix::zeros(0, 0);
    model.matrix(c, a, &mut m).unwrap();
    m
}

fn fixed(n: usize) -> Multipole {
    Multipole::new(Order::Fixed(n))
}

fn max_a2(a: &[f64]) -> f64 {
    a.iter().fold(0.0f64, |m, r| m.max(r * r))
}

fn min_eigenvalue(m: &DMatrix<f64>) -> f64 {
    let s = (m + m.transpose()) * 0.5;
    s.symmetric_eigenvalues().min()
}

/// Least-squares slope of `ln y` against `ln x`.
fn loglog_slope(x: &[f64], y: &[f64]) -> f64 {
    let lx: Vec<f64> = x.iter().map(|v| v.ln()).collect();
    let ly: Vec<f64> = y.iter().map(|v| v.ln()).collect();
    slope(&lx, &ly)
}

fn slope(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx).powi(2)).sum();
    sxy / sxx
}

/// Fourth-order central difference of `f` along centre coordinate `k` (`x_{k/2}` or `y_{k/2}`):
/// `[8 (f(h) − f(−h)) − (f(2h) − f(−2h))] / 12h`.
fn central_difference(
    f: impl Fn(&[[f64; 2]]) -> DMatrix<f64>,
    c: &[[f64; 2]],
    k: usize,
    h: f64,
) -> DMatrix<f64> {
    let at = |s: f64| {
        let mut cc = c.to_vec();
        cc[k / 2][k % 2] += s * h;
        f(&cc)
    };
    ((at(1.0) - at(-1.0)) * 8.0 - (at(2.0) - at(-2.0))) / (12.0 * h)
}

/// Max-abs of the 2×2 block `(i, j)`.
fn block_amax(m: &DMatrix<f64>, i: usize, j: usize) -> f64 {
    m.view((2 * i, 2 * j), (2, 2)).amax()
}

// ---------------------------------------------------------------------------------------------
// Exact values
// ---------------------------------------------------------------------------------------------

#[test]
fn one_cylinder_is_a_squared_identity() {
    for &(a, x, y) in &[(1.0, 0.0, 0.0), (0.37, -3.0, 12.5), (2.5, 1e3, -7.0)] {
        for order in [Order::Fixed(1), Order::Fixed(9), Order::Auto] {
            let model = Multipole::new(order);
            let (c, r) = ([[x, y]], [a]);
            let (mut m, mut dm) = (DMatrix::zeros(0, 0), Vec::new());
            model
                .matrix_and_derivatives(&c, &r, &mut m, &mut dm)
                .unwrap();
            let err = (&m - DMatrix::identity(2, 2) * (a * a)).amax();
            assert!(err <= 1e-15 * a * a, "a = {a}: |M − a²I| = {err:e}");
            assert_eq!(dm.len(), 2);
            assert!(dm.iter().all(|d| d.amax() == 0.0));
        }
    }
}

#[test]
fn two_cylinders_match_closed_form_series() {
    // (a1, a2, d): equal radii down to d/a = 2.1 and 2.02, unequal radii with gaps 2 %–100 %.
    let cases = [
        (1.0, 1.0, 2.02),
        (1.0, 1.0, 2.1),
        (1.0, 1.0, 2.5),
        (1.0, 1.0, 3.0),
        (1.0, 1.0, 6.0),
        (0.4, 0.4, 0.84),
        (1.0, 0.5, 1.53),
        (1.0, 0.5, 1.65),
        (1.0, 0.5, 3.0),
        (0.3, 1.0, 1.365),
        (1.0, 0.2, 1.26),
        (1.0, 0.2, 1.5),
        (2.0, 1.3, 3.6),
    ];
    let mut worst: f64 = 0.0;
    for &(a1, a2, d) in &cases {
        for beta in [0.0, 0.3, PI / 4.0, 2.0, -1.1] {
            let c = pair([0.7, -1.9], d, beta);
            let r = [a1, a2];
            let m = matrix(&Multipole::default(), &c, &r);
            let exact = exact_two(a1, a2, d, beta);
            let err = (&m - &exact).amax() / max_a2(&r);
            worst = worst.max(err);
            let n = Multipole::default().order_used(&c, &r).unwrap();
            assert!(
                err < 1e-11,
                "a = ({a1}, {a2}), d = {d}, β = {beta}: rel. error {err:e} at N = {n}"
            );
        }
    }
    println!("two cylinders vs closed form, auto order: worst relative error {worst:.2e}");
}

#[test]
fn two_cylinder_table_values_of_model_md() {
    // docs/model.md §3 table: d/a, m11, m12 (along the line of centres), far field −2(a/d)².
    let table = [
        (2.1, 1.2245831726, -0.5587113437),
        (2.5, 1.0772584876, -0.3388886767),
        (3.0, 1.0319255348, -0.2268559179),
        (4.0, 1.0089349126, -0.1256410594),
        (6.0, 1.0016340690, -0.0556036557),
    ];
    for &(d, m11, m12) in &table {
        let m = matrix(
            &Multipole::default(),
            &pair([0.0, 0.0], d, 0.0),
            &[1.0, 1.0],
        );
        // Ten decimals in the table: rounding error ≤ 5e-11.
        for (got, want, what) in [
            (m[(0, 0)], m11, "m11 xx"),
            (m[(1, 1)], m11, "m11 yy"),
            (m[(2, 2)], m11, "m22 xx"),
            (m[(0, 2)], m12, "m12 xx"),
            (m[(1, 3)], -m12, "m12 yy"),
        ] {
            assert!(
                (got - want).abs() <= 6e-11,
                "d/a = {d}: {what} = {got:.12} vs table {want:.10}"
            );
        }
        assert!(m[(0, 1)].abs() < 1e-15 && m[(0, 3)].abs() < 1e-15);
        println!(
            "d/a = {d}: m11 = {:.10}, m12 = {:.10}",
            m[(0, 0)],
            m[(0, 2)]
        );
    }
}

// ---------------------------------------------------------------------------------------------
// Far field
// ---------------------------------------------------------------------------------------------

/// Fitted exponents of `max |self block − a²I|` and `max |off-diagonal block − far field|`
/// against the scale `s` of the layout (`centres · s`).
fn far_field_exponents(c: &[[f64; 2]], r: &[f64]) -> (f64, f64) {
    let scales: Vec<f64> = (0..7).map(|k| 8.0 * 2f64.powf(0.5 * k as f64)).collect();
    let (mut self_dev, mut off_dev) = (Vec::new(), Vec::new());
    for &s in &scales {
        let cs: Vec<[f64; 2]> = c.iter().map(|p| [p[0] * s, p[1] * s]).collect();
        let m = matrix(&Multipole::default(), &cs, r);
        let ff = matrix(&FarField, &cs, r);
        let diff = &m - &ff; // the far-field self blocks are exactly a²I
        let n = r.len();
        let (mut sd, mut od): (f64, f64) = (0.0, 0.0);
        for i in 0..n {
            for j in 0..n {
                if i == j {
                    sd = sd.max(block_amax(&diff, i, i));
                } else {
                    od = od.max(block_amax(&diff, i, j));
                }
            }
        }
        self_dev.push(sd);
        off_dev.push(od);
    }
    (
        loglog_slope(&scales, &self_dev),
        loglog_slope(&scales, &off_dev),
    )
}

#[test]
fn far_field_limit_exponents() {
    // Two cylinders (equal and unequal radii): self ~ (a/d)⁴, off-diagonal − far field ~ (a/d)⁶.
    for (c, r) in [
        (pair([0.0, 0.0], 1.0, 0.4), vec![1.0, 1.0]),
        (pair([0.3, 0.1], 1.0, -2.0), vec![0.6, 1.0]),
    ] {
        let (e_self, e_off) = far_field_exponents(&c, &r);
        println!("n = 2, radii {r:?}: self-block exponent {e_self:.3}, off-diagonal {e_off:.3}");
        assert!((e_self + 4.0).abs() < 0.2, "self-block exponent {e_self}");
        assert!((e_off + 6.0).abs() < 0.2, "off-diagonal exponent {e_off}");
    }
    // Three or more: off-diagonal − far field ~ (a/d)⁴ (one reflection through a third body).
    let mut r = rng(7);
    for n in [3, 4, 6] {
        let (c, radii) = random_layout(&mut r, n, 0.5);
        let (e_self, e_off) = far_field_exponents(&c, &radii);
        println!("n = {n}: self-block exponent {e_self:.3}, off-diagonal {e_off:.3}");
        assert!(
            (e_self + 4.0).abs() < 0.2,
            "n = {n}: self-block exponent {e_self}"
        );
        assert!(
            (e_off + 4.0).abs() < 0.2,
            "n = {n}: off-diagonal exponent {e_off}"
        );
    }
}

// ---------------------------------------------------------------------------------------------
// Truncation order
// ---------------------------------------------------------------------------------------------

#[test]
fn truncation_error_falls_geometrically() {
    // Errors against N = 60 decay like q^N with q = e^(−2 ξ_min) of the closest pair.
    let mut r = rng(11);
    let (rc, rr) = random_layout(&mut r, 5, 0.12);
    let layouts: Vec<Layout> = vec![
        (
            "ring n=5, d/a=2.2",
            ring(5, ring_radius(5, 2.2), 0.3),
            vec![1.0; 5],
        ),
        (
            "pair a=(1, 0.5), gap 10%",
            pair([0.0, 0.0], 1.65, 0.7),
            vec![1.0, 0.5],
        ),
        (
            "pair a=(1, 0.2), gap 20%",
            pair([0.0, 0.0], 1.44, 0.7),
            vec![1.0, 0.2],
        ),
        ("random n=5, gap ≥ 12%", rc, rr),
    ];
    for (name, c, a) in layouts {
        let q = hydroring::added_mass::multipole::slowest_pair(&c, &a)
            .unwrap()
            .0;
        let reference = matrix(&fixed(60), &c, &a);
        let (mut ns, mut le) = (Vec::new(), Vec::new());
        let mut line = String::new();
        for n in (4..=40).step_by(4) {
            let e = (&matrix(&fixed(n), &c, &a) - &reference).amax() / max_a2(&a);
            line += &format!(" N{n}:{e:.1e}");
            if e > 1e-13 {
                ns.push(n as f64);
                le.push(e.ln());
            }
        }
        let rate = slope(&ns, &le).exp();
        println!("{name}: q = {q:.3}, fitted rate {rate:.3};{line}");
        assert!(ns.len() >= 4, "{name}: too few points above roundoff");
        // Geometric with the predicted ratio: ln(rate)/ln(q) within [0.85, 1.5].
        let p = rate.ln() / q.ln();
        assert!((0.85..=1.5).contains(&p), "{name}: rate {rate} vs q = {q}");
    }
}

/// Centres of the paper's figs. 5–9 at t = 0: ring radius 1/ε = 2, α = 0, 19π/24, 29π/24.
fn fig_layout() -> Vec<[f64; 2]> {
    let pi = std::f64::consts::PI;
    [0.0, 19.0 * pi / 24.0, 29.0 * pi / 24.0]
        .map(|a: f64| [2.0 * a.cos(), 2.0 * a.sin()])
        .to_vec()
}

#[test]
fn auto_order_meets_its_tolerance() {
    // Auto order must give max |M_auto − M| ≤ 1e-12 · max a², M from the closed form (pairs) or
    // from N_auto + 30 (clusters: ring, hexagonal cluster, collinear, random).
    let mut worst: f64 = 0.0;
    for &(a1, a2, d) in &[
        (1.0, 1.0, 2.05),
        (1.0, 1.0, 2.5),
        (1.0, 0.2, 1.236),
        (1.0, 0.05, 1.1025),
        (0.5, 1.0, 1.6),
    ] {
        let c = pair([0.0, 0.0], d, 1.0);
        let r = [a1, a2];
        let e = (&matrix(&Multipole::default(), &c, &r) - exact_two(a1, a2, d, 1.0)).amax()
            / max_a2(&r);
        let n = auto_order(&c, &r).unwrap();
        println!("pair a = ({a1}, {a2}), d = {d}: N = {n}, error {e:.1e}");
        worst = worst.max(e);
        assert!(
            e <= AUTO_TOLERANCE,
            "pair ({a1}, {a2}, {d}): {e:e} at N = {n}"
        );
    }
    let mut hex = vec![[0.0, 0.0]];
    hex.extend(ring(6, 2.1, 0.2));
    let mut r = rng(5);
    let (rc, rr) = random_layout(&mut r, 6, 0.04);
    let clusters: Vec<Layout> = vec![
        (
            "ring n=4 d/a=2.05",
            ring(4, ring_radius(4, 2.05), 0.0),
            vec![1.0; 4],
        ),
        (
            "ring n=8 d/a=2.5",
            ring(8, ring_radius(8, 2.5), 0.0),
            vec![1.0; 8],
        ),
        ("hexagonal cluster of 7, d/a=2.1", hex, vec![1.0; 7]),
        (
            "line of 4, d/a=2.1",
            (0..4).map(|i| [2.1 * i as f64, 0.0]).collect(),
            vec![1.0; 4],
        ),
        ("random n=6, gap ≥ 4%", rc, rr),
        // Per-cylinder orders differ: figs. 5–9 at t = 0 (12, 24, 24) and a close pair with a
        // far third cylinder.
        ("figs. 5-9 at t = 0", fig_layout(), vec![1.0; 3]),
        (
            "pair d/a=2.2 and a third at 6",
            vec![[0.0, 0.0], [2.2, 0.0], [1.1, 6.0]],
            vec![1.0; 3],
        ),
    ];
    for (name, c, a) in clusters {
        let n = auto_order(&c, &a).unwrap();
        let mut orders = Vec::new();
        auto_orders(&c, &a, &mut orders).unwrap();
        println!("{name}: orders per cylinder {orders:?}");
        let reference = matrix(&fixed((n + 30).min(MAX_ORDER)), &c, &a);
        let e = (&matrix(&Multipole::default(), &c, &a) - &reference).amax() / max_a2(&a);
        println!("{name}: N = {n}, error {e:.1e}");
        worst = worst.max(e);
        assert!(e <= AUTO_TOLERANCE, "{name}: {e:e} at N = {n}");
    }
    println!("auto order: worst error {worst:.1e} (tolerance {AUTO_TOLERANCE:e})");
}

#[test]
fn order_rules_and_errors() {
    // d/a = 2.5: cosh ξ = 1.25 → ξ = ln 2, q = 1/4; N = ceil(ln(1e-13)/ln(1/4)) = 22.
    let c = pair([0.0, 0.0], 2.5, 0.3);
    assert!((pair_ratio(1.0, 1.0, 2.5) - 0.25).abs() < 1e-15);
    assert_eq!(Multipole::default().order_used(&c, &[1.0, 1.0]), Some(22));
    // d/a = 3: q = (3 − √8)²... e^(−2 acosh 1.5) = (1.5 − √1.25)² = 0.1459; N = ceil(15.51) = 16.
    assert_eq!(
        Multipole::default().order_used(&pair([0.0, 0.0], 3.0, 0.0), &[1.0, 1.0]),
        Some(16)
    );
    assert_eq!(
        Multipole::default().order_used(&[[1.0, 2.0]], &[0.5]),
        Some(1)
    );
    assert_eq!(fixed(7).order_used(&c, &[1.0, 1.0]), Some(7));
    let mut m = DMatrix::zeros(0, 0);
    for bad in [0, MAX_ORDER + 1] {
        let e = fixed(bad).matrix(&c, &[1.0, 1.0], &mut m).unwrap_err();
        assert!(
            matches!(e, Error::Input { ref key, .. } if key == "order"),
            "{e}"
        );
    }
    // Touching and overlapping: Overlap, not a slow loop.
    for d in [2.0, 1.5] {
        let e = Multipole::default()
            .matrix(&pair([0.0, 0.0], d, 0.0), &[1.0, 1.0], &mut m)
            .unwrap_err();
        assert!(matches!(e, Error::Overlap { i: 1, j: 2, .. }), "{e}");
        assert_eq!(
            Multipole::default().order_used(&pair([0.0, 0.0], d, 0.0), &[1.0, 1.0]),
            None
        );
    }
    // Gap 1e-6: auto order would exceed MAX_ORDER.
    let e = Multipole::default()
        .matrix(&pair([0.0, 0.0], 2.0 + 2e-6, 0.0), &[1.0, 1.0], &mut m)
        .unwrap_err();
    assert!(
        matches!(e, Error::Model { t: None, .. }) && e.to_string().contains("nearly touch"),
        "{e}"
    );
    // During a run the time is attached and the run fails with exit status 1.
    let e = e.at_time(12.5);
    assert!(
        e.to_string().starts_with("at t = 12.500000") && e.exit_code() == 1,
        "{e}"
    );
    println!("near-touching error: {e}");
}

#[test]
fn registered_by_name() {
    assert_eq!(Model::parse("multipole"), Some(Model::Multipole));
    let model = by_name("multipole", Order::Fixed(9)).unwrap();
    assert_eq!(model.name(), "multipole");
    assert_eq!(
        model.order_used(&pair([0.0, 0.0], 3.0, 0.0), &[1.0, 1.0]),
        Some(9)
    );
    let model = by_name("multipole", Order::Auto).unwrap();
    assert_eq!(
        model.order_used(&pair([0.0, 0.0], 2.5, 0.0), &[1.0, 1.0]),
        Some(22)
    );
}

// ---------------------------------------------------------------------------------------------
// Structure
// ---------------------------------------------------------------------------------------------

#[test]
fn symmetric_positive_definite_and_anisotropic() {
    let mut r = rng(3);
    let (mut worst_asym, mut min_eig): (f64, f64) = (0.0, f64::INFINITY);
    for n in 2..=8 {
        for gap in [0.01, 0.1, 1.0] {
            let (c, a) = random_layout(&mut r, n, gap);
            for order in [Order::Fixed(3), Order::Fixed(10), Order::Auto] {
                let m = matrix(&Multipole::new(order), &c, &a);
                let asym = (&m - m.transpose()).amax() / m.amax();
                worst_asym = worst_asym.max(asym);
                // The truncated matrix is symmetric at every N (docs/model.md §3).
                assert!(
                    asym < 1e-13,
                    "n = {n}, gap {gap}, {order:?}: asymmetry {asym:e}"
                );
                let l = min_eigenvalue(&m);
                min_eig = min_eig.min(l / max_a2(&a));
                assert!(l > 0.0, "n = {n}, gap {gap}, {order:?}: λ_min = {l:e}");
            }
        }
    }
    // Self blocks are anisotropic for n ≥ 3 (and isotropic for n = 2): equilateral triangle.
    let m = matrix(
        &Multipole::default(),
        &ring(3, ring_radius(3, 2.2), 0.0),
        &[1.0; 3],
    );
    let aniso = (m[(0, 0)] - m[(1, 1)]).abs();
    let m2 = matrix(
        &Multipole::default(),
        &pair([0.0, 0.0], 2.2, 0.4),
        &[1.0; 2],
    );
    println!(
        "worst asymmetry {worst_asym:.1e}, smallest λ/a² {min_eig:.3e}, \
         n=3 self-block anisotropy {aniso:.3e}, n=2 {:.1e}",
        (m2[(0, 0)] - m2[(1, 1)]).abs()
    );
    assert!(aniso > 1e-3);
    assert!((m2[(0, 0)] - m2[(1, 1)]).abs() < 1e-14);
}

// ---------------------------------------------------------------------------------------------
// Derivatives
// ---------------------------------------------------------------------------------------------

#[test]
fn derivatives_match_central_differences() {
    // ∂M/∂X_c of the truncated matrix vs the fourth-order central difference at the same N.
    // With gaps g ≥ 5 % of radii ≥ 0.3 (g ≥ 0.03) the truncation is ≈ (h/g)⁴ ≈ 1e-10 and the
    // roundoff ≈ 1e-16/h = 1e-12 (h = 1e-4): tolerance 1e-8 relative to max |∂M|.
    let h = 1e-4;
    let mut r = rng(20260101);
    let mut worst: f64 = 0.0;
    for n in 2..=8 {
        for trial in 0..3 {
            let (c, a) = random_layout(&mut r, n, 0.05 + 0.3 * trial as f64);
            let order = auto_order(&c, &a).unwrap();
            let model = fixed(order);
            let (mut m, mut dm) = (DMatrix::zeros(0, 0), Vec::new());
            model
                .matrix_and_derivatives(&c, &a, &mut m, &mut dm)
                .unwrap();
            assert_eq!(m, matrix(&model, &c, &a));
            assert_eq!(dm.len(), 2 * n);
            let scale = dm.iter().map(|d| d.amax()).fold(0.0, f64::max);
            let mut sum = DMatrix::zeros(2 * n, 2 * n);
            for (k, dmk) in dm.iter().enumerate() {
                let fd = central_difference(|cc| matrix(&model, cc, &a), &c, k, h);
                let e = (dmk - fd).amax() / scale;
                worst = worst.max(e);
                assert!(
                    e < 1e-8,
                    "n = {n}, N = {order}, coordinate {k}: rel. error {e:e}"
                );
                if k % 2 == 0 {
                    sum += dmk;
                }
            }
            // Translation invariance: Σ_i ∂M/∂x_i = 0.
            assert!(sum.amax() < 1e-12 * scale, "Σ ∂M/∂x_i = {:e}", sum.amax());
        }
    }
    println!(
        "derivatives vs 4th-order central differences (h = {h}): worst relative error {worst:.2e}"
    );
}

#[test]
fn kinetic_gradient_matches_derivatives_and_invariances() {
    let mut r = rng(99);
    let (mut worst_dm, mut worst_fd, mut worst_rot): (f64, f64, f64) = (0.0, 0.0, 0.0);
    for n in 2..=8 {
        for trial in 0..3 {
            let (c, a) = random_layout(&mut r, n, 0.03 + 0.2 * trial as f64);
            let model = fixed(auto_order(&c, &a).unwrap());
            let v: Vec<f64> = (0..2 * n).map(|_| r.random_range(-1.0..1.0)).collect();
            let vv = nalgebra::DVector::from_column_slice(&v);
            // Fresh configuration (no cache), then from the cache after `matrix`.
            let mut g = vec![0.0; 2 * n];
            model.kinetic_gradient(&c, &a, &v, &mut g).unwrap();
            let mut g2 = vec![0.0; 2 * n];
            let mut m = DMatrix::zeros(0, 0);
            model.matrix(&c, &a, &mut m).unwrap();
            model.kinetic_gradient(&c, &a, &v, &mut g2).unwrap();
            assert_eq!(g, g2);
            // Against ½ vᵀ ∂M v from the derivative matrices.
            let mut dm = Vec::new();
            model
                .matrix_and_derivatives(&c, &a, &mut m, &mut dm)
                .unwrap();
            let gs = g.iter().fold(0.0f64, |s, x| s.max(x.abs()));
            for (gk, dmk) in g.iter().zip(&dm) {
                let want = 0.5 * vv.dot(&(dmk * &vv));
                worst_dm = worst_dm.max((gk - want).abs() / gs);
            }
            // Against fourth-order central differences of T = ½ vᵀ M v (h = 1e-4).
            for (k, gk) in g.iter().enumerate() {
                let t = |cc: &[[f64; 2]]| {
                    DMatrix::from_element(1, 1, 0.5 * vv.dot(&(matrix(&model, cc, &a) * &vv)))
                };
                let fd = central_difference(t, &c, k, 1e-4)[(0, 0)];
                worst_fd = worst_fd.max((gk - fd).abs() / gs);
            }
            // Invariances of T(X, V): translation Σ g_x = Σ g_y = 0; rotation
            // Σ (x_i g_yi − y_i g_xi) + Σ (u_i (MV)_yi − v_i (MV)_xi) = 0.
            let mv = &m * &vv;
            let (mut sx, mut sy, mut rot) = (0.0, 0.0, 0.0);
            for i in 0..n {
                sx += g[2 * i];
                sy += g[2 * i + 1];
                rot += c[i][0] * g[2 * i + 1] - c[i][1] * g[2 * i];
                rot += v[2 * i] * mv[2 * i + 1] - v[2 * i + 1] * mv[2 * i];
            }
            let scale =
                gs.max(mv.amax()) * (1.0 + c.iter().map(|p| p[0].hypot(p[1])).fold(0.0, f64::max));
            worst_rot = worst_rot.max(rot.abs() / scale);
            assert!(
                sx.abs() < 1e-13 * gs && sy.abs() < 1e-13 * gs,
                "Σ g = ({sx:e}, {sy:e})"
            );
            assert!(rot.abs() < 1e-12 * scale, "rotation identity: {rot:e}");
        }
    }
    println!(
        "kinetic gradient: vs derivative matrices {worst_dm:.1e}, vs FD of T {worst_fd:.1e}, \
         rotation identity {worst_rot:.1e} (relative)"
    );
    assert!(worst_dm < 1e-13, "{worst_dm:e}");
    assert!(worst_fd < 1e-8, "{worst_fd:e}");
}

#[test]
fn per_thread_cache_is_safe_across_threads() {
    // Several threads share one model and call it at different configurations; results must be
    // bit-identical to serial calls.
    let mut r = rng(42);
    let layouts: Vec<_> = (0..8)
        .map(|k| random_layout(&mut r, 2 + k % 5, 0.1))
        .collect();
    let model = std::sync::Arc::new(Multipole::default());
    let serial: Vec<DMatrix<f64>> = layouts.iter().map(|(c, a)| matrix(&*model, c, a)).collect();
    std::thread::scope(|s| {
        for t in 0..4 {
            let (model, layouts, serial) = (&model, &layouts, &serial);
            s.spawn(move || {
                for rep in 0..20 {
                    let k = (t + 3 * rep) % layouts.len();
                    let (c, a) = &layouts[k];
                    assert_eq!(matrix(&**model, c, a), serial[k]);
                }
            });
        }
    });
}

// ---------------------------------------------------------------------------------------------
// Far-field positive-definiteness threshold on rings (docs/added_mass.md table)
// ---------------------------------------------------------------------------------------------

/// Smallest eigenvalue of a model's Cartesian matrix for the n-ring of unit cylinders at ε.
fn ring_min_eig(model: &dyn AddedMass, n: usize, eps: f64) -> f64 {
    min_eigenvalue(&matrix(model, &ring(n, 1.0 / eps, 0.0), &vec![1.0; n]))
}

#[test]
fn far_field_loses_positive_definiteness_before_touching() {
    // Independent expectation: for the rigid-rotation velocity U_j = i e^(iφ_j) every far-field
    // pair term −2 Re(U_i U_j / d_ij²) = −ε² / (2 sin²(π(j−i)/n)) is negative, and
    // Σ_{k=1..n−1} csc²(πk/n) = (n² − 1)/3, so its Rayleigh quotient is 1 − ε² (n² − 1)/6:
    // PD is lost at ε = √(6/(n² − 1)) if that is the smallest eigenvalue (checked here by
    // bisection on the computed λ_min). For n = 3 this is exactly the touching ε = sin(π/3).
    println!(
        "| n | far-field PD lost at ε (bisection) | √(6/(n²−1)) | touching ε = sin(π/n) | \
         λ_min far field at touching | λ_min multipole at the far-field threshold | \
         λ_min multipole at 0.99 × touching |"
    );
    println!("|---|---|---|---|---|---|---|");
    for n in 3..=8 {
        let touch = (PI / n as f64).sin();
        let predicted = (6.0 / (n * n - 1) as f64).sqrt();
        // Scan ε upwards on a fine grid strictly below touching to the first λ_min ≤ 0.
        let grid = 4000;
        let mut lo = touch / grid as f64;
        assert!(ring_min_eig(&FarField, n, lo) > 0.0);
        let mut hi = None;
        for k in 2..grid {
            let e = touch * k as f64 / grid as f64;
            if ring_min_eig(&FarField, n, e) <= 0.0 {
                hi = Some(e);
                break;
            }
            lo = e;
        }
        let at_touch = ring_min_eig(&FarField, n, touch);
        let mp_touch = ring_min_eig(&Multipole::default(), n, 0.99 * touch);
        assert!(
            mp_touch > 0.0,
            "multipole must stay PD: n = {n}, λ_min = {mp_touch:e}"
        );
        match hi {
            None => {
                // n = 3: PD on the whole grid below touching, λ_min → 0 exactly at touching.
                assert_eq!(n, 3, "n = {n}: far field stayed PD up to touching");
                assert!((predicted - touch).abs() < 1e-15);
                assert!(at_touch.abs() < 1e-12, "λ_min at touching = {at_touch:e}");
                println!(
                    "| {n} | none before touching (λ_min → 0 at touching) | {predicted:.6} | \
                     {touch:.6} | {at_touch:.1e} | — | {mp_touch:.4} |"
                );
            }
            Some(mut hi) => {
                while hi - lo > 1e-13 {
                    let mid = 0.5 * (lo + hi);
                    if ring_min_eig(&FarField, n, mid) > 0.0 {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                let eps_pd = 0.5 * (lo + hi);
                // Sign of λ_min on either side of the threshold.
                assert!(ring_min_eig(&FarField, n, eps_pd - 1e-9) > 0.0);
                assert!(ring_min_eig(&FarField, n, eps_pd + 1e-9) < 0.0);
                assert!(eps_pd < touch);
                assert!(
                    (eps_pd - predicted).abs() < 1e-10,
                    "n = {n}: bisection {eps_pd} vs √(6/(n²−1)) = {predicted}"
                );
                let mp = ring_min_eig(&Multipole::default(), n, eps_pd);
                assert!(mp > 0.0);
                println!(
                    "| {n} | {eps_pd:.6} | {predicted:.6} | {touch:.6} | {at_touch:.4} | \
                     {mp:.4} | {mp_touch:.4} |"
                );
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Whole runs (docs/model.md §5 invariants) with the multipole model
// ---------------------------------------------------------------------------------------------

fn figure(name: &str) -> hydroring::harness::Scenario {
    let p = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("validation/figures")
        .join(format!("{name}.toml"));
    hydroring::harness::Scenario::load(&p).unwrap_or_else(|e| panic!("{e}"))
}

/// Run a figure's scenario, coupled variant, with the multipole model (auto order) and Tsit45 at
/// `rtol` (atol = rtol/100).
fn coupled_multipole_run(fig: &str, rtol: f64) -> hydroring::harness::run::Summary {
    use hydroring::harness::{execute, RunSpec};
    use hydroring::integrators::MethodConfig;
    use hydroring::model::Variant;
    let method = MethodConfig {
        name: "rk45".into(),
        integrator: Kind::Rk45,
        rtol: Some(rtol),
        atol: Some(rtol * 1e-2),
        ..MethodConfig::default()
    };
    let mut spec = RunSpec::new(figure(fig), method, Variant::Coupled);
    spec.added_mass = Model::Multipole.build(Order::Auto);
    execute(&spec)
        .unwrap_or_else(|e| panic!("{fig}: {e}"))
        .summary
}

/// Figs. 5 and 7 (free ring, ε = 0.5, t = 0…100) with the multipole model: p_x, p_y and h are
/// conserved to roundoff (M does not depend on x0, y0 and is rotation invariant), and the energy
/// error is the integrator's: it falls in proportion to the tolerance, with no floor. An
/// inconsistency between M and ∂M/∂q would leave an energy drift independent of the tolerance.
#[test]
fn figs_5_and_7_conserve_invariants_with_multipole() {
    for fig in ["fig05", "fig07"] {
        let loose = coupled_multipole_run(fig, 1e-8);
        let tight = coupled_multipole_run(fig, 1e-10);
        let (el, et) = (
            loose.invariants.max_rel_drift.energy,
            tight.invariants.max_rel_drift.energy,
        );
        let d = &tight.invariants.max_abs_drift;
        let (px, py) = (d.px.unwrap(), d.py.unwrap());
        println!(
            "{fig}: order {:?}, rtol 1e-8 → 1e-10: max |ΔE|/E {el:.2e} → {et:.2e} \
             (ratio {:.0}), max |Δh| {:.1e}, |Δp_x| {px:.1e}, |Δp_y| {py:.1e}, \
             {} steps, {} RHS evaluations, {:.1} s",
            tight.order,
            el / et,
            d.h,
            tight.stats.steps,
            tight.stats.rhs_evals,
            tight.stats.wall_seconds
        );
        assert!(tight.order.is_some_and(|n| (16..=32).contains(&n)));
        assert!(
            d.h < 1e-12 && px < 1e-12 && py < 1e-12,
            "{fig}: momenta drift"
        );
        // Error ∝ tolerance: a factor 100 in rtol gives ≥ 30 in the energy error, down to
        // 1e-8 (measured: ratios 95 and 61, errors 6.8e-9 and 4.3e-10 at rtol 1e-10).
        assert!(
            el / et > 30.0,
            "{fig}: energy error {el:e} → {et:e} does not follow rtol"
        );
        assert!(et < 2e-8, "{fig}: energy error {et:e}");
    }
}

/// Issue 4: runs with the multipole model conserve E, h, p as tightly as with the far-field
/// model — RK45 at rtol = 1e-12 (figs. 5 and 7, t = 25) and the geometric integrators
/// (fig. 7, dt = 0.01, t = 20). Round-off for the momenta, and energy errors of the same size
/// as the far-field run's (the Hamiltonians differ by a few per cent, so the error constants do).
#[test]
fn multipole_runs_conserve_as_tightly_as_far_field() {
    use hydroring::harness::{execute, RunSpec, Scenario};
    use hydroring::integrators::MethodConfig;
    use hydroring::model::Variant;
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/validation/figures");
    let run = |fig: &str, method: MethodConfig, model: &str, t_end: f64| {
        let sc = Scenario::load(format!("{dir}/{fig}.toml")).unwrap();
        let mut spec = RunSpec::new(sc, method, Variant::Coupled);
        spec.added_mass = Model::parse(model)
            .expect("registered model")
            .build(Order::Auto);
        spec.t_end = t_end;
        spec.samples = 11;
        execute(&spec).unwrap().summary
    };
    let rk = MethodConfig {
        rtol: Some(1e-12),
        atol: Some(1e-14),
        ..MethodConfig::default()
    };
    let fixed = |kind: Kind| MethodConfig {
        name: kind.name().into(),
        integrator: kind,
        dt: Some(0.01),
        ..MethodConfig::default()
    };
    let mut cases = vec![
        ("fig05", rk.clone(), 25.0, 1e-9),
        ("fig07", rk.clone(), 25.0, 1e-9),
    ];
    for kind in [Kind::ImplicitMidpoint, Kind::Variational, Kind::Gauss4] {
        cases.push(("fig07", fixed(kind), 20.0, 1e-5));
    }
    for (fig, method, t_end, bound) in cases {
        let ff = run(fig, method.clone(), "far-field", t_end);
        let mp = run(fig, method.clone(), "multipole", t_end);
        let (ef, em) = (
            ff.invariants.max_rel_drift.energy,
            mp.invariants.max_rel_drift.energy,
        );
        let d = &mp.invariants.max_abs_drift;
        let h0 = mp.invariants.initial.h.abs().max(1.0);
        println!(
            "{fig} {}: |ΔE|/E far-field {ef:.2e}, multipole {em:.2e} (order {:?}); multipole |Δh| {:.1e} |Δpx| {:.1e} |Δpy| {:.1e}",
            method.integrator,
            mp.order,
            d.h,
            d.px.unwrap(),
            d.py.unwrap()
        );
        assert!(
            em < bound,
            "{fig} {}: energy error {em:e}",
            method.integrator
        );
        assert!(
            em <= 2.0 * ef + 1e-12,
            "{fig} {}: multipole energy error {em:e} vs far-field {ef:e}",
            method.integrator
        );
        assert!(d.h / h0 < 1e-12, "{fig}: h drift {:e}", d.h);
        assert!(
            d.px.unwrap() < 1e-13 && d.py.unwrap() < 1e-13,
            "{fig}: p drift"
        );
    }
}

// ---------------------------------------------------------------------------------------------
// Reuse between evaluations (issue 9)
// ---------------------------------------------------------------------------------------------

/// The default (reusing) model, checked against a model that factorises afresh at every
/// configuration, on every `EVERY`-th call of the run; records the worst relative differences.
#[derive(Debug)]
struct Checked {
    /// Whether the velocity solve and the positivity certificate of the model are used
    /// (`false`: the system forms `M_add` at every evaluation, the general path).
    bordered: bool,
    reused: Multipole,
    fresh: Multipole,
    calls: std::sync::atomic::AtomicUsize,
    /// Worst relative differences: matrix, kinetic gradient, velocity solve (v and gradient);
    /// and configurations certified positive / checked.
    worst: std::sync::Mutex<(f64, f64)>,
    velocity: std::sync::Mutex<(f64, f64, usize)>,
}

const EVERY: usize = 7;

impl Checked {
    fn new(bordered: bool) -> Checked {
        let no_reuse = hydroring::added_mass::multipole::Reuse {
            enabled: false,
            ..Default::default()
        };
        Checked {
            bordered,
            reused: Multipole::default(),
            fresh: Multipole::with_reuse(Order::Auto, no_reuse),
            calls: 0.into(),
            worst: std::sync::Mutex::new((0.0, 0.0)),
            velocity: std::sync::Mutex::new((0.0, 0.0, 0)),
        }
    }

    fn due(&self) -> bool {
        self.calls
            .fetch_add(1, std::sync::atomic::Ordering::Relaxed)
            .is_multiple_of(EVERY)
    }
}

impl AddedMass for Checked {
    fn name(&self) -> &'static str {
        "multipole"
    }

    fn matrix(&self, c: &[[f64; 2]], a: &[f64], m: &mut DMatrix<f64>) -> hydroring::Result<()> {
        self.reused.matrix(c, a, m)?;
        if self.due() {
            let f = matrix(&self.fresh, c, a);
            let e = (&*m - &f).amax() / f.amax();
            let mut w = self.worst.lock().unwrap();
            w.0 = w.0.max(e);
        }
        Ok(())
    }

    fn matrix_and_derivatives(
        &self,
        c: &[[f64; 2]],
        a: &[f64],
        m: &mut DMatrix<f64>,
        dm: &mut Vec<DMatrix<f64>>,
    ) -> hydroring::Result<()> {
        self.reused.matrix_and_derivatives(c, a, m, dm)
    }

    fn kinetic_gradient(
        &self,
        c: &[[f64; 2]],
        a: &[f64],
        v: &[f64],
        g: &mut [f64],
    ) -> hydroring::Result<()> {
        self.reused.kinetic_gradient(c, a, v, g)?;
        if self.due() {
            let mut gf = vec![0.0; g.len()];
            self.fresh.kinetic_gradient(c, a, v, &mut gf)?;
            // Scale: ½|V|² max|∂M| ~ the size of the largest gradient component possible here.
            let scale = gf.iter().fold(0.0_f64, |s, x| s.max(x.abs()))
                + 1e-3 * v.iter().map(|x| x * x).sum::<f64>();
            let e = g
                .iter()
                .zip(&gf)
                .fold(0.0_f64, |s, (x, y)| s.max((x - y).abs()))
                / scale;
            let mut w = self.worst.lock().unwrap();
            w.1 = w.1.max(e);
        }
        Ok(())
    }

    fn solves_velocity(&self) -> bool {
        self.bordered
    }

    fn solve_velocity(
        &self,
        c: &[[f64; 2]],
        a: &[f64],
        prob: &VelocityProblem<'_>,
        out: VelocityOutput<'_>,
    ) -> Option<hydroring::Result<()>> {
        let VelocityOutput {
            v,
            madd_v,
            mut gradient,
        } = out;
        let out = VelocityOutput {
            v: &mut *v,
            madd_v: &mut *madd_v,
            gradient: gradient.as_deref_mut(),
        };
        if let Err(e) = self.reused.solve_velocity(c, a, prob, out)? {
            return Some(Err(e));
        }
        if self.due() {
            let (vf, mvf, gf) = self.fresh_velocity(c, a, prob);
            let ev = max_diff(v, &vf, amax(&vf)).max(max_diff(madd_v, &mvf, amax(&mvf)));
            let scale = amax(&gf) + 1e-3 * amax(&vf).powi(2);
            let eg = gradient.map_or(0.0, |g| max_diff(g, &gf, scale));
            let mut w = self.velocity.lock().unwrap();
            w.0 = w.0.max(ev);
            w.1 = w.1.max(eg);
            w.2 += 1;
        }
        Some(Ok(()))
    }

    fn velocity_products(
        &self,
        c: &[[f64; 2]],
        a: &[f64],
        v: &[f64],
        madd_v: &mut [f64],
        mut gradient: Option<&mut [f64]>,
    ) -> Option<hydroring::Result<()>> {
        let done = self
            .reused
            .velocity_products(c, a, v, madd_v, gradient.as_deref_mut())?;
        if let Err(e) = done {
            return Some(Err(e));
        }
        if self.due() {
            let m = matrix(&self.fresh, c, a);
            let mvf = &m * nalgebra::DVector::from_column_slice(v);
            let mut gf = vec![0.0; v.len()];
            self.fresh.kinetic_gradient(c, a, v, &mut gf).unwrap();
            let ev = max_diff(madd_v, mvf.as_slice(), amax(mvf.as_slice()));
            let scale = amax(&gf) + 1e-3 * amax(v).powi(2);
            let eg = gradient.map_or(0.0, |g| max_diff(g, &gf, scale));
            let mut w = self.velocity.lock().unwrap();
            w.0 = w.0.max(ev);
            w.1 = w.1.max(eg);
            w.2 += 1;
        }
        Some(Ok(()))
    }

    fn certifies_positive(&self, c: &[[f64; 2]], a: &[f64]) -> bool {
        let sure = self.bordered && self.reused.certifies_positive(c, a);
        if sure && self.due() {
            assert!(
                min_eigenvalue(&matrix(&self.fresh, c, a)) > 0.0,
                "certified, but not PD"
            );
        }
        sure
    }
}

/// `max |x|`.
fn amax(x: &[f64]) -> f64 {
    x.iter().fold(0.0_f64, |s, y| s.max(y.abs()))
}

/// `max |a − b| / scale`.
fn max_diff(a: &[f64], b: &[f64], scale: f64) -> f64 {
    a.iter()
        .zip(b)
        .fold(0.0_f64, |s, (x, y)| s.max((x - y).abs()))
        / scale
}

impl Checked {
    /// The velocity solve of the fresh model by the general path: `M_add` formed, the mass
    /// matrix `base + Jᵀ M_add J` factorised, `V = J v`, the gradient from `kinetic_gradient`.
    fn fresh_velocity(
        &self,
        c: &[[f64; 2]],
        a: &[f64],
        prob: &VelocityProblem<'_>,
    ) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let m = matrix(&self.fresh, c, a);
        let mass = prob.base + prob.jacobian.transpose() * &m * prob.jacobian;
        let v = mass
            .cholesky()
            .unwrap()
            .solve(&nalgebra::DVector::from_column_slice(prob.p));
        let big_v = prob.jacobian * &v;
        let mv = &m * &big_v;
        let mut g = vec![0.0; big_v.len()];
        self.fresh
            .kinetic_gradient(c, a, big_v.as_slice(), &mut g)
            .unwrap();
        (v.as_slice().to_vec(), mv.as_slice().to_vec(), g)
    }
}

/// Along whole fig. 5 and fig. 7 runs (RK45 rtol 1e-10 and Gauss4 dt 0.01, t = 100) the model
/// that reuses factorisations agrees with fresh factorisations to 1e-13 relative: through its
/// velocity solve (`v`, `M_add V` and the kinetic gradient against the mass matrix formed and
/// factorised afresh) and its products at a given velocity (the variational integrator's
/// momenta and forces), and on fig. 7 (RK45 and the variational integrator) through the general
/// path (matrix and kinetic gradient); configurations it certifies positive definite are; and
/// identical runs give bit-identical results.
#[test]
fn reused_factorisation_matches_fresh_along_runs() {
    use hydroring::harness::{load_method, Scenario};
    use hydroring::integrators::RunConfig;
    use hydroring::model::Variant;
    use std::sync::Arc;
    let root = env!("CARGO_MANIFEST_DIR");
    let cases = [
        ("fig05", "rk45", true),
        ("fig05", "gauss4", true),
        ("fig07", "rk45", true),
        ("fig07", "gauss4", true),
        ("fig07", "variational", true),
        ("fig07", "rk45", false),
        ("fig07", "variational", false),
    ];
    for (fig, method, bordered) in cases {
        {
            let sc = Scenario::load(format!("{root}/validation/figures/{fig}.toml")).unwrap();
            let m = load_method(std::path::Path::new(&format!(
                "{root}/methods/{method}.toml"
            )))
            .unwrap();
            let run = |model: Arc<dyn AddedMass>| {
                let sys = Variant::Coupled.system(&sc.ring, &model);
                let init = sc.initial_for(Variant::Coupled, &model).unwrap();
                let y0 = init.state(&sys, &sys, Default::default()).unwrap();
                let cfg = RunConfig::new(sc.t_end, 101);
                m.integrator().unwrap().integrate(&sys, &y0, &cfg).unwrap()
            };
            let checked = Arc::new(Checked::new(bordered));
            let out = run(checked.clone());
            let (em, eg) = *checked.worst.lock().unwrap();
            let (ev, egv, checks) = *checked.velocity.lock().unwrap();
            let s = checked.reused.stats();
            println!(
                "{fig} {method} (bordered {bordered}): reused vs fresh, matrix {em:.1e}, gradient {eg:.1e}; velocity \
                 solve {ev:.1e}, its gradient {egv:.1e} ({checks} checked); {} matrix solves \
                 ({:.2} iterations each), {} velocity solves ({:.2} iterations each), {} \
                 factorisations",
                s.solves,
                s.iterations as f64 / s.solves.max(1) as f64,
                s.velocity_solves,
                s.velocity_iterations as f64 / s.velocity_solves as f64,
                s.factorisations,
            );
            assert!(em < 1e-13 && eg < 1e-13, "{fig} {method}: {em:e} {eg:e}");
            assert!(ev < 1e-13 && egv < 1e-13, "{fig} {method}: {ev:e} {egv:e}");
            let exercised = if bordered { checks } else { s.solves };
            assert!(exercised > 100, "{fig} {method}: path not exercised");
            assert!(
                s.factorisations < (s.solves + s.velocity_solves) / 4,
                "{fig} {method}: no reuse"
            );
            if method == "rk45" && bordered {
                let again = run(Arc::new(Multipole::default()));
                assert_eq!(
                    again.final_state, out.final_state,
                    "{fig}: not reproducible"
                );
            }
        }
    }
}
