//! The Parquet form of a sweep's rows (`--format parquet`): a dataset folder `cases/` of part
//! files, one per batch, `part-<first id>-<end id>.parquet` (13-digit ids, so the names sort
//! in id order), each written under a hidden temporary name ([`temp_name`]) and renamed when
//! complete by the command line. Columns: the names and order of cases.csv (or the outputs
//! `--columns` keeps), typed — `case_id` INT64 (delta-encoded), `train`, `track` and `status`
//! dictionary-encoded UTF-8 strings, `speed_kmh` and the variables DOUBLE, the outputs
//! optional DOUBLE (null where cases.csv has an empty field: a case whose scenario could not be
//! prepared or whose evaluation panicked; NaN and ±inf stay as they are). Floats use the
//! BYTE_STREAM_SPLIT encoding; every column is zstd compressed; one row group per part, chunk
//! statistics (string minima and maxima whole, not truncated). The footer's key-value
//! metadata: `rideopt.tool`, `rideopt.format`, `rideopt.plan_name`, `rideopt.plan_hash`,
//! `rideopt.cases` (`first..end`), `rideopt.units` (column → SI unit), `rideopt.notes` (the
//! manifest's column notes) and `rideopt.xxh64`, the XXH64 (seed 0, 16 hex digits) of the
//! column chunks' bytes in column order: the crate writes no page checksums, and a part
//! changed after it was written (a flipped bit, an edit) would otherwise still decode, to
//! other values; reading a part checks it.
//!
//! The chunks are encoded here, page by page (`PartEncoder::encode_doubles`, `encode_ids`,
//! `encode_strings`: the pages through the crate's page writer, the metadata by its builder,
//! tested equal in values, statistics and metadata to the crate's column writer, which is
//! kept for ids that are not consecutive).
//! The column chunks of a part are encoded in parallel on the sweep's rayon pool
//! ([`PartEncoder::encode`], into memory: a page's compressed data stays in the buffer it was
//! compressed into) and spliced into the file by the writer ([`PartEncoder::write`], any
//! `io::Write`: the crate writes the magic and footer, the chunks go in one vectored write,
//! copied nowhere on the way); reading takes any Parquet `ChunkReader`. Nothing here opens a
//! file.

use super::columns::ColumnPart;
use super::layout::{Kind, Layout, FORMAT_VERSION};
use super::outcome::Outcome;
use super::plan::Plan;
use super::rows::{tool_version, BatchPart};
use crate::error::{Error, Result};
use crate::response::simd::{selected_kernel, Kernel};
use bytes::Bytes;
use parquet::basic::{Compression, Encoding, LogicalType, PageType, Repetition, Type as Physical, ZstdLevel};
use parquet::column::page::{CompressedPage, Page, PageWriter};
use parquet::column::reader::{get_typed_column_reader, ColumnReader};
use parquet::column::writer::{
    get_column_writer, get_typed_column_writer_mut, ColumnCloseResult, ColumnWriter, ColumnWriterImpl,
};
use parquet::data_type::{ByteArray, ByteArrayType, DataType, DoubleType, Int64Type};
use parquet::file::metadata::{ColumnChunkMetaData, KeyValue, PageEncodingStats, ParquetMetaDataReader};
use parquet::file::properties::{EnabledStatistics, WriterProperties, WriterPropertiesPtr};
use parquet::file::reader::{ChunkReader, FileReader, SerializedFileReader};
use parquet::file::statistics::{Statistics, ValueStatistics};
use parquet::file::writer::{SerializedFileWriter, SerializedPageWriter, TrackedWrite};
use parquet::schema::types::{ColumnPath, SchemaDescPtr, SchemaDescriptor, Type, TypePtr};
use rayon::prelude::*;
use std::borrow::Cow;
use std::hash::Hasher;
use std::io::{IoSlice, Write};
use std::ops::Range;
use std::sync::Arc;

/// The dataset folder inside a results folder.
pub const DATASET_DIR: &str = "cases";

/// The footer key of a part's checksum (XXH64 of its column chunks, [`PartEncoder::write`]).
pub const CHECKSUM_KEY: &str = "rideopt.xxh64";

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
    // A part wholly outside the range (another shard's, copied in): that one file is the damage.
    if let Some((n, r)) = parts.iter().find(|(_, r)| r.end <= range.start || r.start >= range.end) {
        return Err(Error::parse(
            source,
            0,
            format!(
                "{n} holds {}, outside this folder's {} (a part of another shard?); remove it",
                crate::util::cases_text(r),
                crate::util::cases_text(range)
            ),
        ));
    }
    let mut done = range.start;
    for (n, r) in &parts {
        if r.start != done || r.end > range.end {
            let why = if r.start > done && r.end <= range.end {
                format!("{} missing before {n}", crate::util::cases_text(&(done..r.start)))
            } else {
                format!("{n} overlaps another part or lies outside this folder's {}", crate::util::cases_text(range))
            };
            return Err(Error::parse(
                source,
                0,
                format!("{why}; the dataset was changed by hand (remove {n} and the parts after it, then rerun to compute them again)"),
            ));
        }
        done = r.end;
    }
    temporary.sort();
    Ok(Listing { parts, temporary, done })
}

/// One encoded column chunk of a part: its bytes in file order as segments (the page headers
/// and the crate's writes in buffers of their own, each page's compressed data the buffer it was
/// compressed into, not copied).
#[derive(Debug, Clone)]
pub struct EncodedColumn {
    segments: Vec<Bytes>,
    close: ColumnCloseResult,
}

impl EncodedColumn {
    /// The chunk's length in bytes.
    fn len(&self) -> usize {
        self.segments.iter().map(Bytes::len).sum()
    }
}

/// What a column chunk is written into ([`EncodedColumn`]): the bytes written are kept in
/// buffers of their own, except a write of (part of) a page's data, which the page writer passes
/// through whole and which is kept as a slice of that page's buffer.
struct Segments<'a> {
    pages: &'a [Bytes],
    /// Every byte written but the page data, in order (one buffer per chunk).
    own: Vec<u8>,
    /// The page data written, each with the length of `own` when it came.
    borrowed: Vec<(usize, Bytes)>,
}

impl<'a> Segments<'a> {
    fn new(pages: &'a [Bytes]) -> Self {
        Segments { pages, own: Vec::new(), borrowed: Vec::new() }
    }

    fn finish(self) -> Vec<Bytes> {
        let own = Bytes::from(self.own);
        let mut out = Vec::with_capacity(2 * self.borrowed.len() + 1);
        let mut at = 0;
        for (end, page) in self.borrowed {
            out.push(own.slice(at..end));
            out.push(page);
            at = end;
        }
        out.push(own.slice(at..));
        out.retain(|b| !b.is_empty());
        out
    }
}

impl Write for Segments<'_> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let within = |b: &&Bytes| {
            let (b0, s0) = (b.as_ptr() as usize, buf.as_ptr() as usize);
            s0 >= b0 && s0 + buf.len() <= b0 + b.len()
        };
        match self.pages.iter().find(within) {
            Some(page) if !buf.is_empty() => self.borrowed.push((self.own.len(), page.slice_ref(buf))),
            _ => self.own.extend_from_slice(buf),
        }
        Ok(buf.len())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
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
        let zstd = Compression::ZSTD(ZstdLevel::try_new(ZSTD_LEVEL).map_err(|e| parquet_error("zstd level", e))?);
        let mut props = WriterProperties::builder()
            .set_compression(zstd)
            .set_dictionary_enabled(false)
            .set_statistics_enabled(EnabledStatistics::Chunk)
            .set_statistics_truncate_length(None)
            .set_offset_index_disabled(true)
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
        assert!(parts.iter().all(|p| p.cols.is_finished()), "a part's outputs are encoded once finished");
        // One task per column, as for the chunks of `format_batch_into`.
        (0..self.layout.len()).into_par_iter().with_max_len(1).map(|c| self.encode_column(c, parts)).collect()
    }

    fn encode_column(&self, c: usize, parts: &[BatchPart]) -> Result<EncodedColumn> {
        let fast = match self.doubles(c, parts) {
            Some(doubles) => Some(self.encode_doubles(c, doubles)),
            None => self.encode_ids(c, parts).or_else(|| self.encode_strings(c, parts)),
        };
        match fast {
            Some(chunk) => chunk.map_err(|e| parquet_error("encoding", e)),
            None => self.encode_column_generic(c, parts),
        }
    }

    /// Encodes column `c` with the parquet crate's column writer (ids that are not
    /// consecutive; for every other column the reference the fast paths are tested against).
    fn encode_column_generic(&self, c: usize, parts: &[BatchPart]) -> Result<EncodedColumn> {
        let mut sink = TrackedWrite::new(Segments::new(&[]));
        let close = {
            let pages = SerializedPageWriter::new(&mut sink);
            let mut w = get_column_writer(self.schema.column(c), self.props.clone(), Box::new(pages));
            for p in parts.iter().map(|p| &p.cols) {
                self.write_values(c, p, &mut w).map_err(|e| parquet_error("encoding", e))?;
            }
            w.close().map_err(|e| parquet_error("encoding", e))?
        };
        let segments = sink.into_inner().map_err(|e| parquet_error("encoding", e))?.finish();
        Ok(EncodedColumn { segments, close })
    }

    /// The values of column `c` when it is a DOUBLE column: the values per part and, for an
    /// optional (output) column, each part's definition levels; `None` for other columns.
    fn doubles<'p>(&self, c: usize, parts: &'p [BatchPart]) -> Option<Doubles<'p>> {
        let l = &self.layout;
        let mut d = Doubles { values: Vec::new(), defined: None };
        match l.columns()[c].kind {
            Kind::Speed => {
                let speeds = |p: &BatchPart| p.cols.scenarios.iter().map(|&s| self.scenarios[s as usize].2).collect();
                d.values = parts.iter().map(|p| Cow::Owned(speeds(p))).collect();
            }
            Kind::Var { k, .. } => d.values = parts.iter().map(|p| Cow::Borrowed(&p.cols.vars[k][..])).collect(),
            Kind::CaseId | Kind::Train | Kind::Track | Kind::Status => return None,
            _ => {
                let m = l.output_columns().position(|x| x == c).expect("an output column");
                d.values = parts.iter().map(|p| Cow::Borrowed(&p.cols.outputs[m][..])).collect();
                d.defined = Some(parts.iter().map(|p| &p.cols.defined[..]).collect());
            }
        }
        Some(d)
    }

    /// Encodes a DOUBLE column chunk directly (the parquet crate's generic column writer costs
    /// several times more per value): one data page (v1) holding the definition levels (RLE,
    /// for an optional column) and the values in BYTE_STREAM_SPLIT, zstd-compressed (level 1,
    /// one compression context per worker thread, reused), chunk statistics (min and max
    /// ignoring NaN, a zero minimum written as -0 and a zero maximum as +0, the null count) as
    /// the crate writes them. Tested equal, value for value and statistic for statistic, to
    /// the crate's writer.
    fn encode_doubles(&self, c: usize, d: Doubles<'_>) -> parquet::errors::Result<EncodedColumn> {
        let values = &d.values[..];
        let n_values: usize = values.iter().map(|v| v.len()).sum();
        let levels = d.defined.as_ref().map(|defined| rle_levels(defined));
        let n_levels = d.defined.as_ref().map_or(n_values, |defined| defined.iter().map(|p| p.len()).sum());
        let head = levels.as_ref().map_or(0, |l| 4 + l.len());
        let uncompressed = head + 8 * n_values;
        let (compressed, (min, max)) = PAGE.with(|page| -> parquet::errors::Result<(Vec<u8>, Bounds)> {
            // Every byte of the page is written below: the buffer only grows (zeroed once).
            let mut buf = page.borrow_mut();
            if buf.len() < uncompressed {
                buf.resize(uncompressed, 0);
            }
            let page = &mut buf[..uncompressed];
            if let Some(l) = &levels {
                page[..4].copy_from_slice(&(l.len() as u32).to_le_bytes());
                page[4..head].copy_from_slice(l);
            }
            let bounds = split_and_bounds(values, &mut page[head..]);
            zstd_page(page).map(|p| (p, bounds))
        })?;
        // A row without outputs has a level 0 and no value.
        let nulls = (n_levels - n_values) as u64;
        let data = Page::DataPage {
            buf: Bytes::from(compressed),
            num_values: n_levels as u32,
            encoding: Encoding::BYTE_STREAM_SPLIT,
            def_level_encoding: Encoding::RLE,
            rep_level_encoding: Encoding::RLE,
            statistics: None,
        };
        let stats = ValueStatistics::<f64>::new(min, max, None, Some(nulls), false)
            .with_backwards_compatible_min_max(true)
            .into();
        let encodings = vec![Encoding::RLE, Encoding::BYTE_STREAM_SPLIT];
        self.chunk(c, vec![CompressedPage::new(data, uncompressed)], encodings, stats, n_levels, None)
    }

    /// A column chunk of already encoded `pages` (a dictionary page first, if any): the pages
    /// through the crate's page writer, and the chunk metadata (`encodings`, `stats`, `rows`
    /// values, the unencoded bytes of a string column) as the crate's column writer sets them.
    fn chunk(
        &self,
        c: usize,
        pages: Vec<CompressedPage>,
        encodings: Vec<Encoding>,
        stats: Statistics,
        rows: usize,
        string_bytes: Option<i64>,
    ) -> parquet::errors::Result<EncodedColumn> {
        let descr = self.schema.column(c);
        let data: Vec<Bytes> = pages.iter().map(|p| p.compressed_page().buffer().clone()).collect();
        let mut sink = TrackedWrite::new(Segments::new(&data));
        let mut meta = ColumnChunkMetaData::builder(descr.clone())
            .set_compression(self.props.compression(descr.path()))
            .set_encodings(encodings)
            .set_num_values(rows as i64)
            .set_statistics(stats)
            .set_unencoded_byte_array_data_bytes(string_bytes);
        let (mut compressed, mut uncompressed, mut page_stats) = (0, 0, Vec::new());
        {
            let mut writer = SerializedPageWriter::new(&mut sink);
            for page in pages {
                let encoding = page.encoding();
                let spec = writer.write_page(page)?;
                meta = match spec.page_type {
                    PageType::DICTIONARY_PAGE => meta.set_dictionary_page_offset(Some(spec.offset as i64)),
                    _ => meta.set_data_page_offset(spec.offset as i64),
                };
                page_stats.push(PageEncodingStats { page_type: spec.page_type, encoding, count: 1 });
                compressed += spec.compressed_size as i64;
                uncompressed += spec.uncompressed_size as i64;
            }
            writer.close()?;
        }
        let metadata = meta
            .set_page_encoding_stats(page_stats)
            .set_total_compressed_size(compressed)
            .set_total_uncompressed_size(uncompressed)
            .build()?;
        let bytes_written = sink.bytes_written() as u64;
        let segments = sink.into_inner()?.finish();
        let close = ColumnCloseResult {
            bytes_written,
            rows_written: rows as u64,
            metadata,
            bloom_filter: None,
            column_index: None,
            offset_index: None,
        };
        Ok(EncodedColumn { segments, close })
    }

    /// Encodes the `case_id` column of consecutive ids directly (`None` if they are not): one
    /// DELTA_BINARY_PACKED data page, every delta 1, so blocks of 128 (four miniblocks of
    /// 32) whose minimum delta is 1 and whose miniblocks have bit width 0 and no bytes.
    fn encode_ids(&self, c: usize, parts: &[BatchPart]) -> Option<parquet::errors::Result<EncodedColumn>> {
        if self.layout.columns()[c].kind != Kind::CaseId {
            return None;
        }
        let mut ids = parts.iter().flat_map(|p| &p.cols.ids);
        let first = *ids.next()?;
        let mut n = 1usize;
        for &id in ids {
            if id != first + n as i64 {
                return None;
            }
            n += 1;
        }
        let last = first + n as i64 - 1;
        let mut page = Vec::new();
        uleb(&mut page, 128);
        uleb(&mut page, 4);
        uleb(&mut page, n as u64);
        uleb(&mut page, ((first << 1) ^ (first >> 63)) as u64);
        for _ in 0..(n - 1).div_ceil(128) {
            page.extend_from_slice(&[2, 0, 0, 0, 0]); // minimum delta 1 (zigzag 2), four widths 0
        }
        let stats = ValueStatistics::<i64>::new(Some(first), Some(last), None, Some(0), false)
            .with_backwards_compatible_min_max(true)
            .into();
        let page = self.data_page(page, n, Encoding::DELTA_BINARY_PACKED);
        Some(
            page.and_then(|p| {
                self.chunk(c, vec![p], vec![Encoding::RLE, Encoding::DELTA_BINARY_PACKED], stats, n, None)
            }),
        )
    }

    /// Encodes a string column (train, track, status) directly: its rows as runs of equal
    /// values, a dictionary page (PLAIN, the values in order of first appearance, as the
    /// crate's dictionary encoder numbers them) and one RLE_DICTIONARY data page of RLE runs
    /// only. `None` for other columns.
    fn encode_strings(&self, c: usize, parts: &[BatchPart]) -> Option<parquet::errors::Result<EncodedColumn>> {
        fn extend<'a>(runs: &mut Vec<(&'a [u8], u64)>, v: &'a [u8], n: u64) {
            match runs.last_mut() {
                Some((last, len)) if *last == v => *len += n,
                _ => runs.push((v, n)),
            }
        }
        let kind = self.layout.columns()[c].kind;
        if !matches!(kind, Kind::Train | Kind::Track | Kind::Status) {
            return None;
        }
        let mut runs: Vec<(&[u8], u64)> = Vec::new();
        for p in parts.iter().map(|p| &p.cols) {
            let mut i = 0;
            while i < p.len() {
                let (v, n) = match kind {
                    Kind::Train | Kind::Track => {
                        let s = p.scenarios[i];
                        let n = p.scenarios[i..].iter().take_while(|&&x| x == s).count();
                        let (t, k, _) = self.scenarios[s as usize];
                        (if kind == Kind::Train { self.trains[t][0].data() } else { self.tracks[k][0].data() }, n)
                    }
                    _ => match &p.status[i] {
                        None => (self.ok[0].data(), p.status[i..].iter().take_while(|x| x.is_none()).count()),
                        Some(t) => (t.as_bytes(), 1),
                    },
                };
                extend(&mut runs, v, n as u64);
                i += n;
            }
        }
        let rows: u64 = runs.iter().map(|r| r.1).sum();
        let string_bytes: u64 = runs.iter().map(|(v, n)| v.len() as u64 * n).sum();
        let mut dict: Vec<&[u8]> = Vec::new();
        let mut index = std::collections::HashMap::new();
        let keys: Vec<(u32, u64)> = runs
            .iter()
            .map(|&(v, n)| {
                let k = *index.entry(v).or_insert_with(|| {
                    dict.push(v);
                    dict.len() as u32 - 1
                });
                (k, n)
            })
            .collect();
        let (&min, &max) = (dict.iter().min()?, dict.iter().max()?);
        let mut plain = Vec::new();
        for v in &dict {
            plain.extend_from_slice(&(v.len() as u32).to_le_bytes());
            plain.extend_from_slice(v);
        }
        let width = (u32::BITS - (dict.len() as u32 - 1).leading_zeros()) as u8;
        let mut data = vec![width];
        for (k, n) in keys {
            uleb(&mut data, n << 1);
            data.extend_from_slice(&k.to_le_bytes()[..usize::from(width.div_ceil(8))]);
        }
        let descr = self.schema.column(c);
        let stats = ValueStatistics::<ByteArray>::new(
            Some(ByteArray::from(min.to_vec())),
            Some(ByteArray::from(max.to_vec())),
            None,
            Some(0),
            false,
        )
        .with_backwards_compatible_min_max(descr.sort_order().is_signed())
        .into();
        let pages = (|| {
            let uncompressed = plain.len();
            let buf = Bytes::from(zstd_page(&plain)?);
            let dict_page = Page::DictionaryPage {
                buf,
                num_values: dict.len() as u32,
                encoding: Encoding::PLAIN,
                is_sorted: false,
            };
            Ok(vec![
                CompressedPage::new(dict_page, uncompressed),
                self.data_page(data, rows as usize, Encoding::RLE_DICTIONARY)?,
            ])
        })();
        let encodings = vec![Encoding::PLAIN, Encoding::RLE, Encoding::RLE_DICTIONARY];
        Some(pages.and_then(|p| self.chunk(c, p, encodings, stats, rows as usize, Some(string_bytes as i64))))
    }

    /// A data page of `buf` (values only: a required column), zstd-compressed.
    fn data_page(&self, buf: Vec<u8>, values: usize, encoding: Encoding) -> parquet::errors::Result<CompressedPage> {
        let page = Page::DataPage {
            buf: Bytes::from(zstd_page(&buf)?),
            num_values: values as u32,
            encoding,
            def_level_encoding: Encoding::RLE,
            rep_level_encoding: Encoding::RLE,
            statistics: None,
        };
        Ok(CompressedPage::new(page, buf.len()))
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
    /// `w` and returns it (flushed). The crate writes the file's magic, metadata and footer; the
    /// column chunks go from their buffers to `w` as they are (one vectored write, no copy on the
    /// way: pass an unbuffered file).
    pub fn write<W: Write + Send>(&self, mut w: W, columns: &[EncodedColumn], cases: &Range<u64>) -> Result<W> {
        let e = |e| parquet_error("writing", e);
        // Each chunk's bytes are its segments, from the chunk's first byte.
        if columns.iter().any(|col| col.close.metadata.byte_range() != (0, col.len() as u64)) {
            return Err(Error::Unsupported("Parquet writing: a column chunk is not the bytes encoded for it".into()));
        }
        let lens: Vec<usize> = columns.iter().map(EncodedColumn::len).collect();
        let segments = || columns.iter().flat_map(|col| col.segments.iter().map(|b| &b[..]));
        let magic = 4;
        let mut f =
            SerializedFileWriter::new(Splice::new(magic, &lens), self.root.clone(), self.props.clone()).map_err(e)?;
        let mut rg = f.next_row_group().map_err(e)?;
        for col in columns {
            rg.append_column(&Placeholder, col.close.clone()).map_err(e)?;
        }
        rg.close().map_err(e)?;
        f.append_key_value_metadata(KeyValue::new("rideopt.cases".into(), format!("{}..{}", cases.start, cases.end)));
        let mut h = twox_hash::XxHash64::with_seed(0);
        for b in segments() {
            h.write(b);
        }
        f.append_key_value_metadata(KeyValue::new(CHECKSUM_KEY.into(), format!("{:016x}", h.finish())));
        let meta = f.finish().map_err(e)?;
        let splice = std::mem::take(f.inner_mut());
        // The chunks sit where the metadata says (right after the magic, in column order).
        let at = meta.row_groups().first().map(|rg| rg.columns());
        let placed = at.is_some_and(|cols| {
            cols.len() == lens.len()
                && cols
                    .iter()
                    .zip(splice.starts())
                    .zip(&lens)
                    .all(|((c, start), &len)| c.byte_range() == (start as u64, len as u64))
        });
        if !placed || splice.head.len() != magic {
            return Err(Error::Unsupported(
                "Parquet writing: the column chunks are not where the footer places them".into(),
            ));
        }
        let mut slices: Vec<IoSlice> = std::iter::once(&splice.head[..])
            .chain(segments())
            .chain(std::iter::once(&splice.tail[..]))
            .map(IoSlice::new)
            .collect();
        let io = |x: std::io::Error| e(x.into());
        write_all_vectored(&mut w, &mut slices).map_err(io)?;
        w.flush().map_err(io)?;
        Ok(w)
    }
}

/// Writes every byte of `slices` into `w`, as few calls as `w` takes (one `writev` of a file).
fn write_all_vectored<W: Write>(w: &mut W, mut slices: &mut [IoSlice<'_>]) -> std::io::Result<()> {
    IoSlice::advance_slices(&mut slices, 0);
    while !slices.is_empty() {
        match w.write_vectored(slices) {
            Ok(0) => return Err(std::io::ErrorKind::WriteZero.into()),
            Ok(n) => IoSlice::advance_slices(&mut slices, n),
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(())
}

/// What the crate's file writer writes into: the bytes before the column chunks (the magic)
/// and after them (metadata and footer) are kept; the chunks' own bytes, which the crate copies
/// from a [`Placeholder`], are counted and dropped (the caller writes them from their buffers).
#[derive(Debug, Default)]
struct Splice {
    /// The chunks' lengths, and the file offsets they span (right after the head).
    lens: Vec<usize>,
    body: Range<usize>,
    pos: usize,
    head: Vec<u8>,
    tail: Vec<u8>,
}

impl Splice {
    fn new(head_len: usize, lens: &[usize]) -> Self {
        let body = head_len..head_len + lens.iter().sum::<usize>();
        Splice { lens: lens.to_vec(), body, ..Splice::default() }
    }

    /// The file offset of each chunk.
    fn starts(&self) -> impl Iterator<Item = usize> + '_ {
        self.lens.iter().scan(self.body.start, |at, len| {
            let s = *at;
            *at += len;
            Some(s)
        })
    }
}

impl Write for Splice {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let body = self.body.clone();
        let end = self.pos + buf.len();
        // The parts of `buf` before and after the chunks' span.
        let before = body.start.saturating_sub(self.pos).min(buf.len());
        self.head.extend_from_slice(&buf[..before]);
        let after = end.saturating_sub(body.end.max(self.pos)).min(buf.len());
        self.tail.extend_from_slice(&buf[buf.len() - after..]);
        self.pos = end;
        Ok(buf.len())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

/// The source the crate's `append_column` copies a chunk from: bytes it does not look at, which
/// [`Splice`] drops (the buffer the crate reads into is left as it is).
struct Placeholder;

impl parquet::file::reader::Length for Placeholder {
    fn len(&self) -> u64 {
        u64::MAX
    }
}

impl ChunkReader for Placeholder {
    type T = Placeholder;
    fn get_read(&self, _: u64) -> parquet::errors::Result<Self::T> {
        Ok(Placeholder)
    }
    fn get_bytes(&self, _: u64, length: usize) -> parquet::errors::Result<Bytes> {
        Ok(Bytes::from(vec![0; length]))
    }
}

impl std::io::Read for Placeholder {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        Ok(buf.len())
    }
}

fn typed<'a, 'b, T: DataType>(w: &'a mut ColumnWriter<'b>) -> &'a mut ColumnWriterImpl<'b, T> {
    get_typed_column_writer_mut::<T>(w)
}

/// The zstd level the crate's column writer is given (it writes ids that are not consecutive,
/// and the reference chunks of the tests; it takes 1 to 22).
const ZSTD_LEVEL: i32 = 1;

/// The zstd level of the pages encoded here: on the DOUBLE pages, whose low mantissa bytes do
/// not compress, level -1 gives the ratio of level 1 (0.67 of the byte-stream-split bytes on
/// million.toml's parts) in less time (BENCHMARKS.md).
const PAGE_ZSTD_LEVEL: i32 = -1;

thread_local! {
    /// The zstd compression context of this worker thread (made once, reused per chunk).
    static ZSTD: std::cell::RefCell<Option<zstd::bulk::Compressor<'static>>> = const { std::cell::RefCell::new(None) };
    /// The page buffer of this worker thread's DOUBLE chunks (kept, so a page is neither
    /// allocated nor zeroed per chunk).
    static PAGE: std::cell::RefCell<Vec<u8>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// A page compressed by this worker thread's zstd context.
fn zstd_page(page: &[u8]) -> parquet::errors::Result<Vec<u8>> {
    ZSTD.with(|z| {
        let mut z = z.borrow_mut();
        if z.is_none() {
            *z = Some(zstd::bulk::Compressor::new(PAGE_ZSTD_LEVEL).map_err(io_error)?);
        }
        z.as_mut().expect("set above").compress(page).map_err(io_error)
    })
}

/// Appends the ULEB128 encoding of `v`.
fn uleb(out: &mut Vec<u8>, mut v: u64) {
    while v >= 0x80 {
        out.push((v as u8) | 0x80);
        v >>= 7;
    }
    out.push(v as u8);
}

fn io_error(e: std::io::Error) -> parquet::errors::ParquetError {
    parquet::errors::ParquetError::External(Box::new(e))
}

/// A DOUBLE column chunk's values per part (the speeds computed per row, the other columns the
/// parts' own), and for an optional column the parts' definition levels.
struct Doubles<'p> {
    values: Vec<Cow<'p, [f64]>>,
    defined: Option<Vec<&'p [i16]>>,
}

/// Definition levels (0 or 1, bit width 1) in Parquet's RLE / bit-packed hybrid encoding, as
/// RLE runs only: per run of equal levels its length shifted left by one (ULEB128) and the
/// level as one byte.
fn rle_levels(parts: &[&[i16]]) -> Vec<u8> {
    fn flush(out: &mut Vec<u8>, level: i16, n: u64) {
        uleb(out, n << 1);
        out.push(level as u8);
    }
    let mut out = Vec::new();
    let (mut level, mut n) = (0i16, 0u64);
    for p in parts {
        let mut rest = &p[..];
        while let Some(&l) = rest.first() {
            let run = rest.iter().position(|&x| x != l).unwrap_or(rest.len());
            if l == level || n == 0 {
                n += run as u64;
            } else {
                flush(&mut out, level, n);
                n = run as u64;
            }
            level = l;
            rest = &rest[run..];
        }
    }
    if n > 0 {
        flush(&mut out, level, n);
    }
    out
}

/// The smallest and largest value of a column chunk ([`min_max`]).
type Bounds = (Option<f64>, Option<f64>);

/// [`byte_stream_split`] of `values` into `s`, then their [`min_max`], compiled for the widest
/// [`selected_kernel`] variant (integer moves and comparisons only: every variant gives the same
/// bytes and bounds).
fn split_and_bounds<V: AsRef<[f64]>>(values: &[V], s: &mut [u8]) -> Bounds {
    match selected_kernel() {
        // SAFETY: `selected_kernel` only returns variants the CPU supports.
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx512 if std::arch::is_x86_feature_detected!("avx512vbmi") => unsafe {
            split_and_bounds_vbmi(values, s)
        },
        // SAFETY: as above.
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx512 => unsafe { split_and_bounds_avx512(values, s) },
        // SAFETY: as above.
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx2 => unsafe { split_and_bounds_avx2(values, s) },
        _ => split_and_bounds_inline(values, s),
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn split_and_bounds_avx512<V: AsRef<[f64]>>(values: &[V], s: &mut [u8]) -> Bounds {
    split_and_bounds_inline(values, s)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn split_and_bounds_avx2<V: AsRef<[f64]>>(values: &[V], s: &mut [u8]) -> Bounds {
    split_and_bounds_inline(values, s)
}

/// [`split_and_bounds`] with AVX-512 VBMI, in one pass: 64 values at a time (a byte permute in
/// each register and a transpose of eight registers' words give each stream 64 bytes; the
/// bounds from the same registers, `min`/`max` being the same compare-and-select as
/// [`min_max`]'s), the rest of each slice one value at a time.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vbmi")]
unsafe fn split_and_bounds_vbmi<V: AsRef<[f64]>>(values: &[V], s: &mut [u8]) -> Bounds {
    use std::arch::x86_64::*;
    let n: usize = values.iter().map(|v| v.as_ref().len()).sum();
    assert_eq!(s.len(), 8 * n, "a byte-stream-split page holds 8 bytes per value");
    // Byte 8k + i of a register of 8 values gets byte k of value i.
    const BYTES: [u8; 64] = {
        let mut t = [0; 64];
        let mut j = 0;
        while j < 64 {
            t[j] = ((j % 8) * 8 + j / 8) as u8;
            j += 1;
        }
        t
    };
    // Two-source word permutes (index ≥ 8: the second register): pairs, quads, eights.
    const PAIRS: [[i64; 8]; 2] = [[0, 8, 1, 9, 2, 10, 3, 11], [4, 12, 5, 13, 6, 14, 7, 15]];
    const QUADS: [[i64; 8]; 2] = [[0, 1, 8, 9, 2, 3, 10, 11], [4, 5, 12, 13, 6, 7, 14, 15]];
    const EIGHTS: [[i64; 8]; 2] = [[0, 1, 2, 3, 8, 9, 10, 11], [4, 5, 6, 7, 12, 13, 14, 15]];
    let load = |w: &[i64; 8]| _mm512_loadu_si512(w.as_ptr().cast());
    let bytes = _mm512_loadu_si512(BYTES.as_ptr().cast());
    let (pairs, quads, eights) = (PAIRS.map(|w| load(&w)), QUADS.map(|w| load(&w)), EIGHTS.map(|w| load(&w)));
    let (mut lo, mut hi) = (_mm512_set1_pd(f64::INFINITY), _mm512_set1_pd(f64::NEG_INFINITY));
    let (mut rest_lo, mut rest_hi, mut seen) = (f64::INFINITY, f64::NEG_INFINITY, false);
    let mut at = 0;
    for v in values.iter().map(AsRef::as_ref) {
        let mut blocks = v.chunks_exact(64);
        for block in &mut blocks {
            let x: [__m512d; 8] = std::array::from_fn(|j| _mm512_loadu_pd(block[8 * j..].as_ptr()));
            for &x in &x {
                // x < lo ? x : lo, x > hi ? x : hi (a NaN x keeps the bound).
                lo = _mm512_min_pd(x, lo);
                hi = _mm512_max_pd(x, hi);
                seen |= _mm512_cmp_pd_mask::<_CMP_ORD_Q>(x, x) != 0;
            }
            // r[j] word k: byte k of values 8j … 8j + 7.
            let r: [__m512i; 8] = std::array::from_fn(|j| _mm512_permutexvar_epi8(bytes, _mm512_castpd_si512(x[j])));
            for half in 0..2 {
                // p[m]: words k = 4·half … 4·half + 3 of r[2m], r[2m + 1], in pairs.
                let p: [__m512i; 4] =
                    std::array::from_fn(|m| _mm512_permutex2var_epi64(r[2 * m], pairs[half], r[2 * m + 1]));
                for q in 0..2 {
                    // Words k = 4·half + 2q, + 1 of r[0 … 3] and of r[4 … 7].
                    let first = _mm512_permutex2var_epi64(p[0], quads[q], p[1]);
                    let second = _mm512_permutex2var_epi64(p[2], quads[q], p[3]);
                    for e in 0..2 {
                        let k = 4 * half + 2 * q + e;
                        let stream = _mm512_permutex2var_epi64(first, eights[e], second);
                        _mm512_storeu_si512(s[k * n + at..k * n + at + 64].as_mut_ptr().cast(), stream);
                    }
                }
            }
            at += 64;
        }
        for &x in blocks.remainder() {
            for (k, b) in x.to_bits().to_le_bytes().into_iter().enumerate() {
                s[k * n + at] = b;
            }
            rest_lo = if x < rest_lo { x } else { rest_lo };
            rest_hi = if x > rest_hi { x } else { rest_hi };
            seen |= !x.is_nan();
            at += 1;
        }
    }
    let (mut los, mut his) = ([rest_lo; 9], [rest_hi; 9]);
    _mm512_storeu_pd(los.as_mut_ptr(), lo);
    _mm512_storeu_pd(his.as_mut_ptr(), hi);
    bounds(&los, &his, seen)
}

#[inline(always)]
fn split_and_bounds_inline<V: AsRef<[f64]>>(values: &[V], s: &mut [u8]) -> Bounds {
    byte_stream_split(values, s);
    min_max(values)
}

/// The smallest and largest value ignoring NaN (`None` when every value is NaN or there is
/// none), a zero minimum as -0 and a zero maximum as +0 (the parquet crate's statistics).
#[inline(always)]
fn min_max<V: AsRef<[f64]>>(values: &[V]) -> (Option<f64>, Option<f64>) {
    // Four lanes of compare-and-select (a NaN never compares less or greater, so it is skipped).
    let (mut lo, mut hi) = ([f64::INFINITY; 4], [f64::NEG_INFINITY; 4]);
    let mut seen = false;
    for v in values.iter().map(AsRef::as_ref) {
        let mut quads = v.chunks_exact(4);
        for q in &mut quads {
            for l in 0..4 {
                lo[l] = if q[l] < lo[l] { q[l] } else { lo[l] };
                hi[l] = if q[l] > hi[l] { q[l] } else { hi[l] };
            }
        }
        for &x in quads.remainder() {
            lo[0] = if x < lo[0] { x } else { lo[0] };
            hi[0] = if x > hi[0] { x } else { hi[0] };
        }
        // ±inf alone leave a lane where it started: whether anything but NaN was seen.
        seen = seen || v.iter().any(|x| !x.is_nan());
    }
    bounds(&lo, &hi, seen)
}

/// The bounds from lanes of running minima `lo` and maxima `hi` ([`min_max`]), `seen`: whether
/// any value but NaN was seen. The order of the lanes does not matter (NaN is never kept, and
/// the sign of a zero is set at the end).
#[inline(always)]
fn bounds(lo: &[f64], hi: &[f64], seen: bool) -> Bounds {
    if !seen {
        return (None, None);
    }
    let lo = lo.iter().fold(f64::INFINITY, |a, &b| if b < a { b } else { a });
    let hi = hi.iter().fold(f64::NEG_INFINITY, |a, &b| if b > a { b } else { a });
    (Some(if lo == 0.0 { -0.0 } else { lo }), Some(if hi == 0.0 { 0.0 } else { hi }))
}

/// Writes the BYTE_STREAM_SPLIT encoding of the doubles (the slices in order, n in all) into
/// `s` (8n bytes, every one written): byte k of every value, little-endian, for k = 0 … 7 in
/// turn (one pass over the values per byte, which vectorises).
#[inline(always)]
fn byte_stream_split<V: AsRef<[f64]>>(values: &[V], s: &mut [u8]) {
    let n: usize = values.iter().map(|v| v.as_ref().len()).sum();
    assert_eq!(s.len(), 8 * n, "a byte-stream-split page holds 8 bytes per value");
    if n == 0 {
        return;
    }
    for (k, stream) in s.chunks_exact_mut(n).enumerate() {
        let mut at = 0;
        for v in values.iter().map(AsRef::as_ref) {
            for (d, x) in stream[at..at + v.len()].iter_mut().zip(v) {
                *d = (x.to_bits() >> (8 * k)) as u8;
            }
            at += v.len();
        }
    }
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
    let damaged = |what: String| {
        bad(format!(
            "{what}; a kill leaves only whole parts, so it was damaged after it was \
             written (remove it and the parts after it, then rerun to compute them again)"
        ))
    };
    let incomplete = |e: parquet::errors::ParquetError| damaged(format!("not a complete Parquet file ({e})"));
    let footer = ParquetMetaDataReader::new().parse_and_finish(&r).map_err(incomplete)?;
    let stored = footer
        .file_metadata()
        .key_value_metadata()
        .and_then(|m| m.iter().find(|x| x.key == CHECKSUM_KEY))
        .and_then(|x| x.value.clone());
    // Every part this format's writer makes carries the checksum: a part without one was
    // rewritten by another program (which can change any value, ids included, unseen).
    let Some(stored) = stored else {
        return Err(damaged(format!(
            "no {CHECKSUM_KEY} checksum in its metadata (every part rideopt writes has one, so another \
             program rewrote it)"
        )));
    };
    let mut h = twox_hash::XxHash64::with_seed(0);
    for rg in footer.row_groups() {
        for c in rg.columns() {
            let (start, len) = c.byte_range();
            h.write(&r.get_bytes(start, len as usize).map_err(incomplete)?);
        }
    }
    let found = format!("{:016x}", h.finish());
    if found != stored {
        return Err(damaged(format!(
            "its data does not match its checksum ({CHECKSUM_KEY} {stored}, the data gives {found})"
        )));
    }
    let f = SerializedFileReader::new(r).map_err(incomplete)?;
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

    /// Two parts of columns (256 + 44 rows): outputs with NaN, ±inf, ±0 and rows without
    /// outputs (`defined` 0), or (`all_failed`) no outputs at all.
    fn columns(plan: &Plan, all_failed: bool) -> Vec<BatchPart> {
        let layout = plan.layout();
        let mut parts = vec![BatchPart::default(), BatchPart::default()];
        for (k, part) in parts.iter_mut().enumerate() {
            part.cols.clear(layout);
            let ids = if k == 0 { 0..256u64 } else { 256..300 };
            for id in ids {
                let c = &mut part.cols;
                c.ids.push(id as i64);
                // Runs of 7 rows per scenario (crossing the parts' boundary), trains and tracks
                // alternating.
                c.scenarios.push(((id / 7) % 4) as u32);
                for (j, v) in c.vars.iter_mut().enumerate() {
                    v.push(1e3 * (id as f64 + 1.0) * (j as f64 + 0.5));
                }
                let defined = !all_failed && id % 7 != 3;
                c.defined.push(i16::from(defined));
                // Two failure texts, one longer than the crate's default statistics truncation.
                let failure = if id % 3 == 0 {
                    "failed: scenario not prepared: test".to_string()
                } else {
                    format!("failed: evaluation panicked: {}", "a long message ".repeat(6))
                };
                c.status.push((!defined).then_some(failure));
                if defined {
                    for (m, col) in c.outputs.iter_mut().enumerate() {
                        let x = match (id + m as u64) % 11 {
                            0 => f64::NAN,
                            1 => f64::INFINITY,
                            2 => -0.0,
                            3 => 0.0,
                            4 => f64::NEG_INFINITY,
                            _ => (id as f64 * 0.37 + m as f64).sin() * 10f64.powi((id % 5) as i32 - 2),
                        };
                        col.push(x);
                    }
                }
            }
        }
        parts
    }

    /// Bit patterns of the values read back (NaN compares equal to itself).
    fn bits(p: &Part) -> Vec<(String, Vec<Option<u64>>)> {
        p.values
            .iter()
            .map(|(n, v)| {
                let b = match v {
                    Values::Double(d) => d.iter().map(|x| x.map(f64::to_bits)).collect(),
                    Values::Int64(i) => i.iter().map(|&x| Some(x as u64)).collect(),
                    Values::Text(t) => t.iter().map(|x| Some(x.len() as u64)).collect(),
                };
                (n.clone(), b)
            })
            .collect()
    }

    /// Two trains × two tracks (four scenarios, as [`columns`] writes), a 3 × 3 damping grid.
    fn two_by_two_plan() -> Plan {
        let text = "name='d'\ntrains=['thalys','crh2']\nmethod='grid'\npoints=3\n[scenario]\n\
                    tracks=['german-low','german-high']\n\
                    [vars.c1z]\nmin=20e3\nmax=80e3\n[vars.c2z]\nmin=20e3\nmax=80e3\n";
        Plan::from_toml_str(text, "d.toml").unwrap()
    }

    #[test]
    fn the_fast_paths_write_what_the_crates_column_writer_writes() {
        let plan = two_by_two_plan();
        let enc = PartEncoder::new(&plan, plan.layout()).unwrap();
        for all_failed in [false, true] {
            let parts = columns(&plan, all_failed);
            let n = enc.layout().len();
            // Every column has its fast path (which the comparison below is of).
            for c in 0..n {
                let fast = enc.doubles(c, &parts).is_some() as u8
                    + enc.encode_ids(c, &parts).is_some() as u8
                    + enc.encode_strings(c, &parts).is_some() as u8;
                assert_eq!(fast, 1, "{}", enc.layout().columns()[c].name);
            }
            let fast: Vec<EncodedColumn> = (0..n).map(|c| enc.encode_column(c, &parts).unwrap()).collect();
            let generic: Vec<EncodedColumn> = (0..n).map(|c| enc.encode_column_generic(c, &parts).unwrap()).collect();
            let ids = 0..300;
            let a = Bytes::from(enc.write(Vec::new(), &fast, &ids).unwrap());
            let b = Bytes::from(enc.write(Vec::new(), &generic, &ids).unwrap());
            let (pa, pb) =
                (read_part(a.clone(), None, "fast").unwrap(), read_part(b.clone(), None, "generic").unwrap());
            assert_eq!(pa.rows, 300);
            assert_eq!(bits(&pa), bits(&pb), "values (all failed: {all_failed})");
            let (ma, mb) = (SerializedFileReader::new(a).unwrap(), SerializedFileReader::new(b).unwrap());
            let (ra, rb) = (ma.metadata().row_group(0), mb.metadata().row_group(0));
            for c in 0..n {
                let (ca, cb) = (ra.column(c), rb.column(c));
                let name = &enc.layout().columns()[c].name;
                // Debug shows -0 and +0 apart.
                assert_eq!(format!("{:?}", ca.statistics()), format!("{:?}", cb.statistics()), "statistics of {name}");
                assert_eq!(ca.num_values(), cb.num_values(), "{name}");
                assert_eq!(ca.compression(), cb.compression(), "{name}");
                assert_eq!(ca.encodings().collect::<Vec<_>>(), cb.encodings().collect::<Vec<_>>(), "{name}");
                assert_eq!(ca.page_encoding_stats(), cb.page_encoding_stats(), "{name}");
                assert_eq!(ca.dictionary_page_offset().is_some(), cb.dictionary_page_offset().is_some(), "{name}");
                assert_eq!(ca.unencoded_byte_array_data_bytes(), cb.unencoded_byte_array_data_bytes(), "{name}");
            }
            // Ids that are not consecutive take the crate's writer.
            let mut gap = parts.clone();
            gap[1].cols.ids[0] += 1;
            assert!(enc.encode_ids(0, &gap).is_none() && enc.encode_ids(0, &parts).is_some());
            if !all_failed {
                // The doubles' chunks are the fast path's (one page, zstd): smaller than plain.
                let c = enc.layout().output_columns().next().unwrap();
                assert!(ra.column(c).compressed_size() < 300 * 8, "{}", ra.column(c).compressed_size());
            }
        }
    }

    #[test]
    fn a_spliced_part_is_the_file_the_crate_writes_when_it_copies_the_chunks() {
        let plan = two_by_two_plan();
        let enc = PartEncoder::new(&plan, plan.layout()).unwrap();
        for all_failed in [false, true] {
            let parts = columns(&plan, all_failed);
            let cols: Vec<EncodedColumn> =
                (0..enc.layout().len()).map(|c| enc.encode_column(c, &parts).unwrap()).collect();
            let ids = 0..300;
            let spliced = enc.write(Vec::new(), &cols, &ids).unwrap();
            // The crate copying each chunk from its buffer, with the same footer keys.
            let mut f = SerializedFileWriter::new(Vec::new(), enc.root.clone(), enc.props.clone()).unwrap();
            let mut rg = f.next_row_group().unwrap();
            let mut h = twox_hash::XxHash64::with_seed(0);
            for col in &cols {
                let bytes = Bytes::from(col.segments.concat());
                rg.append_column(&bytes, col.close.clone()).unwrap();
                h.write(&bytes);
            }
            rg.close().unwrap();
            f.append_key_value_metadata(KeyValue::new("rideopt.cases".into(), "0..300".to_string()));
            f.append_key_value_metadata(KeyValue::new(CHECKSUM_KEY.into(), format!("{:016x}", h.finish())));
            let copied = f.into_inner().unwrap();
            assert_eq!(spliced.len(), copied.len());
            assert!(spliced == copied, "all failed: {all_failed}");
            assert_eq!(read_part(Bytes::from(spliced), None, "spliced").unwrap().rows, 300);
        }
        // With no column chunk at all, too.
        let none = enc.write(Vec::new(), &enc.encode(&[]).unwrap(), &(0..0)).unwrap();
        assert_eq!(read_part(Bytes::from(none), None, "empty").unwrap().rows, 0);
    }

    #[test]
    fn a_chunk_keeps_its_page_data_in_the_page_buffer_and_copies_the_rest() {
        let page = Bytes::from(vec![7u8; 100]);
        let pages = [page.clone()];
        let mut s = Segments::new(&pages);
        s.write_all(b"head").unwrap();
        s.write_all(&page[..60]).unwrap();
        s.write_all(&page[60..]).unwrap();
        s.write_all(&[7u8; 5]).unwrap();
        s.write_all(b"tail").unwrap();
        let out = s.finish();
        assert_eq!(out.concat(), [&b"head"[..], &[7; 105][..], b"tail"].concat());
        // The page's bytes are the page buffer's (two slices of it), the other writes one buffer.
        assert_eq!(out.len(), 4);
        assert_eq!((out[1].as_ptr(), out[2].as_ptr()), (page.as_ptr(), page[60..].as_ptr()));
        assert_eq!(&out[3][..], &[&[7u8; 5][..], b"tail"].concat()[..]);
    }

    #[test]
    fn a_part_without_its_checksum_is_refused() {
        // A part rewritten by another program without the key (which can then hold any ids or
        // values) is refused, as a changed byte is.
        let plan = two_by_two_plan();
        let enc = PartEncoder::new(&plan, plan.layout()).unwrap();
        let parts = columns(&plan, false);
        let cols: Vec<EncodedColumn> = (0..enc.layout().len()).map(|c| enc.encode_column(c, &parts).unwrap()).collect();
        let good = enc.write(Vec::new(), &cols, &(0..300)).unwrap();
        assert!(read_part(Bytes::from(good.clone()), None, "good").is_ok());
        // The key renamed in place (same length: the footer stays a valid Parquet footer).
        let at = good.windows(CHECKSUM_KEY.len()).position(|w| w == CHECKSUM_KEY.as_bytes()).unwrap();
        let mut renamed = good;
        renamed[at + CHECKSUM_KEY.len() - 1] = b'X';
        let e = read_part(Bytes::from(renamed), None, "p.parquet").unwrap_err().to_string();
        assert!(e.contains("p.parquet") && e.contains("no rideopt.xxh64 checksum"), "{e}");
    }

    #[test]
    fn definition_levels_are_rle_runs() {
        // Runs 3 × 1, 1 × 0, 200 × 1: headers 3<<1, 1<<1, 200<<1 = 400 (ULEB128 0x90 0x03).
        let ones = vec![1i16; 197];
        assert_eq!(rle_levels(&[&[1, 1, 1, 0, 1], &[1, 1], &ones]), vec![6, 1, 2, 0, 0x90, 0x03, 1]);
        assert_eq!(rle_levels(&[&[0], &[0, 0]]), vec![6, 0]);
        // Byte k of every value in turn.
        // (Buffers filled with 0xAA first: every byte is written.)
        let mut out = vec![0xAA; 16];
        byte_stream_split(&[&[f64::from_bits(0x0102030405060708)], &[f64::from_bits(0x1112131415161718)]], &mut out);
        assert_eq!(out, vec![8, 0x18, 7, 0x17, 6, 0x16, 5, 0x15, 4, 0x14, 3, 0x13, 2, 0x12, 1, 0x11]);
        // Slices of any length, and one value at a time, agree.
        let x: Vec<f64> = (0..61).map(|i| f64::from_bits(0x0123_4567_89ab_cdef_u64.wrapping_mul(i + 1))).collect();
        let (mut a, mut b) = (vec![0xAA; 8 * 61], vec![0xAA; 8 * 61]);
        byte_stream_split(&[&x[..29], &x[29..37], &x[37..]], &mut a);
        let singles: Vec<&[f64]> = x.chunks(1).collect();
        byte_stream_split(&singles, &mut b);
        assert_eq!(a, b);
        for (k, stream) in a.chunks(61).enumerate() {
            assert!(stream.iter().zip(&x).all(|(&s, v)| s == v.to_le_bytes()[k]));
        }
        // Every compiled variant writes the same bytes and bounds, on slices shorter and longer
        // than a block of 64 values, at any offset.
        let mut y: Vec<f64> = (0..421).map(|i| f64::from_bits(0x0123_4567_89ab_cdef_u64.wrapping_mul(i + 7))).collect();
        y[7] = f64::NAN;
        y[300] = f64::NAN;
        // Also NaN but for one -inf, and zeros of both signs only.
        let mut nans = vec![f64::NAN; 421];
        nans[100] = f64::NEG_INFINITY;
        let zeros: Vec<f64> = (0..421).map(|i| if i % 3 == 0 { -0.0 } else { 0.0 }).collect();
        for (y, cuts) in [
            (&y, vec![29]),
            (&y, vec![29, 200, 264]),
            (&y, vec![64, 128, 421]),
            (&y, vec![1, 2, 3, 67]),
            (&nans, vec![64, 300]),
            (&zeros, vec![10, 100]),
        ] {
            let ends: Vec<usize> = std::iter::once(0).chain(cuts).chain(std::iter::once(421)).collect();
            let slices: Vec<&[f64]> = ends.windows(2).map(|w| &y[w[0]..w[1]]).collect();
            // The reference: the one-slice split (byte k of every value in stream k) and bounds.
            let mut want = vec![0xAA; 8 * 421];
            byte_stream_split(&[&y[..]], &mut want);
            assert!(want
                .chunks(421)
                .enumerate()
                .all(|(k, st)| st.iter().zip(y.iter()).all(|(&b, v)| b == v.to_le_bytes()[k])));
            let want = (want, min_max(&[&y[..]]));
            for kernel in crate::response::simd::Kernel::VARIANTS {
                let mut c = vec![0xAA; 8 * 421];
                let (ran, bounds) = crate::response::simd::with_kernel(kernel, || split_and_bounds(&slices, &mut c));
                assert_eq!((c, bounds), want, "{ran:?} {ends:?}");
            }
            // The AVX-512 variant without VBMI (the kernel choice takes VBMI where the CPU has it).
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx512f") {
                let mut c = vec![0xAA; 8 * 421];
                // SAFETY: the CPU has AVX-512F.
                let bounds = unsafe { split_and_bounds_avx512(&slices, &mut c) };
                assert_eq!((c, bounds), want, "avx512f {ends:?}");
            }
        }
        assert_eq!(min_max(&[&[f64::INFINITY]]), (Some(f64::INFINITY), Some(f64::INFINITY)));
        assert_eq!(
            min_max(&[&[f64::NEG_INFINITY, f64::NAN, 1.0, 2.0, 3.0, -5.0]]),
            (Some(f64::NEG_INFINITY), Some(3.0))
        );
        assert_eq!(min_max(&[&[f64::NAN, 0.0, 2.0][..], &[-1.0, f64::NAN]]), (Some(-1.0), Some(2.0)));
        let (lo, hi) = min_max(&[&[0.0, -0.0]]);
        assert!(lo.unwrap().is_sign_negative() && hi.unwrap().is_sign_positive());
        assert_eq!(min_max(&[&[f64::NAN]]), (None, None));
    }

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
        assert!(e.contains("cases 20 to 29 missing"), "{e}");
        let e = scan_listing(&names(&[10..20, 15..25]), &(10..50), "cases").unwrap_err().to_string();
        assert!(e.contains("overlaps"), "{e}");
        assert!(scan_listing(&["notes.txt".into()], &(0..5), "cases").is_err());
        // Another shard's part copied in (it sorts first): that part alone is named for removal.
        let stray = part_name(&(0..10));
        let e = scan_listing(&names(&[0..10, 10..20, 20..30]), &(10..50), "cases").unwrap_err().to_string();
        assert!(e.contains(&format!("{stray} holds cases 0 to 9, outside this folder's cases 10 to 49")), "{e}");
        assert!(e.ends_with("remove it") && !e.contains("parts after it"), "{e}");
    }
}
