//! The panels a scenario declares (drawn by [`crate::harness::plots::panels`]).
//!
//! A scenario declares its panels (`panels = ["snapshots", "path-com: coupled, locked"]`):
//!
//! | panel | draws |
//! |---|---|
//! | `gammaK` | `Γ_K(t)`, every variant |
//! | `angular-momentum: T` | `h_Γ`, `h_rot` and its running mean over `T`; the running mean alone (coupled) |
//! | `snapshots` | per variant: ring-centre and centre-of-mass paths, configurations at 0 and `t_end` |
//! | `path-com`, `path-ring` | the path of the centre of mass / ring centre, every variant or those listed after `:` |
//! | `x-com`, `x-ring` | x against time, every variant |
//! | `exchange` | E, h, p_x, p_y: total and body-only (coupled), body-only (decoupled) |
//!
//! Without `panels`, a fixed ring gets every `gammaK`, a free ring `snapshots` and `path-com`.

use super::measures::PathPoint;
use super::FileValues;
use crate::error::Result;
use crate::model::{Ring, RingKind, Variant};

/// A panel of a figure.
#[derive(Debug, Clone, PartialEq)]
pub enum Panel {
    /// `Γ_k(t)` (1-based mode), variants overlaid.
    Gamma(usize),
    /// `h_Γ`, `h_rot` and its running mean over the window; and the running mean alone.
    AngularMomentum(f64),
    /// One chart per variant: paths with the configurations at t = 0 and t_end.
    Snapshots,
    /// Paths of a point in the plane for the listed variants (`None`: all).
    Paths(PathPoint, Option<Vec<Variant>>),
    /// `x(t)` of a point.
    XvsT(PathPoint),
    /// E, h, p_x, p_y: total and body-only parts.
    Exchange,
}

fn point_of(s: &str) -> Option<PathPoint> {
    match s {
        "com" => Some(PathPoint::CentreOfMass),
        "ring" => Some(PathPoint::RingCentre),
        _ => None,
    }
}

impl Panel {
    /// Parse `panels[k]`.
    pub fn parse(v: &FileValues, key: &str, s: &str, ring: &Ring) -> Result<Panel> {
        let (head, arg) = match s.split_once(':') {
            Some((h, a)) => (h.trim(), Some(a.trim())),
            None => (s.trim(), None),
        };
        let bad = |why: &str| v.err(key, format!("{why} in panel {s:?}"));
        let variants = |a: Option<&str>| -> Result<Option<Vec<Variant>>> {
            a.map(|a| {
                a.split(',')
                    .map(|x| Variant::parse(x.trim()).ok_or_else(|| bad("unknown variant")))
                    .collect()
            })
            .transpose()
        };
        let panel = match head {
            "snapshots" => Panel::Snapshots,
            "exchange" => Panel::Exchange,
            "angular-momentum" => {
                let t: f64 = arg.and_then(|a| a.parse().ok()).ok_or_else(|| bad("need a window T > 0 after ':'"))?;
                if !(t.is_finite() && t > 0.0) {
                    return Err(bad("need a window T > 0 after ':'"));
                }
                Panel::AngularMomentum(t)
            }
            h if h.starts_with("gamma") => match h[5..].parse::<usize>() {
                Ok(k) if (1..=ring.n).contains(&k) => Panel::Gamma(k),
                _ => return Err(bad(&format!("need a mode 1 to {}", ring.n))),
            },
            h if h.starts_with("path-") => Panel::Paths(
                point_of(&h[5..]).ok_or_else(|| bad("need path-com or path-ring"))?,
                variants(arg)?,
            ),
            h if h.starts_with("x-") => {
                Panel::XvsT(point_of(&h[2..]).ok_or_else(|| bad("need x-com or x-ring"))?)
            }
            _ => return Err(bad("unknown panel (known: gammaK, angular-momentum: T, snapshots, path-com, path-ring, x-com, x-ring, exchange)")),
        };
        let takes_arg = matches!(panel, Panel::AngularMomentum(_) | Panel::Paths(..));
        if arg.is_some() && !takes_arg {
            return Err(bad("this panel takes no ':' argument"));
        }
        Ok(panel)
    }

    /// Parse a scenario's `panels` list.
    pub fn parse_list(v: &FileValues, list: &[String], ring: &Ring) -> Result<Vec<Panel>> {
        list.iter()
            .enumerate()
            .map(|(k, s)| Panel::parse(v, &format!("panels[{}]", k + 1), s, ring))
            .collect()
    }

    /// The panels of a scenario that declares none.
    pub fn defaults(ring: &Ring, variants: &[Variant]) -> Vec<Panel> {
        match ring.kind {
            RingKind::Fixed => (1..=ring.n).map(Panel::Gamma).collect(),
            RingKind::Free => vec![
                Panel::Snapshots,
                Panel::Paths(PathPoint::CentreOfMass, Some(variants.to_vec())),
            ],
        }
    }
}
