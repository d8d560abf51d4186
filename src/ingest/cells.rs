//! The cells of a log row: where each is in the line (blanks and quotes around it
//! stripped), and the parsing of a decimal cell (a fast path bit-identical to the standard
//! parser), and the parsing of a row's cells into numbers, quarantining a row on its first bad
//! cell. Split from [`super::source`], which reads the rows.

use super::QuarantineRow;

/// The cells of one row (blanks and double quotes around a cell already stripped):
/// `cells[i]` is cell i; [`Cells::join`] the row as the quarantine's `raw` text.
pub(super) struct Cells<'a> {
    pub(super) text: &'a str,
    pub(super) spans: &'a [(usize, usize)],
    /// A bag's row: the values as numbers (no text; `spans` is empty), the time first, and
    /// the time exact in ns.
    pub(super) nums: Option<(&'a [f64], i64)>,
}

impl<'a> Cells<'a> {
    /// Cells of a line of text.
    pub(super) fn text(text: &'a str, spans: &'a [(usize, usize)]) -> Cells<'a> {
        Cells {
            text,
            spans,
            nums: None,
        }
    }

    /// A bag's row: `values` (the time as f64 first), the time exact in ns.
    pub(super) fn nums(values: &'a [f64], t_ns: i64) -> Cells<'a> {
        Cells {
            text: "",
            spans: &[],
            nums: Some((values, t_ns)),
        }
    }

    /// The exact time (ns) of a bag's row.
    pub(super) fn time_ns(&self) -> Option<i64> {
        self.nums.map(|n| n.1)
    }

    /// The cells joined by `sep` (what `Vec<&str>::join` gave).
    pub(super) fn join(&self, sep: &str) -> String {
        if let Some((v, t)) = self.nums {
            let mut s = format!("t_ns={t}");
            for x in v.iter().skip(1) {
                s.push_str(sep);
                s.push_str(&x.to_string());
            }
            return s;
        }
        let mut s = String::with_capacity(self.text.len());
        for (k, &(a, b)) in self.spans.iter().enumerate() {
            if k > 0 {
                s.push_str(sep);
            }
            s.push_str(&self.text[a..b]);
        }
        s
    }
}

impl std::ops::Index<usize> for Cells<'_> {
    type Output = str;
    fn index(&self, i: usize) -> &str {
        let Some(&(a, b)) = self.spans.get(i) else {
            return "";
        };
        &self.text[a..b]
    }
}

/// The byte range of [`cell`]`(&text[a..b])` in `text`; the common case (first and last
/// bytes printable ASCII, not a quote) without looking inside.
pub(super) fn cell_span(text: &str, a: usize, b: usize) -> (usize, usize) {
    let bytes = text.as_bytes();
    // Printable ASCII other than a quote: nothing `str::trim` or the quotes would strip.
    let plain = |c: u8| c > b' ' && c < 0x7f && c != b'"';
    if b > a && plain(bytes[a]) && plain(bytes[b - 1]) {
        return (a, b);
    }
    let c = cell(&text[a..b]);
    if c.is_empty() {
        return (a, a);
    }
    // `cell` returns a subslice: its offset in `text`.
    let start = c.as_ptr() as usize - text.as_ptr() as usize;
    (start, start + c.len())
}

/// A cell without surrounding blanks and double quotes.
pub(super) fn cell(c: &str) -> &str {
    let c = c.trim();
    c.strip_prefix('"').and_then(|c| c.strip_suffix('"')).unwrap_or(c)
}

/// Powers of ten exactly representable as f64 (10^0 … 10^22).
const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18,
    1e19, 1e20, 1e21, 1e22,
];

/// `s.parse::<f64>()`, with the common case of a log cell — `[-]digits[.digits]`, at most
/// 19 digits — on Clinger's fast path: the digits as an integer m < 2⁵³
/// and the number of decimals e ≤ 22 are both exact in f64, so m / 10^e is the correctly
/// rounded value, bit for bit what the standard parser returns. Anything else (exponents,
/// `+`, `inf`, `NaN`, more digits, no digit on one side of the point) goes to the standard
/// parser.
pub(super) fn parse_f64(s: &str) -> Result<f64, std::num::ParseFloatError> {
    let b = s.as_bytes();
    let (neg, digits) = match b.first() {
        Some(b'-') => (true, &b[1..]),
        _ => (false, b),
    };
    let (mut m, mut n_int, mut n_frac, mut dot) = (0u64, 0usize, 0usize, false);
    for &c in digits {
        match c {
            b'0'..=b'9' if n_int + n_frac < 19 => {
                m = m * 10 + u64::from(c - b'0');
                if dot {
                    n_frac += 1;
                } else {
                    n_int += 1;
                }
            }
            b'.' if !dot => dot = true,
            _ => return s.parse::<f64>(),
        }
    }
    if n_int == 0 || (dot && n_frac == 0) || m >= 1 << 53 || n_frac > 22 {
        return s.parse::<f64>();
    }
    let v = m as f64 / POW10[n_frac];
    Ok(if neg { -v } else { v })
}

/// Parses the named cells of a row; quarantines the row on the first bad cell.
pub(super) fn parse_cells(
    cells: &Cells,
    idx: &[usize],
    names: &[String],
    src: &str,
    row: i64,
    quarantine: &mut Vec<QuarantineRow>,
) -> Option<Vec<f64>> {
    let mut out = Vec::with_capacity(idx.len());
    parse_cells_into(cells, idx, names, src, row, quarantine, &mut out).then_some(out)
}

/// [`parse_cells`] into a reused buffer (cleared first; no allocation per row); false when
/// the row was quarantined.
pub(super) fn parse_cells_into(
    cells: &Cells,
    idx: &[usize],
    names: &[String],
    src: &str,
    row: i64,
    quarantine: &mut Vec<QuarantineRow>,
    out: &mut Vec<f64>,
) -> bool {
    out.clear();
    if let Some((v, _)) = cells.nums {
        if let Some(name) = first_non_finite(v, idx.iter().copied().zip(names)) {
            quarantine.push(QuarantineRow {
                source: src.to_string(),
                row,
                column: name.clone(),
                reason: "non_finite",
                raw: cells.join(","),
            });
            return false;
        }
        out.extend(idx.iter().map(|&i| v.get(i).copied().unwrap_or(f64::NAN)));
        return true;
    }
    for (&i, name) in idx.iter().zip(names) {
        let raw = &cells[i];
        let reason = if raw.is_empty() {
            Some("missing_value")
        } else {
            match parse_f64(raw) {
                Ok(v) if v.is_finite() => {
                    out.push(v);
                    None
                }
                Ok(_) => Some("non_finite"),
                Err(_) => Some("unparsable"),
            }
        };
        if let Some(reason) = reason {
            quarantine.push(QuarantineRow {
                source: src.to_string(),
                row,
                column: name.clone(),
                reason,
                raw: cells.join(","),
            });
            return false;
        }
    }
    true
}

/// The first of `cols` (index into a bag row's numbers `v`, name) whose value is missing or
/// not finite: what [`parse_cells_into`] checks of numbers.
pub(super) fn first_non_finite<'n>(
    v: &[f64],
    cols: impl IntoIterator<Item = (usize, &'n String)>,
) -> Option<&'n String> {
    cols.into_iter()
        .find(|&(i, _)| !v.get(i).is_some_and(|x| x.is_finite()))
        .map(|c| c.1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_f64_is_the_standard_parser_bit_for_bit() {
        let mut cases: Vec<String> = [
            "0",
            "-0",
            "0.0",
            "-0.000",
            "1",
            "-6.251124",
            "1704.3752",
            "0.504208099",
            "1000000",
            "3548376000000",
            "9007199254740991",
            "9007199254740992",
            "9007199254740993",
            "1234567890123456789",
            "12345678901234567890",
            "0.1",
            "0.30000000000000004",
            "0.0000000000000000000001",
            "1.00000000000000000000001",
            "123.4567890123456789",
            "5.",
            ".5",
            "-.5",
            "+5",
            "-",
            "",
            ".",
            "1e5",
            "1E-3",
            "inf",
            "-inf",
            "NaN",
            "nan",
            "1.2.3",
            "1,5",
            "--1",
            "0x10",
            "1_000",
            " 1",
            "1 ",
            "١",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        // Decimals as a logger prints them: 1–19 digits, 0–22 decimals.
        let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
        for _ in 0..20_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let digits = (x % 10u64.pow((1 + x % 19) as u32)).to_string();
            let dec = ((x >> 40) % 23) as usize;
            let s = if dec == 0 || dec >= digits.len() {
                format!("0.{}{digits}", "0".repeat(dec.saturating_sub(digits.len())))
            } else {
                format!(
                    "{}.{}",
                    &digits[..digits.len() - dec],
                    &digits[digits.len() - dec..]
                )
            };
            cases.push(if x & 1 == 0 { s } else { format!("-{s}") });
        }
        for s in &cases {
            match (parse_f64(s), s.parse::<f64>()) {
                (Ok(a), Ok(b)) => assert_eq!(a.to_bits(), b.to_bits(), "'{s}'"),
                (Err(_), Err(_)) => {}
                (a, b) => panic!("'{s}': fast {a:?}, std {b:?}"),
            }
        }
    }

    #[test]
    fn cell_spans_strip_blanks_and_quotes_like_cell() {
        let line = "a, b ,\"c\", \" d \" ,,\u{a0}e\u{a0},\",\u{b}f,g\t,\"\"";
        let mut a = 0;
        let mut ends: Vec<usize> = line.match_indices(',').map(|(i, _)| i).collect();
        ends.push(line.len());
        for b in ends {
            let (x, y) = cell_span(line, a, b);
            assert_eq!(&line[x..y], cell(&line[a..b]), "field {:?}", &line[a..b]);
            a = b + 1;
        }
    }
}
