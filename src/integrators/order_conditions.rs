//! Butcher's order conditions of a Runge–Kutta tableau `(A, b, c)` on the rooted trees, and the
//! structural properties of a tableau (Hairer, Nørsett & Wanner, *Solving ODEs I*, §II.2–II.3;
//! Hairer, Lubich & Wanner, *Geometric Numerical Integration*, §III.1, §VI.4).
//!
//! A method has order `p` iff for every rooted tree `τ` with `|τ| ≤ p` nodes
//!
//! ```text
//! Φ(τ) = Σ_i b_i g_i(τ) = 1/γ(τ),   g_i(τ) = Π_{children σ} (A g(σ))_i,   γ(τ) = |τ| Π γ(σ)
//! ```
//!
//! (HNW I, Theorem II.2.13). The trees are generated, not listed: those of order `k + 1` are the
//! trees of order `k` with one leaf grafted onto one node, each kept once in a canonical form
//! (children sorted), giving 1, 1, 2, 4, 9, 20, 48, 115, 286, 719 trees of orders 1 … 10.
//!
//! Coefficients read from a file are correct only to rounding, so a condition holds when
//! `|Φ(τ) − 1/γ(τ)| ≤ ORDER_TOLERANCE · max(1, Σ_i |b_i g_i(τ)|)`: relative to the size of the
//! terms summed, which keeps the test meaningful for pairs with large weights (DOP853 has
//! `|b_i| ≈ 5.8`).

use std::collections::BTreeSet;

/// Relative tolerance of an order condition (module doc): exact-fraction entries evaluated in
/// double precision meet the conditions to ~1e-15; a false claim misses one by far more (RK4
/// misses the order-5 bushy tree by 1/120).
pub const ORDER_TOLERANCE: f64 = 1e-12;

/// Highest order the checker generates trees for.
pub const MAX_ORDER: usize = 12;

/// A rooted tree as the sorted list of its subtrees (the leaf `τ` has none).
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub struct Tree(pub Vec<Tree>);

impl Tree {
    /// Number of nodes `|τ|` (the order of its condition).
    pub fn order(&self) -> usize {
        1 + self.0.iter().map(Tree::order).sum::<usize>()
    }

    /// The density `γ(τ) = |τ| Π γ(child)`.
    pub fn density(&self) -> f64 {
        self.order() as f64 * self.0.iter().map(Tree::density).product::<f64>()
    }

    /// Every tree obtained by attaching one leaf to one node, in canonical form.
    fn grafts(&self) -> Vec<Tree> {
        let mut with_leaf = self.0.clone();
        with_leaf.push(Tree(vec![]));
        with_leaf.sort();
        let mut out = vec![Tree(with_leaf)];
        for (i, c) in self.0.iter().enumerate() {
            for g in c.grafts() {
                let mut ch = self.0.clone();
                ch[i] = g;
                ch.sort();
                out.push(Tree(ch));
            }
        }
        out
    }

    /// Butcher's bracket notation: `τ`, `[τ]`, `[τ²]`, `[[τ]]`, `[τ[τ]]`, … (equal subtrees
    /// as powers).
    pub fn bracket(&self) -> String {
        if self.0.is_empty() {
            return "τ".into();
        }
        let mut s = String::from("[");
        let mut i = 0;
        while i < self.0.len() {
            let n = self.0[i..].iter().take_while(|t| **t == self.0[i]).count();
            s += &self.0[i].bracket();
            if n > 1 {
                s += &superscript(n);
            }
            i += n;
        }
        s + "]"
    }

    /// `g(τ)` for the rows `a` (row `i` holds `a_i1 …`; missing entries are zero): the
    /// elementary weight of `τ` under weights `w` is `Σ w_i g_i(τ)`.
    pub fn stage_weights<R: AsRef<[f64]>>(&self, a: &[R]) -> Vec<f64> {
        let mut g = vec![1.0; a.len()];
        for child in &self.0 {
            let gc = child.stage_weights(a);
            for (gi, row) in g.iter_mut().zip(a) {
                *gi *= row
                    .as_ref()
                    .iter()
                    .zip(&gc)
                    .map(|(x, y)| x * y)
                    .sum::<f64>();
            }
        }
        g
    }
}

fn superscript(n: usize) -> String {
    const DIGITS: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];
    n.to_string()
        .bytes()
        .map(|b| DIGITS[(b - b'0') as usize])
        .collect()
}

/// Every rooted tree of order `1 … p`, by order, each order in canonical (sorted) order: the
/// bushy tree `[τ^(k−1)]` comes first among the trees of order `k`.
pub fn trees(p: usize) -> Vec<Tree> {
    let mut all = vec![];
    let mut last: BTreeSet<Tree> = [Tree(vec![])].into();
    for k in 1..=p {
        if k > 1 {
            last = last.iter().flat_map(Tree::grafts).collect();
        }
        all.extend(last.iter().cloned());
    }
    all
}

/// A violated order condition: the tree, its order and `Φ(τ) − 1/γ(τ)`.
#[derive(Debug, Clone, PartialEq)]
pub struct Violation {
    /// The tree in bracket notation ([`Tree::bracket`]).
    pub tree: String,
    /// Its order `|τ|`.
    pub order: usize,
    /// `Σ b_i g_i(τ) − 1/γ(τ)`.
    pub residual: f64,
}

impl std::fmt::Display for Violation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "order-{} condition of tree {} fails: Σ b_i Φ_i − 1/γ = {:.3e}",
            self.order, self.tree, self.residual
        )
    }
}

/// The first tree of order `≤ p` (by order, then canonical order) whose condition the weights
/// `b` with the rows `a` violate beyond [`ORDER_TOLERANCE`], if any. `p` is capped at
/// [`MAX_ORDER`].
pub fn first_violation(a: &[Vec<f64>], b: &[f64], p: usize) -> Option<Violation> {
    trees(p.min(MAX_ORDER)).into_iter().find_map(|t| {
        let g = t.stage_weights(a);
        let terms = b.iter().zip(&g).map(|(x, y)| x * y);
        let size = terms.clone().map(f64::abs).sum::<f64>().max(1.0);
        let residual = terms.sum::<f64>() - 1.0 / t.density();
        (residual.abs() > ORDER_TOLERANCE * size).then(|| Violation {
            tree: t.bracket(),
            order: t.order(),
            residual,
        })
    })
}

/// The largest `p ≤ max` for which every condition of order `≤ p` holds.
pub fn order_of(a: &[Vec<f64>], b: &[f64], max: usize) -> usize {
    match first_violation(a, b, max) {
        Some(v) => v.order - 1,
        None => max.min(MAX_ORDER),
    }
}

/// Structural properties of a tableau (rows of `a` may be short: missing entries are zero).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Structure {
    /// `B A + Aᵀ B − b bᵀ = 0`, `B = diag(b)` (HLW Theorem VI.4.3), to [`ORDER_TOLERANCE`].
    pub symplectic: bool,
    /// The last row of `a` equals `b`.
    pub stiffly_accurate: bool,
    /// `a` strictly lower triangular.
    pub explicit: bool,
    /// First same as last: stiffly accurate with a zero first row (the last stage of a step is
    /// the first of the next).
    pub fsal: bool,
}

/// The [`Structure`] of `(a, b)`.
pub fn structure(a: &[Vec<f64>], b: &[f64]) -> Structure {
    let s = b.len();
    let at = |i: usize, j: usize| a.get(i).and_then(|r| r.get(j)).copied().unwrap_or(0.0);
    let close = |x: f64, y: f64| (x - y).abs() <= ORDER_TOLERANCE * x.abs().max(y.abs()).max(1.0);
    let symplectic =
        (0..s).all(|i| (0..s).all(|j| close(b[i] * at(i, j) + b[j] * at(j, i), b[i] * b[j])));
    let stiffly_accurate = s > 0 && (0..s).all(|j| close(at(s - 1, j), b[j]));
    let explicit = (0..s).all(|i| (i..s).all(|j| at(i, j) == 0.0));
    let fsal = stiffly_accurate && (0..s).all(|j| at(0, j) == 0.0);
    Structure {
        symplectic,
        stiffly_accurate,
        explicit,
        fsal,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rows(a: &[&[f64]]) -> Vec<Vec<f64>> {
        a.iter().map(|r| r.to_vec()).collect()
    }

    /// The numbers of rooted trees of orders 1 … 10 (OEIS A000081).
    #[test]
    fn tree_counts() {
        let ts = trees(10);
        for (k, n) in [1, 1, 2, 4, 9, 20, 48, 115, 286, 719].iter().enumerate() {
            assert_eq!(
                ts.iter().filter(|t| t.order() == k + 1).count(),
                *n,
                "order {}",
                k + 1
            );
        }
        let names: Vec<String> = trees(3).iter().map(Tree::bracket).collect();
        assert_eq!(names, ["τ", "[τ]", "[τ²]", "[[τ]]"]);
        // γ([τ[τ]]) = 4 · 1 · 2.
        assert_eq!(
            Tree(vec![Tree(vec![]), Tree(vec![Tree(vec![])])]).density(),
            8.0
        );
    }

    /// Classical RK4 has order 4, not 5; its first failing tree is the bushy `[τ⁴]`:
    /// `Σ b_i c_i⁴ = 2/3 · 1/16 + 1/6 = 5/24`, residual `5/24 − 1/5 = 1/120`.
    #[test]
    fn rk4() {
        let a = rows(&[&[], &[0.5], &[0.0, 0.5], &[0.0, 0.0, 1.0]]);
        let b = [1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0];
        assert_eq!(first_violation(&a, &b, 4), None);
        let v = first_violation(&a, &b, 5).expect("not order 5");
        assert_eq!((v.tree.as_str(), v.order), ("[τ⁴]", 5));
        assert!((v.residual - 1.0 / 120.0).abs() < 1e-15, "{v}");
        assert_eq!(order_of(&a, &b, 10), 4);
        let s = structure(&a, &b);
        assert!(s.explicit && !s.symplectic && !s.stiffly_accurate && !s.fsal);
    }

    /// Heun's 2-stage method has order 2: `Σ b_i c_i² = 1/2 ≠ 1/3` at `[τ²]`.
    #[test]
    fn heun() {
        let a = rows(&[&[], &[1.0]]);
        let v = first_violation(&a, &[0.5, 0.5], 3).expect("not order 3");
        assert_eq!((v.tree.as_str(), v.order), ("[τ²]", 3));
        assert!((v.residual - (0.5 - 1.0 / 3.0)).abs() < 1e-15);
    }

    /// The 2-stage Gauss method has order 4 (not 5) and is symplectic, not stiffly accurate.
    #[test]
    fn gauss4() {
        let r = 3f64.sqrt() / 6.0;
        let a = rows(&[&[0.25, 0.25 - r], &[0.25 + r, 0.25]]);
        let b = [0.5, 0.5];
        assert_eq!(order_of(&a, &b, 10), 4);
        let s = structure(&a, &b);
        assert!(s.symplectic && !s.explicit && !s.stiffly_accurate && !s.fsal);
    }

    /// Lobatto IIIA with 2 stages (the trapezoidal rule): order 2, stiffly accurate, FSAL.
    #[test]
    fn trapezoidal() {
        let a = rows(&[&[0.0, 0.0], &[0.5, 0.5]]);
        let b = [0.5, 0.5];
        assert_eq!(order_of(&a, &b, 10), 2);
        let s = structure(&a, &b);
        assert!(s.stiffly_accurate && s.fsal && !s.explicit && !s.symplectic);
    }
}
