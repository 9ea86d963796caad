//! Writing fixed-point numbers compactly, for the text formats that carry tens of
//! thousands of coordinates (SVG paths, G-code moves): an integer count of `10^-decimals`
//! units becomes its decimal text with the fraction's trailing zeros (and a bare point)
//! dropped, and no sign on zero. Digits go straight onto the output: formatting through
//! `format!` allocated for every number and took half the time of writing a page.

/// Append `units` × 10^-`decimals` to `out`, e.g. `(-12500, 3)` as `-12.5`, `(2000, 3)` as
/// `2`, `(50, 3)` as `0.05`. `decimals` is at most 18.
pub fn push_fixed(out: &mut String, units: i64, decimals: u32) {
    if units < 0 {
        out.push('-');
    }
    let a = units.unsigned_abs();
    let unit = 10u64.pow(decimals.min(18));
    let mut digits = itoa::Buffer::new();
    out.push_str(digits.format(a / unit));
    let mut frac = a % unit;
    if frac == 0 {
        return;
    }
    let mut width = decimals as usize;
    while frac.is_multiple_of(10) {
        frac /= 10;
        width -= 1;
    }
    out.push('.');
    push_digits(out, frac, width);
}

/// Append the decimal digits of `n`, padded with leading zeros to at least `width`.
fn push_digits(out: &mut String, n: u64, width: usize) {
    let mut digits = itoa::Buffer::new();
    let s = digits.format(n);
    for _ in s.len()..width {
        out.push('0');
    }
    out.push_str(s);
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
        let mut s = String::new();
        push_digits(&mut s, 42, 5);
        push_digits(&mut s, 0, 1);
        push_digits(&mut s, u64::MAX, 1);
        assert_eq!(s, "00042018446744073709551615");
    }
}
