//! Numbers as the box reads and writes them.
//!
//! **Host → box** ([`format_real`]): the shortest decimal that reads back to the same `f64`,
//! laid out the way Python's `repr` does (`2.5`, `5.0`, `0.0001`, `1e-05`, `1.5e+16`). That is
//! what PI's own Python library puts on the wire, so a box accepts it; the exponent form for
//! magnitudes below 1e-4 or from 1e16 up keeps every number within [`REAL_MAX_LEN`] bytes.
//!
//! **Box → host** ([`format_fixed7`]): seven decimals (`1=5.0000000`), the way PI's boxes print
//! positions; magnitudes from 1e9 up fall back to the [`format_real`] form so a line never
//! grows absurd (`{:.7}` of 1e300 would be 308 digits).
//!
//! **Parsing** ([`parse_real`]): `[+-]digits[.digits][e[+-]digits]` (also `.5`, `5.`), finite
//! only. Rust's own `f64::from_str` would also take `inf` and `NaN`, which no box sends or
//! accepts. Integers are plain decimal; parameter ids are decimal or `0x` hex.

use crate::bytes::{SliceWriter, parse_decimal_u64, parse_hex};
use core::fmt::Write as _;

/// Longest text [`format_real`] or [`format_fixed7`] produces (`-1.2345678901234567e-308` is 24).
pub const REAL_MAX_LEN: usize = 32;

/// Magnitudes from here up are printed by [`format_fixed7`] as [`format_real`] does.
const FIXED7_LIMIT: f64 = 1e9;

/// Shortest round-trip decimal of `x` in Python `repr` layout; `None` for NaN or ±inf.
pub fn format_real(x: f64, buf: &mut [u8; REAL_MAX_LEN]) -> Option<&str> {
    if !x.is_finite() {
        return None;
    }
    // `{:e}` gives the shortest round-trip digits (`-1.2345e-5`, `0e0`); lay them out anew.
    let mut sci_buf = [0u8; 40];
    let mut sci = SliceWriter::new(&mut sci_buf);
    write!(sci, "{x:e}").ok()?;
    let sci = sci.into_written();
    let (negative, sci) = match sci.split_first() {
        Some((b'-', rest)) => (true, rest),
        _ => (false, sci),
    };
    let e_at = sci.iter().position(|&b| b == b'e')?;
    let (mantissa, exponent) = (&sci[..e_at], &sci[e_at + 1..]);
    let mut digits_buf = [0u8; 20];
    let mut n = 0;
    for &d in mantissa.iter().filter(|b| b.is_ascii_digit()) {
        *digits_buf.get_mut(n)? = d;
        n += 1;
    }
    let digits = &digits_buf[..n];
    let exp: i32 = core::str::from_utf8(exponent).ok()?.parse().ok()?;

    let mut w = SliceWriter::new(buf);
    if negative {
        w.push(b'-').ok()?;
    }
    if (-4..16).contains(&exp) {
        if exp >= 0 {
            let int_len = exp as usize + 1;
            for i in 0..int_len {
                w.push(digits.get(i).copied().unwrap_or(b'0')).ok()?;
            }
            w.push(b'.').ok()?;
            match digits.get(int_len..) {
                Some(frac) if !frac.is_empty() => w.extend(frac).ok()?,
                _ => w.push(b'0').ok()?,
            }
        } else {
            w.extend(b"0.").ok()?;
            for _ in 0..(-exp - 1) {
                w.push(b'0').ok()?;
            }
            w.extend(digits).ok()?;
        }
    } else {
        w.push(*digits.first()?).ok()?;
        if digits.len() > 1 {
            w.push(b'.').ok()?;
            w.extend(&digits[1..]).ok()?;
        }
        w.push(b'e').ok()?;
        w.push(if exp < 0 { b'-' } else { b'+' }).ok()?;
        w.decimal(u64::from(exp.unsigned_abs()), 2).ok()?;
    }
    let written = w.into_written();
    core::str::from_utf8(written).ok()
}

/// `x` with seven decimals (`5.0000000`), as PI's boxes print positions; the [`format_real`]
/// form from 1e9 up. `None` for NaN or ±inf.
pub fn format_fixed7(x: f64, buf: &mut [u8; REAL_MAX_LEN]) -> Option<&str> {
    if !x.is_finite() {
        return None;
    }
    if x.abs() >= FIXED7_LIMIT {
        return format_real(x, buf);
    }
    let mut w = SliceWriter::new(buf);
    write!(w, "{x:.7}").ok()?;
    core::str::from_utf8(w.into_written()).ok()
}

/// True when `text` has the shape of a GCS real: `[+-]digits[.digits][e[+-]digits]`, `.5`, `5.`.
pub fn is_real_syntax(text: &[u8]) -> bool {
    let mut i = 0;
    if matches!(text.first(), Some(b'+' | b'-')) {
        i = 1;
    }
    let int_start = i;
    while text.get(i).is_some_and(u8::is_ascii_digit) {
        i += 1;
    }
    let mut mantissa_digits = i - int_start;
    if text.get(i) == Some(&b'.') {
        i += 1;
        let frac_start = i;
        while text.get(i).is_some_and(u8::is_ascii_digit) {
            i += 1;
        }
        mantissa_digits += i - frac_start;
    }
    if mantissa_digits == 0 {
        return false;
    }
    if matches!(text.get(i), Some(b'e' | b'E')) {
        i += 1;
        if matches!(text.get(i), Some(b'+' | b'-')) {
            i += 1;
        }
        let exp_start = i;
        while text.get(i).is_some_and(u8::is_ascii_digit) {
            i += 1;
        }
        if i == exp_start {
            return false;
        }
    }
    i == text.len()
}

/// Parses a GCS real (see [`is_real_syntax`]); `None` if malformed or if it overflows to ±inf.
pub fn parse_real(text: &[u8]) -> Option<f64> {
    if !is_real_syntax(text) {
        return None;
    }
    let value: f64 = core::str::from_utf8(text).ok()?.parse().ok()?;
    value.is_finite().then_some(value)
}

/// Why an integer token was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IntError {
    /// Not `[+-]digits`.
    Syntax,
    /// Digits, but outside the target type's range.
    Range,
}

/// Parses `[+-]digits` into an `i64`.
pub fn parse_int(text: &[u8]) -> Result<i64, IntError> {
    let (negative, digits) = match text.split_first() {
        Some((b'-', rest)) => (true, rest),
        Some((b'+', rest)) => (false, rest),
        _ => (false, text),
    };
    if digits.is_empty() || !digits.iter().all(u8::is_ascii_digit) {
        return Err(IntError::Syntax);
    }
    let mut value: i64 = 0;
    for &d in digits {
        let d = i64::from(d - b'0');
        value = value
            .checked_mul(10)
            .and_then(|v| {
                if negative {
                    v.checked_sub(d)
                } else {
                    v.checked_add(d)
                }
            })
            .ok_or(IntError::Range)?;
    }
    Ok(value)
}

/// Parses a parameter id: decimal (`9`) or hex with `0x`/`0X` (`0x9`, `0x3C`), at most 32 bits.
pub fn parse_param_id(text: &[u8]) -> Option<u32> {
    match text {
        [b'0', b'x' | b'X', hex @ ..] => {
            if hex.len() > 8 {
                return None;
            }
            parse_hex(hex).and_then(|v| u32::try_from(v).ok())
        }
        _ => parse_decimal_u64(text).and_then(|v| u32::try_from(v).ok()),
    }
}

/// Parses a hex register value with an optional `0x` prefix (`0x9000`, `9000`, `0`), ≤ 32 bits.
pub fn parse_hex_u32(text: &[u8]) -> Option<u32> {
    let hex = match text {
        [b'0', b'x' | b'X', hex @ ..] => hex,
        _ => text,
    };
    if hex.len() > 8 {
        return None;
    }
    parse_hex(hex).and_then(|v| u32::try_from(v).ok())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn real(x: f64) -> String {
        format_real(x, &mut [0; REAL_MAX_LEN]).unwrap().to_owned()
    }

    #[test]
    fn real_is_python_repr() {
        for (x, text) in [
            (2.5, "2.5"),
            (5.0, "5.0"),
            (0.0, "0.0"),
            (-0.0, "-0.0"),
            (0.1, "0.1"),
            (0.0001, "0.0001"),
            (0.00001, "1e-05"),
            (1.5e-7, "1.5e-07"),
            (-32766.0, "-32766.0"),
            (1e15, "1000000000000000.0"),
            (1e16, "1e+16"),
            (123456789012345678.0, "1.2345678901234568e+17"),
            (1e300, "1e+300"),
            (f64::MIN_POSITIVE, "2.2250738585072014e-308"),
            (5e-324, "5e-324"),
            (18.0, "18.0"),
            (0.30000000000000004, "0.30000000000000004"),
        ] {
            assert_eq!(real(x), text, "{x:e}");
        }
        assert_eq!(format_real(f64::NAN, &mut [0; REAL_MAX_LEN]), None);
        assert_eq!(format_real(f64::INFINITY, &mut [0; REAL_MAX_LEN]), None);
    }

    #[test]
    fn real_round_trips_and_fits() {
        for x in [
            f64::MAX,
            f64::MIN,
            -f64::MIN_POSITIVE,
            1.2345678901234567e-300,
            -0.00012345678901234567,
            1234567890123456.7,
        ] {
            let text = real(x);
            assert!(text.len() <= 24, "{text}");
            assert_eq!(parse_real(text.as_bytes()), Some(x), "{text}");
        }
    }

    #[test]
    fn fixed7_as_pi_prints() {
        let mut buf = [0; REAL_MAX_LEN];
        assert_eq!(format_fixed7(5.0, &mut buf), Some("5.0000000"));
        assert_eq!(format_fixed7(-2.5, &mut buf), Some("-2.5000000"));
        assert_eq!(format_fixed7(1e12, &mut buf), Some("1000000000000.0"));
        assert_eq!(format_fixed7(-1e300, &mut buf), Some("-1e+300"));
        assert_eq!(format_fixed7(f64::NAN, &mut buf), None);
    }

    #[test]
    fn parse_real_accepts_box_forms_only() {
        for (text, value) in [
            ("1e-05", 1e-5),
            ("1E5", 1e5),
            ("+2.5", 2.5),
            ("-.5", -0.5),
            ("5.", 5.0),
            ("007", 7.0),
        ] {
            assert_eq!(parse_real(text.as_bytes()), Some(value), "{text}");
        }
        for text in [
            "", "+", ".", "e5", "1e", "1e+", "inf", "NaN", "infinity", "1e999", "1.2.3", " 1",
            "1 ", "0x10", "1_0",
        ] {
            assert_eq!(parse_real(text.as_bytes()), None, "{text}");
        }
    }

    #[test]
    fn ints_and_ids() {
        assert_eq!(parse_int(b"-32766"), Ok(-32766));
        assert_eq!(parse_int(b"+1"), Ok(1));
        assert_eq!(parse_int(b"-9223372036854775808"), Ok(i64::MIN));
        assert_eq!(parse_int(b"9223372036854775808"), Err(IntError::Range));
        assert_eq!(parse_int(b"1.0"), Err(IntError::Syntax));
        assert_eq!(parse_int(b"-"), Err(IntError::Syntax));
        assert_eq!(parse_param_id(b"9"), Some(9));
        assert_eq!(parse_param_id(b"0x9"), Some(9));
        assert_eq!(parse_param_id(b"0X3c"), Some(0x3c));
        assert_eq!(parse_param_id(b"0xFFFFFFFF"), Some(u32::MAX));
        assert_eq!(parse_param_id(b"0x100000000"), None);
        assert_eq!(parse_param_id(b"0x"), None);
        assert_eq!(parse_param_id(b"x9"), None);
        assert_eq!(parse_hex_u32(b"0x9000"), Some(0x9000));
        assert_eq!(parse_hex_u32(b"0"), Some(0));
    }
}
