//! Byte-level helpers shared by the ASCII parsers: a line iterator that accepts `\n`,
//! `\r\n` and lone `\r` endings, whitespace tokenising, and number parsing without
//! allocation.
//!
//! Float parsing takes Clinger's fast path (mantissa below 2^53, power of ten at most
//! 10^22: one correctly rounded operation, so the result is bit-identical to
//! `str::parse`) and falls back to `str::parse` for everything else, including
//! `nan`/`inf` spellings, which the callers then reject as non-finite.

/// One line of input: 1-based line number and its bytes without the terminator.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Line<'a> {
    pub number: usize,
    pub bytes: &'a [u8],
}

/// Iterates lines of a byte slice.
pub(crate) struct Lines<'a> {
    data: &'a [u8],
    pos: usize,
    number: usize,
}

impl<'a> Lines<'a> {
    pub fn new(data: &'a [u8]) -> Self {
        Self {
            data,
            pos: 0,
            number: 0,
        }
    }

    /// Byte offset of the first byte not yet returned.
    pub fn position(&self) -> usize {
        self.pos
    }

    /// Number of the last line returned (0 before the first).
    pub fn number(&self) -> usize {
        self.number
    }
}

impl<'a> Iterator for Lines<'a> {
    type Item = Line<'a>;

    #[inline]
    fn next(&mut self) -> Option<Line<'a>> {
        if self.pos >= self.data.len() {
            return None;
        }
        let start = self.pos;
        let rest = &self.data[start..];
        // memchr: SIMD search, the line scan is the one pass over every byte.
        let (len, term) = match memchr::memchr2(b'\n', b'\r', rest) {
            Some(i) if rest[i] == b'\r' && rest.get(i + 1) == Some(&b'\n') => (i, 2),
            Some(i) => (i, 1),
            None => (rest.len(), 0),
        };
        self.pos = start + len + term;
        self.number += 1;
        Some(Line {
            number: self.number,
            bytes: &rest[..len],
        })
    }
}

/// The part of a line before a `#` comment.
#[inline]
pub(crate) fn strip_comment(line: &[u8]) -> &[u8] {
    match memchr::memchr(b'#', line) {
        Some(i) => &line[..i],
        None => line,
    }
}

/// Whitespace-separated tokens of a line.
#[inline]
pub(crate) fn tokens(line: &[u8]) -> impl Iterator<Item = &[u8]> {
    line.split(|b| b.is_ascii_whitespace())
        .filter(|t| !t.is_empty())
}

/// Whether a line holds only whitespace.
#[inline]
pub(crate) fn is_blank(line: &[u8]) -> bool {
    line.iter().all(|b| b.is_ascii_whitespace())
}

const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// Parses a decimal float token. `None` if it is not a number at all; `nan` and `inf`
/// spellings parse (as `str::parse` does) so that callers can name them precisely.
#[inline]
pub(crate) fn parse_f64(t: &[u8]) -> Option<f64> {
    fast_f64(t).or_else(|| std::str::from_utf8(t).ok()?.parse().ok())
}

#[inline]
fn fast_f64(t: &[u8]) -> Option<f64> {
    let (neg, s) = match t.first()? {
        b'-' => (true, &t[1..]),
        b'+' => (false, &t[1..]),
        _ => (false, t),
    };
    let mut i = 0;
    let mut mant: u64 = 0;
    let mut sig = 0u32; // significant digits taken into `mant`
    let mut any = false;
    let mut exp: i32 = 0;
    while i < s.len() && s[i].is_ascii_digit() {
        let d = (s[i] - b'0') as u64;
        if mant != 0 || d != 0 {
            sig += 1;
            if sig > 19 {
                return None;
            }
        }
        mant = mant * 10 + d;
        any = true;
        i += 1;
    }
    if i < s.len() && s[i] == b'.' {
        i += 1;
        while i < s.len() && s[i].is_ascii_digit() {
            let d = (s[i] - b'0') as u64;
            if mant != 0 || d != 0 {
                sig += 1;
                if sig > 19 {
                    return None;
                }
            }
            mant = mant * 10 + d;
            exp -= 1;
            any = true;
            i += 1;
        }
    }
    if !any {
        return None;
    }
    if i < s.len() && (s[i] == b'e' || s[i] == b'E') {
        i += 1;
        let eneg = match s.get(i) {
            Some(b'-') => {
                i += 1;
                true
            }
            Some(b'+') => {
                i += 1;
                false
            }
            _ => false,
        };
        let start = i;
        let mut e: i32 = 0;
        while i < s.len() && s[i].is_ascii_digit() {
            if i - start >= 4 {
                return None; // huge exponent: leave it to the slow path
            }
            e = e * 10 + (s[i] - b'0') as i32;
            i += 1;
        }
        if i == start {
            return None;
        }
        exp += if eneg { -e } else { e };
    }
    if i != s.len() {
        return None;
    }
    let v = if mant == 0 {
        0.0
    } else {
        if mant > (1u64 << 53) || !(-22..=22).contains(&exp) {
            return None;
        }
        let m = mant as f64;
        if exp < 0 {
            m / POW10[(-exp) as usize]
        } else {
            m * POW10[exp as usize]
        }
    };
    Some(if neg { -v } else { v })
}

/// Parses a decimal integer token (optional sign), `None` on junk or overflow.
#[inline]
pub(crate) fn parse_i64(t: &[u8]) -> Option<i64> {
    let (neg, s) = match t.first()? {
        b'-' => (true, &t[1..]),
        b'+' => (false, &t[1..]),
        _ => (false, t),
    };
    if s.is_empty() {
        return None;
    }
    let mut v: i64 = 0;
    for &b in s {
        if !b.is_ascii_digit() {
            return None;
        }
        v = v.checked_mul(10)?.checked_sub((b - b'0') as i64)?;
    }
    // Accumulated negatively so that i64::MIN parses.
    if neg {
        Some(v)
    } else {
        v.checked_neg()
    }
}

/// A token for an error message: at most 40 bytes, lossy UTF-8.
pub(crate) fn show(t: &[u8]) -> String {
    let cut = &t[..t.len().min(40)];
    let mut s = String::from_utf8_lossy(cut).into_owned();
    if t.len() > 40 {
        s.push('…');
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floats_match_std_bit_for_bit() {
        for s in [
            "0",
            "-0",
            "1",
            "-1.5",
            "3.14159265358979",
            "1e-5",
            "2.5E+3",
            ".5",
            "5.",
            "0.1",
            "123456789012345678",
            "1.7976931348623157e308",
            "4.9e-324",
            "0.30000000000000004",
            "-0.0992587",
            "9007199254740993",
            "1e22",
            "1e23",
            "12345678901234567890",
        ] {
            let want: f64 = s.parse().unwrap();
            let got = parse_f64(s.as_bytes()).unwrap();
            assert_eq!(got.to_bits(), want.to_bits(), "{s}");
        }
        for s in ["", "-", ".", "e5", "1e", "1x", "--1", "1..2"] {
            assert!(parse_f64(s.as_bytes()).is_none(), "{s}");
        }
        assert!(parse_f64(b"nan").unwrap().is_nan());
        assert!(parse_f64(b"-inf").unwrap().is_infinite());
    }

    #[test]
    fn ints_and_lines() {
        assert_eq!(parse_i64(b"-42"), Some(-42));
        assert_eq!(parse_i64(b"+7"), Some(7));
        assert_eq!(parse_i64(b"-9223372036854775808"), Some(i64::MIN));
        assert_eq!(parse_i64(b"9223372036854775808"), None);
        assert_eq!(parse_i64(b"1/2"), None);
        let lines: Vec<_> = Lines::new(b"a\r\nb\rc\n\nd")
            .map(|l| (l.number, l.bytes))
            .collect();
        assert_eq!(
            lines,
            vec![(1, &b"a"[..]), (2, b"b"), (3, b"c"), (4, b""), (5, b"d")]
        );
    }
}
