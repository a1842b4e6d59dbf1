//! The CSV conventions every table of the store shares: a header of a flat
//! serde struct's field names, in order; numbers as Rust prints them (`2`,
//! not `2.0`) and an absent value as an empty cell; rows read by column name,
//! so that a table of an older header still reads.

use std::path::Path;

use serde::Serialize;
use serde::de::DeserializeOwned;

use super::{StoreError, io};

/// The fields of a flat serde struct, in order: names and values.
fn fields<T: Serialize>(x: &T) -> serde_json::Map<String, serde_json::Value> {
    match serde_json::to_value(x) {
        Ok(serde_json::Value::Object(map)) => map,
        _ => unreachable!("a struct of scalars serialises as a map"),
    }
}

/// The column names of a flat struct.
pub(super) fn names<T: Serialize + Default>() -> Vec<String> {
    fields(&T::default()).keys().cloned().collect()
}

/// The cells of a flat struct's values.
pub(super) fn cells<T: Serialize>(x: &T) -> impl Iterator<Item = String> {
    fields(x).into_iter().map(|(_, value)| match value {
        serde_json::Value::Null => String::new(),
        serde_json::Value::String(s) => s,
        serde_json::Value::Number(n) => match (n.as_u64(), n.as_i64(), n.as_f64()) {
            (Some(u), _, _) => u.to_string(),
            (_, Some(i), _) => i.to_string(),
            (_, _, Some(f)) => f.to_string(),
            _ => n.to_string(),
        },
        other => other.to_string(),
    })
}

/// A CSV text of `header` and `records`.
pub(super) fn to_csv(
    header: &[String],
    records: impl IntoIterator<Item = csv::StringRecord>,
) -> Vec<u8> {
    let mut w = csv::WriterBuilder::new()
        .has_headers(false)
        .from_writer(Vec::new());
    w.write_record(header).expect("writing to memory");
    for record in records {
        w.write_record(&record).expect("writing to memory");
    }
    w.into_inner().expect("writing to memory")
}

/// The rows of a table of `T` written with its header.
pub(super) fn rows_to_csv<'a, T: Serialize + Default + 'a>(
    rows: impl IntoIterator<Item = &'a T>,
) -> Vec<u8> {
    to_csv(
        &names::<T>(),
        rows.into_iter()
            .map(|r| cells(r).collect::<csv::StringRecord>()),
    )
}

/// A table as read: its header and its records.
pub(super) struct Read {
    pub header: csv::StringRecord,
    pub records: Vec<csv::StringRecord>,
}

impl Read {
    /// The table at `path`; `None` where there is no file.
    pub fn of(path: &Path) -> Result<Option<Self>, StoreError> {
        let file = match std::fs::File::open(path) {
            Ok(f) => f,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(e) => return Err(io(path)(e)),
        };
        let csv_err = |source| StoreError::Csv {
            path: path.into(),
            source,
        };
        let mut reader = csv::Reader::from_reader(file);
        let header = reader.headers().map_err(csv_err)?.clone();
        let records = reader
            .records()
            .collect::<Result<Vec<_>, _>>()
            .map_err(csv_err)?;
        Ok(Some(Self { header, records }))
    }

    /// Where each of `columns` is; `Err` names the first that is missing.
    pub fn positions(&self, columns: &[String], path: &Path) -> Result<Vec<usize>, StoreError> {
        columns
            .iter()
            .map(|c| {
                self.header
                    .iter()
                    .position(|h| h == c)
                    .ok_or_else(|| StoreError::Corrupt {
                        path: path.into(),
                        message: format!("column `{c}` is missing"),
                    })
            })
            .collect()
    }

    /// The cells at `at` of each record, read as a `T`; `Err` names the row.
    pub fn rows<T: DeserializeOwned>(
        &self,
        at: &[usize],
        path: &Path,
    ) -> Result<Vec<T>, StoreError> {
        self.records
            .iter()
            .enumerate()
            .map(|(i, r)| {
                at.iter()
                    .map(|&k| r.get(k).unwrap_or(""))
                    .collect::<csv::StringRecord>()
                    .deserialize(None)
                    .map_err(|e| StoreError::Corrupt {
                        path: path.into(),
                        message: format!("row {}: {e}", i + 2),
                    })
            })
            .collect()
    }
}

/// The rows of the table of `T` at `path`, by column name; `None` where
/// there is no file.
pub(super) fn read_rows<T: Serialize + DeserializeOwned + Default>(
    path: &Path,
) -> Result<Option<Vec<T>>, StoreError> {
    let Some(table) = Read::of(path)? else {
        return Ok(None);
    };
    let at = table.positions(&names::<T>(), path)?;
    table.rows(&at, path).map(Some)
}
