//! A statement's arguments and a row's columns, the same for both databases:
//! [`Value`] (each backend maps it to its driver's types), the [`args!`]
//! macro, and [`Row`] with typed readers that say which column was wrong.

use crate::{Error, Result};

/// One argument or column value.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    Null,
    Int(i64),
    Real(f64),
    Text(String),
    /// JSON text: `jsonb` in PostgreSQL, `TEXT` in SQLite. Read back as the
    /// same JSON (PostgreSQL may reorder keys and respell numbers; serde reads
    /// both to the same values).
    Json(String),
    Blob(Vec<u8>),
}

impl From<i64> for Value {
    fn from(v: i64) -> Self {
        Value::Int(v)
    }
}

impl From<u32> for Value {
    fn from(v: u32) -> Self {
        Value::Int(v.into())
    }
}

impl From<u8> for Value {
    fn from(v: u8) -> Self {
        Value::Int(v.into())
    }
}

impl From<f64> for Value {
    fn from(v: f64) -> Self {
        Value::Real(v)
    }
}

impl From<&str> for Value {
    fn from(v: &str) -> Self {
        Value::Text(v.to_string())
    }
}

impl From<String> for Value {
    fn from(v: String) -> Self {
        Value::Text(v)
    }
}

impl From<&String> for Value {
    fn from(v: &String) -> Self {
        Value::Text(v.clone())
    }
}

impl From<Vec<u8>> for Value {
    fn from(v: Vec<u8>) -> Self {
        Value::Blob(v)
    }
}

impl<T: Into<Value>> From<Option<T>> for Value {
    fn from(v: Option<T>) -> Self {
        v.map_or(Value::Null, Into::into)
    }
}

/// The arguments of a statement, `args![a, b, …]` (each `Into<Value>`).
#[macro_export]
macro_rules! args {
    ($($v:expr),* $(,)?) => { &[$($crate::Value::from($v)),*] as &[$crate::Value] };
}

/// A row's values, read by column index.
#[derive(Debug, Clone, PartialEq)]
pub struct Row(pub Vec<Value>);

impl Row {
    fn at(&self, i: usize) -> Result<&Value> {
        self.0.get(i).ok_or_else(|| Error::Damaged {
            location: String::new(),
            detail: format!("a row has no column {i}"),
        })
    }

    fn wrong(&self, i: usize, want: &str) -> Error {
        Error::Damaged {
            location: String::new(),
            detail: format!("column {i} is {:?}, not {want}", self.0.get(i)),
        }
    }

    pub fn int(&self, i: usize) -> Result<i64> {
        self.opt_int(i)?.ok_or_else(|| self.wrong(i, "an integer"))
    }

    pub fn opt_int(&self, i: usize) -> Result<Option<i64>> {
        match self.at(i)? {
            Value::Null => Ok(None),
            Value::Int(v) => Ok(Some(*v)),
            _ => Err(self.wrong(i, "an integer")),
        }
    }

    pub fn real(&self, i: usize) -> Result<f64> {
        self.opt_real(i)?.ok_or_else(|| self.wrong(i, "a number"))
    }

    /// A number; SQLite answers an integer for a `REAL` column holding a whole value.
    pub fn opt_real(&self, i: usize) -> Result<Option<f64>> {
        match self.at(i)? {
            Value::Null => Ok(None),
            Value::Real(v) => Ok(Some(*v)),
            Value::Int(v) => Ok(Some(*v as f64)),
            _ => Err(self.wrong(i, "a number")),
        }
    }

    pub fn text(&self, i: usize) -> Result<String> {
        self.opt_text(i)?.ok_or_else(|| self.wrong(i, "text"))
    }

    /// Text, or JSON as its text.
    pub fn opt_text(&self, i: usize) -> Result<Option<String>> {
        match self.at(i)? {
            Value::Null => Ok(None),
            Value::Text(v) | Value::Json(v) => Ok(Some(v.clone())),
            _ => Err(self.wrong(i, "text")),
        }
    }

    /// Bytes of a `BLOB`/`BYTEA` column.
    pub fn opt_blob(&self, i: usize) -> Result<Option<Vec<u8>>> {
        match self.at(i)? {
            Value::Null => Ok(None),
            Value::Blob(v) => Ok(Some(v.clone())),
            _ => Err(self.wrong(i, "bytes")),
        }
    }

    /// The raw value.
    pub fn value(&self, i: usize) -> Result<&Value> {
        self.at(i)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_read_typed_and_say_which_column_was_wrong() {
        let row = Row(vec![
            Value::Int(3),
            Value::Null,
            Value::Real(0.5),
            Value::Json("{}".into()),
        ]);
        assert_eq!(row.int(0).unwrap(), 3);
        assert_eq!(row.real(0).unwrap(), 3.0);
        assert_eq!(row.real(2).unwrap(), 0.5);
        assert_eq!(row.opt_text(1).unwrap(), None);
        assert_eq!(row.text(3).unwrap(), "{}");
        let err = row.text(0).unwrap_err().to_string();
        assert!(err.contains("column 0") && err.contains("Int(3)"), "{err}");
        assert!(row.int(7).is_err());
        assert_eq!(args![1i64, "a", None::<i64>].len(), 3);
    }
}
