//! Writing a link: the stimulus quantised, checked as the decoder will check it, the header and the
//! delta-coded series, deflated and base64url'd.

use super::*;
use crate::error::Result;
use serde::ser::Serializer;
use serde::Serialize;

/// A number written as JavaScript's `JSON.stringify` writes it (integers without `.0`): the header's
/// bytes are the same whichever side wrote the link.
struct JsNum(f64);

impl Serialize for JsNum {
    fn serialize<S: Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        match js_integer(self.0) {
            Some(i) => s.serialize_i64(i),
            None => s.serialize_f64(self.0),
        }
    }
}

#[derive(Serialize)]
#[serde(rename_all = "camelCase")]
struct ViewOut<'a> {
    mode: &'a str,
    #[serde(skip_serializing_if = "Option::is_none")]
    background: Option<&'a str>,
    #[serde(skip_serializing_if = "Option::is_none")]
    dot_px: Option<JsNum>,
    #[serde(skip_serializing_if = "Option::is_none")]
    dots: Option<&'a str>,
}

#[derive(Serialize)]
#[serde(rename_all = "camelCase")]
struct ManipulationOut<'a> {
    amplitude: JsNum,
    time_scale: JsNum,
    frame_range: Option<[JsNum; 2]>,
    lowpass_hz: Option<JsNum>,
    source: &'a str,
}

#[derive(Serialize)]
struct FaceOut {
    landmarks: Vec<(u32, [JsNum; 3])>,
    smoothing_m: JsNum,
}

#[derive(Serialize)]
struct ModelOut<'a> {
    id: &'a str,
    version: &'a str,
}

/// The header, its fields in the format's order.
#[derive(Serialize)]
struct Header<'a> {
    model: ModelOut<'a>,
    rate_hz: JsNum,
    frames: usize,
    command_scale: JsNum,
    view: ViewOut<'a>,
    manipulation: ManipulationOut<'a>,
    // the paper's set is written as before the whole face existed (older links read unchanged)
    #[serde(skip_serializing_if = "Option::is_none")]
    muscles: Option<&'static str>,
    #[serde(skip_serializing_if = "Option::is_none")]
    controls: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    face: Option<FaceOut>,
    #[serde(skip_serializing_if = "Option::is_none")]
    jaw_shift: Option<bool>,
    #[serde(skip_serializing_if = "Option::is_none")]
    head_motion: Option<bool>,
    #[serde(skip_serializing_if = "Option::is_none")]
    profile: Option<&'a crate::calibrate::Profile>,
}

/// JavaScript's `Math.round` (halves toward +∞), so that links made before the core wrote them for the
/// page quantise alike.
fn js_round(v: f64) -> i64 {
    (v + 0.5).floor() as i64
}

/// Components `offset`, `offset + stride`, … of `v` in quanta of `1/scale`, each step no larger than the
/// original's (from rest, 0, before the first); +1e-6 quantum so that an already quantised trace comes
/// back unchanged despite rounding in the product.
fn quanta_limited(v: &[f64], scale: f64, stride: usize, offset: usize) -> Vec<i64> {
    let (mut pq, mut pj) = (0i64, 0.0);
    v.iter()
        .skip(offset)
        .step_by(stride)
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

/// `count` interleaved series of a frame-major array, each in quanta of `1/scale` (rounded).
fn quanta_rounded(v: &[f64], scale: f64, count: usize) -> Vec<Vec<i64>> {
    (0..count).map(|c| v.iter().skip(c).step_by(count).map(|&x| js_round(x * scale)).collect()).collect()
}

/// Every series of a stimulus in quanta, in the order the payload holds them.
fn quanta(s: &Stimulus, controls: usize) -> Vec<(Vec<i64>, f64)> {
    let mut out: Vec<(Vec<i64>, f64)> =
        quanta_rounded(&s.commands, CMD_SCALE, controls).into_iter().map(|q| (q, CMD_SCALE)).collect();
    out.push((quanta_limited(&s.jaw, JAW_SCALE, 1, 0), JAW_SCALE));
    if let Some(sh) = &s.jaw_shift {
        out.extend((0..2).map(|c| (quanta_limited(sh, SHIFT_SCALE, 2, c), SHIFT_SCALE)));
    }
    if let Some(h) = &s.head {
        out.extend(quanta_rounded(h, POSE_SCALE, 7).into_iter().map(|q| (q, POSE_SCALE)));
    }
    out
}

/// The stimulus as its link holds it: every series quantised (what the page plays once it has made
/// the link, and what the link's decoder gives back, to the bit).
pub fn quantize(s: &Stimulus) -> Result<Stimulus> {
    let controls = check(s)?;
    let q = quanta(s, controls);
    let frames = s.frames();
    let interleave = |series: &[(Vec<i64>, f64)]| {
        let n = series.len();
        let mut out = vec![0.0; n * frames];
        for (c, (q, scale)) in series.iter().enumerate() {
            for (f, &v) in q.iter().enumerate() {
                out[n * f + c] = v as f64 / scale;
            }
        }
        out
    };
    let (cmds, rest) = q.split_at(controls);
    let (jaw, rest) = rest.split_at(1);
    let (shift, head) = rest.split_at(if s.jaw_shift.is_some() { 2 } else { 0 });
    Ok(Stimulus {
        meta: s.meta.clone(),
        commands: interleave(cmds),
        jaw: interleave(jaw),
        jaw_shift: s.jaw_shift.as_ref().map(|_| interleave(shift)),
        head: s.head.as_ref().map(|_| interleave(head)),
    })
}

/// Checks what the decoder will check; the set's control count.
fn check(s: &Stimulus) -> Result<usize> {
    let m = &s.meta;
    let frames = s.frames();
    if frames == 0 || frames > MAX_FRAMES {
        return Err(err(format!("the stimulus has {frames} frames; a link holds 1 to {MAX_FRAMES}")));
    }
    let nc = m.muscles.controls().len();
    if s.commands.len() != nc * frames {
        return Err(err(format!(
            "{} command frames of {nc} controls for {frames} jaw angles",
            js_num(s.commands.len() as f64 / nc as f64)
        )));
    }
    let all = s.commands.iter().chain(&s.jaw).chain(s.jaw_shift.iter().flatten()).chain(s.head.iter().flatten());
    if let Some(v) = all.copied().find(|v| !v.is_finite()) {
        return Err(err(format!("a non-finite value ({v}) cannot be linked")));
    }
    if let Some(sh) = &s.jaw_shift {
        if sh.len() != 2 * frames || sh.iter().any(|v| v.abs() > MAX_SHIFT_M) {
            return Err(err(format!(
                "the jaw's translation has {} values for {frames} frames (or one beyond ±{} mm)",
                js_num(sh.len() as f64 / 2.0),
                js_num(MAX_SHIFT_M * 1000.0)
            )));
        }
    }
    if let Some(h) = &s.head {
        if h.len() != 7 * frames || h.iter().any(|v| v.abs() > MAX_POSE) {
            return Err(err(format!(
                "the head motion has {} poses for {frames} frames (or a value beyond ±{})",
                js_num(h.len() as f64 / 7.0),
                js_num(MAX_POSE)
            )));
        }
    }
    if m.model.id != MODEL_ID {
        return Err(err(format!("a link is for {MODEL_ID}, not {}", short(&m.model.id, 60))));
    }
    if !(m.rate_hz.is_finite() && m.rate_hz > 0.0) {
        return Err(err(format!("the frame rate {} Hz is not a rate", js_num(m.rate_hz))));
    }
    if !(m.command_scale.is_finite() && (0.0..=3.0).contains(&m.command_scale)) {
        return Err(err(format!("the command scale {} is not between 0 and 3", js_num(m.command_scale))));
    }
    check_view(&m.view)?;
    if let Some(f) = &m.face {
        check_face(f)?;
    }
    if let Some(p) = &m.profile {
        check_profile(p, m.muscles)?;
    }
    Ok(nc)
}

/// The header of a checked stimulus.
fn header(s: &Stimulus, controls: usize) -> Header<'_> {
    let m = &s.meta;
    let paper = m.muscles == MuscleSet::Paper;
    Header {
        model: ModelOut { id: &m.model.id, version: &m.model.version },
        rate_hz: JsNum(m.rate_hz),
        frames: s.frames(),
        command_scale: JsNum(m.command_scale),
        view: ViewOut {
            mode: &m.view.mode,
            background: m.view.background.as_deref(),
            dot_px: m.view.dot_px.map(JsNum),
            dots: m.view.dots.as_deref(),
        },
        manipulation: ManipulationOut {
            amplitude: JsNum(m.manipulation.amplitude),
            time_scale: JsNum(m.manipulation.time_scale),
            frame_range: m.manipulation.frame_range.map(|[a, b]| [JsNum(a), JsNum(b)]),
            lowpass_hz: m.manipulation.lowpass_hz.map(JsNum),
            source: &m.manipulation.source,
        },
        muscles: (!paper).then(|| m.muscles.name()),
        controls: (!paper).then_some(controls),
        face: m.face.as_ref().map(|f| FaceOut {
            landmarks: f.landmarks.iter().map(|(n, p)| (*n, p.map(JsNum))).collect(),
            smoothing_m: JsNum(f.smoothing_m),
        }),
        jaw_shift: s.jaw_shift.as_ref().map(|_| true),
        head_motion: s.head.as_ref().map(|_| true),
        profile: m.profile.as_ref(),
    }
}

/// The header a stimulus's link holds, as JSON (what the page reads a stimulus's fields from).
pub fn header_json(s: &Stimulus) -> Result<String> {
    let controls = check(s)?;
    serde_json::to_string(&header(s, controls)).map_err(|e| err(e.to_string()))
}

/// The uncompressed payload: magic, version, header, series.
fn payload(s: &Stimulus) -> Result<Vec<u8>> {
    let controls = check(s)?;
    let header = header(s, controls);
    let header = serde_json::to_vec(&header).map_err(|e| err(e.to_string()))?;
    if header.len() > MAX_HEADER {
        return Err(err(format!(
            "the stimulus's header is {} bytes; a link's holds at most {MAX_HEADER}",
            header.len()
        )));
    }
    let mut out = b"FDST".to_vec();
    out.push(LINK_VERSION);
    varint(&mut out, header.len() as i64);
    out.extend_from_slice(&header);
    for (q, _) in quanta(s, controls) {
        let mut prev = 0;
        for v in q {
            varint(&mut out, v - prev);
            prev = v;
        }
    }
    Ok(out)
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

/// The link's hash part, `s=1.<base64url>` (the page's address, `#` and this replay it); refused when
/// no page would open it (longer than [`MAX_LINK_CHARS`]), saying how to shorten it.
pub fn encode(s: &Stimulus) -> Result<String> {
    let p = payload(s)?;
    let hash = format!("s={LINK_VERSION}.{}", b64url(&miniz_oxide::deflate::compress_to_vec(&p, 9)));
    if hash.len() > MAX_LINK_CHARS {
        return Err(err(format!(
            "the stimulus makes a link of {} characters; links of at most {MAX_LINK_CHARS} are opened: shorten it (the frame range){}",
            hash.len(),
            if s.head.is_some() { " or leave the head motion out" } else { "" }
        )));
    }
    Ok(hash)
}

#[cfg(test)]
pub(super) fn payload_for_test(s: &Stimulus) -> Result<Vec<u8>> {
    payload(s)
}
