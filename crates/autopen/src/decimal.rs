//! Writing fixed-point numbers compactly, for the text formats that carry tens of
//! thousands of coordinates (SVG paths, G-code moves): an integer count of `10^-decimals`
//! units becomes its decimal text with the fraction's trailing zeros (and a bare point)
//! dropped, and no sign on zero. Digits go straight onto the output: formatting through
//! `format!` allocated for every number and took half the time of writing a page.

/// Append `units` × 10^-`decimals` to `out`, e.g. `(-12500, 3)` as `-12.5`, `(2000, 3)` as
/// `2`, `(50, 3)` as `0.05`. `decimals` is at most 18.
pub fn push_fixed(out: &mut String, units: i64, decimals: u32) {
    let mut buf = [0u8; FIXED_MAX];
    out.push_str(format_fixed(units, decimals, &mut buf));
}

/// The longest text [`format_fixed`] writes: a sign, 19 digits of `i64`, a point, and the
/// zeros that pad a fraction of at most 18 digits.
pub const FIXED_MAX: usize = 48;

/// The text of `units` × 10^-`decimals` (as [`push_fixed`] writes it), built backwards in
/// `buf` with one division per digit, so that the caller appends it in one piece: the
/// writers of SVG, G-code and ink files spend most of their time here.
pub fn format_fixed(units: i64, decimals: u32, buf: &mut [u8; FIXED_MAX]) -> &str {
    let mut a = units.unsigned_abs();
    let mut pos = FIXED_MAX;
    let mut fraction = false;
    for _ in 0..decimals.min(18) {
        let digit = (a % 10) as u8;
        a /= 10;
        if fraction || digit != 0 {
            fraction = true;
            pos -= 1;
            buf[pos] = b'0' + digit;
        }
    }
    if fraction {
        pos -= 1;
        buf[pos] = b'.';
    }
    loop {
        pos -= 1;
        buf[pos] = b'0' + (a % 10) as u8;
        a /= 10;
        if a == 0 {
            break;
        }
    }
    if units < 0 {
        pos -= 1;
        buf[pos] = b'-';
    }
    // Only ASCII digits, a point and a sign were written.
    std::str::from_utf8(&buf[pos..]).unwrap_or("0")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fixed(units: i64, decimals: u32) -> String {
        let mut s = String::new();
        push_fixed(&mut s, units, decimals);
        s
    }

    #[test]
    fn fixed_point_numbers_are_exact_and_compact() {
        assert_eq!(fixed(-12500, 3), "-12.5");
        assert_eq!(fixed(2000, 3), "2");
        assert_eq!(fixed(50, 3), "0.05");
        assert_eq!(fixed(-7, 3), "-0.007");
        assert_eq!(fixed(0, 3), "0");
        assert_eq!(fixed(123456789, 0), "123456789");
        assert_eq!(fixed(i64::MIN, 3), "-9223372036854775.808");
        assert_eq!(fixed(1, 18), "0.000000000000000001");
        assert_eq!(fixed(-1_000_000_000_000_000_000, 18), "-1");
        assert_eq!(fixed(i64::MAX, 18), "9.223372036854775807");
        assert_eq!(fixed(i64::MIN, 0), "-9223372036854775808");
        assert_eq!(fixed(105, 1), "10.5");
    }

    /// The digits of the integer with the point put back by text and the zeros trimmed:
    /// what `push_fixed` must write, for every sign, size and number of decimals.
    #[test]
    fn agrees_with_inserting_the_point_in_the_integer_text() {
        let mut v: i64 = 1;
        let mut values = vec![0, i64::MAX, i64::MIN];
        for _ in 0..200 {
            v = v
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            values.extend([v, v >> 20, v >> 40, v >> 55, v % 1000]);
        }
        for &units in &values {
            for decimals in 0..=18u32 {
                let digits = units.unsigned_abs().to_string();
                let padded = format!("{digits:0>width$}", width = decimals as usize + 1);
                let (int, frac) = padded.split_at(padded.len() - decimals as usize);
                let frac = frac.trim_end_matches('0');
                let sign = if units < 0 { "-" } else { "" };
                let expected = if frac.is_empty() {
                    format!("{sign}{int}")
                } else {
                    format!("{sign}{int}.{frac}")
                };
                assert_eq!(fixed(units, decimals), expected, "{units} at {decimals}");
            }
        }
    }
}
