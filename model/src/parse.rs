//! Parsing of comma-separated numbers (`X,Y,Z`, `X,Y`, `LAT,LON,ALT`) for the command lines of
//! skylane and the SITL: exactly N finite numbers, spaces around each allowed. Range checks
//! (above the ground, within 1e6, a latitude) stay with the caller.

/// Why a list of numbers was refused; every variant carries the text as given.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum NumbersError {
    /// Not exactly the expected count of parts.
    #[error("'{text}' is not {what} ({} comma-separated numbers)", count(*.expected))]
    Count {
        /// The whole text.
        text: String,
        /// The expected shape, e.g. `X,Y,Z`.
        what: String,
        /// How many numbers the shape has.
        expected: usize,
    },
    /// A part that does not parse as a number.
    #[error("'{part}' in '{text}' is not a number")]
    NotANumber {
        /// The part, trimmed.
        part: String,
        /// The whole text.
        text: String,
    },
    /// A part that parses to NaN or an infinity.
    #[error("'{part}' in '{text}' is not a finite number")]
    NotFinite {
        /// The part, trimmed.
        part: String,
        /// The whole text.
        text: String,
    },
}

/// Parses exactly `N` finite comma-separated numbers; `what` names the expected shape in the
/// error (`"X,Y,Z"`), e.g. `'1,2' is not X,Y,Z (three comma-separated numbers)`.
pub fn numbers<const N: usize>(s: &str, what: &str) -> Result<[f64; N], NumbersError> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != N {
        return Err(NumbersError::Count {
            text: s.into(),
            what: what.into(),
            expected: N,
        });
    }
    let mut v = [0.0; N];
    for (x, p) in v.iter_mut().zip(&parts) {
        *x = p.parse::<f64>().map_err(|_| NumbersError::NotANumber {
            part: (*p).into(),
            text: s.into(),
        })?;
        if !x.is_finite() {
            return Err(NumbersError::NotFinite {
                part: (*p).into(),
                text: s.into(),
            });
        }
    }
    Ok(v)
}

/// `n` in words for the small counts of the error message.
fn count(n: usize) -> String {
    match n {
        1 => "one".into(),
        2 => "two".into(),
        3 => "three".into(),
        4 => "four".into(),
        _ => n.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_exactly_n_numbers_with_spaces() {
        assert_eq!(numbers::<3>("1,-2.5, 3", "X,Y,Z"), Ok([1.0, -2.5, 3.0]));
        assert_eq!(numbers::<2>(" 4.6 ,0 ", "X,Y"), Ok([4.6, 0.0]));
        assert_eq!(numbers::<3>("1e3,0,-0", "X,Y,Z"), Ok([1000.0, 0.0, 0.0]));
    }

    #[test]
    fn a_wrong_count_names_the_shape() {
        assert_eq!(
            numbers::<3>("1,2", "X,Y,Z").unwrap_err().to_string(),
            "'1,2' is not X,Y,Z (three comma-separated numbers)"
        );
        assert_eq!(
            numbers::<2>("1,2,3", "X,Y").unwrap_err().to_string(),
            "'1,2,3' is not X,Y (two comma-separated numbers)"
        );
        assert!(matches!(
            numbers::<3>("", "X,Y,Z"),
            Err(NumbersError::Count { expected: 3, .. })
        ));
        assert!(numbers::<3>("1,2,3,", "X,Y,Z").is_err());
    }

    #[test]
    fn a_bad_part_is_named() {
        assert_eq!(
            numbers::<3>("1,b,3", "X,Y,Z").unwrap_err().to_string(),
            "'b' in '1,b,3' is not a number"
        );
        assert_eq!(
            numbers::<3>("1,,3", "X,Y,Z"),
            Err(NumbersError::NotANumber {
                part: String::new(),
                text: "1,,3".into()
            })
        );
    }

    #[test]
    fn nan_and_infinity_are_refused() {
        for s in ["1,2,nan", "1,2,inf", "-infinity,2,3", "NaN,0,0"] {
            let e = numbers::<3>(s, "X,Y,Z").unwrap_err();
            assert!(matches!(e, NumbersError::NotFinite { .. }), "{s}: {e}");
        }
    }
}
