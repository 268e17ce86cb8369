//! Reals as the shortest text that reads back to the same f64, byte for byte what Rust's
//! `{:?}` prints (the results' format since the first release, locked by
//! tests/test_identical.py), but faster: the digits come from `zmij` (Schubfach, not std's
//! Grisu with Dragon fallback), only the layout is ours. `{:?}` writes `0.0001` to `9999999999999998.0` (and zero) as a decimal with
//! at least one fractional digit and everything else as `1.5e-7` / `1e16`; `zmij` agrees on
//! that decimal range and writes the rest as `1.5e-7` or `1.5e+16`, and `1.5e-5` as
//! `0.000015`, so those are laid out again from its digits. The two also differ where two
//! shortest candidates are equally near (`1684464861251291.25`: `{:?}` rounds to even, `.2`,
//! zmij up, `.3`); such ties need an exact value of at most 18 significant digits, which
//! [`may_tie`] finds, and those few print through `{:?}` itself.

/// Appends the shortest round-trip text of `x` to `out`, exactly as `format!("{x:?}")`.
#[inline(always)]
pub fn push_f64(out: &mut Vec<u8>, x: f64) {
    let mut buffer = zmij::Buffer::new();
    let digits = digits(&mut buffer, x);
    push_digits(out, x, digits);
}

/// The first half of [`push_f64`]: zmij's text of `x` in `buffer`, or `None` for a zero or a
/// non-finite `x` (printed without it). Formatting the next number between the halves lets the
/// bytes zmij stored settle before they are read (read at once, they stall on store forwarding).
#[inline(always)]
pub fn digits(buffer: &mut zmij::Buffer, x: f64) -> Option<&str> {
    (x.is_finite() && x != 0.0).then(|| buffer.format_finite(x))
}

/// The second half of [`push_f64`]: appends `x`, given what [`digits`] made of it.
#[inline(always)]
pub fn push_digits(out: &mut Vec<u8>, x: f64, digits: Option<&str>) {
    let Some(text) = digits else {
        if !x.is_finite() {
            return out.extend_from_slice(non_finite(x).as_bytes());
        }
        // A fifth of a teleoperation result is zeros (forces and torques at rest); each text
        // is appended on its own, as a constant length copies without a call to memcpy.
        return if x.is_sign_negative() {
            out.extend_from_slice(b"-0.0")
        } else {
            out.extend_from_slice(b"0.0")
        };
    };
    let abs = x.abs();
    if may_tie(abs, text) {
        out.extend_from_slice(format!("{x:?}").as_bytes());
    } else if (1e-4..1e16).contains(&abs) {
        append_short(out, text.as_bytes());
    } else {
        push_exponential(out, text.as_bytes());
    }
}

/// [`push_f64`] onto text (the text is ASCII, so each byte is its character).
pub fn push_f64_text(out: &mut String, x: f64) {
    let mut bytes = Vec::with_capacity(32);
    push_f64(&mut bytes, x);
    out.extend(bytes.iter().map(|&byte| char::from(byte)));
}

/// Appends a short text (a number's, a time label's) sixteen, then eight bytes at a time, then
/// byte by byte: for the few bytes of a number that is cheaper than a call to memcpy, a million
/// of which were a tenth of a whole run's time.
#[inline(always)]
pub fn append_short(out: &mut Vec<u8>, bytes: &[u8]) {
    let (wide, rest) = bytes.as_chunks::<16>();
    for chunk in wide {
        out.extend_from_slice(chunk);
    }
    let (words, rest) = rest.as_chunks::<8>();
    for word in words {
        out.extend_from_slice(word);
    }
    for &byte in rest {
        out.push(byte);
    }
}

#[cold]
fn non_finite(x: f64) -> &'static str {
    if x.is_nan() {
        "NaN"
    } else if x > 0.0 {
        "inf"
    } else {
        "-inf"
    }
}

/// Whether two shortest candidates may be equally near the finite `abs`, whose shortest text
/// (from zmij) is `text`: only if its exact value has one digit more than `text`. `M 2^q`
/// (M odd) is exactly the digits of `M 5^-q` for q < 0; an integer below 2^53 is its own
/// shortest text; larger ones are left to `{:?}`.
#[inline]
fn may_tie(abs: f64, text: &str) -> bool {
    if abs >= 9007199254740992.0 {
        return true;
    }
    let bits = abs.to_bits();
    let (exponent, fraction) = ((bits >> 52) as i32, bits & ((1 << 52) - 1));
    let (mantissa, q) = match exponent {
        0 => (fraction, -1074),
        _ => (fraction | (1 << 52), exponent - 1075),
    };
    let shift = mantissa.trailing_zeros() as i32;
    let q = q + shift;
    // 5^26 > 10^18: more fraction digits than that make more than 18 significant digits.
    if mantissa == 0 || !(-26..0).contains(&q) {
        return false;
    }
    let exact = u128::from(mantissa >> shift) * 5u128.pow(q.unsigned_abs());
    exact < 1_000_000_000_000_000_000 && exact.ilog10() == significant_digits(text) as u32
}

/// The significant digits of zmij's text: no sign, point, exponent, leading or trailing zeros
/// (a shortest text's digits never end in a zero that matters: `12.0` is `12`).
#[cold]
fn significant_digits(text: &str) -> usize {
    let mantissa = text.split('e').next().unwrap_or(text);
    let digits = mantissa.bytes().filter(u8::is_ascii_digit);
    let mut nonzero = digits.enumerate().filter(|&(_, d)| d != b'0').map(|(i, _)| i);
    match nonzero.next() {
        Some(first) => nonzero.last().unwrap_or(first) - first + 1,
        None => 0,
    }
}

/// Re-lays zmij's `-1.5e-07`, `1.5e+16` and `0.000015` as `{:?}`'s `-1.5e-7`, `1.5e16` and
/// `1.5e-5`: the exponent without `+` or leading zeros (it is never 0 here), and the decimals
/// in [1e-5, 1e-4) as digits with a point after the first.
#[inline(always)]
fn push_exponential(out: &mut Vec<u8>, text: &[u8]) {
    // zmij's exponent is `e`, a sign and one to three digits: look for the `e` there only.
    let e = (3..=5)
        .filter_map(|back| text.len().checked_sub(back))
        .find(|&i| text[i] == b'e');
    if let Some(e) = e {
        append_short(out, &text[..=e]);
        if text[e + 1] == b'-' {
            out.push(b'-');
        }
        let digits = &text[e + 2..];
        for &digit in digits.strip_prefix(b"0").unwrap_or(digits) {
            out.push(digit);
        }
        return;
    }
    let (negative, unsigned) = match text.strip_prefix(b"-") {
        Some(rest) => (true, rest),
        None => (false, text),
    };
    // zmij writes a number in [1e-5, 1e-4) as `0.0000` and its digits.
    let digits = unsigned.strip_prefix(b"0.0000").unwrap_or_else(|| {
        let leading = unsigned.iter().take_while(|&&c| c == b'0' || c == b'.').count();
        &unsigned[leading..]
    });
    if negative {
        out.push(b'-');
    }
    if let Some((first, rest)) = digits.split_first() {
        out.push(*first);
        if !rest.is_empty() {
            out.push(b'.');
            append_short(out, rest);
        }
    }
    out.extend_from_slice(b"e-5");
}

#[cfg(test)]
mod tests {
    use super::push_f64;

    fn check(x: f64) {
        let mut ours = Vec::new();
        push_f64(&mut ours, x);
        assert_eq!(
            String::from_utf8(ours).unwrap(),
            format!("{x:?}"),
            "bits {:#018x}",
            x.to_bits()
        );
        let mut text = String::from("t=");
        super::push_f64_text(&mut text, x);
        assert_eq!(text, format!("t={x:?}"));
    }

    #[test]
    fn the_edges_of_both_layouts_print_as_debug_does() {
        let edges = [
            0.0,
            1e-4,
            1e-5,
            1e16,
            1.0,
            0.1,
            123456.0,
            9999999999999998.0,
            f64::MAX,
            f64::MIN_POSITIVE,
            f64::EPSILON,
            5e-324,
            f64::NAN,
            f64::INFINITY,
        ];
        for x in edges {
            for y in [x, x.next_up(), x.next_down(), -x, -x.next_up(), -x.next_down()] {
                check(y);
            }
        }
        for e in -330..=310 {
            let p = format!("1e{e}").parse::<f64>().unwrap();
            for y in [p, p.next_up(), p.next_down(), 1.5 * p, 9.5 * p, -p, -3.25 * p] {
                check(y);
            }
        }
    }

    #[test]
    fn random_bit_patterns_and_random_values_print_as_debug_does() {
        // xorshift: reproducible, no dependency.
        let mut state: u64 = 0x9E37_79B9_7F4A_7C15;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        for i in 0..300_000 {
            let bits = next();
            check(f64::from_bits(bits));
            let unit = (bits >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
            check(unit * 10f64.powi((i % 48) - 24));
            check((unit * 1e6).round() / 1e3);
            // Few significant bits: where two shortest candidates tie.
            let dyadic = (bits >> (40 - i % 40)) as f64 * 2f64.powi((i % 90) - 60);
            check(dyadic);
            check(-dyadic);
        }
    }

    #[test]
    #[ignore = "a longer campaign: cargo test --release -p cosim shortest -- --ignored"]
    fn fifty_million_random_values_print_as_debug_does() {
        let mut state: u64 = 0x2545_F491_4F6C_DD1D;
        for i in 0..50_000_000u64 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            check(f64::from_bits(state));
            check((state >> (11 + i % 42)) as f64 * 2f64.powi((i % 120) as i32 - 80));
        }
    }
}
