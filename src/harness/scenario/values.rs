//! Numbers in scenario and layout files: a TOML number or a string holding an arithmetic
//! expression ([`crate::expr`]), checked finite, with errors naming the file and the key.

use crate::error::{Error, Result};
use crate::expr;
use serde::Deserialize;

/// A number or an expression string.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum Num {
    /// An integer literal.
    Int(i64),
    /// A float literal.
    Float(f64),
    /// An expression such as `"sec(5*pi/24)/2"`.
    Expr(String),
}

impl Num {
    /// The value; `key` and `file` name the place in error messages.
    pub fn value(&self, file: &str, key: &str) -> Result<f64> {
        FileValues { file }.num(key, self)
    }
}

/// One number or a list (for `springs`).
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum NumOrList {
    /// The same value for every cylinder.
    One(Num),
    /// One value per cylinder.
    List(Vec<Num>),
}

/// `order = 16` or `order = "auto"`.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum OrderSpec {
    /// A fixed order.
    Fixed(i64),
    /// `"auto"`.
    Named(String),
}

/// Evaluates the numbers of one file (its name goes into every error).
pub struct FileValues<'a> {
    /// The file, as shown in errors.
    pub file: &'a str,
}

impl FileValues<'_> {
    /// An input error at `key`.
    pub fn err(&self, key: &str, reason: impl Into<String>) -> Error {
        Error::input(self.file, key, reason)
    }

    /// The value of `v` (finite).
    pub fn num(&self, key: &str, v: &Num) -> Result<f64> {
        let x = match v {
            Num::Int(i) => *i as f64,
            Num::Float(f) => *f,
            Num::Expr(s) => expr::eval(s).map_err(|e| self.err(key, e))?,
        };
        if !x.is_finite() {
            return Err(self.err(key, format!("value is not finite ({x})")));
        }
        Ok(x)
    }

    /// A required number.
    pub fn required(&self, key: &str, v: &Option<Num>) -> Result<f64> {
        self.num(key, v.as_ref().ok_or_else(|| self.err(key, "missing"))?)
    }

    /// Exactly `len` numbers (`key[1]`, … in errors).
    pub fn list(&self, key: &str, v: &[Num], len: usize) -> Result<Vec<f64>> {
        if v.len() != len {
            return Err(self.err(key, format!("expected {len} values, got {}", v.len())));
        }
        v.iter()
            .enumerate()
            .map(|(i, x)| self.num(&format!("{key}[{}]", i + 1), x))
            .collect()
    }

    /// `len` numbers, zeros when absent.
    pub fn opt_list(&self, key: &str, v: &Option<Vec<Num>>, len: usize) -> Result<Vec<f64>> {
        match v {
            Some(v) => self.list(key, v, len),
            None => Ok(vec![0.0; len]),
        }
    }

    /// A non-negative integer.
    pub fn count(&self, key: &str, v: &Num) -> Result<usize> {
        let x = self.num(key, v)?;
        if x < 0.0 || x.fract() != 0.0 || x > 1e9 {
            return Err(self.err(key, format!("must be a non-negative integer, got {x}")));
        }
        Ok(x as usize)
    }
}
