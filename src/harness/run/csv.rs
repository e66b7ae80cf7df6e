//! CSV number formatting for `trajectory.csv`: shortest round-trip decimal of each f64 (the
//! `zmij` formatter, the one serde_json uses), so that parsing a field gives back the exact
//! value, at a fraction of the cost of `format!("{:.17e}")`. Non-finite values are written as
//! `NaN`, `inf`, `-inf` (they cannot occur in a finished run; the driver stops on them).

/// Append `vals` as one comma-separated row (with newline) to `out`.
pub fn push_row(out: &mut String, vals: impl IntoIterator<Item = f64>) {
    let mut buf = zmij::Buffer::new();
    for (i, v) in vals.into_iter().enumerate() {
        if i > 0 {
            out.push(',');
        }
        out.push_str(buf.format(v));
    }
    out.push('\n');
}

#[cfg(test)]
mod tests {
    use super::push_row;

    #[test]
    fn fields_round_trip_exactly() {
        let vals = [
            0.0,
            -0.0,
            1.0,
            0.1,
            -1.0 / 3.0,
            6.02214076e23,
            5e-324,
            f64::MAX,
            1e-7,
        ];
        let mut s = String::new();
        push_row(&mut s, vals);
        assert!(s.ends_with('\n'));
        let back: Vec<f64> = s
            .trim_end()
            .split(',')
            .map(|f| f.parse().unwrap())
            .collect();
        assert_eq!(back.len(), vals.len());
        for (a, b) in back.iter().zip(&vals) {
            assert_eq!(a.to_bits(), b.to_bits(), "{a} vs {b}");
        }
    }
}
