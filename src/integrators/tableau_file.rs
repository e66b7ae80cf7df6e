//! Butcher tableaux as method files (docs/methods.md, "Tableau files"): `integrator =
//! "explicit-rk"` runs `(a, b, c)` on the adaptive explicit core ([`super::explicit`]) — at a
//! fixed `dt`, or with the embedded weights `b_hat` under `rtol`/`atol` — and `integrator =
//! "implicit-rk"` runs a full `a` on the implicit core ([`super::implicit_rk`]) at a fixed `dt`.
//!
//! Entries are numbers or expression strings ([`Coef`]); the harness evaluates the strings in
//! double precision before a tableau is built ([`evaluate`], `harness::method`), so this layer
//! never parses them. The stated `order` (and `embedded_order`) is checked against the rooted-tree
//! conditions ([`super::order_conditions`]), and `c_i = Σ_j a_ij`, to the relative tolerance
//! [`ORDER_TOLERANCE`].

use super::explicit::{Dense, ErrorEstimate, ExplicitRk, Rows, Tableau as ExplicitTableau};
use super::fixed_step::require_dt;
use super::implicit_rk::{tableau::Tableau as ImplicitTableau, ImplicitRk};
use super::order_conditions::{first_violation, ORDER_TOLERANCE};
use super::MethodConfig;
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::borrow::Cow;
use std::sync::Arc;

/// One entry of a tableau file: a number, or an expression string (`"1/2 - sqrt(3)/6"`) that
/// the harness evaluates to a number ([`evaluate`]).
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum Coef {
    /// A number (also what an expression evaluates to).
    Value(f64),
    /// An expression not yet evaluated.
    Expr(String),
}

/// A number (integers converted to `f64`) or a string; anything else is an error saying so.
impl<'de> Deserialize<'de> for Coef {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Coef, D::Error> {
        struct Entry;
        impl serde::de::Visitor<'_> for Entry {
            type Value = Coef;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a number or an expression string (e.g. \"1/3\")")
            }
            fn visit_f64<E>(self, v: f64) -> std::result::Result<Coef, E> {
                Ok(Coef::Value(v))
            }
            fn visit_i64<E>(self, v: i64) -> std::result::Result<Coef, E> {
                Ok(Coef::Value(v as f64))
            }
            fn visit_u64<E>(self, v: u64) -> std::result::Result<Coef, E> {
                Ok(Coef::Value(v as f64))
            }
            fn visit_str<E>(self, v: &str) -> std::result::Result<Coef, E> {
                Ok(Coef::Expr(v.to_string()))
            }
        }
        d.deserialize_any(Entry)
    }
}

/// Replace every expression entry of `c`, `a`, `b`, `b_hat` by its value under `eval`; an
/// expression that does not evaluate, or an entry that is not finite, is an input error naming
/// the key and the entry.
pub fn evaluate(
    cfg: &mut MethodConfig,
    eval: &dyn Fn(&str) -> std::result::Result<f64, String>,
) -> Result<()> {
    let name = cfg.name.clone();
    let one = |key: &str, at: String, e: &mut Coef| -> Result<()> {
        let bad = |why: String| Error::input(&name, key, format!("entry {key}{at}: {why}"));
        let v = match e {
            Coef::Value(v) => *v,
            Coef::Expr(s) => {
                eval(s).map_err(|why| bad(format!("{s:?} does not evaluate: {why}")))?
            }
        };
        if !v.is_finite() {
            return Err(bad(format!("{v} is not finite")));
        }
        *e = Coef::Value(v);
        Ok(())
    };
    for (key, v) in [
        ("c", &mut cfg.c),
        ("b", &mut cfg.b),
        ("b_hat", &mut cfg.b_hat),
    ] {
        for (i, e) in v.iter_mut().flatten().enumerate() {
            one(key, format!("[{i}]"), e)?;
        }
    }
    for (i, row) in cfg.a.iter_mut().flatten().enumerate() {
        for (j, e) in row.iter_mut().enumerate() {
            one("a", format!("[{i}][{j}]"), e)?;
        }
    }
    Ok(())
}

/// A tableau file's coefficients as numbers, checked: `a` (rows of length `s`, zeros filled in
/// above the diagonal for an explicit one), `b`, `c`, and `b_hat` if given.
struct Butcher {
    a: Vec<Vec<f64>>,
    b: Vec<f64>,
    c: Vec<f64>,
    b_hat: Option<Vec<f64>>,
}

fn values(file: &str, key: &str, v: &[Coef]) -> Result<Vec<f64>> {
    v.iter()
        .map(|e| match e {
            Coef::Value(x) if x.is_finite() => Ok(*x),
            Coef::Value(x) => Err(Error::input(file, key, format!("{x} is not finite"))),
            Coef::Expr(s) => Err(Error::input(
                file,
                key,
                format!("expression {s:?} not evaluated (read tableau files through hydroring::harness::method)"),
            )),
        })
        .collect()
}

/// The rows of `a`, each of length `s`: for an explicit tableau, rows `i` of length `i` (the
/// strictly lower triangle) or all of length `s` with zeros on and above the diagonal.
fn rows(cfg: &MethodConfig, s: usize, explicit: bool) -> Result<Vec<Vec<f64>>> {
    let bad = |reason: String| Error::input(&cfg.name, "a", reason);
    let raw = cfg
        .a
        .as_ref()
        .ok_or_else(|| bad(format!("required for integrator = \"{}\"", cfg.integrator)))?;
    if raw.len() != s {
        return Err(bad(format!(
            "has {} rows, expected {s} (one per stage, as b)",
            raw.len()
        )));
    }
    let triangle = explicit && raw.iter().enumerate().all(|(i, r)| r.len() == i);
    let square = raw.iter().all(|r| r.len() == s);
    if !triangle && !square {
        // The first row that fits neither shape (else, of a mix, the first off the triangle).
        let want = |i: usize| if explicit { i } else { s };
        let off = |(i, r): &(usize, &Vec<Coef>)| r.len() != want(*i);
        let rows = || raw.iter().enumerate();
        let (i, r) = (rows().find(|x| off(x) && x.1.len() != s))
            .or_else(|| rows().find(off))
            .expect("a row off both shapes");
        let shape = if explicit {
            format!("{i} (a strictly lower triangle, a = [[], [a21], [a31, a32], …]) or {s} in every row")
        } else {
            format!("{s} (a square {s} × {s} matrix)")
        };
        return Err(bad(format!(
            "ragged: row {} has {} entries, expected {shape}",
            i + 1,
            r.len()
        )));
    }
    let mut a = Vec::with_capacity(s);
    for (i, r) in raw.iter().enumerate() {
        let mut row = values(&cfg.name, "a", r)?;
        if let Some(j) = (explicit && !triangle)
            .then(|| (i..s).find(|&j| row[j] != 0.0))
            .flatten()
        {
            return Err(bad(format!(
                "not strictly lower triangular: a[{i}][{j}] = {} ≠ 0 (use integrator = \"implicit-rk\")",
                row[j]
            )));
        }
        row.resize(s, 0.0);
        a.push(row);
    }
    Ok(a)
}

impl Butcher {
    /// Read and check the keys of `cfg` (module doc).
    fn read(cfg: &MethodConfig, explicit: bool) -> Result<Butcher> {
        let file = cfg.name.as_str();
        let need = |key: &str, v: Option<&Vec<Coef>>| -> Result<Vec<f64>> {
            let v = v.ok_or_else(|| {
                Error::input(
                    file,
                    key,
                    format!("required for integrator = \"{}\"", cfg.integrator),
                )
            })?;
            values(file, key, v)
        };
        let b = need("b", cfg.b.as_ref())?;
        if b.is_empty() {
            return Err(Error::input(file, "b", "needs at least one stage"));
        }
        let s = b.len();
        let c = need("c", cfg.c.as_ref())?;
        let b_hat = cfg
            .b_hat
            .as_ref()
            .map(|v| values(file, "b_hat", v))
            .transpose()?;
        for (key, n) in [
            ("c", c.len()),
            ("b_hat", b_hat.as_ref().map_or(s, Vec::len)),
        ] {
            if n != s {
                return Err(Error::input(
                    file,
                    key,
                    format!("has {n} entries, expected {s} (as b)"),
                ));
            }
        }
        let a = rows(cfg, s, explicit)?;
        for (i, (row, ci)) in a.iter().zip(&c).enumerate() {
            let sum: f64 = row.iter().sum();
            let size = row.iter().map(|x| x.abs()).sum::<f64>().max(1.0);
            if (sum - ci).abs() > ORDER_TOLERANCE * size {
                return Err(Error::input(
                    file,
                    "c",
                    format!("c[{i}] = {ci} is not the row sum Σ_j a[{i}][j] = {sum}"),
                ));
            }
        }
        let t = Butcher { a, b, c, b_hat };
        t.check_orders(cfg)?;
        Ok(t)
    }

    /// The stated `order` and `embedded_order` against the rooted-tree conditions.
    fn check_orders(&self, cfg: &MethodConfig) -> Result<()> {
        let file = cfg.name.as_str();
        let max = super::order_conditions::MAX_ORDER as u32;
        let check = |key: &str, p: Option<u32>, w: &[f64]| -> Result<()> {
            let p = p.ok_or_else(|| {
                Error::input(
                    file,
                    key,
                    format!(
                        "required with {}",
                        if key == "order" { "b" } else { "b_hat" }
                    ),
                )
            })?;
            if !(1..=max).contains(&p) {
                return Err(Error::input(
                    file,
                    key,
                    format!("must be 1 … {max}, got {p}"),
                ));
            }
            match first_violation(&self.a, w, p as usize) {
                Some(v) => Err(Error::input(
                    file,
                    key,
                    format!("claims order {p}, but the {v}"),
                )),
                None => Ok(()),
            }
        };
        check("order", cfg.order, &self.b)?;
        match &self.b_hat {
            Some(bh) => check("embedded_order", cfg.embedded_order, bh),
            None if cfg.embedded_order.is_some() => Err(Error::input(
                file,
                "embedded_order",
                "only with b_hat (the embedded weights)",
            )),
            None => Ok(()),
        }
    }
}

/// `integrator = "explicit-rk"`: the tableau on the explicit core. Without `b_hat` it runs at
/// the fixed step `dt` (required; `rtol`/`atol` do not apply); with `b_hat` under error control
/// (`ẽ = b − b̂`, step-size exponent `1/(embedded_order + 1)`), or at `dt` if given. The core
/// reuses the stage `f(t + h, y₁)` as the next step's first: when the file's last stage already
/// is that stage (last row of `a` = `b`, `c = 1`) and carries no error weight it is used as is,
/// else one stage `(a = b, c = 1)` is appended (Dormand–Prince 5(4), whose estimate weighs its
/// last stage, then costs 7 evaluations per step instead of 6). Dense output: [`Dense::Hermite`].
pub fn explicit_rk(cfg: &MethodConfig) -> Result<ExplicitRk> {
    let t = Butcher::read(cfg, true)?;
    let s = t.b.len();
    let e: Vec<f64> = match &t.b_hat {
        Some(bh) => t.b.iter().zip(bh).map(|(b, bh)| b - bh).collect(),
        None => {
            require_dt(&cfg.name, cfg.dt)?;
            if let Some(key) = [("rtol", cfg.rtol), ("atol", cfg.atol)]
                .iter()
                .find(|k| k.1.is_some())
                .map(|k| k.0)
            {
                return Err(Error::input(&cfg.name, key, "needs an embedded pair (b_hat, embedded_order) or drop it: without b_hat the step is the fixed dt"));
            }
            vec![0.0; s]
        }
    };
    let fsal = t.a[s - 1] == t.b && t.c[s - 1] == 1.0 && e[s - 1] == 0.0;
    let (mut a, mut c) = (t.a, t.c);
    if !fsal {
        a.push(t.b.clone());
        c.push(1.0);
    }
    // The core reads row `i` as `a_i1 … a_i,i−1`.
    let a = a.into_iter().enumerate().map(|(i, mut r)| {
        r.truncate(i);
        r
    });
    let tableau = ExplicitTableau {
        name: Cow::Owned(cfg.name.clone()),
        order: cfg.order.unwrap_or(1),
        error_order: cfg.embedded_order.map_or(1, |q| q + 1),
        stages: c.len(),
        a: Rows::Owned(a.collect()),
        c: Cow::Owned(c),
        b: Cow::Owned(t.b),
        error: ErrorEstimate::Embedded(Cow::Owned(e)),
        dense: Dense::Hermite,
    };
    Ok(ExplicitRk {
        tableau: Arc::new(tableau),
        rtol: cfg.rtol.unwrap_or(1e-10),
        atol: cfg.atol.unwrap_or(1e-12),
        dt: cfg.dt,
    })
}

/// `integrator = "implicit-rk"`: the full tableau on the implicit core at the fixed step `dt`,
/// with the file's Newton options. `b_hat` does not apply. The stage order (the largest `q ≤ s`
/// with `C(q)`: `Σ_j a_ij c_j^(k−1) = c_i^k/k`, to [`ORDER_TOLERANCE`] relative) selects the
/// dense output as for the built-in tableaux (stage slopes for `q ≥ 3`, else cubic Hermite).
pub fn implicit_rk(cfg: &MethodConfig) -> Result<ImplicitRk> {
    if cfg.b_hat.is_some() || cfg.embedded_order.is_some() {
        let key = if cfg.b_hat.is_some() {
            "b_hat"
        } else {
            "embedded_order"
        };
        return Err(Error::input(
            &cfg.name,
            key,
            "only for integrator = \"explicit-rk\" (an embedded pair)",
        ));
    }
    let t = Butcher::read(cfg, false)?;
    let s = t.b.len();
    let stage_order = (1..=s)
        .take_while(|&k| simplifying_c(&t.a, &t.c, k))
        .count();
    let flat: Vec<f64> = t.a.concat();
    let tableau = ImplicitTableau {
        name: Cow::Owned(cfg.name.clone()),
        s,
        a_q: flat.clone(),
        a_p: flat,
        b: t.b,
        c: t.c,
        order: cfg.order.unwrap_or(1) as usize,
        stage_order,
    };
    Ok(ImplicitRk {
        tableau: Arc::new(tableau),
        dt: require_dt(&cfg.name, cfg.dt)?,
        newton: cfg.newton_options(),
    })
}

/// `C(k)` for one power: `Σ_j a_ij c_j^(k−1) = c_i^k / k` for every row.
fn simplifying_c(a: &[Vec<f64>], c: &[f64], k: usize) -> bool {
    a.iter().zip(c).all(|(row, ci)| {
        let terms = row.iter().zip(c).map(|(x, cj)| x * cj.powi(k as i32 - 1));
        let size = terms.clone().map(f64::abs).sum::<f64>().max(1.0);
        (terms.sum::<f64>() - ci.powi(k as i32) / k as f64).abs() <= ORDER_TOLERANCE * size
    })
}

/// The checked `(a, b)` of a tableau file (`a` square, zeros above the diagonal of an explicit
/// one), for its properties.
pub fn coefficients(cfg: &MethodConfig) -> Result<(Vec<Vec<f64>>, Vec<f64>)> {
    let t = Butcher::read(cfg, cfg.integrator == super::Kind::ExplicitRk)?;
    Ok((t.a, t.b))
}
