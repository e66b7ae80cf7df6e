//! The properties of a method that `run --json` reports under `method.properties`
//! (docs/methods.md, "Properties"): its order and, for Runge–Kutta methods, the structure of its
//! tableau ([`super::order_conditions::structure`]). Computed from the tableau wherever the
//! method has one (tableau files, `dop853`, `verner98`, the Gauss, Radau and Lobatto kinds);
//! `rk45` (diffsol's Tsit5, whose tableau this crate does not hold) states the known values; the
//! variational, discrete-gradient and composition methods give `order`, `symplectic` and
//! `explicit` and omit `stiffly_accurate` and `fsal`, which are properties of a tableau.

use super::implicit_rk::{gauss, lobatto, radau, tableau::Tableau as ImplicitTableau};
use super::order_conditions::{structure, Structure, ORDER_TOLERANCE};
use super::{explicit, tableau_file, Kind, MethodConfig};
use crate::error::{Error, Result};
use serde::Serialize;

/// `method.properties` of `run --json` (keys that do not apply are omitted).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Properties {
    /// Classical order `p` (global error `O(h^p)`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub order: Option<u32>,
    /// Symplectic: `B A + Aᵀ B − b bᵀ = 0`, `B = diag(b)` for a Runge–Kutta method.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub symplectic: Option<bool>,
    /// The last row of `a` equals `b`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stiffly_accurate: Option<bool>,
    /// No nonlinear solve per step (`a` strictly lower triangular).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub explicit: Option<bool>,
    /// First same as last.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fsal: Option<bool>,
}

impl Properties {
    fn of_tableau(order: u32, s: Structure) -> Properties {
        Properties {
            order: Some(order),
            symplectic: Some(s.symplectic),
            stiffly_accurate: Some(s.stiffly_accurate),
            explicit: Some(s.explicit),
            fsal: Some(s.fsal),
        }
    }

    /// A method without a tableau: what is known.
    fn known(order: Option<u32>, symplectic: bool) -> Properties {
        Properties {
            order,
            symplectic: Some(symplectic),
            stiffly_accurate: None,
            explicit: Some(false),
            fsal: None,
        }
    }
}

/// An explicit pair's propagation stages (the first-same-as-last stage included, `b_s = 0`).
fn explicit_pair(t: &explicit::Tableau) -> Properties {
    let s = t.stages;
    let a: Vec<Vec<f64>> = (0..s).map(|i| t.a.row(i).to_vec()).collect();
    let mut b = t.b.to_vec();
    b.resize(s, 0.0);
    Properties::of_tableau(t.order, structure(&a, &b))
}

/// An implicit (possibly partitioned) tableau: symplectic by HLW Theorem VI.4.6 for a
/// partitioned pair, the other properties of both matrices.
fn implicit(t: &ImplicitTableau) -> Properties {
    let s = t.s;
    let rows = |m: &[f64]| m.chunks(s).map(<[f64]>::to_vec).collect::<Vec<_>>();
    let (q, p) = (
        structure(&rows(&t.a_q), &t.b),
        structure(&rows(&t.a_p), &t.b),
    );
    Properties::of_tableau(
        t.order as u32,
        Structure {
            symplectic: t.symplecticity_defect() <= ORDER_TOLERANCE,
            stiffly_accurate: q.stiffly_accurate && p.stiffly_accurate,
            explicit: q.explicit && p.explicit,
            fsal: q.fsal && p.fsal,
        },
    )
}

impl MethodConfig {
    /// The method's properties (module doc); an input error if its tableau is bad.
    pub fn properties(&self) -> Result<Properties> {
        let tab = |t: std::result::Result<ImplicitTableau, _>| {
            t.map(|t| implicit(&t))
                .map_err(|e: super::implicit_rk::tableau::TableauError| {
                    Error::input(&self.name, "integrator", e.to_string())
                })
        };
        Ok(match self.integrator {
            Kind::Rk45 => Properties {
                order: Some(5),
                symplectic: Some(false),
                stiffly_accurate: Some(true),
                explicit: Some(true),
                fsal: Some(true),
            },
            k @ (Kind::Dop853 | Kind::Verner98) => {
                explicit_pair(explicit::tableau(k).expect("explicit kinds have a tableau"))
            }
            Kind::ExplicitRk | Kind::ImplicitRk => {
                let (a, b) = tableau_file::coefficients(self)?;
                Properties::of_tableau(self.order.unwrap_or(1), structure(&a, &b))
            }
            Kind::ImplicitMidpoint | Kind::Gauss2 => tab(gauss::tableau(1))?,
            Kind::Gauss4 => tab(gauss::tableau(2))?,
            Kind::Gauss6 => tab(gauss::tableau(3))?,
            Kind::Gauss8 => tab(gauss::tableau(4))?,
            Kind::Radau3 => tab(radau::radau3())?,
            Kind::Radau5 => tab(radau::radau5())?,
            Kind::Lobatto3ab => tab(lobatto::tableau())?,
            Kind::Variational | Kind::VariationalMidpoint => Properties::known(Some(2), true),
            Kind::DiscreteGradient | Kind::EnergyMomentum => Properties::known(Some(2), false),
            Kind::Compose => self.composition_properties()?,
            Kind::Adaptive => {
                let base = self.base.unwrap_or(Kind::ImplicitMidpoint);
                let order = MethodConfig::of_kind(base).properties()?.order;
                Properties::known(order, false)
            }
        })
    }

    /// A composition of `base` by `scheme`: symplectic iff the base is; the scheme's order for a
    /// base of order 2 (its coefficients are those of a base of order 2), else not stated.
    fn composition_properties(&self) -> Result<Properties> {
        let base =
            MethodConfig::of_kind(self.base.unwrap_or(Kind::ImplicitMidpoint)).properties()?;
        let order = match (base.order, self.scheme) {
            (Some(2), Some(s)) => Some(s.order() as u32),
            _ => None,
        };
        Ok(Properties::known(order, base.symplectic.unwrap_or(false)))
    }
}
