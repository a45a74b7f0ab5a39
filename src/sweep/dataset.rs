//! The Parquet form of a sweep's rows (`--format parquet`): a dataset folder `cases/` of part
//! files, one per batch, `part-<first id>-<end id>.parquet` (13-digit ids, so the names sort
//! in id order), each written under a hidden temporary name ([`temp_name`]) and renamed when
//! complete by the command line. Columns: the names and order of cases.csv (or the outputs
//! `--columns` keeps), typed — `case_id` INT64 (delta-encoded), `train`, `track` and `status`
//! dictionary-encoded UTF-8 strings, `speed_kmh` and the variables DOUBLE, the outputs
//! optional DOUBLE (null where cases.csv has an empty field: a case whose scenario could not be
//! prepared or whose evaluation panicked; NaN and ±inf stay as they are). Floats use the
//! BYTE_STREAM_SPLIT encoding; every column is zstd (level 1) compressed; one row group per
//! part, chunk statistics. The footer's key-value metadata: `rideopt.tool`, `rideopt.format`,
//! `rideopt.plan_name`, `rideopt.plan_hash`, `rideopt.cases` (`first..end`), `rideopt.units`
//! (column → SI unit) and `rideopt.notes` (the manifest's column notes).
//!
//! The column chunks of a part are encoded in parallel on the sweep's rayon pool
//! ([`PartEncoder::encode`], into memory) and spliced into the file by the writer
//! ([`PartEncoder::write`], any `io::Write`); reading takes any Parquet `ChunkReader`. Nothing
//! here opens a file.

use super::columns::ColumnPart;
use super::layout::{Kind, Layout, FORMAT_VERSION};
use super::outcome::Outcome;
use super::plan::Plan;
use super::rows::{tool_version, BatchPart};
use crate::error::{Error, Result};
use bytes::Bytes;
use parquet::basic::{Compression, Encoding, LogicalType, Repetition, Type as Physical, ZstdLevel};
use parquet::column::reader::{get_typed_column_reader, ColumnReader};
use parquet::column::writer::{
    get_column_writer, get_typed_column_writer_mut, ColumnCloseResult, ColumnWriter, ColumnWriterImpl,
};
use parquet::data_type::{ByteArray, ByteArrayType, DataType, DoubleType, Int64Type};
use parquet::file::metadata::KeyValue;
use parquet::file::properties::{EnabledStatistics, WriterProperties, WriterPropertiesPtr};
use parquet::file::reader::{ChunkReader, FileReader, SerializedFileReader};
use parquet::file::writer::{SerializedFileWriter, SerializedPageWriter, TrackedWrite};
use parquet::schema::types::{ColumnPath, SchemaDescPtr, SchemaDescriptor, Type, TypePtr};
use rayon::prelude::*;
use std::io::Write;
use std::ops::Range;
use std::sync::Arc;

/// The dataset folder inside a results folder.
pub const DATASET_DIR: &str = "cases";

/// Digits of the ids in part names (ids below [`super::plan::MAX_CASES`] = 10^12).
const ID_DIGITS: usize = 13;

/// The name of the part holding the case ids `cases`.
pub fn part_name(cases: &Range<u64>) -> String {
    format!("part-{:0w$}-{:0w$}.parquet", cases.start, cases.end, w = ID_DIGITS)
}

/// The temporary name a part is written under (hidden: readers of `cases/` and of
/// `cases/*.parquet` skip it).
pub fn temp_name(cases: &Range<u64>) -> String {
    format!(".{}.tmp", part_name(cases))
}

/// The case ids of a part file name, `None` for any other name.
pub fn parse_part_name(name: &str) -> Option<Range<u64>> {
    let ids = name.strip_prefix("part-")?.strip_suffix(".parquet")?;
    let (a, b) = ids.split_once('-')?;
    if a.len() != ID_DIGITS || b.len() != ID_DIGITS {
        return None;
    }
    let (a, b) = (a.parse().ok()?, b.parse().ok()?);
    (a < b).then_some(a..b)
}

/// What the listing of a dataset folder says about a shard's range: the complete parts from its
/// start, the temporary files a killed run left.
#[derive(Debug, Clone, PartialEq)]
pub struct Listing {
    /// Complete parts in id order (names and ids), covering `range.start .. done`.
    pub parts: Vec<(String, Range<u64>)>,
    /// Temporary files (deleted on resume).
    pub temporary: Vec<String>,
    /// The first id not covered.
    pub done: u64,
}

/// Sorts the file names of a dataset folder into complete parts and temporary files, and
/// checks that the parts cover a prefix of `range` exactly (no gap, no overlap, nothing
/// outside; a kill leaves only whole parts, so anything else is damage). `source` names the
/// folder in errors.
pub fn scan_listing(names: &[String], range: &Range<u64>, source: &str) -> Result<Listing> {
    let mut parts = Vec::new();
    let mut temporary = Vec::new();
    for n in names {
        if let Some(r) = parse_part_name(n) {
            parts.push((n.clone(), r));
        } else if n.starts_with(".part-") && n.ends_with(".parquet.tmp") {
            temporary.push(n.clone());
        } else {
            return Err(Error::parse(source, 0, format!("'{n}' is not a part of this dataset (remove it)")));
        }
    }
    parts.sort_by_key(|(_, r)| r.start);
    let mut done = range.start;
    for (n, r) in &parts {
        if r.start != done || r.end > range.end {
            let why = if r.start > done && r.end <= range.end {
                format!("cases {done}..{} are missing before {n}", r.start)
            } else {
                format!("{n} overlaps another part or lies outside this folder's cases {}..{}", range.start, range.end)
            };
            return Err(Error::parse(source, 0, format!("{why}; the dataset was changed by hand")));
        }
        done = r.end;
    }
    temporary.sort();
    Ok(Listing { parts, temporary, done })
}

/// One encoded column chunk of a part.
#[derive(Debug, Clone)]
pub struct EncodedColumn {
    bytes: Bytes,
    close: ColumnCloseResult,
}

/// Encodes batches of a plan's rows (in `layout`) into Parquet parts.
#[derive(Debug)]
pub struct PartEncoder {
    layout: Layout,
    root: TypePtr,
    schema: SchemaDescPtr,
    props: WriterPropertiesPtr,
    /// Per scenario: train, track (indices into `trains`, `tracks`), speed.
    scenarios: Vec<(usize, usize, f64)>,
    /// Per train and per track: `CHUNK` copies of its name (runs are written as slices).
    trains: Vec<Vec<ByteArray>>,
    tracks: Vec<Vec<ByteArray>>,
    /// `CHUNK` copies of `ok`.
    ok: Vec<ByteArray>,
}

/// `CHUNK` copies of a string (the longest run a part of [`super::rows::CHUNK`] cases holds).
fn copies(s: &str) -> Vec<ByteArray> {
    vec![ByteArray::from(Bytes::copy_from_slice(s.as_bytes())); super::rows::CHUNK as usize]
}

/// Writes a string column whose row i is `runs[keys[i]][0]`, a run of equal keys at a time
/// (a slice of the prebuilt copies: no string is cloned per row).
fn write_runs(
    w: &mut ColumnWriterImpl<'_, ByteArrayType>,
    keys: impl Iterator<Item = usize>,
    runs: &[Vec<ByteArray>],
) -> parquet::errors::Result<()> {
    let mut keys = keys.peekable();
    while let Some(k) = keys.next() {
        let mut n = 1;
        while n < runs[k].len() && keys.next_if_eq(&k).is_some() {
            n += 1;
        }
        w.write_batch(&runs[k][..n], None, None)?;
    }
    Ok(())
}

/// A field of the schema.
fn field(name: &str, physical: Physical, string: bool, optional: bool) -> Result<TypePtr> {
    let rep = if optional { Repetition::OPTIONAL } else { Repetition::REQUIRED };
    let logical = string.then_some(LogicalType::String);
    Type::primitive_type_builder(name, physical)
        .with_repetition(rep)
        .with_logical_type(logical)
        .build()
        .map(Arc::new)
        .map_err(|e| parquet_error("schema", e))
}

fn parquet_error(what: &str, e: parquet::errors::ParquetError) -> Error {
    Error::Unsupported(format!("Parquet {what}: {e}"))
}

/// The footer key-value pairs every part of `plan`'s dataset in `layout` carries.
fn metadata(plan: &Plan, layout: &Layout) -> Vec<KeyValue> {
    let units: serde_json::Map<String, serde_json::Value> =
        layout.columns().iter().filter(|c| !c.unit.is_empty()).map(|c| (c.name.clone(), c.unit.into())).collect();
    let notes = Layout::units_json(&plan.params());
    [
        ("rideopt.tool", tool_version()),
        ("rideopt.format", FORMAT_VERSION.to_string()),
        ("rideopt.plan_name", plan.file.name.clone()),
        ("rideopt.plan_hash", plan.hash().to_string()),
        ("rideopt.units", serde_json::Value::Object(units).to_string()),
        ("rideopt.notes", notes.to_string()),
    ]
    .into_iter()
    .map(|(k, v)| KeyValue::new(k.to_string(), v))
    .collect()
}

impl PartEncoder {
    /// The encoder of `plan`'s rows in `layout`.
    pub fn new(plan: &Plan, layout: &Layout) -> Result<PartEncoder> {
        let mut fields = Vec::new();
        let zstd = Compression::ZSTD(ZstdLevel::try_new(1).map_err(|e| parquet_error("zstd level", e))?);
        let mut props = WriterProperties::builder()
            .set_compression(zstd)
            .set_dictionary_enabled(false)
            .set_statistics_enabled(EnabledStatistics::Chunk)
            .set_key_value_metadata(Some(metadata(plan, layout)));
        for c in layout.columns() {
            let path = ColumnPath::from(c.name.as_str());
            let (physical, string, optional, encoding) = match c.kind {
                Kind::CaseId => (Physical::INT64, false, false, Some(Encoding::DELTA_BINARY_PACKED)),
                Kind::Train | Kind::Track | Kind::Status => (Physical::BYTE_ARRAY, true, false, None),
                Kind::Speed | Kind::Var { .. } => (Physical::DOUBLE, false, false, Some(Encoding::BYTE_STREAM_SPLIT)),
                _ => (Physical::DOUBLE, false, true, Some(Encoding::BYTE_STREAM_SPLIT)),
            };
            props = match encoding {
                Some(e) => props.set_column_encoding(path, e),
                None => props.set_column_dictionary_enabled(path, true),
            };
            fields.push(field(&c.name, physical, string, optional)?);
        }
        let root = Arc::new(
            Type::group_type_builder("rideopt_cases")
                .with_fields(fields)
                .build()
                .map_err(|e| parquet_error("schema", e))?,
        );
        let schema = Arc::new(SchemaDescriptor::new(root.clone()));
        let scenarios = plan.scenarios.iter().map(|s| (s.train, s.track, s.speed_kmh)).collect();
        Ok(PartEncoder {
            layout: layout.clone(),
            root,
            schema,
            props: Arc::new(props.build()),
            scenarios,
            trains: plan.trains.iter().map(|t| copies(&t.key)).collect(),
            tracks: plan.tracks.iter().map(|(n, _)| copies(n)).collect(),
            ok: copies("ok"),
        })
    }

    /// The layout the parts hold.
    pub fn layout(&self) -> &Layout {
        &self.layout
    }

    /// Encodes the rows of `parts` (concatenated in order) column by column, in parallel on the
    /// current rayon pool.
    pub fn encode(&self, parts: &[BatchPart]) -> Result<Vec<EncodedColumn>> {
        (0..self.layout.len()).into_par_iter().map(|c| self.encode_column(c, parts)).collect()
    }

    fn encode_column(&self, c: usize, parts: &[BatchPart]) -> Result<EncodedColumn> {
        let mut sink = TrackedWrite::new(Vec::new());
        let close = {
            let pages = SerializedPageWriter::new(&mut sink);
            let mut w = get_column_writer(self.schema.column(c), self.props.clone(), Box::new(pages));
            for p in parts.iter().map(|p| &p.cols) {
                self.write_values(c, p, &mut w).map_err(|e| parquet_error("encoding", e))?;
            }
            w.close().map_err(|e| parquet_error("encoding", e))?
        };
        let bytes = sink.into_inner().map_err(|e| parquet_error("encoding", e))?;
        Ok(EncodedColumn { bytes: Bytes::from(bytes), close })
    }

    /// Writes column `c` of one part.
    fn write_values(&self, c: usize, p: &ColumnPart, w: &mut ColumnWriter) -> parquet::errors::Result<()> {
        let l = &self.layout;
        let scenario = |i: usize| &self.scenarios[p.scenarios[i] as usize];
        match l.columns()[c].kind {
            Kind::CaseId => {
                typed::<Int64Type>(w).write_batch(&p.ids, None, None)?;
            }
            Kind::Train => write_runs(typed(w), (0..p.len()).map(|i| scenario(i).0), &self.trains)?,
            Kind::Track => write_runs(typed(w), (0..p.len()).map(|i| scenario(i).1), &self.tracks)?,
            Kind::Speed => {
                let v: Vec<f64> = (0..p.len()).map(|i| scenario(i).2).collect();
                typed::<DoubleType>(w).write_batch(&v, None, None)?;
            }
            Kind::Var { k, .. } => {
                typed::<DoubleType>(w).write_batch(&p.vars[k], None, None)?;
            }
            Kind::Status => {
                let w = typed::<ByteArrayType>(w);
                let mut rest = &p.status[..];
                while !rest.is_empty() {
                    let ok = rest.iter().take(self.ok.len()).take_while(|s| s.is_none()).count();
                    if ok > 0 {
                        w.write_batch(&self.ok[..ok], None, None)?;
                    } else if let Some(t) = &rest[0] {
                        w.write_batch(&[ByteArray::from(t.as_str())], None, None)?;
                    }
                    rest = &rest[ok.max(1)..];
                }
            }
            _ => {
                let m = l.output_columns().position(|x| x == c).expect("an output column");
                typed::<DoubleType>(w).write_batch(&p.outputs[m], Some(&p.defined), None)?;
            }
        }
        Ok(())
    }

    /// Writes one part (the columns of [`PartEncoder::encode`], holding the ids `cases`) into
    /// `w` and returns it (flushed).
    pub fn write<W: Write + Send>(&self, w: W, columns: &[EncodedColumn], cases: &Range<u64>) -> Result<W> {
        let e = |e| parquet_error("writing", e);
        let mut f = SerializedFileWriter::new(w, self.root.clone(), self.props.clone()).map_err(e)?;
        let mut rg = f.next_row_group().map_err(e)?;
        for col in columns {
            rg.append_column(&col.bytes, col.close.clone()).map_err(e)?;
        }
        rg.close().map_err(e)?;
        f.append_key_value_metadata(KeyValue::new("rideopt.cases".into(), format!("{}..{}", cases.start, cases.end)));
        f.into_inner().map_err(e)
    }
}

fn typed<'a, 'b, T: DataType>(w: &'a mut ColumnWriter<'b>) -> &'a mut ColumnWriterImpl<'b, T> {
    get_typed_column_writer_mut::<T>(w)
}

/// The values of one column of a part.
#[derive(Debug, Clone, PartialEq)]
pub enum Values {
    /// `case_id`.
    Int64(Vec<i64>),
    /// A float column (`None`: null).
    Double(Vec<Option<f64>>),
    /// A string column.
    Text(Vec<String>),
}

/// A part read back: its footer facts and the columns asked for.
#[derive(Debug, Clone, PartialEq)]
pub struct Part {
    /// The case ids the footer says it holds.
    pub cases: Range<u64>,
    /// `rideopt.plan_hash`.
    pub plan_hash: String,
    /// `rideopt.tool`.
    pub tool: String,
    /// Every column name of the file, in order.
    pub columns: Vec<String>,
    /// Rows.
    pub rows: u64,
    /// The columns read: (name, values).
    pub values: Vec<(String, Values)>,
}

impl Part {
    /// The values of column `name`, if read.
    pub fn get(&self, name: &str) -> Option<&Values> {
        self.values.iter().find(|(n, _)| n == name).map(|(_, v)| v)
    }
}

/// Reads a part: its footer, and the columns named in `read` (every column for `None`).
/// `source` names the file in errors.
pub fn read_part<R: ChunkReader + 'static>(r: R, read: Option<&[String]>, source: &str) -> Result<Part> {
    let bad = |m: String| Error::parse(source, 0, m);
    let f = SerializedFileReader::new(r).map_err(|e| bad(format!("not a complete Parquet file ({e})")))?;
    let meta = f.metadata().file_metadata();
    let kv = |k: &str| -> Result<String> {
        meta.key_value_metadata()
            .and_then(|m| m.iter().find(|x| x.key == k))
            .and_then(|x| x.value.clone())
            .ok_or_else(|| bad(format!("no {k} in the file metadata (not a rideopt part)")))
    };
    let cases = kv("rideopt.cases")?;
    let cases = cases
        .split_once("..")
        .and_then(|(a, b)| Some(a.parse::<u64>().ok()?..b.parse::<u64>().ok()?))
        .ok_or_else(|| bad(format!("rideopt.cases = '{cases}' is not first..end")))?;
    let schema = meta.schema_descr();
    let columns: Vec<String> = (0..schema.num_columns()).map(|i| schema.column(i).name().to_string()).collect();
    let rows = meta.num_rows() as u64;
    if rows != cases.end - cases.start || f.num_row_groups() > 1 {
        return Err(bad(format!("holds {rows} rows in {} row groups for cases {cases:?}", f.num_row_groups())));
    }
    let mut values = Vec::new();
    for (i, name) in columns.iter().enumerate() {
        if read.is_some_and(|names| !names.contains(name)) {
            continue;
        }
        let v = if f.num_row_groups() == 0 {
            Values::Int64(Vec::new())
        } else {
            let rg = f.get_row_group(0).map_err(|e| bad(e.to_string()))?;
            let col = rg.get_column_reader(i).map_err(|e| bad(e.to_string()))?;
            read_column(col, rows as usize).map_err(|e| bad(format!("column {name}: {e}")))?
        };
        values.push((name.clone(), v));
    }
    Ok(Part { cases, plan_hash: kv("rideopt.plan_hash")?, tool: kv("rideopt.tool")?, columns, rows, values })
}

/// Decodes a whole column chunk of `rows` rows.
fn read_column(col: ColumnReader, rows: usize) -> parquet::errors::Result<Values> {
    fn all<T: DataType>(col: ColumnReader, rows: usize) -> parquet::errors::Result<(Vec<T::T>, Vec<i16>)> {
        let mut r = get_typed_column_reader::<T>(col);
        let (mut v, mut def) = (Vec::with_capacity(rows), Vec::with_capacity(rows));
        while v.len() < rows && def.len() < rows {
            let (n, _, _) = r.read_records(rows, Some(&mut def), None, &mut v)?;
            if n == 0 {
                break;
            }
        }
        Ok((v, def))
    }
    Ok(match col {
        ColumnReader::Int64ColumnReader(_) => Values::Int64(all::<Int64Type>(col, rows)?.0),
        ColumnReader::DoubleColumnReader(_) => {
            let (v, def) = all::<DoubleType>(col, rows)?;
            if def.is_empty() {
                Values::Double(v.into_iter().map(Some).collect())
            } else {
                let mut it = v.into_iter();
                Values::Double(def.iter().map(|&d| if d == 1 { it.next() } else { None }).collect())
            }
        }
        ColumnReader::ByteArrayColumnReader(_) => Values::Text(
            all::<ByteArrayType>(col, rows)?.0.iter().map(|b| String::from_utf8_lossy(b.data()).into_owned()).collect(),
        ),
        _ => return Err(parquet::errors::ParquetError::General("not a rideopt column type".into())),
    })
}

/// The column names [`outcomes`] reads of `plan`'s parts in `layout`.
pub fn outcome_columns(plan: &Plan, layout: &Layout) -> Vec<String> {
    let mut n = vec!["case_id".to_string(), "status".to_string()];
    n.extend(Outcome::columns(plan).into_iter().filter(|&k| layout.position(k).is_some()).map(Kind::name));
    n
}

/// The outcomes of a part's rows (read with at least [`outcome_columns`]), in id order.
pub fn outcomes(plan: &Plan, part: &Part, source: &str) -> Result<Vec<Outcome>> {
    let bad = |m: String| Error::parse(source, 0, m);
    let (Some(Values::Int64(ids)), Some(Values::Text(status))) = (part.get("case_id"), part.get("status")) else {
        return Err(bad("no case_id or status column".into()));
    };
    let need = Outcome::columns(plan);
    let mut cols = Vec::new();
    for &k in &need {
        match part.get(&k.name()) {
            Some(Values::Double(v)) => cols.push((k, v)),
            _ => return Err(bad(format!("no {} column", k.name()))),
        }
    }
    (0..ids.len())
        .map(|i| {
            let id = ids[i] as u64;
            if status[i] != "ok" {
                return Ok(Outcome::failed(id));
            }
            Outcome::read(plan, id, true, |k| {
                let (_, v) = cols.iter().find(|(x, _)| *x == k).expect("read above");
                v[i].ok_or_else(|| bad(format!("case {id}: {} is null", k.name())))
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn part_names_sort_in_id_order_and_parse_back() {
        let a = part_name(&(0..10_000));
        assert_eq!(a, "part-0000000000000-0000000010000.parquet");
        assert!(part_name(&(9_990_000..10_000_000)) < part_name(&(10_000_000..10_010_000)));
        assert_eq!(parse_part_name(&a), Some(0..10_000));
        assert_eq!(temp_name(&(5..7)), ".part-0000000000005-0000000000007.parquet.tmp");
        for bad in ["part-1-2.parquet", "part-0000000000002-0000000000001.parquet", "x.parquet"] {
            assert_eq!(parse_part_name(bad), None, "{bad}");
        }
    }

    #[test]
    fn a_listing_accepts_a_prefix_and_refuses_gaps() {
        let names = |r: &[Range<u64>]| r.iter().map(part_name).collect::<Vec<_>>();
        let mut n = names(&[20..30, 10..20]);
        n.push(temp_name(&(30..40)));
        let l = scan_listing(&n, &(10..50), "cases").unwrap();
        assert_eq!((l.done, l.parts.len(), l.temporary.len()), (30, 2, 1));
        let e = scan_listing(&names(&[10..20, 30..40]), &(10..50), "cases").unwrap_err().to_string();
        assert!(e.contains("cases 20..30 are missing"), "{e}");
        let e = scan_listing(&names(&[10..20, 15..25]), &(10..50), "cases").unwrap_err().to_string();
        assert!(e.contains("overlaps"), "{e}");
        assert!(scan_listing(&["notes.txt".into()], &(0..5), "cases").is_err());
    }
}
