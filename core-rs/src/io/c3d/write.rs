//! C3D writer: the points of a trajectory as the C3D specification lays them out, so that the field's
//! readers (ezc3d, btk, Vicon Nexus, Visual3D, Mokka) and ours open it. The layout written:
//!
//! - block 1, the header: the parameter section's block (2) and 0x50; the point count; 0 analog samples;
//!   the first frame (1) and the last (1-based, at most 65535: past it POINT:LONG_FRAMES holds the count);
//!   the scale (negative: float data); the data section's first block; the frame rate;
//! - from block 2, the parameter section: its block count and the processor, then the groups POINT (USED,
//!   SCALE, RATE, DATA_START, FRAMES, LONG_FRAMES when needed, LABELS and LABELS2…, DESCRIPTIONS and
//!   DESCRIPTIONS2… 255 at a time, UNITS), ANALOG (USED 0, RATE 0) and MANUFACTURER (COMPANY, SOFTWARE), each record
//!   followed by the offset to the next, the last one's 0;
//! - then the data, frame by frame: x, y, z and the residual word per point (float data: 0 for a sample,
//!   −1 for a missing one, its coordinates 0), padded to whole 512-byte blocks.
//!
//! Hand-written beside the reader (see there why): about 150 lines, and the same byte layout the reader's
//! tests build their variants with (Intel, DEC and MIPS; integer and float).

use super::Processor;
use crate::error::{CoreError, Result};
use crate::io::Trajectory;

/// Points per LABELS parameter: a char array's dimensions are bytes.
const LABELS_PER_PARAMETER: usize = 255;
/// Longest label written (C3D readers commonly allow 30 or 32 characters).
const LABEL_WIDTH_MAX: usize = 32;

/// The trajectory as an Intel float C3D (its own units, its rate): the export of the resynthesised face.
/// Refused: no marker or frame, more points than POINT:USED holds (32767), a rate that is not positive.
pub fn write(t: &Trajectory) -> Result<Vec<u8>> {
    let bad = |reason: String| CoreError::arg("c3d", reason);
    if t.markers() == 0 || t.frames() == 0 {
        return Err(bad(format!("nothing to write: {} points, {} frames", t.markers(), t.frames())));
    }
    if t.markers() > i16::MAX as usize {
        return Err(bad(format!("{} points; a C3D holds at most {}", t.markers(), i16::MAX)));
    }
    if !(t.rate_hz.is_finite() && t.rate_hz > 0.0) {
        return Err(bad(format!("frame rate {} Hz", t.rate_hz)));
    }
    Ok(encode(t, Processor::Intel, true, &[]))
}

/// Writes an Intel float C3D — used to build test files.
pub fn write_float_intel(t: &Trajectory) -> Vec<u8> {
    encode(t, Processor::Intel, true, &[])
}

/// An Intel float C3D with more POINT parameters, each a list of strings (e.g. `ANGLES` naming the points
/// that are angles, or `UNITS` once per point) — for tests of files whose POINT group holds more than markers.
pub fn write_float_intel_with(t: &Trajectory, point_lists: &[(&str, Vec<String>)]) -> Vec<u8> {
    encode(t, Processor::Intel, true, point_lists)
}

/// A C3D in the given processor format ("intel", "dec", "mips"), float or integer data (the scale chosen
/// from the data range) — for tests of the reader's variants.
pub fn write_variant(t: &Trajectory, processor: &str, float: bool) -> Vec<u8> {
    let p = match processor {
        "dec" => Processor::Dec,
        "mips" => Processor::Mips,
        _ => Processor::Intel,
    };
    encode(t, p, float, &[])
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

fn encode_i16(v: i16, p: Processor) -> [u8; 2] {
    if p == Processor::Mips {
        v.to_be_bytes()
    } else {
        v.to_le_bytes()
    }
}

/// The parameter section's records, in order.
struct Parameters {
    p: Processor,
    bytes: Vec<u8>,
    /// Where the last record's offset word is (set to 0 when the section is closed).
    last_offset_at: usize,
}

impl Parameters {
    fn record(&mut self, name: &str, id: i8, body: Vec<u8>) {
        self.bytes.push(name.len() as u8);
        self.bytes.push(id as u8);
        self.bytes.extend_from_slice(name.as_bytes());
        self.last_offset_at = self.bytes.len();
        self.bytes.extend_from_slice(&encode_i16((body.len() + 2) as i16, self.p));
        self.bytes.extend_from_slice(&body);
    }
    fn group(&mut self, name: &str, id: i8) {
        self.record(name, -id, vec![0]); // no description
    }
    fn i16(&mut self, group: i8, name: &str, v: i16) {
        let mut b = vec![2u8, 0];
        b.extend_from_slice(&encode_i16(v, self.p));
        b.push(0);
        self.record(name, group, b);
    }
    fn f32(&mut self, group: i8, name: &str, v: f32) {
        let mut b = vec![4u8, 0];
        b.extend_from_slice(&encode_f32(v, self.p));
        b.push(0);
        self.record(name, group, b);
    }
    /// A char array of `list.len()` strings, each padded to the longest (at most LABEL_WIDTH_MAX bytes).
    fn strings(&mut self, group: i8, name: &str, list: &[String]) {
        let w = list.iter().map(|s| s.len()).max().unwrap_or(1).clamp(1, LABEL_WIDTH_MAX);
        let mut b = vec![0xffu8, 2, w as u8, list.len() as u8];
        for s in list {
            let mut v: Vec<u8> = s.bytes().take(w).collect();
            v.resize(w, b' ');
            b.extend_from_slice(&v);
        }
        b.push(0);
        self.record(name, group, b);
    }
    /// The section, block-padded, with its header (block count, processor) and the last offset 0.
    fn finish(mut self) -> Vec<u8> {
        let at = self.last_offset_at;
        self.bytes[at..at + 2].copy_from_slice(&[0, 0]);
        let blocks = self.bytes.len().div_ceil(512);
        self.bytes[2] = blocks as u8;
        self.bytes.resize(blocks * 512, 0);
        self.bytes
    }
}

fn encode(t: &Trajectory, p: Processor, float: bool, point_lists: &[(&str, Vec<String>)]) -> Vec<u8> {
    let (m, n) = (t.markers(), t.frames());
    let max = t.data.iter().filter(|v| v.is_finite()).fold(0.0f64, |a, v| a.max(v.abs()));
    let iscale = if max > 0.0 { (max / 30000.0) as f32 } else { 0.1 };
    let scale: f32 = if float { -iscale.max(0.001) } else { iscale.max(1e-6) };
    let parameters = |data_start: usize| {
        let mut par = Parameters { p, bytes: vec![1, 0x50, 0, p as u8], last_offset_at: 0 };
        par.group("POINT", 1);
        par.i16(1, "USED", m as i16);
        par.f32(1, "SCALE", scale);
        par.f32(1, "RATE", t.rate_hz as f32);
        par.i16(1, "DATA_START", data_start as i16);
        par.i16(1, "FRAMES", n.min(65535) as u16 as i16);
        if n > 65535 {
            par.f32(1, "LONG_FRAMES", n as f32);
        }
        let described: Vec<String> = t.names.iter().map(|_| "facedyn".to_string()).collect();
        for (list, key) in [(&t.names, "LABELS"), (&described, "DESCRIPTIONS")] {
            for (k, chunk) in list.chunks(LABELS_PER_PARAMETER).enumerate() {
                par.strings(1, &if k == 0 { key.to_string() } else { format!("{key}{}", k + 1) }, chunk);
            }
        }
        for (name, list) in point_lists.iter().filter(|(n, _)| *n != "UNITS") {
            par.strings(1, name, list);
        }
        let units = match point_lists.iter().find(|(n, _)| *n == "UNITS") {
            Some((_, list)) => list.clone(),
            None => vec![t.units.as_str().to_string()],
        };
        par.strings(1, "UNITS", &units);
        par.group("ANALOG", 2);
        par.i16(2, "USED", 0);
        par.f32(2, "RATE", 0.0); // no analog channels: a rate of 0 (readers check it against the header)
        par.group("MANUFACTURER", 3);
        par.strings(3, "COMPANY", &["facedyn".to_string()]);
        par.strings(3, "SOFTWARE", &[format!("facedyn-core {}", env!("CARGO_PKG_VERSION"))]);
        par.finish()
    };
    // the data's first block depends on the section's size, which the DATA_START value does not change
    let data_start = 2 + parameters(0).len() / 512;
    let par = parameters(data_start);
    let mut out = vec![0u8; 512];
    out[0] = 2;
    out[1] = 0x50;
    let mut put16 = |word: usize, v: u16| out[2 * (word - 1)..2 * word].copy_from_slice(&encode_i16(v as i16, p));
    put16(2, m as u16);
    put16(3, 0);
    put16(4, 1);
    put16(5, n.min(65535) as u16);
    put16(9, data_start as u16);
    out[12..16].copy_from_slice(&encode_f32(scale, p));
    out[20..24].copy_from_slice(&encode_f32(t.rate_hz as f32, p));
    out.extend_from_slice(&par);
    for q in t.data.chunks(3) {
        let missing = q.iter().any(|v| v.is_nan());
        if float {
            for v in q {
                out.extend_from_slice(&encode_f32(if missing { 0.0 } else { *v as f32 }, p));
            }
            out.extend_from_slice(&encode_f32(if missing { -1.0 } else { 0.0 }, p));
        } else {
            for v in q {
                out.extend_from_slice(&encode_i16(if missing { 0 } else { (v / scale as f64).round() as i16 }, p));
            }
            out.extend_from_slice(&encode_i16(if missing { -1 } else { 0 }, p));
        }
    }
    out.resize(out.len().div_ceil(512) * 512, 0);
    out
}
