//! Arithmetic expressions of input files (scenario files, Poincaré sections; docs/interface.md):
//! numbers, `pi`, `+ - * / ^`, parentheses and the functions
//! `sin cos tan sec csc cot asin acos atan sqrt exp ln abs`.
//! `^` binds tighter than unary minus and is right-associative (`-2^2 = -4`, `2^3^2 = 512`).
//! One parser evaluates in `f64` ([`eval`], [`eval_with`]) or in second-order jets
//! ([`eval_jet`], [`jet`]: value, first and second derivative by forward-mode differentiation).

pub mod jet;

pub use jet::Jet;

/// Evaluate `src`. The error says what is wrong and at which character.
pub fn eval(src: &str) -> Result<f64, String> {
    eval_with(src, &|_| None)
}

/// Longest expression accepted (bytes), checked before parsing.
pub const MAX_LEN: usize = 10_000;

/// Deepest nesting accepted: parentheses, function calls, unary signs and `^` each open one
/// level of the recursive-descent parser, so this bounds its stack.
pub const MAX_NESTING: usize = 200;

/// Characters of the expression an error message shows.
const SHOWN: usize = 60;

/// `src` as an error message shows it: quoted, cut after [`SHOWN`] characters.
fn shown(src: &str) -> String {
    match src.char_indices().nth(SHOWN) {
        None => format!("{src:?}"),
        Some((cut, _)) => format!("{:?}… ({} characters)", &src[..cut], src.chars().count()),
    }
}

/// Evaluate `src` with named variables (`vars(name)`, consulted before the built-in names;
/// names may contain `_`), e.g. a Poincaré section condition `gamma2_dot`.
pub fn eval_with(src: &str, vars: &dyn Fn(&str) -> Option<f64>) -> Result<f64, String> {
    eval_generic(src, vars)
}

/// Evaluate `src`, an expression of the variable `var`, with its value and first two time
/// derivatives at `t` ([`Jet`], forward-mode differentiation: `var` is the jet `(t, 1, 0)`);
/// exact to round-off, no finite differences. E.g. a gait `Γ(t) = 0.2 sin(t)` gives
/// `(0.2 sin t, 0.2 cos t, −0.2 sin t)`.
pub fn eval_jet(src: &str, var: &str, t: f64) -> Result<Jet, String> {
    let j = eval_generic(src, &|name| (name == var).then_some(Jet::variable(t)))?;
    if !(j.d1.is_finite() && j.d2.is_finite()) {
        return Err(format!(
            "the derivatives of {} are not finite at {var} = {t} ({}, {})",
            shown(src),
            j.d1,
            j.d2
        ));
    }
    Ok(j)
}

fn eval_generic<T: Scalar>(src: &str, vars: &dyn Fn(&str) -> Option<T>) -> Result<T, String> {
    if src.len() > MAX_LEN {
        return Err(format!(
            "expression {} is longer than {MAX_LEN} bytes",
            shown(src)
        ));
    }
    let mut p = Parser {
        s: src.as_bytes(),
        i: 0,
        depth: 0,
        vars,
    };
    let v = p.sum()?;
    p.ws();
    if p.i < p.s.len() {
        return Err(p.err("unexpected character"));
    }
    if !v.value().is_finite() {
        return Err(format!(
            "expression {} is not finite ({})",
            shown(src),
            v.value()
        ));
    }
    Ok(v)
}

struct Parser<'a, T> {
    s: &'a [u8],
    i: usize,
    /// Current nesting (see [`MAX_NESTING`]).
    depth: usize,
    vars: &'a dyn Fn(&str) -> Option<T>,
}

impl<T: Scalar> Parser<'_, T> {
    /// Enter one nesting level of [`MAX_NESTING`].
    fn enter(&mut self) -> Result<(), String> {
        self.depth += 1;
        if self.depth > MAX_NESTING {
            return Err(self.err(&format!("nesting deeper than {MAX_NESTING} levels")));
        }
        Ok(())
    }

    fn err(&self, what: &str) -> String {
        let src = shown(&String::from_utf8_lossy(self.s));
        match self.s.get(self.i) {
            Some(&c) => format!("{what} {:?} at position {} in {src}", c as char, self.i + 1),
            None => format!("{what}: unexpected end of {src}"),
        }
    }

    fn ws(&mut self) {
        while self.i < self.s.len() && self.s[self.i].is_ascii_whitespace() {
            self.i += 1;
        }
    }

    fn eat(&mut self, c: u8) -> bool {
        self.ws();
        if self.s.get(self.i) == Some(&c) {
            self.i += 1;
            true
        } else {
            false
        }
    }

    fn sum(&mut self) -> Result<T, String> {
        let mut v = self.product()?;
        loop {
            if self.eat(b'+') {
                v = v + self.product()?;
            } else if self.eat(b'-') {
                v = v - self.product()?;
            } else {
                return Ok(v);
            }
        }
    }

    fn product(&mut self) -> Result<T, String> {
        let mut v = self.unary()?;
        loop {
            if self.eat(b'*') {
                v = v * self.unary()?;
            } else if self.eat(b'/') {
                v = v / self.unary()?;
            } else {
                return Ok(v);
            }
        }
    }

    fn unary(&mut self) -> Result<T, String> {
        self.enter()?;
        let v = if self.eat(b'-') {
            -self.unary()?
        } else if self.eat(b'+') {
            self.unary()?
        } else {
            self.power()?
        };
        self.depth -= 1;
        Ok(v)
    }

    fn power(&mut self) -> Result<T, String> {
        let base = self.atom()?;
        if self.eat(b'^') {
            let exp = self.unary()?;
            Ok(base.pow(exp))
        } else {
            Ok(base)
        }
    }

    fn atom(&mut self) -> Result<T, String> {
        self.ws();
        let start = self.i;
        match self.s.get(self.i) {
            Some(b'(') => {
                self.i += 1;
                let v = self.sum()?;
                if !self.eat(b')') {
                    return Err(self.err("expected ')'"));
                }
                Ok(v)
            }
            Some(c) if c.is_ascii_digit() || *c == b'.' => self.number(start),
            Some(c) if c.is_ascii_alphabetic() => self.name(start),
            _ => Err(self.err("expected a number, a name or '('")),
        }
    }

    /// A number literal starting at `start`: digits and '.', an optional exponent.
    fn number(&mut self, start: usize) -> Result<T, String> {
        while self.i < self.s.len() && (self.s[self.i].is_ascii_digit() || self.s[self.i] == b'.') {
            self.i += 1;
        }
        if self.i < self.s.len() && (self.s[self.i] == b'e' || self.s[self.i] == b'E') {
            let save = self.i;
            self.i += 1;
            if self.i < self.s.len() && (self.s[self.i] == b'+' || self.s[self.i] == b'-') {
                self.i += 1;
            }
            if self.i < self.s.len() && self.s[self.i].is_ascii_digit() {
                while self.i < self.s.len() && self.s[self.i].is_ascii_digit() {
                    self.i += 1;
                }
            } else {
                self.i = save;
            }
        }
        let text = std::str::from_utf8(&self.s[start..self.i]).unwrap_or("");
        text.parse::<f64>().map(T::constant).map_err(|_| {
            self.i = start;
            self.err("bad number")
        })
    }

    /// A variable, `pi`, or a function of [`FUNCTIONS`] applied to a parenthesised sum.
    fn name(&mut self, start: usize) -> Result<T, String> {
        while self.i < self.s.len()
            && (self.s[self.i].is_ascii_alphanumeric() || self.s[self.i] == b'_')
        {
            self.i += 1;
        }
        let name = std::str::from_utf8(&self.s[start..self.i]).unwrap_or("");
        if let Some(v) = (self.vars)(name) {
            return Ok(v);
        }
        if name == "pi" {
            return Ok(T::constant(std::f64::consts::PI));
        }
        let Some(k) = FUNCTIONS.iter().position(|(n, _)| *n == name) else {
            self.i = start;
            let known: Vec<&str> = FUNCTIONS.iter().map(|(n, _)| *n).collect();
            return Err(format!(
                "unknown name {} at position {} in {} (known: pi, {})",
                shown(name),
                start + 1,
                shown(&String::from_utf8_lossy(self.s)),
                known.join(", ")
            ));
        };
        if !self.eat(b'(') {
            return Err(self.err(&format!("expected '(' after {}", shown(name))));
        }
        let v = self.sum()?;
        if !self.eat(b')') {
            return Err(self.err("expected ')'"));
        }
        Ok(v.apply(k))
    }
}

/// A named function of one argument.
type Function = (&'static str, fn(f64) -> f64);

/// The numbers an expression evaluates in: `f64`, or a [`Jet`] carrying two time derivatives.
pub trait Scalar:
    Copy
    + std::ops::Add<Output = Self>
    + std::ops::Sub<Output = Self>
    + std::ops::Mul<Output = Self>
    + std::ops::Div<Output = Self>
    + std::ops::Neg<Output = Self>
{
    /// A constant.
    fn constant(x: f64) -> Self;
    /// The value.
    fn value(self) -> f64;
    /// `self ^ e`.
    fn pow(self, e: Self) -> Self;
    /// Function `k` of [`FUNCTIONS`] applied to `self`.
    fn apply(self, k: usize) -> Self;
}

impl Scalar for f64 {
    fn constant(x: f64) -> f64 {
        x
    }
    fn value(self) -> f64 {
        self
    }
    fn pow(self, e: f64) -> f64 {
        self.powf(e)
    }
    fn apply(self, k: usize) -> f64 {
        (FUNCTIONS[k].1)(self)
    }
}

/// The functions an expression may call, by name.
pub(crate) const FUNCTIONS: [Function; 13] = [
    ("sin", f64::sin),
    ("cos", f64::cos),
    ("tan", f64::tan),
    ("sec", sec),
    ("csc", csc),
    ("cot", cot),
    ("asin", f64::asin),
    ("acos", f64::acos),
    ("atan", f64::atan),
    ("sqrt", f64::sqrt),
    ("exp", f64::exp),
    ("ln", f64::ln),
    ("abs", f64::abs),
];

fn sec(x: f64) -> f64 {
    1.0 / x.cos()
}

fn csc(x: f64) -> f64 {
    1.0 / x.sin()
}

fn cot(x: f64) -> f64 {
    1.0 / x.tan()
}

#[cfg(test)]
mod tests {
    use super::eval;
    use std::f64::consts::PI;

    #[test]
    fn arithmetic_and_functions() {
        assert_eq!(eval("1 + 2 * 3").unwrap(), 7.0);
        assert_eq!(eval("-2^2").unwrap(), -4.0);
        assert_eq!(eval("2^3^2").unwrap(), 512.0);
        assert_eq!(eval("(1+2)*3").unwrap(), 9.0);
        assert_eq!(eval("1e-3").unwrap(), 0.001);
        assert!((eval("19*pi/24").unwrap() - 19.0 * PI / 24.0).abs() < 1e-15);
        assert!((eval("sec(5*pi/24)/2").unwrap() - 0.5 / (5.0 * PI / 24.0).cos()).abs() < 1e-15);
        assert!(
            (eval("(sin(19*pi/24) - sin(29*pi/24))/3").unwrap()
                - ((19.0 * PI / 24.0).sin() - (29.0 * PI / 24.0).sin()) / 3.0)
                .abs()
                < 1e-15
        );
        assert_eq!(eval("sqrt(16)").unwrap(), 4.0);
    }

    #[test]
    fn errors_say_where() {
        assert!(eval("1 +").unwrap_err().contains("end"));
        assert!(eval("foo(1)").unwrap_err().contains("unknown name \"foo\""));
        assert!(eval("2 * (3").unwrap_err().contains("')'"));
        assert!(eval("1/0").unwrap_err().contains("not finite"));
        assert!(eval("3 4").unwrap_err().contains("position 3"));
    }
}
