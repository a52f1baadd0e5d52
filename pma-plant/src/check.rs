//! Rules on configuration fields shared by the components' `check()`: one
//! rule, one message.

/// The first of `fields` (`(name, value)`) that is not finite and > 0, as the
/// `(field, rule)` error of a component's `check()`.
pub fn positive_finite(fields: &[(&str, f64)]) -> Result<(), (String, String)> {
    for &(k, v) in fields {
        if !v.is_finite() || v <= 0.0 {
            return Err((k.into(), format!("must be finite and > 0 (got {v})")));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_the_first_bad_field() {
        assert_eq!(positive_finite(&[("a", 1.0), ("b", 2e-9)]), Ok(()));
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let (k, rule) = positive_finite(&[("a", 1.0), ("b", bad), ("c", 0.0)]).unwrap_err();
            assert_eq!(k, "b");
            assert_eq!(rule, format!("must be finite and > 0 (got {bad})"));
        }
    }
}
