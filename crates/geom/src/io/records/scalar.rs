//! Scalar types of binary point records (PLY properties, PCD fields) and the
//! conversions between their bytes, their text form and `f64`.
//!
//! Shared by the PLY, PCD and text readers: each describes its records as
//! typed columns and lets [`super::points`] decode them.

/// A fixed-size number as stored in a record.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum ScalarType {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    I64,
    U64,
    F32,
    F64,
}

/// Expands `$get!(T, N)` for the Rust type `T` (of `N` bytes) that the
/// [`ScalarType`] `$ty` names: one list of the types for every conversion.
/// With `$f32, $f64` given, the float types expand to those instead (an
/// integer-only conversion says what a float gives).
macro_rules! by_type {
    ($ty:expr, $get:ident) => {
        by_type!($ty, $get, $get!(f32, 4), $get!(f64, 8))
    };
    ($ty:expr, $get:ident, $f32:expr, $f64:expr) => {
        match $ty {
            ScalarType::I8 => $get!(i8, 1),
            ScalarType::U8 => $get!(u8, 1),
            ScalarType::I16 => $get!(i16, 2),
            ScalarType::U16 => $get!(u16, 2),
            ScalarType::I32 => $get!(i32, 4),
            ScalarType::U32 => $get!(u32, 4),
            ScalarType::I64 => $get!(i64, 8),
            ScalarType::U64 => $get!(u64, 8),
            ScalarType::F32 => $f32,
            ScalarType::F64 => $f64,
        }
    };
}

impl ScalarType {
    /// Bytes one value takes.
    pub(crate) fn size(self) -> usize {
        match self {
            ScalarType::I8 | ScalarType::U8 => 1,
            ScalarType::I16 | ScalarType::U16 => 2,
            ScalarType::I32 | ScalarType::U32 | ScalarType::F32 => 4,
            ScalarType::I64 | ScalarType::U64 | ScalarType::F64 => 8,
        }
    }

    pub(crate) fn is_float(self) -> bool {
        matches!(self, ScalarType::F32 | ScalarType::F64)
    }

    /// The type a PLY header names: the classic names and the sized aliases.
    pub(crate) fn from_ply_name(name: &str) -> Option<ScalarType> {
        Some(match name {
            "char" | "int8" => ScalarType::I8,
            "uchar" | "uint8" => ScalarType::U8,
            "short" | "int16" => ScalarType::I16,
            "ushort" | "uint16" => ScalarType::U16,
            "int" | "int32" => ScalarType::I32,
            "uint" | "uint32" => ScalarType::U32,
            "float" | "float32" => ScalarType::F32,
            "double" | "float64" => ScalarType::F64,
            _ => return None,
        })
    }

    /// The type a PCD header names with its `TYPE` letter and `SIZE`.
    pub(crate) fn from_pcd(letter: &str, size: usize) -> Option<ScalarType> {
        Some(match (letter, size) {
            ("I", 1) => ScalarType::I8,
            ("U", 1) => ScalarType::U8,
            ("I", 2) => ScalarType::I16,
            ("U", 2) => ScalarType::U16,
            ("I", 4) => ScalarType::I32,
            ("U", 4) => ScalarType::U32,
            ("I", 8) => ScalarType::I64,
            ("U", 8) => ScalarType::U64,
            ("F", 4) => ScalarType::F32,
            ("F", 8) => ScalarType::F64,
            _ => return None,
        })
    }

    /// Smallest and largest value an integer type holds (as `f64`, exact for ≤ 32 bits).
    fn int_range(self) -> (f64, f64) {
        macro_rules! range {
            ($t:ty, $n:literal) => {
                (<$t>::MIN as f64, <$t>::MAX as f64)
            };
        }
        let any = (f64::NEG_INFINITY, f64::INFINITY);
        by_type!(self, range, any, any)
    }
}

/// `N` bytes at `at`, or `None` past the end (callers validate ranges first;
/// this keeps a broken invariant from ever becoming a panic).
#[inline(always)]
fn take<const N: usize>(bytes: &[u8], at: usize) -> Option<[u8; N]> {
    let end = at.checked_add(N)?;
    let slice = bytes.get(at..end)?;
    let mut out = [0u8; N];
    out.copy_from_slice(slice);
    Some(out)
}

/// A little-endian `f32` at `at`; NaN past the end, so the point is dropped.
#[inline(always)]
pub(crate) fn read_f32_le(bytes: &[u8], at: usize) -> f32 {
    take::<4>(bytes, at).map_or(f32::NAN, f32::from_le_bytes)
}

/// The value of type `ty` at `at` as `f64`; NaN past the end.
#[inline]
pub(crate) fn read_f64(bytes: &[u8], at: usize, ty: ScalarType, big_endian: bool) -> f64 {
    macro_rules! get {
        ($t:ty, $n:literal) => {
            match take::<$n>(bytes, at) {
                Some(b) if big_endian => <$t>::from_be_bytes(b) as f64,
                Some(b) => <$t>::from_le_bytes(b) as f64,
                None => f64::NAN,
            }
        };
    }
    by_type!(ty, get)
}

/// An integer value (list counts, vertex indices) at `at`; `None` past the
/// end or for a float type.
#[inline]
pub(crate) fn read_int(bytes: &[u8], at: usize, ty: ScalarType, big_endian: bool) -> Option<i128> {
    macro_rules! get {
        ($t:ty, $n:literal) => {{
            let b = take::<$n>(bytes, at)?;
            Some(if big_endian {
                <$t>::from_be_bytes(b)
            } else {
                <$t>::from_le_bytes(b)
            } as i128)
        }};
    }
    by_type!(ty, get, None, None)
}

/// The raw 32 bits at `at` (PCD packs RGB into the bits of a float or uint).
#[inline]
pub(crate) fn read_bits_u32(bytes: &[u8], at: usize) -> u32 {
    take::<4>(bytes, at).map_or(0, u32::from_le_bytes)
}

/// Parses one text token as type `ty` and appends it little-endian to `out`.
///
/// Integers written as `3.0` are accepted (some writers do that); values that
/// do not fit the type are an error, so nothing wraps silently.
pub(crate) fn push_token(out: &mut Vec<u8>, token: &[u8], ty: ScalarType) -> Result<(), String> {
    let text = std::str::from_utf8(token).map_err(|_| "is not text".to_string())?;
    let bad = || format!("'{}' is not a valid {}", shorten(text), type_label(ty));
    match ty {
        ScalarType::F32 => {
            out.extend_from_slice(&text.parse::<f32>().map_err(|_| bad())?.to_le_bytes())
        }
        ScalarType::F64 => {
            out.extend_from_slice(&text.parse::<f64>().map_err(|_| bad())?.to_le_bytes())
        }
        _ => {
            let value = parse_integer(text, ty).ok_or_else(bad)?;
            push_int(out, value, ty);
        }
    }
    Ok(())
}

fn parse_integer(text: &str, ty: ScalarType) -> Option<i128> {
    let value = match text.parse::<i128>() {
        Ok(v) => v,
        Err(_) => {
            let f = text.parse::<f64>().ok()?;
            if !f.is_finite() || f.fract() != 0.0 {
                return None;
            }
            f as i128
        }
    };
    let (lo, hi) = ty.int_range();
    let in_range = match ty {
        ScalarType::I64 => i64::try_from(value).is_ok(),
        ScalarType::U64 => u64::try_from(value).is_ok(),
        _ => (lo..=hi).contains(&(value as f64)),
    };
    in_range.then_some(value)
}

/// Appends an integer already known to fit `ty`.
pub(crate) fn push_int(out: &mut Vec<u8>, value: i128, ty: ScalarType) {
    macro_rules! put {
        ($t:ty, $n:literal) => {
            out.extend_from_slice(&(value as $t).to_le_bytes())
        };
    }
    by_type!(ty, put)
}

fn type_label(ty: ScalarType) -> &'static str {
    match ty {
        ScalarType::F32 | ScalarType::F64 => "number",
        ScalarType::I8 => "int8",
        ScalarType::U8 => "uint8",
        ScalarType::I16 => "int16",
        ScalarType::U16 => "uint16",
        ScalarType::I32 => "int32",
        ScalarType::U32 => "uint32",
        ScalarType::I64 => "int64",
        ScalarType::U64 => "uint64",
    }
}

/// A token cut to a length that fits an error message.
pub(crate) fn shorten(text: &str) -> String {
    const MAX_CHARS: usize = 40;
    if text.chars().count() <= MAX_CHARS {
        text.to_string()
    } else {
        format!("{}…", text.chars().take(MAX_CHARS).collect::<String>())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tokens_round_trip_through_bytes() {
        let mut out = Vec::new();
        push_token(&mut out, b"-1.5", ScalarType::F32).unwrap();
        push_token(&mut out, b"200", ScalarType::U8).unwrap();
        push_token(&mut out, b"3.0", ScalarType::I16).unwrap();
        assert_eq!(read_f64(&out, 0, ScalarType::F32, false), -1.5);
        assert_eq!(read_f64(&out, 4, ScalarType::U8, false), 200.0);
        assert_eq!(read_int(&out, 5, ScalarType::I16, false), Some(3));
        assert!(push_token(&mut out, b"256", ScalarType::U8).is_err());
        assert!(push_token(&mut out, b"-1", ScalarType::U32).is_err());
        assert!(push_token(&mut out, b"1.5", ScalarType::I32).is_err());
        assert!(push_token(&mut out, b"abc", ScalarType::F64).is_err());
    }

    #[test]
    fn reads_past_the_end_are_nan_not_panics() {
        assert!(read_f64(&[1, 2], 1, ScalarType::F64, true).is_nan());
        assert!(read_f32_le(&[1, 2], usize::MAX).is_nan());
        assert_eq!(read_int(&[1], 0, ScalarType::U16, false), None);
    }
}
