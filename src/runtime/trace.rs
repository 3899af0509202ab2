//! The per-tick trace: CSV (`trace.csv`, the default) or binary (`trace.bin`).
//!
//! CSV: one header row, then one row per tick. Numbers are written in Rust's shortest
//! round-trip form (scientific notation outside 1e-5 ≤ |x| < 1e15); a non-finite number is
//! written as an empty cell, so the file never contains `NaN` or `inf`. The last column,
//! `event`, holds the names of the events of that tick separated by `;`. A task with phases
//! has a `phase` column before it: the phase whose rows produced the tick's command.
//!
//! Binary ([`TraceFormat::Binary`]), for runs where formatting numbers would cost more than
//! the ticks themselves; all integers and floats little-endian:
//!
//! | bytes | content |
//! |---|---|
//! | 8 | magic `TASLTRC1` |
//! | 4 | `u32` N, the numeric columns including `time` |
//! | N × (4 + len) | each column name: `u32` byte length, then UTF-8 (`time` first) |
//! | per row: 8 N | the row's N numbers as `f64` (an empty CSV cell is NaN) |
//! | per row, with phases only: 4 + len | the active phase: `u32` byte length, then UTF-8 |
//! | per row: 4 + len | the row's events: `u32` byte length, then the names joined by `;` |
//!
//! A trace with phases starts with the magic `TASLTRC2` instead.
//!
//! [`read_binary_trace`] reads it back.

use super::runner::{Observer, RecordError};
use super::stepper::{Step, Stepper};
use crate::expr::{so3, AnyExpr, Type, Value, VarId};
use crate::solver::QpBackend;
use std::collections::HashSet;
use std::io::{self, Write};
use thiserror::Error;

/// Errors of the trace writer.
#[derive(Debug, Error)]
pub enum TraceError {
    /// Two columns would have the same name.
    #[error("trace column `{0}` would appear twice (rename the output or feature variable)")]
    DuplicateColumn(String),
    /// A column name contains a character that would break the CSV.
    #[error("trace column `{0}` contains a comma, quote or line break")]
    BadColumnName(String),
    /// A row has the wrong number of cells.
    #[error("trace row has {got} numeric cells, header has {expected}")]
    RowLength {
        /// Numeric columns in the header.
        expected: usize,
        /// Cells given.
        got: usize,
    },
    /// Writing failed.
    #[error("writing the trace: {0}")]
    Io(#[from] io::Error),
}

/// Errors reading a binary trace.
#[derive(Debug, Error, PartialEq, Eq)]
pub enum TraceReadError {
    /// The file does not start with the magic `TASLTRC1`.
    #[error("not a binary tasl trace (it does not start with TASLTRC1)")]
    NotBinaryTrace,
    /// The file ends inside the header or a row.
    #[error("binary trace truncated at byte {0}")]
    Truncated(usize),
    /// A column name or event text is not UTF-8.
    #[error("binary trace: text at byte {0} is not UTF-8")]
    BadText(usize),
}

/// How the trace is written.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum TraceFormat {
    /// Text, one row per line (`trace.csv`).
    #[default]
    Csv,
    /// Little-endian `f64` rows after a header of column names (`trace.bin`; see the module
    /// documentation).
    Binary,
}

impl TraceFormat {
    /// The file name `tasl run` writes in this format.
    pub fn file_name(self) -> &'static str {
        match self {
            TraceFormat::Csv => "trace.csv",
            TraceFormat::Binary => "trace.bin",
        }
    }
}

/// A binary trace read back: the header and the rows, numbers row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct BinaryTrace {
    /// Numeric column names, `time` first (no `event` column).
    pub columns: Vec<String>,
    /// `rows × columns.len()` numbers, row after row.
    pub values: Vec<f64>,
    /// Each row's events, joined by `;` (empty when none).
    pub events: Vec<String>,
    /// Each row's active phase, for a task with phases (empty otherwise).
    pub phases: Vec<String>,
}

impl BinaryTrace {
    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.events.len()
    }

    /// Row `r`'s numbers (`time` first).
    pub fn row(&self, r: usize) -> &[f64] {
        let n = self.columns.len();
        &self.values[r * n..(r + 1) * n]
    }
}

/// The magic at the start of a binary trace.
pub(crate) const BINARY_TRACE_MAGIC: &[u8; 8] = b"TASLTRC1";
/// First bytes of a binary trace whose rows also carry the active phase.
pub(crate) const BINARY_TRACE_MAGIC_PHASES: &[u8; 8] = b"TASLTRC2";

/// Reads a binary trace (the format is in the module documentation).
pub fn read_binary_trace(bytes: &[u8]) -> Result<BinaryTrace, TraceReadError> {
    struct Cursor<'a> {
        bytes: &'a [u8],
        at: usize,
    }
    impl Cursor<'_> {
        fn take(&mut self, n: usize) -> Result<&[u8], TraceReadError> {
            let end = self
                .at
                .checked_add(n)
                .filter(|&e| e <= self.bytes.len())
                .ok_or(TraceReadError::Truncated(self.bytes.len()))?;
            let s = &self.bytes[self.at..end];
            self.at = end;
            Ok(s)
        }
        fn u32(&mut self) -> Result<usize, TraceReadError> {
            let b = self.take(4)?;
            Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize)
        }
        fn text(&mut self) -> Result<String, TraceReadError> {
            let n = self.u32()?;
            let at = self.at;
            let b = self.take(n)?;
            String::from_utf8(b.to_vec()).map_err(|_| TraceReadError::BadText(at))
        }
    }
    let mut c = Cursor { bytes, at: 0 };
    let phased = match bytes.get(..8) {
        Some(m) if m == BINARY_TRACE_MAGIC => false,
        Some(m) if m == BINARY_TRACE_MAGIC_PHASES => true,
        _ => return Err(TraceReadError::NotBinaryTrace),
    };
    c.at = 8;
    let n = c.u32()?;
    // Each name takes at least its 4-byte length: a larger count is a corrupt file.
    if n > (bytes.len() - c.at) / 4 {
        return Err(TraceReadError::Truncated(bytes.len()));
    }
    let columns = (0..n).map(|_| c.text()).collect::<Result<Vec<_>, _>>()?;
    let (mut values, mut events, mut phases) = (Vec::new(), Vec::new(), Vec::new());
    while c.at < bytes.len() {
        for chunk in c.take(8 * n)?.chunks_exact(8) {
            values.push(f64::from_le_bytes(chunk.try_into().expect("8 bytes")));
        }
        if phased {
            phases.push(c.text()?);
        }
        events.push(c.text()?);
    }
    Ok(BinaryTrace {
        columns,
        values,
        events,
        phases,
    })
}

/// Column suffixes of a rotation (rotation vector, rad, base frame).
pub(crate) const ROTATION_SUFFIXES: [&str; 3] = ["rx", "ry", "rz"];
/// Column suffixes of a vector.
pub(crate) const VECTOR_SUFFIXES: [&str; 3] = ["x", "y", "z"];
/// Column suffixes of a frame: origin, then rotation vector.
pub(crate) const FRAME_SUFFIXES: [&str; 6] = ["x", "y", "z", "rx", "ry", "rz"];
/// Column suffixes of a twist: linear, then angular velocity.
pub(crate) const TWIST_SUFFIXES: [&str; 6] = ["vx", "vy", "vz", "wx", "wy", "wz"];
/// Column suffixes of a wrench: force, then torque.
pub(crate) const WRENCH_SUFFIXES: [&str; 6] = ["fx", "fy", "fz", "tx", "ty", "tz"];

/// Column names `name.suffix` for each suffix (just `name` for no suffixes).
pub fn expand(name: &str, suffixes: &[&str]) -> Vec<String> {
    if suffixes.is_empty() {
        vec![name.to_string()]
    } else {
        suffixes.iter().map(|s| format!("{name}.{s}")).collect()
    }
}

/// Column suffixes used for a value of type `ty`.
pub(crate) fn suffixes(ty: Type) -> &'static [&'static str] {
    match ty {
        Type::Scalar => &[],
        Type::Vector => &VECTOR_SUFFIXES,
        Type::Rotation => &ROTATION_SUFFIXES,
        Type::Frame => &FRAME_SUFFIXES,
        Type::Twist => &TWIST_SUFFIXES,
        Type::Wrench => &WRENCH_SUFFIXES,
    }
}

/// The trace columns of an output `name` of type `ty`.
pub fn value_columns(name: &str, ty: Type) -> Vec<String> {
    expand(name, suffixes(ty))
}

/// Append the trace cells of `v` (as many as [`value_columns`] gives for its type).
///
/// The cells are the expression layer's flat layout ([`Value::write_to`]) with two changes
/// for readability: a rotation is written as its rotation vector (log map, angle in [0, π]),
/// and a frame puts its origin before its rotation.
pub(crate) fn push_value_cells(v: &Value, out: &mut Vec<f64>) {
    let ty = v.ty();
    let mut flat = [0.0; 12];
    v.write_to(&mut flat);
    let log = |m: &[f64]| so3::log(&nalgebra::Matrix3::from_column_slice(m));
    match ty {
        Type::Rotation => out.extend(log(&flat[..9]).iter()),
        Type::Frame => {
            out.extend_from_slice(&flat[9..12]);
            out.extend(log(&flat[..9]).iter());
        }
        _ => out.extend_from_slice(&flat[..ty.value_len()]),
    }
}

/// The inverse of [`push_value_cells`]: the value of type `ty` from its trace cells (a rotation
/// from its rotation vector). Non-finite cells stay non-finite, so a consumer can refuse them.
pub(crate) fn value_from_cells(ty: Type, c: &[f64]) -> Value {
    let mut flat = [0.0; 12];
    // A non-finite rotation vector must stay non-finite so that the controller refuses it.
    let rot = |phi: &[f64], out: &mut [f64]| {
        let phi = nalgebra::Vector3::new(phi[0], phi[1], phi[2]);
        if phi.iter().all(|x| x.is_finite()) {
            out.copy_from_slice(so3::exp(&phi).as_slice());
        } else {
            out.fill(f64::NAN);
        }
    };
    match ty {
        Type::Rotation => rot(&c[..3], &mut flat[..9]),
        Type::Frame => {
            rot(&c[3..6], &mut flat[..9]);
            flat[9..12].copy_from_slice(&c[..3]);
        }
        _ => flat[..ty.value_len()].copy_from_slice(&c[..ty.value_len()]),
    }
    Value::read_from(ty, &flat)
}

/// Format one number for the trace; non-finite numbers become the empty string.
pub(crate) fn format_number(x: f64) -> String {
    let mut s = String::new();
    push_number(&mut s, x);
    s
}

/// Append one number as [`format_number`] writes it, without a temporary string (the trace
/// writes tens of thousands of cells a second).
///
/// The format is Rust's: `{}` (plain decimals) for `1e-5 ≤ |x| < 1e15`, `{:e}` (`1.5e-7`)
/// outside, both with the shortest digits that read back to the same `f64`. The digits come
/// from `zmij` (Schubfach, the shortest round-trip digits as the standard library's), about ten
/// times faster than `write!`; they are laid out here in the standard library's form, so the
/// output is byte for byte `format!("{x}")` / `format!("{x:e}")`.
pub(crate) fn push_number(out: &mut String, x: f64) {
    let mut o = Out {
        bytes: [0; 48],
        len: 0,
    };
    lay_out_number(x, &mut o);
    // ASCII by construction, so this never fails.
    if let Ok(text) = std::str::from_utf8(o.text()) {
        out.push_str(text);
    }
}

/// [`push_number`] onto bytes (the CSV rows are written as bytes: no UTF-8 check per cell).
fn push_number_bytes(out: &mut Vec<u8>, x: f64) {
    let mut o = Out {
        bytes: [0; 48],
        len: 0,
    };
    lay_out_number(x, &mut o);
    out.extend_from_slice(o.text());
}

/// Writes the text of `x` (see [`push_number`]) into `o`.
fn lay_out_number(x: f64, o: &mut Out) {
    if !x.is_finite() {
        return;
    }
    if x == 0.0 {
        o.put(b"0");
        return;
    }
    if has_short_decimal_near(x) {
        // A tie between two shortest candidates, or a candidate on the edge of the rounding
        // interval, can only arise here; zmij and the standard library may break those
        // differently, so these (rare) numbers take the standard library's path.
        use std::io::Write as _;
        let mut cursor = std::io::Cursor::new(&mut o.bytes[..]);
        let _ = if (1e-5..1e15).contains(&x.abs()) {
            write!(cursor, "{x}")
        } else {
            write!(cursor, "{x:e}")
        };
        o.len = cursor.position() as usize;
        return;
    }
    let mut buffer = zmij::Buffer::new();
    let text = buffer.format_finite(x).as_bytes();
    let (negative, text) = match text.split_first() {
        Some((b'-', rest)) => (true, rest),
        _ => (false, text),
    };
    // zmij writes `d.ddd`, `ddd.d`, `0.000ddd` or `d.ddde±XX`: take the digits and the decimal
    // exponent `point` with x = 0.d₁d₂… × 10^point.
    let (mantissa, exponent) = match text.iter().position(|&c| c == b'e') {
        Some(i) => (&text[..i], parse_exponent(&text[i + 1..])),
        None => (text, 0),
    };
    let mut digits = [0u8; 32];
    let mut len = 0;
    let mut before_point = None;
    for &c in mantissa {
        if c == b'.' {
            before_point = Some(len);
        } else if len < digits.len() {
            digits[len] = c;
            len += 1;
        }
    }
    let mut point = before_point.unwrap_or(len) as i32 + exponent;
    let leading = digits[..len].iter().take_while(|&&c| c == b'0').count();
    point -= leading as i32;
    let digits = &digits[leading..len];
    let trailing = digits.iter().rev().take_while(|&&c| c == b'0').count();
    let digits = &digits[..digits.len() - trailing];
    if negative {
        o.put(b"-");
    }
    if (1e-5..1e15).contains(&x.abs()) {
        let nd = digits.len() as i32;
        if point <= 0 {
            o.put(b"0.");
            o.zeros(-point);
            o.put(digits);
        } else if point >= nd {
            o.put(digits);
            o.zeros(point - nd);
        } else {
            o.put(&digits[..point as usize]);
            o.put(b".");
            o.put(&digits[point as usize..]);
        }
    } else {
        o.put(&digits[..1]);
        if digits.len() > 1 {
            o.put(b".");
            o.put(&digits[1..]);
        }
        o.put(b"e");
        let e = point - 1;
        if e < 0 {
            o.put(b"-");
        }
        let mut buf = [0u8; 4];
        let mut k = buf.len();
        let mut m = e.unsigned_abs();
        loop {
            k -= 1;
            buf[k] = b'0' + (m % 10) as u8;
            m /= 10;
            if m == 0 {
                break;
            }
        }
        o.put(&buf[k..]);
    }
}

/// A number's text being laid out in a stack buffer, to be appended at once (at most 25
/// bytes: 17 digits, a sign, a point and `0.0000` or an exponent).
struct Out {
    bytes: [u8; 48],
    len: usize,
}

impl Out {
    fn text(&self) -> &[u8] {
        &self.bytes[..self.len]
    }

    fn put(&mut self, s: &[u8]) {
        let end = (self.len + s.len()).min(self.bytes.len());
        self.bytes[self.len..end].copy_from_slice(&s[..end - self.len]);
        self.len = end;
    }

    fn zeros(&mut self, n: i32) {
        let end = (self.len + n.max(0) as usize).min(self.bytes.len());
        self.bytes[self.len..end].fill(b'0');
        self.len = end;
    }
}

/// Whether `x`, or a midpoint between `x` and a neighbouring `f64` (an end of the interval
/// that reads back as `x`), is exactly a decimal of at most 18 significant digits.
///
/// Shortest round-trip algorithms agree on the digits (the shortest string that reads back,
/// and of those the nearest to `x`) except where two candidates are equally near, or one lies
/// exactly on an end of the interval. A tie between two n-digit candidates puts `x` exactly
/// on the (n+1)-digit decimal between them, and an end of the interval is such a midpoint;
/// n ≤ 17, so outside these values the digits are unique.
fn has_short_decimal_near(x: f64) -> bool {
    let bits = x.to_bits();
    let raw_exp = ((bits >> 52) & 0x7ff) as i32;
    let frac = bits & ((1u64 << 52) - 1);
    // x = m · 2^e exactly.
    let (m, e) = if raw_exp == 0 {
        (frac, -1074)
    } else {
        (frac | (1u64 << 52), raw_exp - 1075)
    };
    if e < -2 {
        // The midpoints (2m ± 1) · 2^(e−1) and (4m − 1) · 2^(e−2) have an odd part above
        // 2^53 (or m is subnormal and e = −1074), times 5^(1−e) ≥ 5⁴: more than 18 digits.
        // Only x itself can be short (the common case, checked without u128 work when not).
        let tz = m.trailing_zeros() as i32;
        let k = -(e + tz);
        if k <= 0 {
            // An integer below 2^50.
            return true;
        }
        return k <= 25 && u128::from(m >> tz) * 5u128.pow(k as u32) < 1_000_000_000_000_000_000;
    }
    // x, the midpoints to either neighbour, and the nearer lower one at a power of two,
    // all as M · 2^(e − 2).
    let m4 = u128::from(m) << 2;
    [m4 - 2, m4 - 1, m4, m4 + 2]
        .into_iter()
        .any(|mm| is_short_decimal(mm, e - 2))
}

/// Whether `mm · 2^e` (mm > 0) is a decimal of at most 18 significant digits.
fn is_short_decimal(mut mm: u128, mut e: i32) -> bool {
    const LIMIT: u128 = 1_000_000_000_000_000_000;
    if mm == 0 {
        return true;
    }
    let tz = mm.trailing_zeros();
    mm >>= tz;
    e += tz as i32;
    if e < 0 {
        // mm / 2^k = mm · 5^k / 10^k, and mm · 5^k is odd: no trailing zeros to drop.
        let k = (-e) as u32;
        if k > 27 {
            return false;
        }
        mm.checked_mul(5u128.pow(k)).is_some_and(|v| v < LIMIT)
    } else {
        // An integer: its trailing zeros pair factors 5 of mm with the 2^e.
        let mut twos = e as u32;
        while twos > 0 && mm.is_multiple_of(5) {
            mm /= 5;
            twos -= 1;
        }
        twos < 64 && mm.checked_mul(1u128 << twos).is_some_and(|v| v < LIMIT)
    }
}

/// The exponent after zmij's `e`: an optional sign and decimal digits.
fn parse_exponent(s: &[u8]) -> i32 {
    let (sign, digits) = match s.split_first() {
        Some((b'-', rest)) => (-1, rest),
        Some((b'+', rest)) => (1, rest),
        _ => (1, s),
    };
    sign * digits
        .iter()
        .fold(0i32, |acc, &c| acc * 10 + i32::from(c - b'0'))
}

/// Name of the trace column holding the active phase (tasks with phases only).
pub(crate) const PHASE_COLUMN: &str = "phase";

fn push_u32(out: &mut Vec<u8>, n: usize) {
    // Column counts and names are far below 4 GiB (the task file itself is capped at 1 MiB).
    out.extend_from_slice(&(n as u32).to_le_bytes());
}

/// Streams the trace to a writer.
pub(crate) struct TraceWriter<W: Write> {
    out: W,
    columns: usize,
    format: TraceFormat,
    /// Whether the rows have a `phase` column (before `event`).
    phase_column: bool,
    /// The row being written (either format).
    bytes: Vec<u8>,
}

impl<W: Write> TraceWriter<W> {
    #[cfg(test)]
    /// Write the CSV header: `time`, the given numeric columns, then `event`.
    pub fn new(out: W, columns: &[String]) -> Result<Self, TraceError> {
        Self::with_format(out, columns, TraceFormat::Csv)
    }

    #[cfg(test)]
    /// Write the header in `format`: `time`, the given numeric columns, then (CSV) `event`.
    pub fn with_format(
        out: W,
        columns: &[String],
        format: TraceFormat,
    ) -> Result<Self, TraceError> {
        Self::with_phases(out, columns, format, false)
    }

    #[cfg(test)]
    /// Write the CSV header: `time`, the given numeric columns, then `phase` (the active
    /// phase's name, when `phase_column`) and `event`.
    pub fn with_phase_column(
        out: W,
        columns: &[String],
        phase_column: bool,
    ) -> Result<Self, TraceError> {
        Self::with_phases(out, columns, TraceFormat::Csv, phase_column)
    }

    /// Write the header in `format`, with the rows carrying the active phase when
    /// `phase_column` (a `phase` column in CSV, a per-row string in binary).
    pub(crate) fn with_phases(
        mut out: W,
        columns: &[String],
        format: TraceFormat,
        phase_column: bool,
    ) -> Result<Self, TraceError> {
        let mut seen = HashSet::new();
        let phase = phase_column.then_some(PHASE_COLUMN);
        for c in ["time", "event"]
            .iter()
            .copied()
            .chain(phase)
            .chain(columns.iter().map(String::as_str))
        {
            if c.contains([',', '"', '\n', '\r']) {
                return Err(TraceError::BadColumnName(c.to_string()));
            }
            if !seen.insert(c) {
                return Err(TraceError::DuplicateColumn(c.to_string()));
            }
        }
        let mut line = String::from("time");
        let mut bytes = Vec::new();
        match format {
            TraceFormat::Csv => {
                for c in columns {
                    line.push(',');
                    line.push_str(c);
                }
                if phase_column {
                    line.push(',');
                    line.push_str(PHASE_COLUMN);
                }
                line.push_str(",event\n");
                out.write_all(line.as_bytes())?;
            }
            TraceFormat::Binary => {
                bytes.extend_from_slice(if phase_column {
                    BINARY_TRACE_MAGIC_PHASES
                } else {
                    BINARY_TRACE_MAGIC
                });
                push_u32(&mut bytes, columns.len() + 1);
                for c in std::iter::once("time").chain(columns.iter().map(String::as_str)) {
                    push_u32(&mut bytes, c.len());
                    bytes.extend_from_slice(c.as_bytes());
                }
                out.write_all(&bytes)?;
            }
        }
        Ok(TraceWriter {
            out,
            columns: columns.len(),
            format,
            phase_column,
            bytes,
        })
    }

    #[cfg(test)]
    /// Write one row: time, numeric cells (same order as the header), events.
    pub fn row(&mut self, time: f64, cells: &[f64], events: &[&str]) -> Result<(), TraceError> {
        self.row_in_phase(time, cells, None, events)
    }

    /// Write one row: time, numeric cells (same order as the header), the phase (written only
    /// when the header has a `phase` column), events.
    pub(crate) fn row_in_phase(
        &mut self,
        time: f64,
        cells: &[f64],
        phase: Option<&str>,
        events: &[&str],
    ) -> Result<(), TraceError> {
        if cells.len() != self.columns {
            return Err(TraceError::RowLength {
                expected: self.columns,
                got: cells.len(),
            });
        }
        if self.format == TraceFormat::Binary {
            self.bytes.clear();
            for x in std::iter::once(time).chain(cells.iter().copied()) {
                self.bytes.extend_from_slice(&x.to_le_bytes());
            }
            if self.phase_column {
                let name = phase.unwrap_or("");
                push_u32(&mut self.bytes, name.len());
                self.bytes.extend_from_slice(name.as_bytes());
            }
            let len_at = self.bytes.len();
            push_u32(&mut self.bytes, 0);
            for (i, e) in events.iter().enumerate() {
                if i > 0 {
                    self.bytes.push(b';');
                }
                self.bytes.extend(
                    e.bytes()
                        .filter(|c| !matches!(c, b',' | b';' | b'"' | b'\n' | b'\r')),
                );
            }
            let len = (self.bytes.len() - len_at - 4) as u32;
            self.bytes[len_at..len_at + 4].copy_from_slice(&len.to_le_bytes());
            self.out.write_all(&self.bytes)?;
            return Ok(());
        }
        let line = &mut self.bytes;
        line.clear();
        push_number_bytes(line, time);
        for &c in cells {
            line.push(b',');
            push_number_bytes(line, c);
        }
        if self.phase_column {
            line.push(b',');
            // Phase names are identifiers.
            line.extend_from_slice(phase.unwrap_or("").as_bytes());
        }
        line.push(b',');
        for (i, e) in events.iter().enumerate() {
            if i > 0 {
                line.push(b';');
            }
            // Event names are identifiers; strip anything that could break the row anyway
            // (ASCII bytes, so never part of a multi-byte character).
            line.extend(
                e.bytes()
                    .filter(|c| !matches!(c, b',' | b';' | b'"' | b'\n' | b'\r')),
            );
        }
        line.push(b'\n');
        self.out.write_all(line)?;
        Ok(())
    }

    /// Flush and return the underlying writer.
    pub fn finish(mut self) -> Result<W, TraceError> {
        self.out.flush()?;
        Ok(self.out)
    }
}

/// Trace columns for a run: `q.<joint>` for every joint, then `qdot.<joint>`, then every
/// feature's value, then every feature's `.dot`, then the outputs (expanded by type; an output
/// whose column would clash with an earlier one is written as `out.<name>`). A task with
/// phases also gets the text column `phase` before `event` ([`TraceWriter::with_phase_column`]).
pub fn trace_columns(
    task: &crate::task::Task,
    joints: &[(String, VarId)],
    features: &[(String, VarId)],
) -> Vec<String> {
    let mut cols = Vec::new();
    cols.extend(joints.iter().map(|(n, _)| format!("q.{n}")));
    cols.extend(joints.iter().map(|(n, _)| format!("qdot.{n}")));
    cols.extend(features.iter().map(|(n, _)| n.clone()));
    cols.extend(features.iter().map(|(n, _)| format!("{n}.dot")));
    // An output named like a joint/feature column (e.g. `output xi = xi`) gets an `out.`
    // prefix instead of failing the run.
    let taken: HashSet<String> = cols.iter().cloned().collect();
    let phased = task.phases().is_some();
    for o in task.outputs() {
        let c = value_columns(&o.name, o.expr.ty());
        if c.iter().any(|c| {
            taken.contains(c) || c == "time" || c == "event" || (phased && c == PHASE_COLUMN)
        }) {
            cols.extend(value_columns(&format!("out.{}", o.name), o.expr.ty()));
        } else {
            cols.extend(c);
        }
    }
    cols
}

/// Observer writing one trace row per step: positions the step saw, velocities it commanded
/// (zero after a failure), outputs (empty cells when not evaluated) and events.
pub struct TraceRecorder<W: Write> {
    writer: TraceWriter<W>,
    joints: Vec<VarId>,
    features: Vec<VarId>,
    outputs: Vec<AnyExpr>,
    cells: Vec<f64>,
}

impl<W: Write> TraceRecorder<W> {
    /// Writes the CSV header (see [`trace_columns`]) for the stepper's joints and `features`.
    pub fn new<B: QpBackend>(
        out: W,
        stepper: &Stepper<B>,
        features: &[(String, VarId)],
    ) -> Result<TraceRecorder<W>, TraceError> {
        Self::with_format(out, stepper, features, TraceFormat::Csv)
    }

    /// Writes the header (see [`trace_columns`]) in `format`.
    pub fn with_format<B: QpBackend>(
        out: W,
        stepper: &Stepper<B>,
        features: &[(String, VarId)],
        format: TraceFormat,
    ) -> Result<TraceRecorder<W>, TraceError> {
        let task = stepper.controller().task();
        let columns = trace_columns(task, stepper.joints(), features);
        Ok(TraceRecorder {
            writer: TraceWriter::with_phases(out, &columns, format, task.phases().is_some())?,
            joints: stepper.joints().iter().map(|(_, v)| *v).collect(),
            features: features.iter().map(|(_, v)| *v).collect(),
            outputs: task.outputs().iter().map(|o| o.expr).collect(),
            cells: Vec::with_capacity(columns.len()),
        })
    }

    /// Flushes and returns the writer.
    pub fn finish(self) -> Result<W, TraceError> {
        self.writer.finish()
    }
}

impl<W: Write, B: QpBackend> Observer<B> for TraceRecorder<W> {
    fn step(&mut self, stepper: &Stepper<B>, step: &Step) -> Result<(), RecordError> {
        let pos = stepper.controller().positions();
        let vel = stepper.velocities();
        let evaluated = stepper.evaluated();
        self.cells.clear();
        self.cells
            .extend(self.joints.iter().map(|v| pos[v.index()]));
        self.cells
            .extend(self.joints.iter().map(|v| vel[v.index()]));
        self.cells
            .extend(self.features.iter().map(|v| pos[v.index()]));
        self.cells
            .extend(self.features.iter().map(|v| vel[v.index()]));
        let ctrl = stepper.controller();
        for (k, &o) in self.outputs.iter().enumerate() {
            let before = self.cells.len();
            push_value_cells(&stepper.value(o), &mut self.cells);
            // Not evaluated this tick, or an output of another phase: empty cells rather
            // than values that mean nothing now.
            if !evaluated || !ctrl.output_active(k) {
                self.cells[before..].iter_mut().for_each(|c| *c = f64::NAN);
            }
        }
        let events: Vec<&str> = stepper.events().collect();
        self.writer
            .row_in_phase(step.time, &self.cells, ctrl.phase_name(), &events)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The trace's number format as the standard library writes it (what `push_number` wrote
    /// before it used zmij's digits).
    fn std_format(x: f64) -> String {
        if !x.is_finite() {
            String::new()
        } else if x == 0.0 {
            "0".into()
        } else if (1e-5..1e15).contains(&x.abs()) {
            format!("{x}")
        } else {
            format!("{x:e}")
        }
    }

    #[test]
    fn numbers_are_written_byte_for_byte_as_the_standard_library_writes_them() {
        let mut rng = crate::support::random::SplitMix64::new(12);
        let mut values = vec![
            0.0,
            -0.0,
            1.0,
            -1.0,
            0.1,
            1.0 / 3.0,
            1e-5,
            1e15,
            1e300,
            -1e-300,
            1e-300,
            f64::MIN_POSITIVE,
            5e-324,
            -5e-324,
            f64::MAX,
            f64::MIN,
            f64::EPSILON,
            9007199254740993.0,
            123456789012345.0,
            999999999999999.9,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        // Both ends of the plain range, one ulp either side.
        for b in [1e-5f64, 1e15] {
            for k in 1..4u64 {
                values.push(f64::from_bits(b.to_bits() + k));
                values.push(f64::from_bits(b.to_bits() - k));
            }
        }
        for _ in 0..200_000 {
            // Any bit pattern: every exponent, subnormals, NaNs.
            values.push(f64::from_bits(rng.next_u64()));
            // Log-uniform over the whole range, either sign.
            let x = 10f64.powf(rng.range(-323.0, 308.0));
            values.push(if rng.uniform() < 0.5 { -x } else { x });
            // Integers, and short decimals as a sensor or a gain would give.
            values.push((rng.next_u64() >> rng.range(0.0, 60.0) as u32) as f64);
            values.push((rng.range(-1e4, 1e4) * 1e3).round() / 1e3);
            // Exact short decimals of 16–18 digits, where two shortest candidates can tie
            // (1e15 + 0.25 has both …0002e15 and …0003e15 at 17 digits).
            let big = rng.range(1e14, 1e17).round();
            for frac in [0.125, 0.25, 0.5, 0.75] {
                values.push(big + frac);
            }
            // Powers of two and their neighbours (the interval is lopsided below them).
            let p2 = 2f64
                .powi(rng.range(-1070.0, 1023.0) as i32)
                .max(f64::MIN_POSITIVE);
            for x in [
                p2,
                f64::from_bits(p2.to_bits() + 1),
                f64::from_bits(p2.to_bits() - 1),
            ] {
                values.push(x);
            }
        }
        let mut out = String::new();
        for x in values {
            out.clear();
            push_number(&mut out, x);
            assert_eq!(out, std_format(x), "{:#018x}", x.to_bits());
            assert_eq!(format_number(x), out);
        }
    }

    #[test]
    fn cells_read_back_to_the_value() {
        use nalgebra::Vector3;
        let r = so3::exp(&Vector3::new(0.3, -1.2, 0.7));
        let values = [
            Value::Scalar(-2.5),
            Value::Vector(Vector3::new(1.0, 2.0, 3.0)),
            Value::Rotation(r),
            Value::Frame {
                rotation: r,
                origin: Vector3::new(-0.1, 0.2, 0.3),
            },
            Value::Twist {
                linear: Vector3::new(1.0, 0.0, -1.0),
                angular: Vector3::new(0.5, 0.25, 0.125),
            },
            Value::Wrench {
                force: Vector3::new(3.0, 2.0, 1.0),
                torque: Vector3::new(-1.0, -2.0, -3.0),
            },
        ];
        for v in values {
            let mut cells = Vec::new();
            push_value_cells(&v, &mut cells);
            assert_eq!(cells.len(), suffixes(v.ty()).len().max(1));
            let back = value_from_cells(v.ty(), &cells).to_flat();
            let err = back
                .iter()
                .zip(v.to_flat())
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(err < 1e-14, "{v:?}: {err}");
        }
        let nan = value_from_cells(Type::Rotation, &[f64::NAN, 0.0, 0.0]);
        assert!(!nan.is_finite());
    }

    #[test]
    fn numbers_round_trip_and_never_nan() {
        for x in [0.001, -1.5, 1e-20, 3.0e17, 0.1 + 0.2, -7.25e-6, 123456.789] {
            let s = format_number(x);
            assert_eq!(s.parse::<f64>().unwrap(), x, "{s}");
        }
        assert_eq!(format_number(0.0), "0");
        assert_eq!(format_number(-0.0), "0");
        assert_eq!(format_number(f64::NAN), "");
        assert_eq!(format_number(f64::INFINITY), "");
        assert_eq!(format_number(f64::NEG_INFINITY), "");
    }

    #[test]
    fn writes_header_and_rows() {
        let cols: Vec<String> = ["q.a".to_string()]
            .into_iter()
            .chain(expand("p", &VECTOR_SUFFIXES))
            .collect();
        let mut w = TraceWriter::new(Vec::new(), &cols).unwrap();
        w.row(0.0, &[1.0, 2.0, f64::NAN, 4.0], &[]).unwrap();
        w.row(0.001, &[1.5, 2.0, 3.0, 4.0], &["a", "b"]).unwrap();
        assert!(matches!(
            w.row(0.002, &[1.0], &[]),
            Err(TraceError::RowLength {
                expected: 4,
                got: 1
            })
        ));
        let text = String::from_utf8(w.finish().unwrap()).unwrap();
        assert_eq!(
            text,
            "time,q.a,p.x,p.y,p.z,event\n0,1,2,,4,\n0.001,1.5,2,3,4,a;b\n"
        );
    }

    #[test]
    fn the_phase_column_comes_before_the_events() {
        let cols = vec!["q.a".to_string()];
        let mut w = TraceWriter::with_phase_column(Vec::new(), &cols, true).unwrap();
        w.row_in_phase(0.0, &[1.0], Some("approach"), &[]).unwrap();
        w.row_in_phase(0.001, &[2.0], Some("press"), &["approach->press"])
            .unwrap();
        let text = String::from_utf8(w.finish().unwrap()).unwrap();
        assert_eq!(
            text,
            "time,q.a,phase,event\n0,1,approach,\n0.001,2,press,approach->press\n"
        );
        let clash = vec!["phase".to_string()];
        assert!(matches!(
            TraceWriter::with_phase_column(Vec::new(), &clash, true),
            Err(TraceError::DuplicateColumn(c)) if c == "phase"
        ));
        // Without phases the column is neither written nor reserved.
        assert!(TraceWriter::new(Vec::new(), &clash).is_ok());
        // The binary trace carries the same phases.
        let mut b = TraceWriter::with_phases(Vec::new(), &cols, TraceFormat::Binary, true).unwrap();
        b.row_in_phase(0.0, &[1.0], Some("approach"), &[]).unwrap();
        b.row_in_phase(0.001, &[2.0], Some("press"), &["approach->press"])
            .unwrap();
        let read = read_binary_trace(&b.finish().unwrap()).unwrap();
        assert_eq!(read.phases, ["approach", "press"]);
        assert_eq!(read.events, ["", "approach->press"]);
        assert_eq!(read.row(1), &[0.001, 2.0]);
    }

    /// The binary trace holds the same numbers as the CSV one (bit for bit, where the CSV
    /// round-trips them), with NaN for the CSV's empty cells, and the same events.
    #[test]
    fn binary_rows_read_back_as_the_csv_rows() {
        let cols: Vec<String> = ["q.a".to_string()]
            .into_iter()
            .chain(expand("p", &VECTOR_SUFFIXES))
            .collect();
        let rows: [(f64, [f64; 4], &[&str]); 3] = [
            (0.0, [1.0, 2.0, f64::NAN, 4.0], &[]),
            (
                0.001,
                [1.5, 0.1 + 0.2, -3.0e-300, f64::INFINITY],
                &["a", "b"],
            ),
            (0.002, [-0.0, 1e17, 7.25e-6, 123456.789], &["x;y"]),
        ];
        let mut csv = TraceWriter::new(Vec::new(), &cols).unwrap();
        let mut bin = TraceWriter::with_format(Vec::new(), &cols, TraceFormat::Binary).unwrap();
        for (t, cells, events) in &rows {
            csv.row(*t, cells, events).unwrap();
            bin.row(*t, cells, events).unwrap();
        }
        let text = String::from_utf8(csv.finish().unwrap()).unwrap();
        let read = read_binary_trace(&bin.finish().unwrap()).unwrap();
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        assert_eq!(read.columns, header[..header.len() - 1]);
        assert_eq!(read.rows(), rows.len());
        for (r, line) in lines.enumerate() {
            let cells: Vec<&str> = line.split(',').collect();
            let (numbers, event) = cells.split_at(cells.len() - 1);
            for (k, cell) in numbers.iter().enumerate() {
                let x = read.row(r)[k];
                if cell.is_empty() {
                    assert!(!x.is_finite(), "row {r}, column {k}: {x}");
                } else {
                    assert_eq!(cell.parse::<f64>().unwrap(), x, "row {r}, column {k}");
                }
            }
            assert_eq!(read.events[r], event[0]);
        }
        assert_eq!(read.row(2)[1].to_bits(), (-0.0f64).to_bits());
        assert!(read.row(0)[3].is_nan());
    }

    #[test]
    fn a_corrupt_binary_trace_is_an_error() {
        let cols = vec!["s".to_string()];
        let mut w = TraceWriter::with_format(Vec::new(), &cols, TraceFormat::Binary).unwrap();
        w.row(0.0, &[1.0], &["e"]).unwrap();
        let bytes = w.finish().unwrap();
        assert!(read_binary_trace(&bytes).is_ok());
        for cut in [0, 7, 9, 14, bytes.len() - 1] {
            assert!(read_binary_trace(&bytes[..cut]).is_err(), "cut at {cut}");
        }
        assert_eq!(
            read_binary_trace(b"time,s,event\n"),
            Err(TraceReadError::NotBinaryTrace)
        );
        let mut huge = BINARY_TRACE_MAGIC.to_vec();
        huge.extend_from_slice(&u32::MAX.to_le_bytes());
        assert!(matches!(
            read_binary_trace(&huge),
            Err(TraceReadError::Truncated(_))
        ));
    }

    #[test]
    fn rejects_duplicate_and_bad_columns() {
        let dup = vec!["s".to_string(), "s".to_string()];
        assert!(matches!(
            TraceWriter::new(Vec::new(), &dup),
            Err(TraceError::DuplicateColumn(c)) if c == "s"
        ));
        let reserved = vec!["time".to_string()];
        assert!(matches!(
            TraceWriter::new(Vec::new(), &reserved),
            Err(TraceError::DuplicateColumn(_))
        ));
        let comma = vec!["a,b".to_string()];
        assert!(matches!(
            TraceWriter::new(Vec::new(), &comma),
            Err(TraceError::BadColumnName(_))
        ));
    }

    #[test]
    fn value_cells_match_columns() {
        use nalgebra::{Matrix3, Vector3};
        let r = so3::axis_angle(&Vector3::new(0.0, 0.0, 1.0), 0.5);
        let values = [
            Value::Scalar(1.0),
            Value::Vector(Vector3::new(1.0, 2.0, 3.0)),
            Value::Rotation(r),
            Value::Frame {
                rotation: r,
                origin: Vector3::new(0.1, 0.2, 0.3),
            },
            Value::Twist {
                linear: Vector3::x(),
                angular: Vector3::y(),
            },
            Value::Wrench {
                force: Vector3::z(),
                torque: Vector3::x(),
            },
        ];
        for v in &values {
            let mut cells = Vec::new();
            push_value_cells(v, &mut cells);
            assert_eq!(
                cells.len(),
                value_columns("o", v.ty()).len(),
                "{:?}",
                v.ty()
            );
        }
        let mut cells = Vec::new();
        push_value_cells(&values[3], &mut cells);
        // Rotation by 0.5 rad about z: rotation vector (0, 0, 0.5).
        let expect = [0.1, 0.2, 0.3, 0.0, 0.0, 0.5];
        for (c, e) in cells.iter().zip(expect) {
            assert!((c - e).abs() < 1e-12, "{cells:?}");
        }
        let mut cells = Vec::new();
        push_value_cells(&Value::Rotation(Matrix3::identity()), &mut cells);
        assert_eq!(cells, vec![0.0, 0.0, 0.0]);
    }

    #[test]
    fn expands_names() {
        assert_eq!(expand("d", &[]), vec!["d"]);
        assert_eq!(
            expand("f", &FRAME_SUFFIXES),
            vec!["f.x", "f.y", "f.z", "f.rx", "f.ry", "f.rz"]
        );
    }
}
