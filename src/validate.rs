//! Range checks shared by every configuration section's `validate` function (`[perception]`,
//! `[antibody]`, `[rl]`, `[hdc]`, the GA's `[eval]`).
//!
//! Each helper returns `Ok(())` or one line that names the key as `section.key = value` and
//! states what was expected, e.g. `hdc.wander_speed = 1200 is outside its allowed interval [0, 1000]`. The
//! bracket style follows the usual interval notation: `[` and `]` for a closed end, `(` and
//! `)` for an open one, `∞` for no upper bound.
//!
//! The module is the ground floor of the configuration: it imports nothing from the crate,
//! so each section module (antigen, antibody, rl, hdc, the GA's evaluation) depends on it
//! alone, and the aggregate `Config` of the config module sits above those sections.

/// `key = v` must be a finite number (not NaN or ±∞).
pub(crate) fn finite(key: &str, v: f64) -> Result<(), String> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(format!("{key} = {v} must be a finite number"))
    }
}

/// `key = v` must be finite and in `[lo, hi]` (`(lo, hi]` when `!lo_closed`); an
/// infinite `hi` is written `∞` and leaves the interval open above.
pub(crate) fn interval(key: &str, v: f64, lo: f64, hi: f64, lo_closed: bool) -> Result<(), String> {
    finite(key, v)?;
    let above_lo = if lo_closed { v >= lo } else { v > lo };
    if above_lo && v <= hi {
        return Ok(());
    }
    let open = if lo_closed { '[' } else { '(' };
    let (hi, close) = if hi.is_infinite() {
        ("∞".to_string(), ')')
    } else {
        (hi.to_string(), ']')
    };
    Err(format!(
        "{key} = {v} is outside its allowed interval {open}{lo}, {hi}{close}"
    ))
}

/// `key = v` must be an integer in `[lo, hi]` (`hi = None`: no upper bound).
pub(crate) fn integer(key: &str, v: u64, lo: u64, hi: Option<u64>) -> Result<(), String> {
    if v >= lo && hi.is_none_or(|h| v <= h) {
        return Ok(());
    }
    let hi = hi.map_or("∞)".to_string(), |h| format!("{h}]"));
    Err(format!(
        "{key} = {v} is outside its allowed interval [{lo}, {hi}"
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn check_helpers_write_the_interval() {
        assert!(finite("a.b", 1.0).is_ok());
        assert_eq!(
            finite("a.b", f64::NAN).unwrap_err(),
            "a.b = NaN must be a finite number"
        );
        assert_eq!(
            interval("a.b", 2.0, 0.0, 1.0, true).unwrap_err(),
            "a.b = 2 is outside its allowed interval [0, 1]"
        );
        assert_eq!(
            interval("a.b", 0.0, 0.0, f64::INFINITY, false).unwrap_err(),
            "a.b = 0 is outside its allowed interval (0, ∞)"
        );
        assert!(interval("a.b", 0.0, 0.0, 1.0, true).is_ok());
        assert!(interval("a.b", 1.0, 0.0, 1.0, true).is_ok());
        assert_eq!(
            integer("a.b", 0, 1, None).unwrap_err(),
            "a.b = 0 is outside its allowed interval [1, ∞)"
        );
        assert_eq!(
            integer("a.b", 11, 1, Some(10)).unwrap_err(),
            "a.b = 11 is outside its allowed interval [1, 10]"
        );
        assert!(integer("a.b", 10, 1, Some(10)).is_ok());
    }
}
