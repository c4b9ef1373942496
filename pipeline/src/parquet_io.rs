//! Parquet I/O: a small column-table type, one pinned `WriterProperties`, a writer and a reader.
//!
//! Every artifact the pipeline writes goes through [`write_table`], so the bytes of a file
//! depend only on its data: `created_by` is fixed, every writer setting is set explicitly, the
//! key-value metadata is sorted (a `BTreeMap`), row groups have a fixed row count. Column names
//! carry SI units (`time_s`, `top_force_x_n`, `radius_m`, …); dimensionless columns carry none.
//! [`Table::values_digest`] hashes the decoded values, so that a parquet crate upgrade shows up
//! as "same data, different bytes" rather than as a physics change.
//!
//! Column types map to Parquet as: `F64` → DOUBLE, `I64` → INT64, `U64` → INT64 with
//! INTEGER(64, unsigned), `U32` → INT32 with INTEGER(32, unsigned), `U8` → INT32 with
//! INTEGER(8, unsigned), `Bool` → BOOLEAN, `Utf8` → BYTE_ARRAY with STRING. Float columns are
//! OPTIONAL: in memory a missing float ("no data": an empty profile bin, a standard error from
//! too few blocks, a skipped fit) is NaN, and in the file it is a Parquet null, so that pandas,
//! polars and DuckDB users see a null, never a NaN they could take for a blow-up (the engine
//! stops on any non-finite state, so no NaN in a result means anything else). Every other
//! column is REQUIRED.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::Write;
use std::path::Path;
use std::sync::Arc;

use parquet::basic::{Compression, LogicalType, Repetition, Type as PhysicalType};
use parquet::column::reader::ColumnReader;
use parquet::data_type::{BoolType, ByteArray, ByteArrayType, DoubleType, Int32Type, Int64Type};
use parquet::file::metadata::KeyValue;
use parquet::file::properties::{EnabledStatistics, WriterProperties, WriterVersion};
use parquet::file::reader::{FileReader, SerializedFileReader};
use parquet::file::writer::SerializedFileWriter;
use parquet::schema::types::Type;

use crate::error::{Error, Result};

/// `created_by` written into every file (never the parquet crate's version string).
pub const CREATED_BY: &str = "granrheo parquet_io v1";

/// Rows per row group (fixed, so the file layout depends on the row count only).
pub const ROW_GROUP_ROWS: usize = 65_536;

/// Values of one column.
#[derive(Clone, Debug, PartialEq)]
pub enum ColumnValues {
    /// 64-bit floats (DOUBLE).
    F64(Vec<f64>),
    /// Signed 64-bit integers (INT64).
    I64(Vec<i64>),
    /// Unsigned 64-bit integers (INT64, unsigned annotation).
    U64(Vec<u64>),
    /// Unsigned 32-bit integers (INT32, unsigned annotation), e.g. particle tags.
    U32(Vec<u32>),
    /// Small unsigned codes (INT32, 8-bit unsigned annotation), e.g. sphere kind.
    U8(Vec<u8>),
    /// Booleans.
    Bool(Vec<bool>),
    /// UTF-8 strings.
    Utf8(Vec<String>),
}

impl ColumnValues {
    /// Number of values.
    pub fn len(&self) -> usize {
        match self {
            ColumnValues::F64(v) => v.len(),
            ColumnValues::I64(v) => v.len(),
            ColumnValues::U64(v) => v.len(),
            ColumnValues::U32(v) => v.len(),
            ColumnValues::U8(v) => v.len(),
            ColumnValues::Bool(v) => v.len(),
            ColumnValues::Utf8(v) => v.len(),
        }
    }

    /// True when the column has no values.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    fn type_name(&self) -> &'static str {
        match self {
            ColumnValues::F64(_) => "f64",
            ColumnValues::I64(_) => "i64",
            ColumnValues::U64(_) => "u64",
            ColumnValues::U32(_) => "u32",
            ColumnValues::U8(_) => "u8",
            ColumnValues::Bool(_) => "bool",
            ColumnValues::Utf8(_) => "utf8",
        }
    }

    fn empty_like(&self) -> ColumnValues {
        match self {
            ColumnValues::F64(_) => ColumnValues::F64(Vec::new()),
            ColumnValues::I64(_) => ColumnValues::I64(Vec::new()),
            ColumnValues::U64(_) => ColumnValues::U64(Vec::new()),
            ColumnValues::U32(_) => ColumnValues::U32(Vec::new()),
            ColumnValues::U8(_) => ColumnValues::U8(Vec::new()),
            ColumnValues::Bool(_) => ColumnValues::Bool(Vec::new()),
            ColumnValues::Utf8(_) => ColumnValues::Utf8(Vec::new()),
        }
    }
}

/// One named column.
#[derive(Clone, Debug, PartialEq)]
pub struct Column {
    /// Column name, `[a-z0-9_]+`, with an SI unit suffix where the quantity has a dimension.
    pub name: String,
    /// The values.
    pub values: ColumnValues,
}

/// A table: equally long named columns plus sorted key-value metadata.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Table {
    /// Columns in file order.
    pub columns: Vec<Column>,
    /// Key-value metadata (sorted by key; values are plain text, floats in shortest
    /// round-trip form).
    pub metadata: BTreeMap<String, String>,
}

impl Table {
    /// An empty table.
    pub fn new() -> Self {
        Self::default()
    }

    /// Appends a column. Panics (a programming error) if its name is not `[a-z0-9_]+`, is a
    /// duplicate, or its length differs from the columns already present.
    pub fn push(&mut self, name: &str, values: ColumnValues) {
        assert!(
            !name.is_empty()
                && name
                    .bytes()
                    .all(|b| b.is_ascii_lowercase() || b.is_ascii_digit() || b == b'_'),
            "column name {name:?} must be [a-z0-9_]+"
        );
        assert!(self.column(name).is_none(), "duplicate column {name}");
        if let Some(first) = self.columns.first() {
            assert_eq!(
                first.values.len(),
                values.len(),
                "column {name} has a different length than {}",
                first.name
            );
        }
        self.columns.push(Column {
            name: name.to_string(),
            values,
        });
    }

    /// Builder-style [`Table::push`].
    pub fn with(mut self, name: &str, values: ColumnValues) -> Self {
        self.push(name, values);
        self
    }

    /// Sets a metadata entry.
    pub fn set_meta(&mut self, key: &str, value: impl ToString) {
        self.metadata.insert(key.to_string(), value.to_string());
    }

    /// Number of rows (0 for a table without columns).
    pub fn n_rows(&self) -> usize {
        self.columns.first().map_or(0, |c| c.values.len())
    }

    /// The column with this name.
    pub fn column(&self, name: &str) -> Option<&ColumnValues> {
        self.columns
            .iter()
            .find(|c| c.name == name)
            .map(|c| &c.values)
    }

    /// Column names in file order.
    pub fn names(&self) -> Vec<&str> {
        self.columns.iter().map(|c| c.name.as_str()).collect()
    }

    fn typed_error(&self, name: &str, want: &str) -> Error {
        let found = match self.column(name) {
            None => "missing".to_string(),
            Some(v) => format!("of type {}", v.type_name()),
        };
        Error::Parquet {
            path: "<table>".into(),
            message: format!("column `{name}` ({want}) is {found}"),
        }
    }

    /// A float column.
    pub fn f64s(&self, name: &str) -> Result<&[f64]> {
        match self.column(name) {
            Some(ColumnValues::F64(v)) => Ok(v),
            _ => Err(self.typed_error(name, "f64")),
        }
    }

    /// An unsigned 64-bit column.
    pub fn u64s(&self, name: &str) -> Result<&[u64]> {
        match self.column(name) {
            Some(ColumnValues::U64(v)) => Ok(v),
            _ => Err(self.typed_error(name, "u64")),
        }
    }

    /// An unsigned 32-bit column.
    pub fn u32s(&self, name: &str) -> Result<&[u32]> {
        match self.column(name) {
            Some(ColumnValues::U32(v)) => Ok(v),
            _ => Err(self.typed_error(name, "u32")),
        }
    }

    /// An 8-bit code column.
    pub fn u8s(&self, name: &str) -> Result<&[u8]> {
        match self.column(name) {
            Some(ColumnValues::U8(v)) => Ok(v),
            _ => Err(self.typed_error(name, "u8")),
        }
    }

    /// A boolean column.
    pub fn bools(&self, name: &str) -> Result<&[bool]> {
        match self.column(name) {
            Some(ColumnValues::Bool(v)) => Ok(v),
            _ => Err(self.typed_error(name, "bool")),
        }
    }

    /// A string column.
    pub fn strings(&self, name: &str) -> Result<&[String]> {
        match self.column(name) {
            Some(ColumnValues::Utf8(v)) => Ok(v),
            _ => Err(self.typed_error(name, "utf8")),
        }
    }

    /// A metadata entry.
    pub fn meta(&self, key: &str) -> Result<&str> {
        self.metadata
            .get(key)
            .map(String::as_str)
            .ok_or_else(|| Error::Parquet {
                path: "<table>".into(),
                message: format!("metadata key `{key}` is missing"),
            })
    }

    /// A metadata entry parsed as a float (shortest round-trip text, so exact).
    pub fn meta_f64(&self, key: &str) -> Result<f64> {
        let text = self.meta(key)?;
        text.parse::<f64>().map_err(|e| Error::Parquet {
            path: "<table>".into(),
            message: format!("metadata key `{key}` = {text:?} is not a float: {e}"),
        })
    }

    /// A metadata entry parsed as an unsigned integer.
    pub fn meta_u64(&self, key: &str) -> Result<u64> {
        let text = self.meta(key)?;
        text.parse::<u64>().map_err(|e| Error::Parquet {
            path: "<table>".into(),
            message: format!("metadata key `{key}` = {text:?} is not an unsigned integer: {e}"),
        })
    }

    /// blake3 over the decoded values (names, types, values as little-endian bytes, and
    /// metadata), independent of the Parquet encoding.
    pub fn values_digest(&self) -> String {
        let mut h = blake3::Hasher::new_derive_key("granrheo parquet_io values digest v1");
        h.update(&(self.columns.len() as u64).to_le_bytes());
        for c in &self.columns {
            h.update(&(c.name.len() as u64).to_le_bytes());
            h.update(c.name.as_bytes());
            h.update(c.values.type_name().as_bytes());
            h.update(&(c.values.len() as u64).to_le_bytes());
            match &c.values {
                ColumnValues::F64(v) => v.iter().for_each(|x| {
                    h.update(&x.to_bits().to_le_bytes());
                }),
                ColumnValues::I64(v) => v.iter().for_each(|x| {
                    h.update(&x.to_le_bytes());
                }),
                ColumnValues::U64(v) => v.iter().for_each(|x| {
                    h.update(&x.to_le_bytes());
                }),
                ColumnValues::U32(v) => v.iter().for_each(|x| {
                    h.update(&x.to_le_bytes());
                }),
                ColumnValues::U8(v) => {
                    h.update(v);
                }
                ColumnValues::Bool(v) => v.iter().for_each(|x| {
                    h.update(&[*x as u8]);
                }),
                ColumnValues::Utf8(v) => v.iter().for_each(|s| {
                    h.update(&(s.len() as u64).to_le_bytes());
                    h.update(s.as_bytes());
                }),
            }
        }
        for (k, v) in &self.metadata {
            h.update(&(k.len() as u64).to_le_bytes());
            h.update(k.as_bytes());
            h.update(&(v.len() as u64).to_le_bytes());
            h.update(v.as_bytes());
        }
        h.finalize().to_hex().to_string()
    }
}

/// The one `WriterProperties` of the project: every setting that could change bytes is set
/// here explicitly.
pub fn writer_properties(metadata: &BTreeMap<String, String>) -> WriterProperties {
    let kv: Vec<KeyValue> = metadata
        .iter()
        .map(|(k, v)| KeyValue::new(k.clone(), v.clone()))
        .collect();
    WriterProperties::builder()
        .set_writer_version(WriterVersion::PARQUET_1_0)
        .set_created_by(CREATED_BY.to_string())
        .set_compression(Compression::SNAPPY)
        .set_dictionary_enabled(true)
        .set_dictionary_page_size_limit(1024 * 1024)
        .set_data_page_size_limit(1024 * 1024)
        .set_data_page_row_count_limit(20_000)
        .set_write_batch_size(1024)
        .set_max_row_group_row_count(Some(ROW_GROUP_ROWS))
        .set_statistics_enabled(EnabledStatistics::Chunk)
        .set_write_page_header_statistics(false)
        .set_bloom_filter_enabled(false)
        .set_offset_index_disabled(false)
        .set_column_index_truncate_length(Some(64))
        .set_statistics_truncate_length(Some(64))
        .set_key_value_metadata(if kv.is_empty() { None } else { Some(kv) })
        .build()
}

fn schema_of(table: &Table) -> std::result::Result<Type, parquet::errors::ParquetError> {
    let mut fields = Vec::with_capacity(table.columns.len());
    for c in &table.columns {
        let (physical, logical) = match &c.values {
            ColumnValues::F64(_) => (PhysicalType::DOUBLE, None),
            ColumnValues::I64(_) => (PhysicalType::INT64, None),
            ColumnValues::U64(_) => (PhysicalType::INT64, Some(LogicalType::integer(64, false))),
            ColumnValues::U32(_) => (PhysicalType::INT32, Some(LogicalType::integer(32, false))),
            ColumnValues::U8(_) => (PhysicalType::INT32, Some(LogicalType::integer(8, false))),
            ColumnValues::Bool(_) => (PhysicalType::BOOLEAN, None),
            ColumnValues::Utf8(_) => (PhysicalType::BYTE_ARRAY, Some(LogicalType::String)),
        };
        let repetition = if matches!(c.values, ColumnValues::F64(_)) {
            Repetition::OPTIONAL
        } else {
            Repetition::REQUIRED
        };
        let field = Type::primitive_type_builder(&c.name, physical)
            .with_repetition(repetition)
            .with_logical_type(logical)
            .build()?;
        fields.push(Arc::new(field));
    }
    Type::group_type_builder("granrheo")
        .with_fields(fields)
        .build()
}

/// Encodes a table as Parquet bytes (deterministic: the same table gives the same bytes).
pub fn table_bytes(table: &Table) -> std::result::Result<Vec<u8>, parquet::errors::ParquetError> {
    let schema = Arc::new(schema_of(table)?);
    let props = Arc::new(writer_properties(&table.metadata));
    let mut out = Vec::new();
    {
        let mut writer = SerializedFileWriter::new(&mut out, schema, props)?;
        let n = table.n_rows();
        let mut start = 0;
        // An empty table still gets one (empty) row group so readers see the schema.
        loop {
            let end = (start + ROW_GROUP_ROWS).min(n);
            let mut rg = writer.next_row_group()?;
            for c in &table.columns {
                let mut col = rg.next_column()?.expect("schema has this column");
                match &c.values {
                    ColumnValues::F64(v) => {
                        let chunk = &v[start..end];
                        let levels: Vec<i16> =
                            chunk.iter().map(|x| i16::from(!x.is_nan())).collect();
                        let present: Vec<f64> =
                            chunk.iter().copied().filter(|x| !x.is_nan()).collect();
                        col.typed::<DoubleType>()
                            .write_batch(&present, Some(&levels), None)?;
                    }
                    ColumnValues::I64(v) => {
                        col.typed::<Int64Type>()
                            .write_batch(&v[start..end], None, None)?;
                    }
                    ColumnValues::U64(v) => {
                        let raw: Vec<i64> = v[start..end].iter().map(|&x| x as i64).collect();
                        col.typed::<Int64Type>().write_batch(&raw, None, None)?;
                    }
                    ColumnValues::U32(v) => {
                        let raw: Vec<i32> = v[start..end].iter().map(|&x| x as i32).collect();
                        col.typed::<Int32Type>().write_batch(&raw, None, None)?;
                    }
                    ColumnValues::U8(v) => {
                        let raw: Vec<i32> = v[start..end].iter().map(|&x| i32::from(x)).collect();
                        col.typed::<Int32Type>().write_batch(&raw, None, None)?;
                    }
                    ColumnValues::Bool(v) => {
                        col.typed::<BoolType>()
                            .write_batch(&v[start..end], None, None)?;
                    }
                    ColumnValues::Utf8(v) => {
                        let raw: Vec<ByteArray> = v[start..end]
                            .iter()
                            .map(|s| ByteArray::from(s.as_bytes().to_vec()))
                            .collect();
                        col.typed::<ByteArrayType>().write_batch(&raw, None, None)?;
                    }
                }
                col.close()?;
            }
            rg.close()?;
            start = end;
            if start >= n {
                break;
            }
        }
        writer.close()?;
    }
    Ok(out)
}

/// Writes a table to `path` (plain write + fsync; atomicity comes from the cache's temporary
/// directory and rename).
pub fn write_table(path: &Path, table: &Table) -> Result<()> {
    let bytes = table_bytes(table).map_err(|e| Error::parquet(path, e))?;
    let mut f = File::create(path).map_err(|e| Error::io(path, "create", e))?;
    f.write_all(&bytes)
        .map_err(|e| Error::io(path, "write", e))?;
    f.sync_all().map_err(|e| Error::io(path, "fsync", e))?;
    Ok(())
}

/// Reads a table written by [`write_table`] (or any flat file of REQUIRED columns of the
/// supported types).
pub fn read_table(path: &Path) -> Result<Table> {
    let file = File::open(path).map_err(|e| Error::io(path, "open", e))?;
    read_table_from(file).map_err(|e| Error::parquet(path, e))
}

fn read_table_from(file: File) -> std::result::Result<Table, String> {
    let reader = SerializedFileReader::new(file).map_err(|e| e.to_string())?;
    let meta = reader.metadata();
    let file_meta = meta.file_metadata();
    let mut table = Table::new();
    if let Some(kv) = file_meta.key_value_metadata() {
        for entry in kv {
            table
                .metadata
                .insert(entry.key.clone(), entry.value.clone().unwrap_or_default());
        }
    }
    let schema = file_meta.schema_descr();
    let mut columns: Vec<Column> = Vec::with_capacity(schema.num_columns());
    for i in 0..schema.num_columns() {
        let desc = schema.column(i);
        let nullable_float =
            desc.physical_type() == PhysicalType::DOUBLE && desc.max_def_level() == 1;
        if (desc.max_def_level() != 0 && !nullable_float) || desc.max_rep_level() != 0 {
            return Err(format!(
                "column `{}` is not a flat column (REQUIRED, or OPTIONAL for floats)",
                desc.name()
            ));
        }
        let unsigned_bits = match desc.logical_type_ref() {
            Some(LogicalType::Integer(t)) if !t.is_signed => Some(t.bit_width),
            _ => None,
        };
        let values = match (desc.physical_type(), unsigned_bits) {
            (PhysicalType::DOUBLE, _) => ColumnValues::F64(Vec::new()),
            (PhysicalType::INT64, Some(64)) => ColumnValues::U64(Vec::new()),
            (PhysicalType::INT64, _) => ColumnValues::I64(Vec::new()),
            (PhysicalType::INT32, Some(32)) => ColumnValues::U32(Vec::new()),
            (PhysicalType::INT32, Some(8)) => ColumnValues::U8(Vec::new()),
            (PhysicalType::BOOLEAN, _) => ColumnValues::Bool(Vec::new()),
            (PhysicalType::BYTE_ARRAY, _) => ColumnValues::Utf8(Vec::new()),
            (t, _) => {
                return Err(format!(
                    "column `{}` has unsupported type {t:?}",
                    desc.name()
                ))
            }
        };
        columns.push(Column {
            name: desc.name().to_string(),
            values,
        });
    }
    for rg_index in 0..reader.num_row_groups() {
        let rg = reader.get_row_group(rg_index).map_err(|e| e.to_string())?;
        let n_rows = rg.metadata().num_rows() as usize;
        for (i, column) in columns.iter_mut().enumerate() {
            let reader = rg.get_column_reader(i).map_err(|e| e.to_string())?;
            let chunk = read_chunk(reader, &column.values, n_rows)
                .map_err(|e| format!("column `{}`: {e}", column.name))?;
            append(&mut column.values, chunk);
        }
    }
    table.columns = columns;
    Ok(table)
}

/// Reads `n_rows` of a DOUBLE column, REQUIRED or OPTIONAL; a null becomes NaN.
fn all_nullable_f64(
    mut r: parquet::column::reader::ColumnReaderImpl<DoubleType>,
    n_rows: usize,
) -> std::result::Result<Vec<f64>, String> {
    let mut values = Vec::with_capacity(n_rows);
    let mut levels = Vec::with_capacity(n_rows);
    let mut rows = 0;
    while rows < n_rows {
        let (records, _, _) = r
            .read_records(n_rows - rows, Some(&mut levels), None, &mut values)
            .map_err(|e| e.to_string())?;
        if records == 0 {
            return Err(format!("ended after {rows} of {n_rows} rows"));
        }
        rows += records;
    }
    if levels.is_empty() {
        // REQUIRED column: no levels, every value present.
        return Ok(values);
    }
    let mut present = values.into_iter();
    levels
        .iter()
        .map(|&l| {
            if l == 0 {
                Ok(f64::NAN)
            } else {
                present
                    .next()
                    .ok_or_else(|| "fewer values than levels".to_string())
            }
        })
        .collect()
}

fn read_chunk(
    reader: ColumnReader,
    like: &ColumnValues,
    n_rows: usize,
) -> std::result::Result<ColumnValues, String> {
    fn all<T: parquet::data_type::DataType>(
        mut r: parquet::column::reader::ColumnReaderImpl<T>,
        n_rows: usize,
    ) -> std::result::Result<Vec<T::T>, String> {
        let mut values = Vec::with_capacity(n_rows);
        while values.len() < n_rows {
            let (records, _, _) = r
                .read_records(n_rows - values.len(), None, None, &mut values)
                .map_err(|e| e.to_string())?;
            if records == 0 {
                return Err(format!("ended after {} of {n_rows} rows", values.len()));
            }
        }
        Ok(values)
    }
    let out = match (reader, like.empty_like()) {
        (ColumnReader::DoubleColumnReader(r), ColumnValues::F64(_)) => {
            ColumnValues::F64(all_nullable_f64(r, n_rows)?)
        }
        (ColumnReader::Int64ColumnReader(r), ColumnValues::I64(_)) => {
            ColumnValues::I64(all(r, n_rows)?)
        }
        (ColumnReader::Int64ColumnReader(r), ColumnValues::U64(_)) => {
            ColumnValues::U64(all(r, n_rows)?.into_iter().map(|x| x as u64).collect())
        }
        (ColumnReader::Int32ColumnReader(r), ColumnValues::U32(_)) => {
            ColumnValues::U32(all(r, n_rows)?.into_iter().map(|x| x as u32).collect())
        }
        (ColumnReader::Int32ColumnReader(r), ColumnValues::U8(_)) => {
            let raw = all(r, n_rows)?;
            let mut v = Vec::with_capacity(raw.len());
            for x in raw {
                v.push(u8::try_from(x).map_err(|_| format!("value {x} out of u8 range"))?);
            }
            ColumnValues::U8(v)
        }
        (ColumnReader::BoolColumnReader(r), ColumnValues::Bool(_)) => {
            ColumnValues::Bool(all(r, n_rows)?)
        }
        (ColumnReader::ByteArrayColumnReader(r), ColumnValues::Utf8(_)) => {
            let raw = all(r, n_rows)?;
            let mut v = Vec::with_capacity(raw.len());
            for b in raw {
                v.push(
                    String::from_utf8(b.data().to_vec())
                        .map_err(|_| "invalid UTF-8".to_string())?,
                );
            }
            ColumnValues::Utf8(v)
        }
        _ => return Err("physical type does not match the schema".to_string()),
    };
    Ok(out)
}

fn append(dst: &mut ColumnValues, src: ColumnValues) {
    match (dst, src) {
        (ColumnValues::F64(d), ColumnValues::F64(s)) => d.extend(s),
        (ColumnValues::I64(d), ColumnValues::I64(s)) => d.extend(s),
        (ColumnValues::U64(d), ColumnValues::U64(s)) => d.extend(s),
        (ColumnValues::U32(d), ColumnValues::U32(s)) => d.extend(s),
        (ColumnValues::U8(d), ColumnValues::U8(s)) => d.extend(s),
        (ColumnValues::Bool(d), ColumnValues::Bool(s)) => d.extend(s),
        (ColumnValues::Utf8(d), ColumnValues::Utf8(s)) => d.extend(s),
        _ => unreachable!("read_chunk returns the column's own type"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample_table(n: usize) -> Table {
        let mut t = Table::new();
        t.push(
            "time_s",
            ColumnValues::F64((0..n).map(|i| i as f64 * 1e-4).collect()),
        );
        t.push(
            "step",
            ColumnValues::U64((0..n as u64).map(|i| i * 10).collect()),
        );
        t.push("tag", ColumnValues::U32((0..n as u32).collect()));
        t.push(
            "kind",
            ColumnValues::U8((0..n).map(|i| (i % 3) as u8).collect()),
        );
        t.push(
            "offset",
            ColumnValues::I64((0..n as i64).map(|i| -i).collect()),
        );
        t.push(
            "trusted",
            ColumnValues::Bool((0..n).map(|i| i % 2 == 0).collect()),
        );
        t.push(
            "case_id",
            ColumnValues::Utf8((0..n).map(|i| format!("case-{}", i % 4)).collect()),
        );
        t.set_meta("lx_m", 0.0583);
        t.set_meta("a_first", "x");
        t
    }

    #[test]
    fn round_trip_preserves_every_value_and_metadata() {
        let dir = std::env::temp_dir().join(format!("granrheo-pq-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for n in [0, 1, 5, ROW_GROUP_ROWS + 3] {
            let t = sample_table(n);
            let path = dir.join(format!("t{n}.parquet"));
            write_table(&path, &t).unwrap();
            let back = read_table(&path).unwrap();
            assert_eq!(back, t, "n = {n}");
            assert_eq!(back.values_digest(), t.values_digest());
            assert_eq!(back.meta_f64("lx_m").unwrap(), 0.0583);
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn identical_tables_give_identical_bytes() {
        let a = table_bytes(&sample_table(1000)).unwrap();
        let b = table_bytes(&sample_table(1000)).unwrap();
        assert_eq!(a, b);
        let mut other = sample_table(1000);
        if let ColumnValues::F64(v) = &mut other.columns[0].values {
            v[500] += 1e-12;
        }
        assert_ne!(table_bytes(&other).unwrap(), a);
        // created_by is pinned, never the crate version.
        let text = String::from_utf8_lossy(&a);
        assert!(text.contains(CREATED_BY));
        assert!(!text.contains("parquet-rs"));
    }

    #[test]
    fn a_missing_float_is_a_parquet_null_and_reads_back_as_nan() {
        let n = ROW_GROUP_ROWS + 7;
        let values: Vec<f64> = (0..n)
            .map(|i| if i % 3 == 0 { f64::NAN } else { i as f64 })
            .collect();
        let t = Table::new().with("x_m", ColumnValues::F64(values.clone()));
        let dir = std::env::temp_dir().join(format!("granrheo-pq-null-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("t.parquet");
        write_table(&path, &t).unwrap();
        let reader = SerializedFileReader::new(File::open(&path).unwrap()).unwrap();
        let meta = reader.metadata();
        let column = meta.file_metadata().schema_descr().column(0);
        assert_eq!(column.max_def_level(), 1, "float columns are OPTIONAL");
        // The nulls are in the file: fewer stored values than rows in every row group.
        let mut stored = 0usize;
        for rg in 0..reader.num_row_groups() {
            let r = reader.get_row_group(rg).unwrap();
            let values = match r.get_column_reader(0).unwrap() {
                ColumnReader::DoubleColumnReader(mut c) => {
                    let (mut v, mut levels) = (Vec::new(), Vec::new());
                    let rows = r.metadata().num_rows() as usize;
                    c.read_records(rows, Some(&mut levels), None, &mut v)
                        .unwrap();
                    v
                }
                _ => unreachable!(),
            };
            assert!(values.iter().all(|x| !x.is_nan()));
            stored += values.len();
        }
        assert_eq!(stored, values.iter().filter(|x| !x.is_nan()).count());
        let back = read_table(&path).unwrap();
        let got = back.f64s("x_m").unwrap();
        for (a, b) in got.iter().zip(&values) {
            assert!(a == b || (a.is_nan() && b.is_nan()));
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
