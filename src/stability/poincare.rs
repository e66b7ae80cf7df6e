//! Poincaré sections as a run observer. A section is a condition `g(state) = 0` crossed in a
//! given direction, optionally restricted to `where > 0`; both are expressions of the crate's
//! expression language ([`crate::expr::eval_with`]) in the variables
//!
//! ```text
//! t, x0, y0, x0_dot, y0_dot (free ring), theta1…thetan, theta1_dot…, gamma1…gamman, gamma1_dot…
//! ```
//!
//! in the full coordinates of the ring (`Γ = Vᵀ Θ`, [`crate::model::Ring::modes`]). The default
//! for a fixed ring, "Γ̇2 = 0 with Γ2 > 0", is `condition = "gamma2_dot"`, direction
//! [`Direction::Down`] (Γ2 at a maximum), `where = "gamma2"`.
//!
//! [`SectionDetector::on_step`] takes one accepted step `(t0, y0) → (t1, y1)` and a dense
//! output inside it, so it plugs into any step loop that offers those; the crossing time is
//! refined by the Illinois variant of regula falsi on the dense output to `10⁻¹³` of the step.

use super::variational::{self, Tolerances};
use crate::error::{Error, Result};
use crate::expr::eval_with;
use crate::model::{RingKind, System};

/// Which sign change of the condition counts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Direction {
    /// From negative to positive.
    Up,
    /// From positive to negative.
    Down,
    /// Either sign change.
    Both,
}

impl Direction {
    /// `up`, `down` or `both`.
    pub fn parse(s: &str) -> Option<Direction> {
        match s {
            "up" => Some(Direction::Up),
            "down" => Some(Direction::Down),
            "both" => Some(Direction::Both),
            _ => None,
        }
    }

    fn crosses(self, a: f64, b: f64) -> bool {
        let up = a < 0.0 && b >= 0.0;
        let down = a > 0.0 && b <= 0.0;
        match self {
            Direction::Up => up,
            Direction::Down => down,
            Direction::Both => up || down,
        }
    }
}

/// A section: condition, direction and optional restriction.
#[derive(Debug, Clone, PartialEq)]
pub struct Section {
    /// Expression that is zero on the section.
    pub condition: String,
    /// Which sign change counts.
    pub direction: Direction,
    /// Keep only crossings where this expression is > 0.
    pub restrict: Option<String>,
}

impl Section {
    /// "Γ̇2 = 0 with Γ2 > 0" (Γ2 at its maxima).
    pub fn gamma2_maxima() -> Section {
        Section {
            condition: "gamma2_dot".into(),
            direction: Direction::Down,
            restrict: Some("gamma2".into()),
        }
    }
}

/// Names and values of the section variables of one state.
pub struct Variables {
    /// Variable names, in the order of the values.
    pub names: Vec<String>,
}

impl Variables {
    /// The variable names of `sys` (see the module doc).
    pub fn of(sys: &System) -> Variables {
        let ring = sys.ring();
        let mut names = vec!["t".to_string()];
        let mut q: Vec<String> = Vec::new();
        if ring.kind == RingKind::Free {
            q.extend(["x0".into(), "y0".into()]);
        }
        q.extend((1..=ring.n).map(|i| format!("theta{i}")));
        q.extend((1..=ring.n).map(|i| format!("gamma{i}")));
        names.extend(q.iter().cloned());
        names.extend(q.iter().map(|c| format!("{c}_dot")));
        Variables { names }
    }

    /// Values in the order of [`Variables::names`] at `(t, y)` (system coordinates).
    pub fn values(&self, sys: &System, t: f64, y: &[f64]) -> Result<Vec<f64>> {
        let d = sys.dof();
        let mut qd = vec![0.0; d];
        sys.velocity(&y[..d], &y[d..], &mut qd)?;
        let ring = sys.ring();
        let (o, n) = (ring.offset(), ring.n);
        let v = ring.modes();
        let with_modes = |full: Vec<f64>| -> Vec<f64> {
            let th = nalgebra::DVector::from_column_slice(&full[o..o + n]);
            let g = v.transpose() * th;
            [full, g.as_slice().to_vec()].concat()
        };
        let mut out = vec![t];
        out.extend(with_modes(sys.expand(&y[..d])));
        out.extend(with_modes(sys.expand(&qd)));
        Ok(out)
    }

    fn eval(&self, expr: &str, values: &[f64]) -> std::result::Result<f64, String> {
        eval_with(expr, &|name| {
            self.names.iter().position(|n| n == name).map(|i| values[i])
        })
    }
}

/// One point on the section.
#[derive(Debug, Clone, PartialEq)]
pub struct Crossing {
    /// Values of the section variables ([`Variables::names`]), `t` first.
    pub values: Vec<f64>,
}

/// Collects the crossings of a section, one accepted step at a time.
pub struct SectionDetector<'a> {
    sys: &'a System,
    section: Section,
    vars: Variables,
    /// Crossings found so far.
    pub crossings: Vec<Crossing>,
}

impl<'a> SectionDetector<'a> {
    /// Checks both expressions at `(0, y0)`: a bad expression is an input error naming `key`.
    pub fn new(sys: &'a System, section: Section, y0: &[f64], key: &str) -> Result<Self> {
        let vars = Variables::of(sys);
        let v = vars.values(sys, 0.0, y0)?;
        for e in std::iter::once(&section.condition).chain(&section.restrict) {
            vars.eval(e, &v)
                .map_err(|m| Error::input("command line", key, m))?;
        }
        Ok(SectionDetector {
            sys,
            section,
            vars,
            crossings: Vec::new(),
        })
    }

    /// Names of the recorded variables.
    pub fn names(&self) -> &[String] {
        &self.vars.names
    }

    fn g(&self, t: f64, y: &[f64]) -> Result<(f64, Vec<f64>)> {
        let v = self.vars.values(self.sys, t, y)?;
        let g = self
            .vars
            .eval(&self.section.condition, &v)
            .map_err(|m| Error::NonFinite {
                t,
                what: format!("the section condition ({m})"),
            })?;
        Ok((g, v))
    }

    /// Look for a crossing in the accepted step `(t0, y0) → (t1, y1)`; `dense(t)` is the state
    /// at `t ∈ [t0, t1]`.
    pub fn on_step(
        &mut self,
        t0: f64,
        y0: &[f64],
        t1: f64,
        y1: &[f64],
        dense: &dyn Fn(f64) -> Result<Vec<f64>>,
    ) -> Result<()> {
        let (ga, _) = self.g(t0, y0)?;
        let (gb, _) = self.g(t1, y1)?;
        if !self.section.direction.crosses(ga, gb) {
            return Ok(());
        }
        let (mut a, mut b, mut fa, mut fb) = (t0, t1, ga, gb);
        let mut side = 0;
        let mut best = (t1, gb);
        for _ in 0..100 {
            if (b - a).abs() <= 1e-13 * (t1 - t0).max(1e-300) {
                break;
            }
            let t = (a * fb - b * fa) / (fb - fa);
            let (ft, _) = self.g(t, &dense(t)?)?;
            best = (t, ft);
            if ft == 0.0 {
                break;
            }
            if (ft > 0.0) == (fb > 0.0) {
                (b, fb) = (t, ft);
                if side == -1 {
                    fa *= 0.5;
                }
                side = -1;
            } else {
                (a, fa) = (t, ft);
                if side == 1 {
                    fb *= 0.5;
                }
                side = 1;
            }
        }
        let t = best.0;
        let (_, v) = self.g(t, &dense(t)?)?;
        if let Some(r) = &self.section.restrict {
            let w = self.vars.eval(r, &v).map_err(|m| Error::NonFinite {
                t,
                what: format!("the section restriction ({m})"),
            })?;
            if w <= 0.0 {
                return Ok(());
            }
        }
        self.crossings.push(Crossing { values: v });
        Ok(())
    }

    /// The crossings as CSV (header of variable names).
    pub fn csv(&self) -> String {
        let mut s = self.vars.names.join(",") + "\n";
        for c in &self.crossings {
            let row: Vec<String> = c.values.iter().map(|v| format!("{v:.17e}")).collect();
            s.push_str(&row.join(","));
            s.push('\n');
        }
        s
    }
}

/// Integrate from `y0` to `t_end` ([`variational::integrate`]) and collect the crossings of
/// `section`.
pub fn section_run<'a>(
    sys: &'a System,
    y0: &[f64],
    t_end: f64,
    section: Section,
    tol: &Tolerances,
) -> Result<SectionDetector<'a>> {
    let mut det = SectionDetector::new(sys, section, y0, "--section")?;
    variational::integrate(sys, y0, t_end, tol, |s| {
        let dense = |t: f64| -> Result<Vec<f64>> {
            let mut y = vec![0.0; y0.len()];
            s.interpolate(t, &mut y)?;
            Ok(y)
        };
        det.on_step(s.t_prev(), s.y_prev(), s.t(), s.y(), &dense)?;
        Ok(true)
    })?;
    Ok(det)
}
