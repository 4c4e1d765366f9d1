//! E57 colour channels onto 8 bit: each channel's range comes from the scan's
//! `colorLimits` when they are usable, else from the field's declared type.

use e57::{RecordDataType, RecordValue};

/// The range a colour channel's values span, mapped linearly onto 0–255.
#[derive(Debug, Clone, Copy)]
pub(super) struct ValueRange {
    min: f64,
    max: f64,
}

impl ValueRange {
    /// From the scan's colour limits when they are usable, else the field's type.
    pub fn for_channel(
        min: &Option<RecordValue>,
        max: &Option<RecordValue>,
        field: &RecordDataType,
    ) -> ValueRange {
        let limit = |v: &Option<RecordValue>| -> Option<f64> {
            match v.as_ref()? {
                RecordValue::Integer(i) => Some(*i as f64),
                RecordValue::Single(s) => Some(f64::from(*s)),
                RecordValue::Double(d) => Some(*d),
                // Limits in ScaledInteger are raw integers in the field's own scaling.
                RecordValue::ScaledInteger(i) => match field {
                    RecordDataType::ScaledInteger { scale, offset, .. } => {
                        Some(*i as f64 * scale + offset)
                    }
                    _ => Some(*i as f64),
                },
            }
        };
        if let (Some(min), Some(max)) = (limit(min), limit(max)) {
            if min.is_finite() && max.is_finite() && max > min {
                return ValueRange { min, max };
            }
        }
        let (min, max) = match *field {
            RecordDataType::Integer { min, max } => (min as f64, max as f64),
            RecordDataType::ScaledInteger {
                min,
                max,
                scale,
                offset,
            } => (min as f64 * scale + offset, max as f64 * scale + offset),
            RecordDataType::Single { min, max } => {
                (min.map_or(0.0, f64::from), max.map_or(1.0, f64::from))
            }
            RecordDataType::Double { min, max } => (min.unwrap_or(0.0), max.unwrap_or(1.0)),
        };
        ValueRange {
            min: min.min(max),
            max: max.max(min),
        }
    }

    pub fn to_u8(self, value: f64) -> u8 {
        let span = self.max - self.min;
        // `span` is NaN or ≤ 0 for degenerate limits: no scale to map through.
        if span.is_nan() || span <= 0.0 || !value.is_finite() {
            return 0;
        }
        (((value - self.min) / span).clamp(0.0, 1.0) * 255.0).round() as u8
    }
}
