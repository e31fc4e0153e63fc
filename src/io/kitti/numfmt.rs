//! Number formatting that reproduces KITTI's files and never loses a value.
//!
//! KITTI writes `%.2f` (object labels), `%f` (tracking labels) and `%.12e`
//! (calib). Writing a parsed value back in the same format gives the file's
//! own bytes; a value that format cannot represent (a detector's 4-decimal
//! score, a value set from code) falls back to the shortest text that
//! re-parses to the same `f64`, so a round trip never changes a value.

/// `%.{decimals}f`, or the shortest exact text where that would round.
pub fn fixed(v: f64, decimals: usize) -> String {
    let s = format!("{v:.decimals$}");
    if s.parse::<f64>().ok() == Some(v) {
        s
    } else {
        shortest(v)
    }
}

/// An integral value as an integer (`-1`, `-1000`), otherwise [`fixed`].
/// KITTI writes DontCare placeholders and tracking truncation this way.
pub fn int_or_fixed(v: f64, decimals: usize) -> String {
    if v.fract() == 0.0 && v.abs() < 1e15 {
        // Exact: the value is integral and well inside i64's range.
        format!("{}", v as i64)
    } else {
        fixed(v, decimals)
    }
}

/// C's `%.{digits}e` (exponent with a sign and at least two digits), or the
/// shortest exact scientific text where that would round.
pub fn sci(v: f64, digits: usize) -> String {
    let s = c_exponent(&format!("{v:.digits$e}"));
    if s.parse::<f64>().ok() == Some(v) {
        s
    } else {
        c_exponent(&format!("{v:e}"))
    }
}

fn shortest(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 || (1e-5..1e16).contains(&a) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// Rust writes `7.2e2`, C `7.2e+02`.
fn c_exponent(s: &str) -> String {
    match s.split_once('e') {
        Some((mantissa, exp)) => {
            let (sign, digits) = match exp.strip_prefix('-') {
                Some(d) => ('-', d),
                None => ('+', exp),
            };
            format!("{mantissa}e{sign}{digits:0>2}")
        }
        None => s.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_c_printf() {
        assert_eq!(fixed(1.85, 2), "1.85");
        assert_eq!(fixed(-0.0, 2), "-0.00");
        assert_eq!(fixed(776.295323, 6), "776.295323");
        assert_eq!(int_or_fixed(-1000.0, 2), "-1000");
        assert_eq!(int_or_fixed(0.5, 2), "0.50");
        assert_eq!(sci(721.5377, 12), "7.215377000000e+02");
        assert_eq!(sci(-0.007445048, 12), "-7.445048000000e-03");
        assert_eq!(sci(0.0, 12), "0.000000000000e+00");
        assert_eq!(sci(1.5e-120, 12), "1.500000000000e-120");
    }

    #[test]
    fn never_loses_a_value() {
        for v in [0.98765, 1.0 / 3.0, 1e-30, 123456789.123, -2.5e300, std::f64::consts::PI] {
            assert_eq!(fixed(v, 2).parse::<f64>().unwrap(), v);
            assert_eq!(int_or_fixed(v, 2).parse::<f64>().unwrap(), v);
            assert_eq!(sci(v, 12).parse::<f64>().unwrap(), v);
        }
    }
}
