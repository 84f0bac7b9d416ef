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

use super::{Trajectory, Units};
use crate::error::{CoreError, Result};
use std::collections::BTreeMap;

fn err(offset: usize, reason: impl Into<String>) -> CoreError {
    CoreError::Decode { what: format!("C3D byte {offset}"), reason: reason.into() }
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Processor {
    Intel,
    Dec,
    Mips,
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
    let b = Bytes { b: bytes, proc_ };
    let mut warnings = Vec::new();
    let w = |k: usize| b.u16(2 * (k - 1));
    let h_points = w(2)? as usize;
    let h_analog = w(3)? as usize;
    let h_first = w(4)? as u64;
    let h_last = w(5)? as u64;
    let h_scale = b.f32(12)? as f64;
    let h_data = w(9)? as usize;
    let h_rate = b.f32(20)? as f64;
    let params = parameters(&b, pstart, &mut warnings)?;
    let num = |k: &str| params.get(k).and_then(Value::first);

    let points = num("POINT:USED").map(|v| v as i64 as u16 as usize).unwrap_or(h_points);
    if points != h_points {
        warnings.push(format!("POINT:USED is {points} but the header says {h_points}; using POINT:USED"));
    }
    if points == 0 {
        return Err(err(2, "the file has no 3-D points (POINT:USED = 0)"));
    }
    let scale = num("POINT:SCALE").unwrap_or(h_scale);
    if !scale.is_finite() || scale == 0.0 {
        return Err(err(12, format!("POINT:SCALE must be a non-zero number, got {scale}")));
    }
    let float = scale < 0.0;
    let rate = num("POINT:RATE").unwrap_or(h_rate);
    if !(rate.is_finite() && rate > 0.0) {
        return Err(err(20, format!("frame rate must be a positive number of Hz, got {rate}")));
    }
    let data_block = num("POINT:DATA_START").map(|v| v as i64 as u16 as usize).filter(|&v| v > 0).unwrap_or(h_data);
    if data_block == 0 {
        return Err(err(16, "data start block is 0"));
    }
    let dstart = (data_block - 1) * 512;
    // Analog values per 3-D frame: header word 3 is channels × samples per frame.
    let analog_per_frame = h_analog;
    let declared: u64 = if let Some(lf) = num("POINT:LONG_FRAMES").filter(|v| *v > 0.0) {
        lf as u64
    } else if let Some(f) = num("POINT:FRAMES") {
        // Stored as int16 (read unsigned) or as a float (c3d.org sample36).
        if f < 0.0 {
            (f as i64 as u16) as u64
        } else {
            f as u64
        }
    } else {
        (h_last + 1).saturating_sub(h_first)
    };
    let hdr_declared = (h_last + 1).saturating_sub(h_first);
    let declared = if declared == 0 { hdr_declared } else { declared };
    let word = if float { 4 } else { 2 };
    let frame_bytes = (points * 4 + analog_per_frame) * word;
    let avail = bytes.len().saturating_sub(dstart);
    let present = (avail / frame_bytes) as u64;
    // Some vendors' files declare one frame more in POINT:FRAMES than the header's first…last range,
    // with the data section padded to whole blocks: the extra "frame" is block padding. When the data
    // hold the header's range, trust it (the header cannot be trusted past 65535 frames: u16).
    let declared = if hdr_declared > 0 && declared != hdr_declared && declared <= 65535 && present >= hdr_declared {
        warnings.push(format!("POINT:FRAMES says {declared} frames, the header's frame range {h_first} … {h_last} holds {hdr_declared}: read {hdr_declared}"));
        hdr_declared
    } else {
        declared
    };
    let mut frames = declared.min(present) as usize;
    if present < declared {
        // The data section is padded to whole 512-byte blocks: trailing all-zero frames of a file that
        // ends early are padding, not data.
        while frames > 0
            && bytes[dstart + (frames - 1) * frame_bytes..dstart + frames * frame_bytes].iter().all(|&x| x == 0)
        {
            frames -= 1;
        }
        warnings.push(format!(
            "the header declares {declared} frames; only {frames} are present in the file's {} bytes (read as present)",
            bytes.len()
        ));
    }
    if frames == 0 {
        return Err(err(dstart, format!("no complete frame: the data section (block {data_block}) holds {avail} bytes, a frame needs {frame_bytes}")));
    }

    // Labels: POINT:LABELS, then LABELS2, LABELS3 … for more than 255 points.
    let mut labels: Vec<String> = Vec::new();
    for key in ["POINT:LABELS", "POINT:LABELS2", "POINT:LABELS3", "POINT:LABELS4"] {
        if let Some(v) = params.get(key) {
            labels.extend(v.strings());
        }
    }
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
    // Usually one string; NDI writes one per point (`mm  ` × 54): the first non-empty one decides.
    let units = params
        .get("POINT:UNITS")
        .and_then(|v| v.strings().into_iter().find(|s| !s.is_empty()))
        .and_then(|s| Units::parse(&s))
        .unwrap_or_else(|| {
            warnings.push("POINT:UNITS missing or unknown; assuming mm".into());
            Units::Mm
        });

    let mut data = Vec::with_capacity(frames * points * 3);
    let abs_scale = scale.abs();
    let mut bad = 0usize;
    for f in 0..frames {
        let base = dstart + f * frame_bytes;
        for p in 0..points {
            let at = base + p * 4 * word;
            let (xyz, resid): ([f64; 3], i32) = if float {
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
    let t = Trajectory { names, rate_hz: rate, units, data, warnings };
    t.validate()?;
    Ok(t)
}

/// Writes a minimal Intel float C3D (points only) — used to build test files of every variant.
pub fn write_float_intel(t: &Trajectory) -> Vec<u8> {
    write_impl(t, Processor::Intel, true)
}

/// Writes a minimal integer-format C3D in the given processor format ("intel", "dec", "mips"),
/// scale chosen from the data range. For tests of the reader's variants.
pub fn write_variant(t: &Trajectory, processor: &str, float: bool) -> Vec<u8> {
    let p = match processor {
        "dec" => Processor::Dec,
        "mips" => Processor::Mips,
        _ => Processor::Intel,
    };
    write_impl(t, p, float)
}

fn encode_f32(v: f32, p: Processor) -> [u8; 4] {
    match p {
        Processor::Intel => v.to_le_bytes(),
        Processor::Mips => v.to_be_bytes(),
        Processor::Dec => {
            let a = (v * 4.0).to_le_bytes();
            [a[2], a[3], a[0], a[1]]
        }
    }
}

fn write_impl(t: &Trajectory, p: Processor, float: bool) -> Vec<u8> {
    let (m, n) = (t.markers(), t.frames());
    let i16b = |v: i16| if p == Processor::Mips { v.to_be_bytes() } else { v.to_le_bytes() };
    let max = t.data.iter().filter(|v| v.is_finite()).fold(0.0f64, |a, v| a.max(v.abs()));
    let iscale = if max > 0.0 { (max / 30000.0) as f32 } else { 0.1 };
    let scale: f32 = if float { -iscale.max(0.001) } else { iscale.max(1e-6) };
    // Parameter section: 2 blocks from block 2; data from block 4.
    let mut par: Vec<u8> = vec![
        1,
        0x50,
        2,
        83 + match p {
            Processor::Intel => 1,
            Processor::Dec => 2,
            Processor::Mips => 3,
        },
    ];
    let mut rec = |name: &str, id: i8, body: Vec<u8>, last: bool| {
        par.push(name.len() as u8);
        par.push(id as u8);
        par.extend_from_slice(name.as_bytes());
        let off = if last { 0 } else { (body.len() + 2) as i16 };
        par.extend_from_slice(&i16b(off));
        par.extend_from_slice(&body);
    };
    rec("POINT", -1, vec![0], false);
    let num_i16 = |v: i16| {
        let mut b = vec![2u8, 0];
        b.extend_from_slice(&i16b(v));
        b.push(0);
        b
    };
    let num_f32 = |v: f32| {
        let mut b = vec![4u8, 0];
        b.extend_from_slice(&encode_f32(v, p));
        b.push(0);
        b
    };
    rec("USED", 1, num_i16(m as i16), false);
    rec("SCALE", 1, num_f32(scale), false);
    rec("RATE", 1, num_f32(t.rate_hz as f32), false);
    rec("FRAMES", 1, num_i16(n as u16 as i16), false);
    rec("DATA_START", 1, num_i16(4), false);
    let w = t.names.iter().map(|s| s.len()).max().unwrap_or(1).max(1);
    let mut lab = vec![0xffu8, 2, w as u8, m as u8];
    for s in &t.names {
        let mut b = s.as_bytes().to_vec();
        b.resize(w, b' ');
        lab.extend_from_slice(&b);
    }
    lab.push(0);
    rec("LABELS", 1, lab, false);
    let mut un = vec![0xffu8, 1, 2];
    un.extend_from_slice(t.units.as_str().as_bytes());
    un.resize(5, b' ');
    un.push(0);
    rec("UNITS", 1, un, true);
    par.resize(1024, 0);
    let mut out = vec![0u8; 512];
    out[0] = 2;
    out[1] = 0x50;
    let put16 = |o: &mut Vec<u8>, word: usize, v: u16| {
        let b = i16b(v as i16);
        o[2 * (word - 1)] = b[0];
        o[2 * (word - 1) + 1] = b[1];
    };
    put16(&mut out, 2, m as u16);
    put16(&mut out, 3, 0);
    put16(&mut out, 4, 1);
    put16(&mut out, 5, n.min(65535) as u16);
    put16(&mut out, 9, 4);
    out[12..16].copy_from_slice(&encode_f32(scale, p));
    out[20..24].copy_from_slice(&encode_f32(t.rate_hz as f32, p));
    out.extend_from_slice(&par);
    for f in 0..n {
        for k in 0..m {
            let q = &t.data[(f * m + k) * 3..(f * m + k) * 3 + 3];
            let missing = q.iter().any(|v| v.is_nan());
            if float {
                for a in 0..3 {
                    out.extend_from_slice(&encode_f32(if missing { 0.0 } else { q[a] as f32 }, p));
                }
                out.extend_from_slice(&encode_f32(if missing { -1.0 } else { 0.0 }, p));
            } else {
                for a in 0..3 {
                    let v = if missing { 0 } else { (q[a] / scale as f64).round() as i16 };
                    out.extend_from_slice(&i16b(v));
                }
                out.extend_from_slice(&i16b(if missing { -1 } else { 0 }));
            }
        }
    }
    let pad = (512 - out.len() % 512) % 512;
    out.extend(std::iter::repeat_n(0u8, pad));
    out
}
