//! Numbers as text for a reader: tables, reports, notes and messages take their digits from
//! here, so that a figure reads the same wherever it appears. Machine formats (CSV cells, JSON)
//! write Rust's shortest text that reads back as the same double (`{}`) and do not come here.

/// What a table shows for a figure that could not be computed.
pub const MISSING: &str = "—";

/// `value` with `decimals` decimals; [`MISSING`] when it is `None` or not finite.
pub fn fixed(value: Option<f64>, decimals: usize) -> String {
    match value {
        Some(v) if v.is_finite() => format!("{v:.decimals$}"),
        _ => MISSING.to_string(),
    }
}

/// `value` with `decimals` decimals and its sign always written (`+1.5`, `-0.3`); [`MISSING`]
/// when it is `None` or not finite.
pub fn signed(value: Option<f64>, decimals: usize) -> String {
    match value {
        Some(v) if v.is_finite() => format!("{v:+.decimals$}"),
        _ => MISSING.to_string(),
    }
}

/// `x` with at most `decimals` decimals, trailing zeros dropped: `trimmed(0.5, 3)` is `0.5`,
/// `trimmed(12.34567, 3)` is `12.346`, `trimmed(2.0, 3)` is `2`.
pub fn trimmed(x: f64, decimals: usize) -> String {
    drop_trailing_zeros(format!("{x:.decimals$}"))
}

/// `x` to `digits` significant digits, trailing zeros dropped (0.0027778 → `0.00278` at three,
/// 0.0100 → `0.01`); digits before the point are never rounded away (123456 stays 123456). In
/// exponent form below 1e-4 and from 1e15 (`2.5e-8`). 0, NaN and ±∞ as Rust writes them.
pub fn significant(x: f64, digits: usize) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let digits = digits.max(1);
    let magnitude = x.abs().log10().floor() as i32;
    if !(-4..15).contains(&magnitude) {
        let text = format!("{x:.*e}", digits - 1);
        return match text.split_once('e') {
            Some((mantissa, exponent)) => {
                format!("{}e{exponent}", drop_trailing_zeros(mantissa.to_string()))
            }
            None => text,
        };
    }
    let decimals = (digits as i32 - 1 - magnitude).max(0) as usize;
    // A carry into a new leading digit (0.09996 → 0.1000) leaves zeros, which are dropped.
    drop_trailing_zeros(format!("{x:.decimals$}"))
}

/// `x` with `decimals` decimals when its size is within `plain`, else in exponent form with
/// `decimals` decimals in the mantissa (`1.2346e-5`); 0 as `0`. For tables of parameters whose
/// sizes span decades.
pub fn fixed_or_exponent(x: f64, decimals: usize, plain: std::ops::Range<f64>) -> String {
    if x == 0.0 {
        "0".to_string()
    } else if plain.contains(&x.abs()) {
        format!("{x:.decimals$}")
    } else {
        format!("{x:.decimals$e}")
    }
}

/// `x` as Rust writes it (the shortest text that reads back as the same double) in the usual
/// range, in exponent form outside it (`1e8`, not `100000000`; `1e-7`); NaN and ±∞ as Rust
/// spells them. For messages that quote a value as the user wrote it.
pub fn shortest(x: f64) -> String {
    let a = x.abs();
    if x == 0.0 || !x.is_finite() || (1e-3..1e6).contains(&a) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// The decimals that show `u` to two significant digits (may be negative: 1 234 is shown to
/// the hundreds).
fn uncertainty_decimals(u: f64) -> i32 {
    let decimals = 1 - u.abs().log10().floor() as i32;
    // Rounding to two digits can carry into a third (0.0996 → 0.100): one decimal fewer.
    if (u.abs() * 10f64.powi(decimals)).round() >= 100.0 {
        decimals - 1
    } else {
        decimals
    }
}

/// `x` rounded to `decimals` decimals, which may be negative (to the tens, hundreds, ...).
fn at_decimals(x: f64, decimals: i32) -> String {
    if decimals >= 0 {
        format!("{x:.*}", decimals as usize)
    } else {
        let step = 10f64.powi(-decimals);
        format!("{:.0}", (x / step).round() * step)
    }
}

/// A standard uncertainty to two significant digits (`0.00027`, `1.2`, `35`, `1200`); 0 as `0`.
pub fn uncertainty(u: f64) -> String {
    if u == 0.0 || !u.is_finite() {
        return "0".to_string();
    }
    at_decimals(u, uncertainty_decimals(u))
}

/// A figure with its standard uncertainty as the GUM (JCGM 100:2008, 7.2.2) writes it: `u` to
/// two significant digits and the value to the same decimal (`2.2683 ± 0.0012`). When `u` is
/// below what the figure's own `decimals` show, the value keeps those decimals and `u` is written
/// as a bound (`1.971 ± < 0.001`); an exact figure (u = 0) reads `60.00 ± 0`. Without an
/// uncertainty, as [`fixed`].
pub fn with_uncertainty(value: Option<f64>, u: Option<f64>, decimals: usize) -> String {
    let (Some(v), Some(u)) = (value, u) else {
        return fixed(value, decimals);
    };
    if !v.is_finite() || !u.is_finite() || u < 0.0 {
        return fixed(value, decimals);
    }
    if u == 0.0 {
        return format!("{v:.decimals$} ± 0");
    }
    let shown = 10f64.powi(-(decimals as i32));
    if u < 0.5 * shown {
        return format!("{v:.decimals$} ± < {}", trimmed(shown, decimals));
    }
    let d = uncertainty_decimals(u);
    format!("{} ± {}", at_decimals(v, d), at_decimals(u, d))
}

fn drop_trailing_zeros(text: String) -> String {
    if text.contains('.') {
        text.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        text
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fixed_and_signed() {
        assert_eq!(fixed(Some(2.26849), 3), "2.268");
        assert_eq!(fixed(None, 3), MISSING);
        assert_eq!(fixed(Some(f64::NAN), 1), MISSING);
        assert_eq!(signed(Some(1.25), 1), "+1.2");
        assert_eq!(signed(Some(-0.31), 1), "-0.3");
        assert_eq!(signed(None, 1), MISSING);
    }

    #[test]
    fn significant_digits() {
        assert_eq!(significant(0.01 / 3.6, 3), "0.00278");
        assert_eq!(significant(0.0100, 3), "0.01");
        assert_eq!(significant(0.40, 3), "0.4");
        assert_eq!(significant(123.4, 3), "123");
        assert_eq!(significant(123456.0, 3), "123456");
        assert_eq!(significant(0.09996, 3), "0.1");
        assert_eq!(significant(-1.23456, 6), "-1.23456");
        assert_eq!(significant(2.5e-8, 3), "2.5e-8");
        assert_eq!(significant(1.234567e16, 3), "1.23e16");
        assert_eq!(significant(0.0, 3), "0");
        assert_eq!(trimmed(0.5, 3), "0.5");
        assert_eq!(trimmed(12.34567, 3), "12.346");
        assert_eq!(trimmed(2.0, 3), "2");
        assert_eq!(fixed_or_exponent(0.82, 4, 1e-2..1e4), "0.8200");
        assert_eq!(fixed_or_exponent(12345.0, 4, 1e-2..1e4), "1.2345e4");
        assert_eq!(fixed_or_exponent(0.0, 4, 1e-2..1e4), "0");
        assert_eq!(shortest(1e8), "1e8");
        assert_eq!(shortest(0.25), "0.25");
        assert_eq!(shortest(1e-7), "1e-7");
    }

    #[test]
    fn uncertainties_as_the_gum_writes_them() {
        assert_eq!(uncertainty(0.00027), "0.00027");
        assert_eq!(uncertainty(1.234), "1.2");
        assert_eq!(uncertainty(35.2), "35");
        assert_eq!(uncertainty(1234.0), "1200");
        assert_eq!(uncertainty(0.0996), "0.10");
        assert_eq!(uncertainty(0.0), "0");
        // The value to u's decimal.
        assert_eq!(
            with_uncertainty(Some(2.26834), Some(0.0012), 3),
            "2.2683 ± 0.0012"
        );
        assert_eq!(
            with_uncertainty(Some(18.7764), Some(0.034), 3),
            "18.776 ± 0.034"
        );
        assert_eq!(
            with_uncertainty(Some(18.7764), Some(0.34), 3),
            "18.78 ± 0.34"
        );
        assert_eq!(with_uncertainty(Some(1234.5), Some(56.0), 1), "1234 ± 56");
        assert_eq!(
            with_uncertainty(Some(123456.0), Some(1234.0), 1),
            "123500 ± 1200"
        );
        assert_eq!(with_uncertainty(Some(5.0), Some(0.0996), 3), "5.00 ± 0.10");
        // Below what the figure shows: a bound, not a string of zeros.
        assert_eq!(
            with_uncertainty(Some(1.971), Some(1.4e-9), 3),
            "1.971 ± < 0.001"
        );
        assert_eq!(
            with_uncertainty(Some(60.0), Some(0.004), 2),
            "60.00 ± < 0.01"
        );
        assert_eq!(
            with_uncertainty(Some(60.0), Some(0.005), 2),
            "60.0000 ± 0.0050"
        );
        assert_eq!(with_uncertainty(Some(7.0), Some(0.6), 0), "7.00 ± 0.60");
        assert_eq!(with_uncertainty(Some(7.0), Some(0.4), 0), "7 ± < 1");
        // Exact, and without an uncertainty.
        assert_eq!(with_uncertainty(Some(60.0), Some(0.0), 2), "60.00 ± 0");
        assert_eq!(with_uncertainty(Some(2.5), None, 2), "2.50");
        assert_eq!(with_uncertainty(None, Some(0.1), 2), MISSING);
    }
}
