//! C3D reader (points only; analog samples are skipped). Facts: docs/data-formats.md §C1.
//!
//! Why a parser of our own rather than the `c3dio` crate (0.8, which reads every c3d.org sample and has
//! `from_bytes`): (1) a truncated file must still import with "N of M declared frames present" — the
//! NDI fixture declares 1149 frames and holds 29 — and c3dio treats a short data section as an error;
//! (2) every failure must name a byte offset, and the reader must never panic or allocate more than the
//! file's size on hostile input (we fuzz it); (3) we need only the 3-D points, about 300 lines, and the
//! wasm module has a 1 MB budget. The layout handled: Intel / DEC / MIPS processor formats, integer and
//! float data, POINT:SCALE, residual word < 0 = missing, parameter records followed by their offsets
//! (never by computed lengths), frame counts from the header, POINT:FRAMES (int or float) or
//! POINT:LONG_FRAMES, and a declared frame count that disagrees with the bytes present.

use super::{NotMarker, Trajectory, Units};
use crate::error::{CoreError, Result};
use std::collections::BTreeMap;

mod write;
pub use write::{write, write_float_intel, write_float_intel_with, write_variant};

fn err(offset: usize, reason: impl Into<String>) -> CoreError {
    CoreError::Decode { what: format!("C3D byte {offset}"), reason: reason.into() }
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Processor {
    Intel = 84,
    Dec = 85,
    Mips = 86,
}

struct Bytes<'a> {
    b: &'a [u8],
    proc_: Processor,
}

impl Bytes<'_> {
    fn u8(&self, at: usize) -> Result<u8> {
        self.b
            .get(at)
            .copied()
            .ok_or_else(|| err(at, format!("unexpected end of file (the file has {} bytes)", self.b.len())))
    }
    fn arr<const N: usize>(&self, at: usize) -> Result<[u8; N]> {
        let s = at
            .checked_add(N)
            .and_then(|e| self.b.get(at..e))
            .ok_or_else(|| err(at, format!("unexpected end of file (the file has {} bytes)", self.b.len())))?;
        let mut a = [0u8; N];
        a.copy_from_slice(s);
        Ok(a)
    }
    fn i16(&self, at: usize) -> Result<i16> {
        let a = self.arr::<2>(at)?;
        Ok(if self.proc_ == Processor::Mips { i16::from_be_bytes(a) } else { i16::from_le_bytes(a) })
    }
    fn u16(&self, at: usize) -> Result<u16> {
        Ok(self.i16(at)? as u16)
    }
    fn f32(&self, at: usize) -> Result<f32> {
        let a = self.arr::<4>(at)?;
        Ok(decode_f32(a, self.proc_))
    }
}

fn decode_f32(a: [u8; 4], p: Processor) -> f32 {
    match p {
        Processor::Intel => f32::from_le_bytes(a),
        Processor::Mips => f32::from_be_bytes(a),
        // DEC (VAX F-float): swap the two 16-bit words, read as IEEE little-endian, divide by 4.
        Processor::Dec => {
            let v = f32::from_le_bytes([a[2], a[3], a[0], a[1]]);
            v / 4.0
        }
    }
}

/// One parameter's value.
#[derive(Debug, Clone)]
enum Value {
    Chars { dims: Vec<usize>, bytes: Vec<u8> },
    Numbers(Vec<f64>),
}

impl Value {
    fn first(&self) -> Option<f64> {
        match self {
            Value::Numbers(v) => v.first().copied(),
            Value::Chars { .. } => None,
        }
    }
    /// Char arrays as strings: the first dimension is the width, the rest is flattened.
    fn strings(&self) -> Vec<String> {
        match self {
            Value::Chars { dims, bytes } => {
                let w = dims.first().copied().unwrap_or(bytes.len()).max(1);
                if dims.len() <= 1 {
                    return vec![String::from_utf8_lossy(bytes).trim().to_string()];
                }
                bytes
                    .chunks(w)
                    .map(|c| String::from_utf8_lossy(c).trim_matches(|ch: char| ch == ' ' || ch == '\0').to_string())
                    .collect()
            }
            Value::Numbers(_) => Vec::new(),
        }
    }
}

/// Parses the parameter section into `GROUP:NAME` → value, following each record's offset.
fn parameters(b: &Bytes, start: usize, warnings: &mut Vec<String>) -> Result<BTreeMap<String, Value>> {
    let mut groups: BTreeMap<i8, String> = BTreeMap::new();
    let mut raw: Vec<(i8, String, Value)> = Vec::new();
    let mut at = start + 4;
    let end = b.b.len();
    // Each record advances by at least 4 bytes, so this bounds the loop by the file size.
    for _ in 0..end / 4 + 1 {
        if at >= end {
            warnings.push(format!(
                "parameter section runs to the end of the file at byte {at} without a terminating record"
            ));
            break;
        }
        let nlen_raw = b.u8(at)? as i8;
        let nlen = nlen_raw.unsigned_abs() as usize;
        if nlen == 0 {
            break;
        }
        let id = b.u8(at + 1)? as i8;
        let name_bytes =
            b.b.get(at + 2..at + 2 + nlen)
                .ok_or_else(|| err(at + 2, "parameter name runs past the end of the file"))?;
        let name = String::from_utf8_lossy(name_bytes).trim().to_ascii_uppercase();
        let off_at = at + 2 + nlen;
        let offset = b.u16(off_at)? as usize;
        let body = off_at + 2;
        if id < 0 {
            groups.insert(-id, name);
        } else if id > 0 {
            match parse_value(b, body) {
                Ok(v) => raw.push((id, name, v)),
                Err(e) => warnings.push(format!("skipped parameter `{name}` at byte {at}: {e}")),
            }
        }
        if offset == 0 {
            break;
        }
        let next = off_at + offset;
        if next <= at {
            return Err(err(off_at, format!("parameter record offset {offset} points backwards")));
        }
        at = next;
    }
    let mut out = BTreeMap::new();
    for (gid, name, v) in raw {
        let g = groups.get(&gid).cloned().unwrap_or_else(|| format!("GROUP{gid}"));
        out.insert(format!("{g}:{name}"), v);
    }
    Ok(out)
}

fn parse_value(b: &Bytes, at: usize) -> Result<Value> {
    let ty = b.u8(at)? as i8;
    let nd = b.u8(at + 1)? as usize;
    let mut dims = Vec::with_capacity(nd);
    for k in 0..nd {
        dims.push(b.u8(at + 2 + k)? as usize);
    }
    let count: usize = dims.iter().product::<usize>();
    let data_at = at + 2 + nd;
    let size = match ty {
        -1 | 1 => 1,
        2 => 2,
        4 => 4,
        t => return Err(err(at, format!("unknown parameter type {t} (expected −1, 1, 2 or 4)"))),
    };
    let bytes = data_at
        .checked_add(count * size)
        .and_then(|e| b.b.get(data_at..e))
        .ok_or_else(|| err(data_at, "parameter data runs past the end of the file"))?;
    Ok(match ty {
        -1 => Value::Chars { dims, bytes: bytes.to_vec() },
        1 => Value::Numbers(bytes.iter().map(|&x| x as f64).collect()),
        2 => Value::Numbers((0..count).map(|k| b.i16(data_at + 2 * k).map(|v| v as f64)).collect::<Result<_>>()?),
        _ => Value::Numbers((0..count).map(|k| b.f32(data_at + 4 * k).map(|v| v as f64)).collect::<Result<_>>()?),
    })
}

/// Reads a C3D file's bytes.
pub fn read(bytes: &[u8]) -> Result<Trajectory> {
    let (b, pstart) = open(bytes)?;
    let header = Header::read(&b)?;
    let mut warnings = Vec::new();
    let params = parameters(&b, pstart, &mut warnings)?;
    let layout = Layout::of(&params, &header, &mut warnings)?;
    let frames = frame_count(bytes, &params, &header, &layout, &mut warnings)?;
    let (names, kinds) = point_names(&params, layout.points, &mut warnings);
    let (names, not_markers) = split_markers(names, &kinds);
    if names.is_empty() {
        return Err(err(
            2,
            format!(
                "the file has no marker: its {} 3-D points are all angles, forces, moments, powers or scalars",
                layout.points
            ),
        ));
    }
    let units = units(&params, &mut warnings);
    let data = samples(&b, &layout, frames, &kinds, &mut warnings)?;
    Trajectory { names, rate_hz: layout.rate, units, data, warnings, not_markers }.finish()
}

/// The file checked as a C3D (its size, its key byte, its parameter section's processor type): its
/// bytes with their processor's byte order, and where the parameter section starts.
fn open(bytes: &[u8]) -> Result<(Bytes<'_>, usize)> {
    if bytes.is_empty() {
        return Err(err(0, "the file is empty"));
    }
    if bytes.len() < 512 {
        return Err(err(bytes.len(), format!("truncated: a C3D header is 512 bytes, the file has {}", bytes.len())));
    }
    if bytes[1] != 0x50 {
        return Err(err(1, format!("not a C3D file: byte 2 must be 0x50, got 0x{:02x}", bytes[1])));
    }
    let pblock = bytes[0] as usize;
    if pblock == 0 {
        return Err(err(0, "parameter section block is 0"));
    }
    let pstart = (pblock - 1) * 512;
    let proc_byte = *bytes
        .get(pstart + 3)
        .ok_or_else(|| err(pstart, format!("the parameter section (block {pblock}) is past the end of the file")))?;
    let proc_ = match proc_byte {
        84 => Processor::Intel,
        85 => Processor::Dec,
        86 => Processor::Mips,
        p => return Err(err(pstart + 3, format!("unknown processor type {p} (84 Intel, 85 DEC, 86 MIPS)"))),
    };
    Ok((Bytes { b: bytes, proc_ }, pstart))
}

/// The header's words the reader uses (the parameters, when present, take precedence).
struct Header {
    points: usize,
    /// analog values per 3-D frame (channels × samples per frame)
    analog: usize,
    first: u64,
    last: u64,
    scale: f64,
    data_block: usize,
    rate: f64,
}

impl Header {
    fn read(b: &Bytes) -> Result<Header> {
        let w = |k: usize| b.u16(2 * (k - 1));
        Ok(Header {
            points: w(2)? as usize,
            analog: w(3)? as usize,
            first: w(4)? as u64,
            last: w(5)? as u64,
            scale: b.f32(12)? as f64,
            data_block: w(9)? as usize,
            rate: b.f32(20)? as f64,
        })
    }

    /// The frames the header's first…last range holds.
    fn frames(&self) -> u64 {
        (self.last + 1).saturating_sub(self.first)
    }
}

type Params = BTreeMap<String, Value>;

fn number(params: &Params, key: &str) -> Option<f64> {
    params.get(key).and_then(Value::first)
}

/// How the 3-D points are stored: how many, integer or float at which scale, at what rate, from where.
struct Layout {
    points: usize,
    scale: f64,
    float: bool,
    rate: f64,
    data_block: usize,
    /// the data section's first byte
    start: usize,
    /// bytes a frame takes (its points and its analog samples)
    frame_bytes: usize,
    /// bytes a value takes (4 float, 2 integer)
    word: usize,
}

impl Layout {
    fn of(params: &Params, h: &Header, warnings: &mut Vec<String>) -> Result<Layout> {
        let points = number(params, "POINT:USED").map(|v| v as i64 as u16 as usize).unwrap_or(h.points);
        if points != h.points {
            warnings.push(format!("POINT:USED is {points} but the header says {}; using POINT:USED", h.points));
        }
        if points == 0 {
            return Err(err(2, "the file has no 3-D points (POINT:USED = 0)"));
        }
        let scale = number(params, "POINT:SCALE").unwrap_or(h.scale);
        if !scale.is_finite() || scale == 0.0 {
            return Err(err(12, format!("POINT:SCALE must be a non-zero number, got {scale}")));
        }
        let rate = number(params, "POINT:RATE").unwrap_or(h.rate);
        if !(rate.is_finite() && rate > 0.0) {
            return Err(err(20, format!("frame rate must be a positive number of Hz, got {rate}")));
        }
        let data_block = number(params, "POINT:DATA_START")
            .map(|v| v as i64 as u16 as usize)
            .filter(|&v| v > 0)
            .unwrap_or(h.data_block);
        if data_block == 0 {
            return Err(err(16, "data start block is 0"));
        }
        let float = scale < 0.0;
        let word = if float { 4 } else { 2 };
        let frame_bytes = (points * 4 + h.analog) * word;
        Ok(Layout { points, scale, float, rate, data_block, start: (data_block - 1) * 512, frame_bytes, word })
    }
}

/// The frames to read: those declared (POINT:LONG_FRAMES, POINT:FRAMES or the header's range, reconciled
/// as the vendors write them) that the data section holds, trailing padding left out; said in a warning
/// when they differ.
fn frame_count(bytes: &[u8], params: &Params, h: &Header, l: &Layout, warnings: &mut Vec<String>) -> Result<usize> {
    let declared: u64 = if let Some(lf) = number(params, "POINT:LONG_FRAMES").filter(|v| *v > 0.0) {
        lf as u64
    } else if let Some(f) = number(params, "POINT:FRAMES") {
        // Stored as int16 (read unsigned) or as a float (c3d.org sample36).
        if f < 0.0 {
            (f as i64 as u16) as u64
        } else {
            f as u64
        }
    } else {
        h.frames()
    };
    let hdr_declared = h.frames();
    let declared = if declared == 0 { hdr_declared } else { declared };
    let avail = bytes.len().saturating_sub(l.start);
    let present = (avail / l.frame_bytes) as u64;
    // Some vendors' files declare one frame more in POINT:FRAMES than the header's first…last range,
    // with the data section padded to whole blocks: the extra "frame" is block padding. When the data
    // hold the header's range, trust it (the header cannot be trusted past 65535 frames: u16).
    let declared = if hdr_declared > 0 && declared != hdr_declared && declared <= 65535 && present >= hdr_declared {
        warnings.push(format!(
            "POINT:FRAMES says {declared} frames, the header's frame range {} … {} holds {hdr_declared}: read {hdr_declared}",
            h.first, h.last
        ));
        hdr_declared
    } else {
        declared
    };
    let mut frames = declared.min(present) as usize;
    if present < declared {
        // The data section is padded to whole 512-byte blocks: trailing all-zero frames of a file that
        // ends early are padding, not data.
        let frame = |f: usize| &bytes[l.start + f * l.frame_bytes..l.start + (f + 1) * l.frame_bytes];
        while frames > 0 && frame(frames - 1).iter().all(|&x| x == 0) {
            frames -= 1;
        }
        warnings.push(format!(
            "the header declares {declared} frames; only {frames} are present in the file's {} bytes (read as present)",
            bytes.len()
        ));
    }
    if frames == 0 {
        return Err(err(
            l.start,
            format!(
                "no complete frame: the data section (block {}) holds {avail} bytes, a frame needs {}",
                l.data_block, l.frame_bytes
            ),
        ));
    }
    Ok(frames)
}

/// Every point's name (POINT:LABELS, then LABELS2, LABELS3 … past 255 points; `PointNNN` without one; a
/// duplicate renamed, with a warning) and what it is when it is not a marker.
fn point_names(params: &Params, points: usize, warnings: &mut Vec<String>) -> (Vec<String>, Vec<Option<String>>) {
    let mut labels: Vec<String> = Vec::new();
    for key in ["POINT:LABELS", "POINT:LABELS2", "POINT:LABELS3", "POINT:LABELS4"] {
        if let Some(v) = params.get(key) {
            labels.extend(v.strings());
        }
    }
    let kinds = point_kinds(params, &labels, points);
    let mut names = Vec::with_capacity(points);
    let mut seen = std::collections::BTreeSet::new();
    for i in 0..points {
        let mut n = labels.get(i).cloned().filter(|s| !s.is_empty()).unwrap_or_else(|| format!("Point{:03}", i + 1));
        if !seen.insert(n.clone()) {
            // Duplicate labels are common in C3D (the label table is optional and often defaulted);
            // unlike text formats, where a duplicate header is an error, we keep the data and say so.
            let base = n.clone();
            let mut k = 2;
            while !seen.insert(format!("{base}_{k}")) {
                k += 1;
            }
            n = format!("{base}_{k}");
            warnings.push(format!("duplicate point label `{base}` (point {}) renamed `{n}`", i + 1));
        }
        names.push(n);
    }
    (names, kinds)
}

/// The length unit: usually one string; NDI writes one per point (`mm  ` × 54): the first non-empty
/// length unit decides; none: mm, with a warning.
fn units(params: &Params, warnings: &mut Vec<String>) -> Units {
    params
        .get("POINT:UNITS")
        .and_then(|v| v.strings().into_iter().find(|s| Units::parse(s).is_some()))
        .and_then(|s| Units::parse(&s))
        .unwrap_or_else(|| {
            warnings.push("POINT:UNITS missing or unknown; assuming mm".into());
            Units::Mm
        })
}

/// The markers' coordinates, frame by frame (points that are not markers skipped); a negative residual
/// or a non-finite coordinate is a missing sample (NaN).
fn samples(
    b: &Bytes,
    l: &Layout,
    frames: usize,
    kinds: &[Option<String>],
    warnings: &mut Vec<String>,
) -> Result<Vec<f64>> {
    let mut data = Vec::with_capacity(frames * l.points * 3);
    let abs_scale = l.scale.abs();
    let mut bad = 0usize;
    for f in 0..frames {
        let base = l.start + f * l.frame_bytes;
        for p in (0..l.points).filter(|&p| kinds[p].is_none()) {
            let at = base + p * 4 * l.word;
            let (xyz, resid): ([f64; 3], i32) = if l.float {
                let x = b.f32(at)? as f64;
                let y = b.f32(at + 4)? as f64;
                let z = b.f32(at + 8)? as f64;
                let r = b.f32(at + 12)?;
                // The residual word of float files is an integer stored as a float.
                let ri = if r.is_finite() { r as i32 } else { -1 };
                ([x, y, z], ri)
            } else {
                let x = b.i16(at)? as f64 * abs_scale;
                let y = b.i16(at + 2)? as f64 * abs_scale;
                let z = b.i16(at + 4)? as f64 * abs_scale;
                ([x, y, z], b.i16(at + 6)? as i32)
            };
            if resid < 0 || xyz.iter().any(|v| !v.is_finite()) {
                if resid >= 0 {
                    bad += 1;
                }
                data.extend_from_slice(&[f64::NAN; 3]);
            } else {
                data.extend_from_slice(&xyz);
            }
        }
    }
    if bad > 0 {
        warnings.push(format!("{bad} samples had non-finite coordinates and were read as missing"));
    }
    Ok(data)
}

/// The POINT parameters that list entries which are not markers, and the kind each says.
const NOT_MARKER_LISTS: [(&str, &str); 6] = [
    ("POINT:ANGLES", "angle"),
    ("POINT:FORCES", "force"),
    ("POINT:MOMENTS", "moment"),
    ("POINT:POWERS", "power"),
    ("POINT:SCALARS", "scalar"),
    ("POINT:REACTIONS", "reaction"),
];

/// For each 3-D point, what it is when it is not a marker: named in one of the POINT lists of angles,
/// forces, moments, powers, scalars or reactions (by label), or given its own unit that is not a length
/// (files that write POINT:UNITS once per point). `None` for a marker.
fn point_kinds(params: &BTreeMap<String, Value>, labels: &[String], points: usize) -> Vec<Option<String>> {
    let mut kinds: Vec<Option<String>> = vec![None; points];
    for (key, kind) in NOT_MARKER_LISTS {
        let Some(listed) = params.get(key).map(Value::strings) else { continue };
        for (i, l) in labels.iter().enumerate().take(points) {
            if !l.is_empty() && kinds[i].is_none() && listed.iter().any(|x| x == l) {
                kinds[i] = Some(kind.to_string());
            }
        }
    }
    let units = params.get("POINT:UNITS").map(Value::strings).unwrap_or_default();
    if units.len() == points && points > 1 {
        for (i, u) in units.iter().enumerate() {
            if kinds[i].is_none() && !u.is_empty() && Units::parse(u).is_none() {
                kinds[i] = Some(format!("unit {u}"));
            }
        }
    }
    kinds
}

/// The labels of the markers, and the entries that are not markers kept apart.
fn split_markers(names: Vec<String>, kinds: &[Option<String>]) -> (Vec<String>, Vec<NotMarker>) {
    let mut markers = Vec::with_capacity(names.len());
    let mut others = Vec::new();
    for (name, kind) in names.into_iter().zip(kinds) {
        match kind {
            None => markers.push(name),
            Some(k) => others.push(NotMarker { name, kind: k.clone() }),
        }
    }
    (markers, others)
}
