//! Numbers as a reader wants them: rounded to a number of significant digits, printed in
//! their shortest form (9.6 / 96 reads 0.1, a sum of costs 27.000000000000007 reads 27).

/// `v` at `digits` significant digits, then in its shortest decimal form.
pub fn significant(v: f64, digits: usize) -> String {
    if !v.is_finite() || digits == 0 {
        return format!("{v}");
    }
    let rounded: f64 = format!("{v:.*e}", digits - 1).parse().unwrap_or(v);
    format!("{rounded}")
}

/// `n` things, in the singular for one: "1 input", "3 rows", "2 boxes".
pub fn count(n: usize, thing: &str) -> String {
    let plural = if thing.ends_with('x') { "es" } else { "s" };
    format!("{n} {thing}{}", if n == 1 { "" } else { plural })
}

#[cfg(test)]
mod tests {
    use super::{count, significant};

    #[test]
    fn one_thing_is_singular() {
        assert_eq!(count(1, "input"), "1 input");
        assert_eq!(count(2, "box"), "2 boxes");
        assert_eq!(count(0, "row"), "0 rows");
    }

    #[test]
    fn rounding_noise_goes_and_digits_stay() {
        assert_eq!(significant(27.000000000000007, 12), "27");
        assert_eq!(significant(9.6 / 96.0, 12), "0.1");
        assert_eq!(significant(0.114605960948123, 12), "0.114605960948");
        assert_eq!(significant(-0.0277433012, 6), "-0.0277433");
        assert_eq!(significant(f64::INFINITY, 6), "inf");
    }
}
