//! The header of a PCD file. In: the file's bytes. Out: a [`PcdHeader`]: how the records are
//! stored (`DATA`) and where they start, how many there are, their layout, and where in a record
//! the fields a point is made of sit (`x y z`, and `intensity`, `ring`, `time` or `t` when
//! present).
//!
//! The header is checked against itself here: one `SIZE`, `TYPE` and `COUNT` entry per field,
//! `WIDTH × HEIGHT` agreeing with `POINTS`, types the reader can decode. Whether the bytes after
//! the header hold that many records is the reader's check ([`super::read`]). Errors come from
//! the caller's `fmt_err(byte offset, message)`, so that they name the file.

use crate::error::{Error, Result};

/// How the records are stored (the `DATA` line).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum DataKind {
    Ascii,
    Binary,
    Compressed,
}

#[derive(Debug, Clone, Copy)]
pub(super) struct Field {
    /// Byte offset of the field inside a record (binary) / column of its first value (ascii).
    pub(super) offset: usize,
    pub(super) column: usize,
    pub(super) size: usize,
    pub(super) kind: u8,
    pub(super) count: usize,
}

/// The fields a point is read from; those that are optional give 0 when absent.
#[derive(Debug, Clone, Copy)]
pub(super) struct PointFields {
    pub(super) x: Field,
    pub(super) y: Field,
    pub(super) z: Field,
    pub(super) intensity: Option<Field>,
    pub(super) ring: Option<Field>,
    /// `time`, or else `t`.
    pub(super) time: Option<Field>,
}

/// A PCD header that agrees with itself.
#[derive(Debug, Clone, Copy)]
pub(super) struct PcdHeader {
    pub(super) data_kind: DataKind,
    /// Offset of the first byte after the `DATA` line.
    pub(super) data_start: usize,
    /// `POINTS`, or `WIDTH × HEIGHT` without it; at most `u32::MAX` (record indices are u32).
    pub(super) num_records: usize,
    /// Bytes of a binary record: the sum of `SIZE × COUNT`.
    pub(super) record_bytes: usize,
    /// Values on an ascii line: the sum of `COUNT`.
    pub(super) columns: usize,
    pub(super) fields: PointFields,
}

/// The callback that makes an error at a byte offset of the file.
pub(super) type FmtErr<'a> = dyn Fn(usize, String) -> Error + 'a;

/// The end of the line starting at `start`: the offset of its newline, or the end of `bytes`.
#[inline]
pub(super) fn line_end(bytes: &[u8], start: usize) -> usize {
    bytes[start..]
        .iter()
        .position(|&b| b == b'\n')
        .map(|e| start + e)
        .unwrap_or(bytes.len())
}

impl PcdHeader {
    /// Reads the header at the start of `bytes` and checks it against itself.
    pub(super) fn parse(bytes: &[u8], fmt_err: &FmtErr) -> Result<Self> {
        let (mut lines, data_kind, data_start) = HeaderLines::read(bytes, fmt_err)?;
        lines.check_entry_counts(fmt_err)?;
        let num_records = lines.record_count(fmt_err)?;
        let layout = lines.layout(fmt_err)?;
        let fields = lines.point_fields(&layout.fields, fmt_err)?;
        Ok(Self {
            data_kind,
            data_start,
            num_records,
            record_bytes: layout.record_bytes,
            columns: layout.columns,
            fields,
        })
    }
}

/// The header's keyword lines as written, before they are checked against each other.
struct HeaderLines {
    names: Vec<String>,
    sizes: Vec<usize>,
    types: Vec<u8>,
    counts: Vec<usize>,
    width: Option<usize>,
    height: usize,
    points: Option<usize>,
}

/// Where every field sits in a record, in header order.
struct RecordLayout {
    fields: Vec<Field>,
    record_bytes: usize,
    columns: usize,
}

impl HeaderLines {
    /// Reads the lines up to the `DATA` line: the lines, the data kind and the offset of the
    /// first byte after the header.
    fn read(bytes: &[u8], fmt_err: &FmtErr) -> Result<(Self, DataKind, usize)> {
        let mut lines = Self {
            names: Vec::new(),
            sizes: Vec::new(),
            types: Vec::new(),
            counts: Vec::new(),
            width: None,
            height: 1,
            points: None,
        };
        let mut pos = 0usize;
        loop {
            if pos >= bytes.len() {
                return Err(fmt_err(pos, "header ends before a DATA line".into()));
            }
            let end = line_end(bytes, pos);
            let line_start = pos;
            let line = std::str::from_utf8(&bytes[pos..end])
                .map_err(|_| fmt_err(line_start, "header line is not UTF-8 text".into()))?
                .trim();
            pos = (end + 1).min(bytes.len());
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            if let Some(data_kind) = lines.take(line, line_start, fmt_err)? {
                return Ok((lines, data_kind, pos));
            }
        }
    }

    /// Takes one keyword line starting at byte `line_start`; the `DATA` line, which ends the
    /// header, gives its data kind.
    fn take(
        &mut self,
        line: &str,
        line_start: usize,
        fmt_err: &FmtErr,
    ) -> Result<Option<DataKind>> {
        let mut it = line.split_whitespace();
        let key = it.next().unwrap_or("").to_ascii_uppercase();
        let vals: Vec<&str> = it.collect();
        let parse_usize = |v: &str| {
            v.parse::<usize>()
                .map_err(|_| fmt_err(line_start, format!("{key}: '{v}' is not a whole number")))
        };
        match key.as_str() {
            "VERSION" | "VIEWPOINT" => {}
            "FIELDS" | "COLUMNS" => self.names = vals.iter().map(|s| s.to_string()).collect(),
            "SIZE" => self.sizes = vals.iter().map(|v| parse_usize(v)).collect::<Result<_>>()?,
            "TYPE" => {
                self.types = vals
                    .iter()
                    .map(|v| match v.to_ascii_uppercase().as_str() {
                        "F" => Ok(b'F'),
                        "U" => Ok(b'U'),
                        "I" => Ok(b'I'),
                        _ => Err(fmt_err(line_start, format!("TYPE '{v}' is not F, U or I"))),
                    })
                    .collect::<Result<_>>()?
            }
            "COUNT" => self.counts = vals.iter().map(|v| parse_usize(v)).collect::<Result<_>>()?,
            "WIDTH" => self.width = Some(parse_usize(vals.first().copied().unwrap_or(""))?),
            "HEIGHT" => self.height = parse_usize(vals.first().copied().unwrap_or(""))?,
            "POINTS" => self.points = Some(parse_usize(vals.first().copied().unwrap_or(""))?),
            "DATA" => {
                return match vals.first().map(|s| s.to_ascii_lowercase()).as_deref() {
                    Some("ascii") => Ok(Some(DataKind::Ascii)),
                    Some("binary") => Ok(Some(DataKind::Binary)),
                    Some("binary_compressed") => Ok(Some(DataKind::Compressed)),
                    other => Err(fmt_err(
                        line_start,
                        format!(
                            "DATA '{}' is not ascii, binary or binary_compressed",
                            other.unwrap_or("")
                        ),
                    )),
                }
            }
            other => {
                return Err(fmt_err(
                    line_start,
                    format!("unknown header keyword '{other}'"),
                ))
            }
        }
        Ok(None)
    }

    /// One `SIZE`, `TYPE` and `COUNT` entry per field (`COUNT` defaults to 1 each).
    fn check_entry_counts(&mut self, fmt_err: &FmtErr) -> Result<()> {
        let names = &self.names;
        if self.counts.is_empty() {
            self.counts = vec![1; names.len()];
        }
        if names.is_empty() || self.sizes.len() != names.len() || self.types.len() != names.len() {
            return Err(fmt_err(
                0,
                format!(
                    "header declares {} FIELDS but {} SIZE and {} TYPE entries",
                    names.len(),
                    self.sizes.len(),
                    self.types.len()
                ),
            ));
        }
        if self.counts.len() != names.len() {
            return Err(fmt_err(
                0,
                format!(
                    "header declares {} FIELDS but {} COUNT entries",
                    names.len(),
                    self.counts.len()
                ),
            ));
        }
        Ok(())
    }

    /// The number of records, from `POINTS` and `WIDTH × HEIGHT`.
    fn record_count(&self, fmt_err: &FmtErr) -> Result<usize> {
        let height = self.height;
        // WIDTH × HEIGHT must not wrap and must agree with POINTS: a header that contradicts
        // itself is more likely corrupt than organised in some way we could guess.
        let organised = match self.width {
            Some(w) => Some(w.checked_mul(height).ok_or_else(|| {
                fmt_err(
                    0,
                    format!("WIDTH {w} × HEIGHT {height} overflows a record count"),
                )
            })?),
            None => None,
        };
        let num = match (self.points, organised) {
            (Some(p), Some(wh)) if p != wh => {
                return Err(fmt_err(
                    0,
                    format!(
                        "POINTS {p} differs from WIDTH {} × HEIGHT {height} = {wh}",
                        self.width.unwrap_or(0)
                    ),
                ))
            }
            (Some(p), _) => p,
            (None, Some(wh)) => wh,
            (None, None) => return Err(fmt_err(0, "header has neither POINTS nor WIDTH".into())),
        };
        // Record indices are stored as u32.
        if num > u32::MAX as usize {
            return Err(fmt_err(
                0,
                format!("POINTS {num} exceeds the {} records supported", u32::MAX),
            ));
        }
        Ok(num)
    }

    /// Where every field sits, after checking its type, size and count.
    fn layout(&self, fmt_err: &FmtErr) -> Result<RecordLayout> {
        let (names, sizes, types, counts) = (&self.names, &self.sizes, &self.types, &self.counts);
        let mut fields = Vec::with_capacity(names.len());
        let (mut offset, mut column) = (0usize, 0usize);
        for i in 0..names.len() {
            let ok = matches!(
                (types[i], sizes[i]),
                (b'F', 4 | 8) | (b'U' | b'I', 1 | 2 | 4 | 8)
            );
            if !ok {
                return Err(fmt_err(
                    0,
                    format!(
                        "field '{}' has unsupported TYPE {} SIZE {}",
                        names[i], types[i] as char, sizes[i]
                    ),
                ));
            }
            if counts[i] == 0 {
                return Err(fmt_err(
                    0,
                    format!("field '{}' has COUNT 0 (must be at least 1)", names[i]),
                ));
            }
            fields.push(Field {
                offset,
                column,
                size: sizes[i],
                kind: types[i],
                count: counts[i],
            });
            let too_big = || {
                fmt_err(
                    0,
                    format!("COUNT {} of field '{}' is too large", counts[i], names[i]),
                )
            };
            offset = sizes[i]
                .checked_mul(counts[i])
                .and_then(|b| offset.checked_add(b))
                .ok_or_else(too_big)?;
            column = column.checked_add(counts[i]).ok_or_else(too_big)?;
        }
        Ok(RecordLayout {
            fields,
            record_bytes: offset,
            columns: column,
        })
    }

    /// The fields points are read from, `fields` being the layout of [`Self::layout`].
    fn point_fields(&self, fields: &[Field], fmt_err: &FmtErr) -> Result<PointFields> {
        let names = &self.names;
        let find = |n: &str| names.iter().position(|f| f == n).map(|i| fields[i]);
        let (x, y, z) = match (find("x"), find("y"), find("z")) {
            (Some(x), Some(y), Some(z)) => (x, y, z),
            _ => {
                return Err(fmt_err(
                    0,
                    format!("FIELDS '{}' lack one of x, y, z", names.join(" ")),
                ))
            }
        };
        Ok(PointFields {
            x,
            y,
            z,
            intensity: find("intensity"),
            ring: find("ring"),
            time: find("time").or_else(|| find("t")),
        })
    }
}
