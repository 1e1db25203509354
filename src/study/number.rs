//! How the study module prints numbers in case ids and messages, in one
//! place so that a value reads the same wherever it is quoted.

/// A number as the study module prints it (case ids, messages): the shortest
/// text that reads back to the same `f64`, without exponent or trailing `.0`
/// (`60.0` → `60`, `1.5e8` → `150000000`, `0.25` → `0.25`).
pub fn format_number(x: f64) -> String {
    if x == 0.0 {
        // Also turns -0 into 0.
        "0".to_owned()
    } else {
        format!("{x}")
    }
}

/// Rounds to 4 significant digits for messages.
pub fn round_sig(x: f64) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    let scale = 10f64.powi(3 - x.abs().log10().floor() as i32);
    (x * scale).round() / scale
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_print_in_shortest_form() {
        assert_eq!(format_number(60.0), "60");
        assert_eq!(format_number(0.25), "0.25");
        assert_eq!(format_number(1.5e8), "150000000");
        assert_eq!(format_number(-0.0), "0");
        assert_eq!(format_number(2.459e11), "245900000000");
        assert_eq!(format_number(f64::NAN), "NaN");
    }
}
