//! ISO 10303-21 ("STEP physical file") text, the encoding of an IFC file: the
//! numbered entity instances `#12=IFCWALL(…);`, and the encodings of the values
//! in them (strings, reals, enumerations, references, lists), plus IFC's
//! 22-character `GlobalId`.
//!
//! It knows nothing of IFC's entities: `ifc` decides what to write, this module
//! only how. Instances are numbered in the order they are added, so the same
//! calls give the same bytes.

use std::fmt::Write as _;

use sha2::{Digest, Sha256};

/// A reference to an instance, `#n`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Ref(pub usize);

impl std::fmt::Display for Ref {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "#{}", self.0)
    }
}

/// The DATA section being written.
#[derive(Debug, Default)]
pub(crate) struct Step {
    data: String,
    next: usize,
}

impl Step {
    /// Adds `ENTITY(args)` and returns its reference. `entity` is written upper-case.
    pub fn add(&mut self, entity: &str, args: &str) -> Ref {
        self.next += 1;
        let _ = writeln!(
            self.data,
            "#{}={}({});",
            self.next,
            entity.to_ascii_uppercase(),
            args
        );
        Ref(self.next)
    }

    /// The whole file: header (description, name, time, schema) and data.
    pub fn finish(self, file_name: &str, time: &str, description: &str) -> String {
        let mut out = String::from("ISO-10303-21;\nHEADER;\n");
        let _ = writeln!(out, "FILE_DESCRIPTION(({}),'2;1');", string(description));
        let _ = writeln!(
            out,
            "FILE_NAME({},{},(''),(''),'scan2twin','scan2twin {}','');",
            string(file_name),
            string(time),
            env!("CARGO_PKG_VERSION")
        );
        out.push_str("FILE_SCHEMA(('IFC4'));\nENDSEC;\nDATA;\n");
        out.push_str(&self.data);
        out.push_str("ENDSEC;\nEND-ISO-10303-21;\n");
        out
    }
}

/// A STEP string: `'…'` with `'` doubled, `\` doubled and anything outside
/// printable ASCII as `\X2\hhhh\X0\` (UTF-16 code units, upper-case hex).
pub(crate) fn string(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 2);
    out.push('\'');
    for c in s.chars() {
        match c {
            '\'' => out.push_str("''"),
            '\\' => out.push_str("\\\\"),
            ' '..='~' => out.push(c),
            _ => {
                out.push_str("\\X2\\");
                let mut units = [0u16; 2];
                for u in c.encode_utf16(&mut units) {
                    let _ = write!(out, "{u:04X}");
                }
                out.push_str("\\X0\\");
            }
        }
    }
    out.push('\'');
    out
}

/// An optional string: the string, or `$`.
pub(crate) fn opt_string(s: Option<&str>) -> String {
    s.map(string).unwrap_or_else(|| "$".into())
}

/// A STEP real: always with a decimal point (`1.`, `0.25`, `-3.5E-7`), never NaN
/// (a non-finite value is written as 0, which the writer's callers exclude).
pub(crate) fn real(v: f64) -> String {
    if !v.is_finite() {
        return "0.".into();
    }
    let v = if v == 0.0 { 0.0 } else { v };
    let text = format!("{v:?}");
    let (mantissa, exponent) = match text.split_once('e') {
        Some((m, e)) => (m.to_string(), Some(e.to_string())),
        None => (text, None),
    };
    let mantissa = if mantissa.contains('.') {
        mantissa.trim_end_matches('0').to_string()
    } else {
        format!("{mantissa}.")
    };
    match exponent {
        Some(e) => format!("{mantissa}E{e}"),
        None => mantissa,
    }
}

/// A STEP real with at most `decimals` decimals (trailing zeros dropped): for
/// mesh coordinates, where full `f64` digits of an `f32` value only cost bytes.
pub(crate) fn real_fixed(v: f64, decimals: usize) -> String {
    if !v.is_finite() {
        return "0.".into();
    }
    let text = format!("{v:.decimals$}");
    let text = if text.contains('.') {
        text.trim_end_matches('0').to_string()
    } else {
        format!("{text}.")
    };
    match text.as_str() {
        "-0." => "0.".into(),
        _ => text,
    }
}

/// `(a,b,c)` of already encoded values.
pub(crate) fn list<I, T>(items: I) -> String
where
    I: IntoIterator<Item = T>,
    T: std::fmt::Display,
{
    let mut out = String::from("(");
    for (i, item) in items.into_iter().enumerate() {
        if i > 0 {
            out.push(',');
        }
        let _ = write!(out, "{item}");
    }
    out.push(')');
    out
}

/// `(x,y,z)` of reals.
pub(crate) fn triple(v: [f64; 3]) -> String {
    list(v.iter().map(|x| real(*x)))
}

const GUID_ALPHABET: &[u8; 64] =
    b"0123456789ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz_$";

/// An IFC `GlobalId` (128 bits as 22 characters of IFC's base-64 alphabet),
/// derived from `seed`: the same seed, the same id, so an element keeps its id
/// across exports and a BIM tool can update it in place.
pub(crate) fn guid(seed: &str) -> String {
    let digest = Sha256::digest(seed.as_bytes());
    let mut bytes = [0u8; 16];
    bytes.copy_from_slice(&digest[..16]);
    let n = u128::from_be_bytes(bytes);
    let mut out = String::with_capacity(22);
    out.push(GUID_ALPHABET[(n >> 126) as usize] as char);
    for i in 1..22 {
        let shift = 126 - 6 * i;
        out.push(GUID_ALPHABET[((n >> shift) & 63) as usize] as char);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reals_always_have_a_decimal_point() {
        assert_eq!(real(1.0), "1.");
        assert_eq!(real(0.25), "0.25");
        assert_eq!(real(-0.0), "0.");
        assert_eq!(real(1e-7), "1.E-7");
        assert_eq!(real(-2.5e21), "-2.5E21");
        assert_eq!(real(1234.5678), "1234.5678");
        assert_eq!(real_fixed(0.300000011920929, 4), "0.3");
        assert_eq!(real_fixed(-0.00001, 4), "0.");
        assert_eq!(real_fixed(12.0, 4), "12.");
    }

    #[test]
    fn strings_escape_quotes_backslashes_and_non_ascii() {
        assert_eq!(string("it's"), "'it''s'");
        assert_eq!(string("a\\b"), "'a\\\\b'");
        assert_eq!(string("Maß"), "'Ma\\X2\\00DF\\X0\\'");
    }

    #[test]
    fn guids_are_22_characters_stable_and_distinct() {
        let a = guid("scan2twin:F-0001");
        assert_eq!(a.len(), 22);
        assert!(matches!(a.as_bytes()[0], b'0'..=b'3'), "{a}");
        assert_eq!(a, guid("scan2twin:F-0001"));
        assert_ne!(a, guid("scan2twin:F-0002"));
    }

    #[test]
    fn instances_are_numbered_in_order() {
        let mut s = Step::default();
        let a = s.add("IfcCartesianPoint", "(0.,0.,0.)");
        let b = s.add("IfcDirection", "(0.,0.,1.)");
        assert_eq!((a, b), (Ref(1), Ref(2)));
        let text = s.finish(
            "x.ifc",
            "2000-01-01T00:00:00",
            "ViewDefinition [ReferenceView_V1.2]",
        );
        assert!(text.contains("#1=IFCCARTESIANPOINT((0.,0.,0.));\n#2=IFCDIRECTION"));
        assert!(text.starts_with("ISO-10303-21;") && text.ends_with("END-ISO-10303-21;\n"));
    }
}
