//! Numbers in messages for people: a value a user wrote (or a range) printed compactly, so that
//! `1e308` reads `1e308` and not 309 digits, and `0.30000000000000004` reads `0.3`.

/// `x` compactly: at most three decimals (trailing zeros dropped) between 0.001 and 1e6,
/// scientific notation outside (`1e308`, `-2.5e7`, `1e-9`), `NaN` as such, the infinities as
/// `infinity` and `-infinity` (what YAML's `.inf` or an overflowed `1e400` is, in words).
pub fn num(x: f64) -> String {
    if x.is_nan() {
        return "NaN".into();
    }
    if x.is_infinite() {
        return if x > 0.0 { "infinity" } else { "-infinity" }.into();
    }
    let a = x.abs();
    if a >= 1e6 || (a != 0.0 && a < 1e-3) {
        let s = format!("{x:.3e}");
        let (mantissa, exp) = s.split_once('e').unwrap_or((&s, "0"));
        return format!("{}e{exp}", trim(mantissa));
    }
    let s = trim(&format!("{x:.3}"));
    if s == "-0" { "0".into() } else { s }
}

/// Degrees of latitude or longitude: to seven decimals (a centimetre), trailing zeros
/// dropped, for a value within ±1000; [`num`] otherwise (`1e308` stays short).
pub fn degrees(x: f64) -> String {
    if x.is_finite() && x.abs() <= 1000.0 {
        let s = trim(&format!("{x:.7}"));
        if s == "-0" { "0".into() } else { s }
    } else {
        num(x)
    }
}

/// Numbers as `[a, b, ...]`, each as [`num`] writes it.
pub fn nums(xs: &[f64]) -> String {
    let parts: Vec<String> = xs.iter().map(|&x| num(x)).collect();
    format!("[{}]", parts.join(", "))
}

/// A point as `[x, y, z]`, each coordinate as [`num`] writes it.
pub fn point(p: &crate::geometry::Vec3) -> String {
    format!("[{}, {}, {}]", num(p.x), num(p.y), num(p.z))
}

/// A size in bytes for people: `512 bytes`, `2.0 KiB`, `64.0 MiB`, `1.5 GiB`.
pub fn bytes(n: u64) -> String {
    const UNITS: [&str; 4] = ["KiB", "MiB", "GiB", "TiB"];
    if n < 1024 {
        return format!("{n} bytes");
    }
    let mut v = n as f64 / 1024.0;
    let mut unit = 0;
    while v >= 1024.0 && unit + 1 < UNITS.len() {
        v /= 1024.0;
        unit += 1;
    }
    format!("{v:.1} {}", UNITS[unit])
}

/// A serde message with Rust type names put in a user's words: `expected f64` → `expected a
/// number`, `expected u32` → `expected a whole number`, `expected struct Foo` → `expected a
/// mapping`, `expected enum Foo` → `expected one of the names`.
pub fn serde_message(msg: &str) -> String {
    let mut out = String::with_capacity(msg.len());
    let mut rest = msg;
    while let Some(i) = rest.find("expected ") {
        let (head, tail) = rest.split_at(i + "expected ".len());
        out.push_str(head);
        let word_end = |t: &str| {
            t.find(|c: char| !(c.is_alphanumeric() || c == '_'))
                .unwrap_or(t.len())
        };
        let w = word_end(tail);
        let (word, after) = tail.split_at(w);
        let replaced = match word {
            "f32" | "f64" => Some("a number"),
            "u8" => Some("a whole number in 0..=255"),
            "u16" => Some("a whole number in 0..=65535"),
            "u32" => Some("a whole number in 0..=4294967295"),
            "u64" | "u128" | "usize" => Some("a whole number >= 0"),
            "i8" | "i16" | "i32" | "i64" | "i128" | "isize" => Some("a whole number"),
            "char" => Some("one character"),
            _ => None,
        };
        match (replaced, word) {
            (Some(r), _) => {
                out.push_str(r);
                rest = after;
            }
            (None, "struct" | "enum" | "tuple") if after.starts_with(' ') => {
                let name_len = word_end(&after[1..]);
                out.push_str(if word == "enum" {
                    "one of the allowed names"
                } else if word == "tuple" {
                    "a sequence"
                } else {
                    "a mapping"
                });
                rest = &after[1 + name_len..];
            }
            _ => rest = tail,
        }
    }
    out.push_str(rest);
    // serde_yaml reads an integer beyond u64 as a u128 and says so: the type is not the user's.
    let out = out.replace("` as u128,", "`,").replace("` as i128,", "`,");
    elide_quotes(&compact_ticked_numbers(&out), 40)
}

/// Writes every number serde quotes in backticks (`` `1000…0.0` `` for 1e308) as [`num`] does.
fn compact_ticked_numbers(msg: &str) -> String {
    let mut parts = msg.split('`');
    let mut out = parts.next().unwrap_or_default().to_string();
    for (i, part) in parts.enumerate() {
        out.push('`');
        match part.parse::<f64>() {
            Ok(x) if i % 2 == 0 => out.push_str(&num(x)),
            _ => out.push_str(part),
        }
    }
    out
}

/// Cuts every double-quoted text in `msg` longer than `max` characters to its first `max`
/// and `…"` (a non-YAML file fed as YAML is not echoed whole). Backslash escapes are kept
/// whole.
fn elide_quotes(msg: &str, max: usize) -> String {
    let mut out = String::with_capacity(msg.len().min(4 * max + 64));
    let mut chars = msg.chars();
    while let Some(c) = chars.next() {
        out.push(c);
        if c != '"' {
            continue;
        }
        let mut kept = 0;
        let mut elided = false;
        while let Some(q) = chars.next() {
            let escaped = if q == '\\' { chars.next() } else { None };
            if q == '"' {
                if elided {
                    out.push('…');
                }
                out.push('"');
                break;
            }
            if kept < max {
                out.push(q);
                out.extend(escaped);
                kept += 1;
            } else {
                elided = true;
            }
        }
    }
    out
}

/// `1.500` → `1.5`, `2.000` → `2`; a string without a point is left alone.
fn trim(s: &str) -> String {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::{bytes, num};

    #[test]
    fn sizes_read_in_binary_units() {
        assert_eq!(bytes(0), "0 bytes");
        assert_eq!(bytes(1023), "1023 bytes");
        assert_eq!(bytes(2048), "2.0 KiB");
        assert_eq!(bytes(64 << 20), "64.0 MiB");
        assert_eq!(bytes(3 << 29), "1.5 GiB");
        assert_eq!(bytes(u64::MAX), "16777216.0 TiB");
    }

    #[test]
    fn huge_values_are_not_309_digits() {
        assert_eq!(num(1e308), "1e308");
        assert_eq!(num(-2.5e7), "-2.5e7");
        assert_eq!(num(f64::MAX), "1.798e308");
        assert!(num(f64::MAX).len() < 12);
    }

    #[test]
    fn ticked_numbers_are_compact() {
        let m = format!(
            "invalid type: floating point `{}.0`, expected a boolean",
            "1".to_string() + &"0".repeat(308)
        );
        assert_eq!(
            super::serde_message(&m),
            "invalid type: floating point `1e308`, expected a boolean"
        );
        let names = "unknown field `foo`, expected one of `world`, `vehicle`";
        assert_eq!(super::serde_message(names), names);
    }

    #[test]
    fn long_quoted_values_are_elided() {
        let long = format!(
            "invalid type: string \"{}\", expected a mapping",
            "x".repeat(100)
        );
        let m = super::serde_message(&long);
        assert_eq!(
            m,
            format!(
                "invalid type: string \"{}…\", expected a mapping",
                "x".repeat(40)
            )
        );
        let short = r#"unknown variant `a`, found "ab\"c""#;
        assert_eq!(super::serde_message(short), short);
    }

    #[test]
    fn serde_messages_lose_rust_type_names() {
        use super::serde_message as m;
        assert_eq!(
            m("buffer: invalid type: string \"x\", expected f64 at line 1 column 9"),
            "buffer: invalid type: string \"x\", expected a number at line 1 column 9"
        );
        assert_eq!(
            m("invalid type: sequence, expected struct WorldFile"),
            "invalid type: sequence, expected a mapping"
        );
        assert_eq!(m("expected u64"), "expected a whole number >= 0");
        assert_eq!(
            m("unknown field `x`, expected one of `a`, `b`"),
            "unknown field `x`, expected one of `a`, `b`"
        );
    }

    #[test]
    fn ordinary_values_read_as_written() {
        assert_eq!(num(5.0), "5");
        assert_eq!(num(-1.0), "-1");
        assert_eq!(num(0.1 + 0.2), "0.3");
        assert_eq!(num(12.25), "12.25");
        assert_eq!(num(999_999.0), "999999");
        assert_eq!(num(0.0), "0");
        assert_eq!(num(-0.0001), "-1e-4");
        assert_eq!(num(f64::NAN), "NaN");
        assert_eq!(num(f64::NEG_INFINITY), "-infinity");
    }

    /// Issue 25, item 9: messages printed `inf`, a Rust `u128`, and "a whole number >= 0" for
    /// a field that takes 0..=255.
    #[test]
    fn messages_say_infinity_whole_number_ranges_and_no_rust_types() {
        use super::serde_message as m;
        assert_eq!(num(f64::INFINITY), "infinity");
        assert_eq!(
            m("invalid type: integer `1e26` as u128, expected u8 at line 56 column 21"),
            "invalid type: integer `1e26`, expected a whole number in 0..=255 at line 56 column 21"
        );
        assert_eq!(
            m("invalid value: integer `256`, expected u8"),
            "invalid value: integer `256`, expected a whole number in 0..=255"
        );
        assert_eq!(m("expected u16"), "expected a whole number in 0..=65535");
        assert_eq!(super::nums(&[1e308, 0.1 + 0.2, -0.0]), "[1e308, 0.3, 0]");
        assert_eq!(super::degrees(11.57500031), "11.5750003");
        assert_eq!(super::degrees(1e308), "1e308");
    }
}
