//! Tidy Parquet tables (docs/outputs.md): long
//! format, `output` and `case` dictionary-encoded strings, every value
//! column Float64 without dictionary, zstd set explicitly (the crate's
//! default is no compression), units and provenance in key-value metadata,
//! repeated as the Arrow schema's metadata, and each column's unit as its
//! field metadata `unit` (what pyarrow and polars show: `schema.metadata`,
//! `schema.field("t").metadata`).
//! Nothing time-dependent goes into a file, so a resumed run writes the
//! same bytes as an uninterrupted one.

use arrow::array::{
    ArrayRef, BooleanArray, DictionaryArray, Float64Array, Int32Array, StringArray,
};
use arrow::datatypes::{DataType, Field, Int32Type, Schema};
use arrow::record_batch::RecordBatch;
use parquet::arrow::ArrowWriter;
use parquet::arrow::arrow_writer::{ArrowColumnChunk, compute_leaves};
use parquet::basic::{Compression, ZstdLevel};
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;
use parquet::schema::types::ColumnPath;
use rayon::prelude::*;
use std::sync::Arc;

use crate::error::{Error, Result};

/// One column of a table.
#[derive(Debug, Clone, PartialEq)]
pub enum Column {
    /// A string column stored as a dictionary: `keys[i]` indexes `values`.
    Dictionary {
        keys: Vec<i32>,
        values: Vec<String>,
    },
    Float64(Vec<f64>),
    Boolean(Vec<bool>),
}

impl Column {
    /// The same string repeated `rows` times.
    pub fn repeated_string(value: &str, rows: usize) -> Self {
        Column::Dictionary {
            keys: vec![0; rows],
            values: vec![value.to_string()],
        }
    }

    /// A string column from one value per row, each distinct value stored
    /// once, in order of first appearance.
    pub fn strings<S: AsRef<str>>(rows: impl IntoIterator<Item = S>) -> Self {
        let mut values: Vec<String> = Vec::new();
        let keys = rows
            .into_iter()
            .map(|s| {
                let s = s.as_ref();
                match values.iter().position(|v| v == s) {
                    Some(i) => i as i32,
                    None => {
                        values.push(s.to_string());
                        values.len() as i32 - 1
                    }
                }
            })
            .collect();
        Column::Dictionary { keys, values }
    }

    fn len(&self) -> usize {
        match self {
            Column::Dictionary { keys, .. } => keys.len(),
            Column::Float64(v) => v.len(),
            Column::Boolean(v) => v.len(),
        }
    }

    fn into_arrow(self) -> (DataType, ArrayRef) {
        match self {
            Column::Dictionary { keys, values } => {
                let dict = DictionaryArray::<Int32Type>::new(
                    Int32Array::from(keys),
                    Arc::new(StringArray::from(values)),
                );
                (
                    DataType::Dictionary(Box::new(DataType::Int32), Box::new(DataType::Utf8)),
                    Arc::new(dict),
                )
            }
            Column::Float64(v) => (DataType::Float64, Arc::new(Float64Array::from(v))),
            Column::Boolean(v) => (DataType::Boolean, Arc::new(BooleanArray::from(v))),
        }
    }
}

/// A table: named columns of equal length and file-level metadata.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Table {
    pub columns: Vec<(String, Column)>,
    pub metadata: Vec<(String, String)>,
}

impl Table {
    pub fn rows(&self) -> usize {
        self.columns.first().map_or(0, |c| c.1.len())
    }

    /// Encodes the table as Parquet bytes.
    pub fn to_parquet(self) -> Result<Vec<u8>> {
        self.encode_grouped(None)
    }

    /// [`Table::to_parquet`] with row groups of at most `max_rows` rows
    /// (the writer's default without).
    fn encode_grouped(self, max_rows: Option<usize>) -> Result<Vec<u8>> {
        let rows = self.rows();
        let (schema, arrays, props) = self.into_arrow(max_rows)?;
        let max_rows = props.max_row_group_row_count().unwrap_or(usize::MAX).max(1);
        let mut buf = Vec::new();
        // ArrowWriter's file, row groups and encoders, but its columns
        // encoded on the rayon pool (compression dominates, and a table's
        // columns are independent): the same bytes as `ArrowWriter::write`.
        let writer = ArrowWriter::try_new(&mut buf, schema.clone(), Some(props)).map_err(perr)?;
        let (mut file, factory) = writer.into_serialized_writer().map_err(perr)?;
        for (group, start) in (0..rows).step_by(max_rows).enumerate() {
            let len = max_rows.min(rows - start);
            let writers = factory.create_column_writers(group).map_err(perr)?;
            let chunks: Vec<parquet::errors::Result<ArrowColumnChunk>> = writers
                .into_par_iter()
                .zip(arrays.par_iter().zip(schema.fields().par_iter()))
                .map(|(mut w, (array, field))| {
                    for leaf in compute_leaves(field, &array.slice(start, len))? {
                        w.write(&leaf)?;
                    }
                    w.close()
                })
                .collect();
            let mut row_group = file.next_row_group().map_err(perr)?;
            for chunk in chunks {
                chunk
                    .and_then(|c| c.append_to_row_group(&mut row_group))
                    .map_err(perr)?;
            }
            row_group.close().map_err(perr)?;
        }
        file.close().map_err(perr)?;
        Ok(buf)
    }

    /// The Arrow schema and arrays of the table, and the writer properties
    /// of the result files (docs/outputs.md).
    fn into_arrow(
        self,
        max_rows: Option<usize>,
    ) -> Result<(Arc<Schema>, Vec<ArrayRef>, WriterProperties)> {
        let rows = self.rows();
        if let Some((name, _)) = self.columns.iter().find(|c| c.1.len() != rows) {
            return Err(Error::Parquet(format!(
                "column `{name}` has a different length"
            )));
        }
        let dictionary_columns: Vec<String> = self
            .columns
            .iter()
            .filter(|c| matches!(c.1, Column::Dictionary { .. }))
            .map(|c| c.0.clone())
            .collect();
        let output_units: std::collections::BTreeMap<String, String> = self
            .metadata
            .iter()
            .find(|(k, _)| k == "units")
            .and_then(|(_, v)| serde_json::from_str(v).ok())
            .unwrap_or_default();
        let (fields, arrays): (Vec<Field>, Vec<ArrayRef>) = self
            .columns
            .into_iter()
            .map(|(name, col)| {
                let (ty, arr) = col.into_arrow();
                let mut field = Field::new(name.as_str(), ty, false);
                if let Some(u) = column_unit(&name, &output_units) {
                    field = field
                        .with_metadata(std::collections::HashMap::from([("unit".to_string(), u)]));
                }
                (field, arr)
            })
            .unzip();
        let schema = Arc::new(Schema::new_with_metadata(
            fields,
            self.metadata
                .iter()
                .cloned()
                .collect::<std::collections::HashMap<_, _>>(),
        ));
        // Checks the arrays against the schema.
        RecordBatch::try_new(schema.clone(), arrays.clone())
            .map_err(|e| Error::Parquet(e.to_string()))?;
        let mut props = WriterProperties::builder()
            .set_compression(Compression::ZSTD(
                ZstdLevel::try_new(3).expect("level 3 is valid"),
            ))
            .set_dictionary_enabled(false)
            .set_created_by(format!("vbi-study {}", env!("CARGO_PKG_VERSION")))
            .set_key_value_metadata(Some(
                self.metadata
                    .into_iter()
                    .map(|(k, v)| KeyValue::new(k, v))
                    .collect(),
            ));
        if max_rows.is_some() {
            props = props.set_max_row_group_row_count(max_rows);
        }
        for c in dictionary_columns {
            props = props.set_column_dictionary_enabled(ColumnPath::from(c), true);
        }
        Ok((schema, arrays, props.build()))
    }
}

/// What a column's field metadata `unit` says: fixed for times,
/// frequencies and speeds; the outputs' unit for value columns when every
/// output has the same one (squared per hertz for the EPSD, per second for
/// `sd_rate`), else `per output` (the schema metadata `units` maps each
/// output to its unit); `1` for dimensionless columns; none for keys and
/// for the checks' `limit`, `worst`, `margin` (their row's `unit` says).
pub fn column_unit(
    column: &str,
    output_units: &std::collections::BTreeMap<String, String>,
) -> Option<String> {
    let common = || {
        let mut u = output_units.values();
        let first = u.next()?;
        u.all(|x| x == first).then(|| first.clone())
    };
    let derived = |f: &dyn Fn(&str) -> String| {
        Some(match common() {
            Some(u) => f(&u),
            None => "per output".to_string(),
        })
    };
    match column {
        "t" | "t_at_max" | "t_worst" | "t_peak" | "t_peak_sd" | "t_peak_mean" => Some("s".into()),
        "f_hz" => Some("Hz".into()),
        "speed" => Some("m/s".into()),
        "mean" | "sd" | "lower" | "upper" | "value" | "max_abs" | "max" | "min" | "peak"
        | "peak_sd" | "peak_mean" => derived(&|u| u.to_string()),
        "sd_rate" => derived(&|u| format!("{u}/s")),
        // As the files' `epsd_units` write it.
        "epsd" => derived(&|u| format!("({u})^2/Hz")),
        "corr_rate" | "bandwidth" | "outside" | "damage" | "p_exceed" => Some("1".into()),
        _ => None,
    }
}

fn perr(e: parquet::errors::ParquetError) -> Error {
    Error::Parquet(e.to_string())
}

/// The column a swept value becomes: numbers Float64, strings dictionary,
/// booleans Boolean, repeated for every row.
pub fn sweep_column(value: &serde_json::Value, rows: usize) -> Column {
    match value {
        serde_json::Value::Number(n) => Column::Float64(vec![n.as_f64().unwrap_or(f64::NAN); rows]),
        serde_json::Value::Bool(b) => Column::Boolean(vec![*b; rows]),
        serde_json::Value::String(s) => Column::repeated_string(s, rows),
        other => Column::repeated_string(&other.to_string(), rows),
    }
}

/// A Parquet file read back: Float64 columns, string (dictionary or plain)
/// columns, and the key-value metadata. [`read_compact`] keeps dictionary
/// columns as `codes` (row → index into the column's values) instead of a
/// string per row.
#[derive(Debug, Clone, Default)]
pub struct ReadTable {
    pub floats: std::collections::HashMap<String, Vec<f64>>,
    pub strings: std::collections::HashMap<String, Vec<String>>,
    pub codes: std::collections::HashMap<String, (Vec<u32>, Vec<String>)>,
    pub metadata: std::collections::HashMap<String, String>,
}

impl ReadTable {
    /// Rows of `output` (contiguous in our files, but not assumed).
    pub fn rows_of(&self, output: &str) -> Vec<usize> {
        if let Some((codes, values)) = self.codes.get("output") {
            let Some(want) = values.iter().position(|v| v == output) else {
                return Vec::new();
            };
            return (0..codes.len())
                .filter(|&i| codes[i] as usize == want)
                .collect();
        }
        self.strings
            .get("output")
            .map(|o| {
                o.iter()
                    .enumerate()
                    .filter(|(_, n)| *n == output)
                    .map(|(i, _)| i)
                    .collect()
            })
            .unwrap_or_default()
    }

    /// The `output` names in order of first appearance.
    pub fn output_names(&self) -> Vec<String> {
        let mut out: Vec<String> = Vec::new();
        let mut add = |o: &String| {
            if out.last() != Some(o) && !out.contains(o) {
                out.push(o.clone());
            }
        };
        match self.codes.get("output") {
            Some((codes, values)) => codes.iter().for_each(|&c| add(&values[c as usize])),
            None => self
                .strings
                .get("output")
                .into_iter()
                .flatten()
                .for_each(add),
        }
        out
    }
}

/// Reads a whole (small) Parquet file.
pub fn read(path: &std::path::Path) -> Result<ReadTable> {
    read_with(path, None, false)
}

/// Reads only `columns` of a Parquet file, dictionary columns as codes: what
/// a large file's figures need (an EPSD of millions of rows), without a
/// string per row.
pub fn read_compact(path: &std::path::Path, columns: &[&str]) -> Result<ReadTable> {
    read_with(path, Some(columns), true)
}

fn read_with(path: &std::path::Path, columns: Option<&[&str]>, compact: bool) -> Result<ReadTable> {
    use arrow::array::{Array, AsArray};
    use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
    let bad = |e: String| Error::Corrupt {
        path: path.to_path_buf(),
        message: e,
    };
    let file = std::fs::File::open(path)
        .map_err(|e| Error::io(format!("reading {}", path.display()), e))?;
    let mut builder =
        ParquetRecordBatchReaderBuilder::try_new(file).map_err(|e| bad(e.to_string()))?;
    if let Some(cols) = columns {
        let mask = parquet::arrow::ProjectionMask::columns(
            builder.metadata().file_metadata().schema_descr(),
            cols.iter().copied(),
        );
        builder = builder.with_projection(mask);
    }
    let mut out = ReadTable::default();
    if let Some(kv) = builder.metadata().file_metadata().key_value_metadata() {
        for k in kv {
            out.metadata
                .insert(k.key.clone(), k.value.clone().unwrap_or_default());
        }
    }
    for batch in builder.build().map_err(|e| bad(e.to_string()))? {
        let batch = batch.map_err(|e| bad(e.to_string()))?;
        for (field, col) in batch.schema().fields().iter().zip(batch.columns()) {
            let name = field.name().clone();
            match col.data_type() {
                DataType::Float64 => out.floats.entry(name).or_default().extend_from_slice(
                    col.as_primitive::<arrow::datatypes::Float64Type>().values(),
                ),
                DataType::Dictionary(_, _) if compact => {
                    let d = col.as_dictionary::<Int32Type>();
                    let values = d.values().as_string::<i32>();
                    let (codes, all) = out.codes.entry(name).or_default();
                    // Each batch has its own dictionary: map it onto the table's.
                    let map: Vec<u32> = (0..values.len())
                        .map(|k| {
                            let v = values.value(k);
                            match all.iter().position(|a| a == v) {
                                Some(i) => i as u32,
                                None => {
                                    all.push(v.to_string());
                                    all.len() as u32 - 1
                                }
                            }
                        })
                        .collect();
                    codes.extend(d.keys().values().iter().map(|&k| map[k as usize]));
                }
                DataType::Dictionary(_, _) => {
                    let d = col.as_dictionary::<Int32Type>();
                    let values = d.values().as_string::<i32>();
                    out.strings.entry(name).or_default().extend(
                        d.keys()
                            .values()
                            .iter()
                            .map(|&k| values.value(k as usize).to_string()),
                    );
                }
                DataType::Utf8 => {
                    let s = col.as_string::<i32>();
                    out.strings
                        .entry(name)
                        .or_default()
                        .extend((0..s.len()).map(|i| s.value(i).to_string()));
                }
                _ => {}
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(rows: usize) -> Table {
        let names = vec!["body_acc".to_string(), "mid1_disp".to_string()];
        Table {
            columns: vec![
                (
                    "output".into(),
                    Column::Dictionary {
                        keys: (0..rows).map(|i| (i % 7 == 0) as i32).collect(),
                        values: names,
                    },
                ),
                ("case".into(), Column::repeated_string("base", rows)),
                (
                    "t".into(),
                    Column::Float64((0..rows).map(|i| (i / 10) as f64 * 1e-3).collect()),
                ),
                (
                    "epsd".into(),
                    Column::Float64((0..rows).map(|i| (i as f64 * 0.37).sin() * 1e-9).collect()),
                ),
                (
                    "flag".into(),
                    Column::Boolean((0..rows).map(|i| i % 3 == 0).collect()),
                ),
            ],
            metadata: vec![("units".into(), "{\"t\":\"s\"}".into())],
        }
    }

    /// What `ArrowWriter::write` of the whole table gives.
    fn reference(t: Table, max_rows: Option<usize>) -> Vec<u8> {
        let (schema, arrays, props) = t.into_arrow(max_rows).expect("valid table");
        let batch = RecordBatch::try_new(schema.clone(), arrays).expect("valid batch");
        let mut buf = Vec::new();
        let mut w = ArrowWriter::try_new(&mut buf, schema, Some(props)).expect("writer");
        w.write(&batch).expect("written");
        w.close().expect("closed");
        buf
    }

    /// The columns encoded in parallel give ArrowWriter's bytes, with one
    /// row group, several (the last one short), and none.
    #[test]
    fn parallel_columns_write_arrow_writers_bytes() {
        for (rows, max_rows) in [(5000, None), (25_000, Some(10_000)), (0, None)] {
            let ours = table(rows).encode_grouped(max_rows).expect("encoded");
            assert_eq!(ours, reference(table(rows), max_rows), "{rows} rows");
        }
        let dir = std::env::temp_dir().join(format!("vbi-parquet-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        let path = dir.join("t.parquet");
        std::fs::write(
            &path,
            table(25_000).encode_grouped(Some(10_000)).expect("ok"),
        )
        .expect("written");
        let back = read(&path).expect("readable");
        assert_eq!(back.floats["t"].len(), 25_000);
        assert_eq!(back.strings["output"][7], "mid1_disp");
        assert_eq!(back.metadata["units"], "{\"t\":\"s\"}");
        // The compact read: the same rows per output, no string per row.
        let compact = read_compact(&path, &["output", "t"]).expect("readable");
        assert!(compact.strings.is_empty() && !compact.floats.contains_key("epsd"));
        assert_eq!(compact.output_names(), back.output_names());
        for o in ["body_acc", "mid1_disp"] {
            assert_eq!(compact.rows_of(o), back.rows_of(o), "{o}");
        }
        std::fs::remove_dir_all(&dir).ok();
    }

    /// Units reach Arrow readers as schema metadata and per field.
    #[test]
    fn units_are_schema_and_field_metadata() {
        use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
        let mut t = table(100);
        t.metadata = vec![(
            "units".into(),
            r#"{"body_acc":"m/s^2","mid1_disp":"m"}"#.into(),
        )];
        t.columns
            .push(("mean".into(), Column::Float64(vec![0.0; 100])));
        let path = std::env::temp_dir().join(format!("vbi-units-{}.parquet", std::process::id()));
        std::fs::write(&path, t.to_parquet().expect("encoded")).expect("written");
        let file = std::fs::File::open(&path).expect("opened");
        let b = ParquetRecordBatchReaderBuilder::try_new(file).expect("readable");
        std::fs::remove_file(&path).ok();
        let schema = b.schema();
        assert_eq!(
            schema.metadata()["units"],
            r#"{"body_acc":"m/s^2","mid1_disp":"m"}"#
        );
        let unit = |c: &str| {
            schema
                .field_with_name(c)
                .unwrap()
                .metadata()
                .get("unit")
                .cloned()
        };
        assert_eq!(unit("t").as_deref(), Some("s"));
        assert_eq!(unit("mean").as_deref(), Some("per output"));
        assert_eq!(unit("output"), None);
    }

    #[test]
    fn a_common_unit_is_the_value_columns_unit() {
        let one: std::collections::BTreeMap<String, String> =
            [("a".to_string(), "m/s^2".to_string())].into();
        assert_eq!(column_unit("sd", &one).as_deref(), Some("m/s^2"));
        assert_eq!(column_unit("epsd", &one).as_deref(), Some("(m/s^2)^2/Hz"));
        assert_eq!(column_unit("sd_rate", &one).as_deref(), Some("m/s^2/s"));
        let m: std::collections::BTreeMap<String, String> =
            [("a".to_string(), "m".to_string())].into();
        assert_eq!(column_unit("epsd", &m).as_deref(), Some("(m)^2/Hz"));
        assert_eq!(column_unit("f_hz", &m).as_deref(), Some("Hz"));
    }
}
