//! Three repairs to the text the `dxf` crate (0.6) writes, so that strict
//! readers (AutoCAD, ezdxf's audit) need no recovery:
//! - every `TABLE` head gets a handle of its own (the crate writes none);
//! - every `ENDBLK` gets a handle of its own (the crate repeats its BLOCK's);
//! - a transparency of 0 (code 440), which is no valid value, is dropped, so
//!   the entity's transparency is ByLayer as meant.
//!
//! New handles continue after the largest in the file, and `$HANDSEED` follows.
//! The text is a sequence of (group code, value) line pairs; nothing else in it
//! is touched.

/// The repaired DXF text.
pub(crate) fn tidy(text: &str) -> String {
    let nl = if text.contains("\r\n") { "\r\n" } else { "\n" };
    let lines: Vec<&str> = text.split(nl).collect();
    let pairs: Vec<(&str, &str)> = lines
        .chunks(2)
        .filter(|c| c.len() == 2)
        .map(|c| (c[0], c[1]))
        .collect();
    let code = |c: &str| c.trim().parse::<i32>().unwrap_or(-1);
    let largest = pairs
        .iter()
        .filter(|(c, _)| matches!(code(c), 5 | 105))
        .filter_map(|(_, v)| u64::from_str_radix(v.trim(), 16).ok())
        .max()
        .unwrap_or(0);
    let mut next = largest + 1;
    let mut out: Vec<(String, String)> = Vec::with_capacity(pairs.len() + 16);
    let mut i = 0;
    while i < pairs.len() {
        let (c, v) = pairs[i];
        match (code(c), v.trim()) {
            (440, "0") => {}
            (0, "TABLE") if pairs.get(i + 1).is_some_and(|(c2, _)| code(c2) == 2) => {
                out.push((c.into(), v.into()));
                out.push((pairs[i + 1].0.into(), pairs[i + 1].1.into()));
                out.push(("  5".into(), format!("{next:X}")));
                next += 1;
                i += 1;
            }
            (0, "ENDBLK") if pairs.get(i + 1).is_some_and(|(c2, _)| code(c2) == 5) => {
                out.push((c.into(), v.into()));
                out.push((pairs[i + 1].0.into(), format!("{next:X}")));
                next += 1;
                i += 1;
            }
            _ => out.push((c.into(), v.into())),
        }
        i += 1;
    }
    if let Some(at) = out
        .iter()
        .position(|(c, v)| code(c) == 9 && v.trim() == "$HANDSEED")
    {
        if let Some(seed) = out.get_mut(at + 1) {
            seed.1 = format!("{next:X}");
        }
    }
    let mut text_out = String::with_capacity(text.len() + 256);
    for (c, v) in out {
        text_out.push_str(&c);
        text_out.push_str(nl);
        text_out.push_str(&v);
        text_out.push_str(nl);
    }
    text_out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tables_and_block_ends_get_fresh_handles_and_the_seed_follows() {
        let text = "  9\n$HANDSEED\n  5\n20\n  0\nTABLE\n  2\nLAYER\n 70\n0\n  0\nBLOCK\n  5\n15\n440\n0\n  0\nENDBLK\n  5\n15\n  0\nEOF\n";
        let fixed = tidy(text);
        assert_eq!(
            fixed,
            "  9\n$HANDSEED\n  5\n23\n  0\nTABLE\n  2\nLAYER\n  5\n21\n 70\n0\n  0\nBLOCK\n  5\n15\n  0\nENDBLK\n  5\n22\n  0\nEOF\n"
        );
    }
}
