//! Stimulus links, written by the core (the batch command writes one per recording) in the format the
//! page reads (`web/src/app/link.ts`, which documents it): `s=1.<base64url>` of a raw-DEFLATE stream
//! holding "FDST", version 1, a varint-prefixed JSON header (model id and version, rate, frames,
//! command scale, view, manipulation, and — when not the paper's 7 — the muscle set and control count),
//! then the command series (one per control) (quantum 1e-4), the jaw (1e-5 rad) and — when the jaw
//! translates (header `jaw_shift: true`) — its protrusion then its lateral shift (1e-6 m), each as
//! zigzag varints of the differences between successive quantised values.

use crate::error::{CoreError, Result};
use crate::JawPose;

/// Link format version.
pub const LINK_VERSION: u8 = 1;
/// The model a link replays on.
pub const MODEL_ID: &str = "facedyn-default-face";
/// Command quantum: 1e-4 of full activation.
pub const CMD_SCALE: f64 = 10_000.0;
/// Jaw quantum: 1e-5 rad.
pub const JAW_SCALE: f64 = 100_000.0;
/// Jaw translation quantum: 1e-6 m.
pub const SHIFT_SCALE: f64 = 1_000_000.0;

/// What a link says besides the series.
#[derive(Debug, Clone)]
pub struct LinkInfo {
    /// Model version (the crate's).
    pub model_version: String,
    /// Frame rate (Hz).
    pub rate_hz: f64,
    /// Command scale applied on replay (0 … 3).
    pub command_scale: f64,
    /// `face` or `points`.
    pub view_mode: String,
    /// The muscle set the commands drive (`paper`, 7 controls, or `face`); a link without one is `paper`.
    pub muscles: String,
    /// Free-form manipulations and source shown to the user (amplitude, timeScale, frameRange,
    /// lowpassHz, source).
    pub manipulation: serde_json::Value,
    /// The talker's face the commands play on (the warp of the face they were inverted on, when the
    /// preparation adapted it); `None`: the default face.
    pub face: Option<crate::physics::config::AdaptConfig>,
}

/// JavaScript's `Math.round` (halves toward +∞), so that both encoders quantise alike.
fn js_round(v: f64) -> i64 {
    (v + 0.5).floor() as i64
}

/// The jaw angles in quanta, each frame's step no larger than the original's (from rest, 0, before the
/// first): a trace turned at the model's speed limit must not round past it (the page's `quantizeJaw`).
fn quantize_jaw(jaw: &[f64]) -> Vec<i64> {
    quantize_limited(jaw, JAW_SCALE)
}

/// A series in quanta of `1/scale`, each frame's step no larger than the original's (the jaw's angle and
/// translation, which the model speed-limits).
fn quantize_limited(series: &[f64], scale: f64) -> Vec<i64> {
    let (mut pq, mut pj) = (0i64, 0.0);
    series
        .iter()
        .map(|&j| {
            let mut q = js_round(j * scale);
            let lim = (j - pj).abs() * scale + 1e-6;
            while ((q - pq).abs() as f64) > lim {
                q += if q > pq { -1 } else { 1 };
            }
            (pq, pj) = (q, j);
            q
        })
        .collect()
}

fn varint(out: &mut Vec<u8>, v: i64) {
    let mut z: u64 = if v >= 0 { (v as u64) << 1 } else { ((-v) as u64) * 2 - 1 };
    while z >= 0x80 {
        out.push((z & 0x7f) as u8 | 0x80);
        z >>= 7;
    }
    out.push(z as u8);
}

/// base64url without padding (RFC 4648 §5); a dozen lines against a dependency.
fn b64url(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789-_";
    let mut s = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for c in bytes.chunks(3) {
        let n = (c[0] as u32) << 16 | (*c.get(1).unwrap_or(&0) as u32) << 8 | *c.get(2).unwrap_or(&0) as u32;
        for k in 0..c.len() + 1 {
            s.push(A[(n >> (18 - 6 * k) & 63) as usize] as char);
        }
    }
    s
}

/// The uncompressed payload of a link (what the page inflates).
pub fn payload(commands: &[Vec<f64>], jaw: &[JawPose], info: &LinkInfo) -> Result<Vec<u8>> {
    let frames = jaw.len();
    if commands.len() != frames || frames == 0 {
        return Err(CoreError::arg("link", format!("{} command frames for {frames} jaw angles", commands.len())));
    }
    let nc = commands[0].len();
    if nc == 0 || commands.iter().any(|c| c.len() != nc) {
        return Err(CoreError::arg("link", "every command frame must have the same, non-zero number of controls"));
    }
    if let Some(v) = commands
        .iter()
        .flatten()
        .copied()
        .chain(jaw.iter().flat_map(|p| [p.angle, p.protrusion, p.lateral]))
        .find(|v| !v.is_finite())
    {
        return Err(CoreError::arg("link", format!("a non-finite value ({v}) cannot be linked")));
    }
    let mut header = serde_json::json!({
        "model": {"id": MODEL_ID, "version": info.model_version},
        "rate_hz": info.rate_hz, "frames": frames, "command_scale": info.command_scale,
        "view": {"mode": info.view_mode}, "manipulation": info.manipulation,
    });
    // older links (and the paper's set) carry neither field: their bytes are unchanged
    if info.muscles != "paper" || nc != 7 {
        header["muscles"] = serde_json::json!(info.muscles);
        header["controls"] = serde_json::json!(nc);
    }
    let shifts = jaw.iter().any(|p| p.shift() != [0.0; 2]);
    if shifts {
        header["jaw_shift"] = serde_json::json!(true);
    }
    if let Some(f) = &info.face {
        header["face"] = serde_json::to_value(f).map_err(|e| CoreError::arg("link", e.to_string()))?;
    }
    let header = header.to_string();
    let mut out = b"FDST".to_vec();
    out.push(LINK_VERSION);
    varint(&mut out, header.len() as i64);
    out.extend_from_slice(header.as_bytes());
    for c in 0..nc {
        let mut prev = 0;
        for u in commands {
            let q = js_round(u[c] * CMD_SCALE);
            varint(&mut out, q - prev);
            prev = q;
        }
    }
    let mut series = vec![quantize_jaw(&jaw.iter().map(|p| p.angle).collect::<Vec<_>>())];
    if shifts {
        series.push(quantize_limited(&jaw.iter().map(|p| p.protrusion).collect::<Vec<_>>(), SHIFT_SCALE));
        series.push(quantize_limited(&jaw.iter().map(|p| p.lateral).collect::<Vec<_>>(), SHIFT_SCALE));
    }
    for s in series {
        for q in s.into_iter().scan(0, |prev, q| Some(q - std::mem::replace(prev, q))) {
            varint(&mut out, q);
        }
    }
    Ok(out)
}

/// The link's hash part, `s=1.<base64url>` (the page's address plus `#` and this replays it).
pub fn encode(commands: &[Vec<f64>], jaw: &[JawPose], info: &LinkInfo) -> Result<String> {
    let p = payload(commands, jaw, info)?;
    Ok(format!("s={LINK_VERSION}.{}", b64url(&miniz_oxide::deflate::compress_to_vec(&p, 9))))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_payload_is_the_formats_golden_bytes() {
        // the same stimulus as the page's golden test (tests/unit/link.test.ts), worked out by hand
        let mut c = vec![vec![0.0; 7]; 2];
        c[0][0] = 0.5;
        c[1][0] = 0.25;
        c[0][2] = 1.0;
        c[1][2] = 1.0;
        c[1][5] = 0.0001;
        let info = LinkInfo {
            model_version: "0.1.0".into(),
            rate_hz: 60.0,
            command_scale: 1.0,
            view_mode: "face".into(),
            muscles: "paper".into(),
            manipulation: serde_json::json!({"source": "x"}),
            face: None,
        };
        let p = payload(&c, &[0.01.into(), (-0.02).into()], &info).unwrap();
        assert_eq!(&p[..5], b"FDST\x01");
        // the header's length: a zigzag varint (7 bits a byte, low first)
        let (mut z, mut at) = (0usize, 5);
        while p[at] & 0x80 != 0 {
            z |= ((p[at] & 0x7f) as usize) << (7 * (at - 5));
            at += 1;
        }
        z |= (p[at] as usize) << (7 * (at - 5));
        let (hl, at) = (z / 2, at + 1);
        let header: serde_json::Value = serde_json::from_slice(&p[at..at + hl]).unwrap();
        assert_eq!((header["frames"].as_u64(), header["model"]["id"].as_str()), (Some(2), Some(MODEL_ID)));
        assert_eq!(
            &p[at + hl..],
            &[0x90, 0x4e, 0x87, 0x27, 0, 0, 0xa0, 0x9c, 0x01, 0, 0, 0, 0, 0, 0, 2, 0, 0, 0xd0, 0x0f, 0xef, 0x2e]
        );
        let link = encode(&c, &[0.01.into(), (-0.02).into()], &info).unwrap();
        assert!(
            link.starts_with("s=1.") && link[4..].bytes().all(|b| b.is_ascii_alphanumeric() || b == b'-' || b == b'_')
        );
        let raw = {
            // decode base64url by hand and inflate: the round trip
            let a = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789-_";
            let vals: Vec<u32> = link[4..].bytes().map(|b| a.iter().position(|x| *x == b).unwrap() as u32).collect();
            let mut out = Vec::new();
            for ch in vals.chunks(4) {
                let n = ch.iter().enumerate().fold(0u32, |n, (k, v)| n | v << (18 - 6 * k));
                for k in 0..ch.len() - 1 {
                    out.push((n >> (16 - 8 * k)) as u8);
                }
            }
            miniz_oxide::inflate::decompress_to_vec(&out).unwrap()
        };
        assert_eq!(raw, p);
        assert!(payload(&c, &[0.0.into()], &info).is_err());
        assert!(payload(&[vec![f64::NAN; 7]], &[0.0.into()], &info).is_err());
        assert_eq!((js_round(-0.5), js_round(0.5), js_round(-1.5)), (0, 1, -1));
        // the jaw never steps faster than the original (a take opened from rest at the speed limit),
        // and a quantised trace is unchanged
        let lim = 4f64.to_radians();
        let jaw: Vec<f64> = (0..12).map(|f| if f < 5 { lim * (f + 1) as f64 } else { 5.0 * lim }).collect();
        let q = quantize_jaw(&jaw);
        let (mut pq, mut pj) = (0i64, 0.0);
        for (k, &v) in q.iter().enumerate() {
            assert!(
                ((v - pq).abs() as f64) <= (jaw[k] - pj).abs() * JAW_SCALE + 1e-6
                    && (v as f64 - jaw[k] * JAW_SCALE).abs() <= 10.0,
                "frame {k}"
            );
            (pq, pj) = (v, jaw[k]);
        }
        let back: Vec<f64> = q.iter().map(|&v| v as f64 / JAW_SCALE).collect();
        assert_eq!(quantize_jaw(&back), q);
        // a talker's face travels in the header as the page reads it: [[node, [x, y, z]], …] and the
        // smoothing, the coordinates exactly (shortest round-trip decimals)
        let face = crate::physics::config::AdaptConfig {
            landmarks: vec![(1, [0.1, -0.02, 1.0 / 3.0]), (13, [0.0, 0.01, 0.05])],
            smoothing_m: 0.0005,
        };
        let p = payload(&c, &[0.01.into(), (-0.02).into()], &LinkInfo { face: Some(face), ..info.clone() }).unwrap();
        let text = String::from_utf8_lossy(&p);
        assert!(
            text.contains(
                r#""face":{"landmarks":[[1,[0.1,-0.02,0.3333333333333333]],[13,[0.0,0.01,0.05]]],"smoothing_m":0.0005}"#
            ),
            "{text}"
        );
    }

    #[test]
    fn a_translating_jaw_adds_two_series_after_the_angle() {
        // the page's decoder (link.ts) reads `jaw_shift: true` and two series of 1e-6 m after the angle
        let c = vec![vec![0.0; 7]; 2];
        let info = LinkInfo {
            model_version: "0.1.0".into(),
            rate_hz: 60.0,
            command_scale: 1.0,
            view_mode: "face".into(),
            muscles: "paper".into(),
            manipulation: serde_json::json!({}),
            face: None,
        };
        let still = payload(&c, &[0.01.into(), (-0.02).into()], &info).unwrap();
        assert!(!String::from_utf8_lossy(&still).contains("jaw_shift"));
        let pose = |angle, protrusion, lateral| JawPose { angle, protrusion, lateral };
        let p = payload(&c, &[pose(0.01, 0.001, 0.0), pose(-0.02, 0.0015, -0.000_002)], &info).unwrap();
        let text = String::from_utf8_lossy(&p);
        assert!(text.contains(r#""jaw_shift":true"#), "{text}");
        // the angle's bytes as before, then protrusion 1000, +500 µm; lateral 0, −2 µm (zigzag varints)
        assert_eq!(&p[p.len() - 6..], &[0xd0, 0x0f, 0xe8, 0x07, 0, 3]);
    }
}
