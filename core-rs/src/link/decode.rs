//! Reading a link: bounded at every step (length, inflation, frames, each value's range), every field
//! checked, each problem named.

use super::*;
use crate::error::Result;
use serde_json::{Map, Value};

/// What the base64url text stands for (padding optional; whitespace and other characters refused).
fn unb64url(s: &str) -> Result<Vec<u8>> {
    let val = |b: u8| match b {
        b'A'..=b'Z' => Some(b - b'A'),
        b'a'..=b'z' => Some(b - b'a' + 26),
        b'0'..=b'9' => Some(b - b'0' + 52),
        b'-' => Some(62),
        b'_' => Some(63),
        _ => None,
    };
    let vals: Option<Vec<u8>> = s.bytes().map(val).collect();
    let vals = vals.ok_or_else(|| err("the link contains characters that are not base64url"))?;
    if vals.len() % 4 == 1 {
        return Err(err("the link is not valid base64url (truncated?)"));
    }
    let mut out = Vec::with_capacity(vals.len() * 3 / 4);
    for ch in vals.chunks(4) {
        let n = ch.iter().enumerate().fold(0u32, |n, (k, &v)| n | (v as u32) << (18 - 6 * k));
        for k in 0..ch.len() - 1 {
            out.push((n >> (16 - 8 * k)) as u8);
        }
    }
    Ok(out)
}

/// The payload, inflated to at most [`MAX_INFLATED`] bytes.
fn inflate_bounded(data: &[u8]) -> Result<Vec<u8>> {
    use miniz_oxide::inflate::TINFLStatus;
    miniz_oxide::inflate::decompress_to_vec_with_limit(data, MAX_INFLATED).map_err(|e| match e.status {
        TINFLStatus::HasMoreOutput => err(format!("the link inflates to more than {} MB", MAX_INFLATED >> 20)),
        TINFLStatus::FailedCannotMakeProgress | TINFLStatus::NeedsMoreInput => {
            err("the link data is truncated (the compressed stream does not end)")
        }
        _ => err("the link data is corrupt (it does not inflate)"),
    })
}

/// The payload's bytes, read front to back.
struct Reader<'a> {
    b: &'a [u8],
    i: usize,
}

impl Reader<'_> {
    fn byte(&mut self) -> Result<u8> {
        let v = *self.b.get(self.i).ok_or_else(|| err(format!("the link data ends early (byte {})", self.i)))?;
        self.i += 1;
        Ok(v)
    }
    /// A zigzag varint of at most 6 bytes (42 bits).
    fn varint(&mut self) -> Result<i64> {
        let mut v: i64 = 0;
        for k in 0..6 {
            let b = self.byte()?;
            v |= ((b & 0x7f) as i64) << (7 * k);
            if b < 0x80 {
                return Ok(if v % 2 == 0 { v / 2 } else { -(v + 1) / 2 });
            }
        }
        Err(err(format!("a number in the link is too long (byte {})", self.i)))
    }
    fn bytes(&mut self, n: usize) -> Result<&[u8]> {
        if self.i + n > self.b.len() {
            return Err(err(format!("the link data ends early (needs {n} bytes at byte {})", self.i)));
        }
        self.i += n;
        Ok(&self.b[self.i - n..self.i])
    }
    fn left(&self) -> usize {
        self.b.len() - self.i
    }
}

/// A JSON value as JavaScript's `String` writes it, at most `n` characters (for messages).
fn js_str(v: Option<&Value>, n: usize) -> String {
    let s = match v {
        None => "undefined".to_string(),
        Some(Value::Null) => "null".to_string(),
        Some(Value::Bool(b)) => b.to_string(),
        Some(Value::Number(x)) => js_num(x.as_f64().unwrap_or(f64::NAN)),
        Some(Value::String(s)) => s.clone(),
        Some(Value::Array(a)) => {
            a.iter().map(|x| if x.is_null() { String::new() } else { js_str(Some(x), n) }).collect::<Vec<_>>().join(",")
        }
        Some(Value::Object(_)) => "[object Object]".to_string(),
    };
    short(&s, n)
}

/// The payload (inflated) of a hash `s=1.…` (with or without `#`).
fn payload(hash: &str) -> Result<Vec<u8>> {
    let h = hash.strip_prefix('#').unwrap_or(hash);
    let chars = h.chars().count();
    if chars > MAX_LINK_CHARS {
        return Err(err(format!("the link is {chars} characters long; at most {MAX_LINK_CHARS} are accepted")));
    }
    let not_ours = || err("this is not a facedyn stimulus link (it must start with #s=1.)");
    let rest = h.strip_prefix("s=").ok_or_else(not_ours)?;
    let (version, data) = rest.split_once('.').ok_or_else(not_ours)?;
    if version.is_empty() || !version.bytes().all(|b| b.is_ascii_digit()) || data.contains(['\n', '\r']) {
        return Err(not_ours());
    }
    if version.trim_start_matches('0') != LINK_VERSION.to_string() {
        return Err(err(format!(
            "stimulus link version {} is not supported (this app reads version {LINK_VERSION})",
            short(version, 10)
        )));
    }
    if data.is_empty() {
        return Err(err("the link has no data (truncated?)"));
    }
    inflate_bounded(&unb64url(data)?)
}

/// The header, checked as far as the format goes, and the reader at the series.
fn read_header(bytes: &[u8]) -> Result<(Map<String, Value>, Reader<'_>)> {
    let mut r = Reader { b: bytes, i: 0 };
    for x in *b"FDST" {
        if r.byte()? != x {
            return Err(err("the link data is not a facedyn stimulus (bad magic)"));
        }
    }
    let ver = r.byte()?;
    if ver != LINK_VERSION {
        return Err(err(format!("stimulus data version {ver} is not supported")));
    }
    let hl = r.varint()?;
    if !(2..=MAX_HEADER as i64).contains(&hl) {
        return Err(err(format!("the link header length {hl} is out of range")));
    }
    let text = std::str::from_utf8(r.bytes(hl as usize)?).map_err(|_| err("the link header is not valid JSON"))?;
    let head = match serde_json::from_str::<Value>(text).map_err(|_| err("the link header is not valid JSON"))? {
        Value::Object(m) => m,
        Value::Array(_) => Map::new(),
        _ => return Err(err("the link header is not an object")),
    };
    Ok((head, r))
}

fn num(v: Option<&Value>) -> Option<f64> {
    v.and_then(Value::as_f64).filter(|x| x.is_finite())
}

/// A face as a link's header carries it.
fn read_face(v: &Value) -> Result<AdaptConfig> {
    let no_list = || err("the link's face has no landmark list");
    let l = v.get("landmarks").and_then(Value::as_array).ok_or_else(no_list)?;
    if l.len() < 4 || l.len() > MAX_LANDMARKS {
        return Err(err(format!("the link's face has {} landmarks; 4 to {MAX_LANDMARKS} are accepted", l.len())));
    }
    let one = |x: &Value| -> Option<(u32, [f64; 3])> {
        let [node, p] = x.as_array()?.as_slice() else { return None };
        let node = node.as_f64().filter(|n| n.fract() == 0.0 && (0.0..MAX_LANDMARKS as f64).contains(n))?;
        let p: Vec<f64> = p.as_array()?.iter().map(Value::as_f64).collect::<Option<_>>()?;
        Some((node as u32, <[f64; 3]>::try_from(p).ok()?))
    };
    let mut landmarks = Vec::with_capacity(l.len());
    for (k, x) in l.iter().enumerate() {
        // the node's range and the coordinates' are check_face's: one message for both
        landmarks.push(one(x).unwrap_or((u32::MAX, [0.0; 3])));
        if landmarks[k].0 == u32::MAX {
            return Err(err(format!(
                "the link's face landmark {k} is not [node 0…{}, [x, y, z] within ±1 m]",
                MAX_LANDMARKS - 1
            )));
        }
    }
    let smoothing_m = num(v.get("smoothing_m")).ok_or_else(|| {
        err(format!("the link's face smoothing {} is not between 0 and 0.1 m", js_str(v.get("smoothing_m"), 20)))
    })?;
    let face = AdaptConfig { landmarks, smoothing_m };
    check_face(&face)?;
    Ok(face)
}

/// A talker's profile as the header carries it (the profile file's JSON), checked against the set.
fn read_profile(v: &Value, muscles: MuscleSet) -> Result<crate::calibrate::Profile> {
    let p = crate::calibrate::Profile::from_json(&v.to_string())
        .map_err(|e| err(format!("the link's profile is not a profile ({})", short(&e.to_string(), 160))))?;
    check_profile(&p, muscles)?;
    Ok(p)
}

fn read_muscles(head: &Map<String, Value>) -> Result<MuscleSet> {
    let named = match head.get("muscles") {
        None => Some(MuscleSet::Paper),
        Some(Value::String(s)) => {
            [MuscleSet::Paper, MuscleSet::Face, MuscleSet::FaceBilateral].into_iter().find(|m| m.name() == s)
        }
        Some(_) => None,
    };
    named.ok_or_else(|| {
        err(format!("the link's muscle set {} is not face, paper, face-bilateral", js_str(head.get("muscles"), 20)))
    })
}

/// The muscle set and the talker's face a link needs, read before an engine is built (so that the face
/// is built once); `None` when the hash is not a readable link (`decode` then says why).
pub fn setup(hash: &str) -> Option<(MuscleSet, Option<AdaptConfig>)> {
    let bytes = payload(hash).ok()?;
    let (head, _) = read_header(&bytes).ok()?;
    let face = match head.get("face") {
        None => None,
        Some(f) => Some(read_face(f).ok()?),
    };
    Some((read_muscles(&head).ok()?, face))
}

/// The model and rate a decoded link must be made for (the app's), or none (a stimulus the page hands to
/// the encoder: its header fields are checked alike, its frames follow from its series).
type Expected<'a> = Option<(&'a str, f64)>;

/// The fields besides the series, checked in the order the page always checked them; the frame count
/// (decoding only).
fn read_meta(head: &Map<String, Value>, expected: Expected) -> Result<(StimulusMeta, usize)> {
    let model = head.get("model");
    let (Some(id), Some(v)) = (
        model.and_then(|m| m.get("id")).and_then(Value::as_str),
        model.and_then(|m| m.get("version")).and_then(Value::as_str),
    ) else {
        return Err(err("the link does not say which model it is for"));
    };
    if id != MODEL_ID {
        return Err(err(format!("the link is for another model (“{}”), not {MODEL_ID}", short(id, 60))));
    }
    if let Some((version, _)) = expected.filter(|(version, _)| v != *version) {
        return Err(err(format!(
            "the link was made with model version {}; this app has {version}, so it would not replay exactly",
            short(v, 30)
        )));
    }
    let rate = num(head.get("rate_hz")).filter(|r| expected.map_or(*r > 0.0, |(_, want)| *r == want));
    let rate = rate.ok_or_else(|| {
        let model = expected.map_or("a positive rate".to_string(), |(_, r)| format!("the model's {} Hz", js_num(r)));
        err(format!("the link's frame rate {} Hz is not {model}", js_str(head.get("rate_hz"), 30)))
    })?;
    let frames = match expected {
        None => 0,
        Some(_) => {
            let f = num(head.get("frames")).filter(|f| f.fract() == 0.0 && *f >= 1.0 && *f <= MAX_FRAMES as f64);
            f.ok_or_else(|| {
                let f = js_str(head.get("frames"), 30);
                err(format!("the link's frame count {f} is not between 1 and {MAX_FRAMES}"))
            })? as usize
        }
    };
    let cs = num(head.get("command_scale")).filter(|c| (0.0..=3.0).contains(c));
    let command_scale = cs.ok_or_else(|| {
        err(format!("the link's command scale {} is not between 0 and 3", js_str(head.get("command_scale"), 30)))
    })?;
    let view = read_view(head.get("view"))?;
    let muscles = read_muscles(head)?;
    let nc = muscles.controls().len();
    if let Some(c) = head.get("controls") {
        if num(Some(c)) != Some(nc as f64) {
            return Err(err(format!(
                "the link has {} controls; the {} muscle set has {nc}",
                js_str(Some(c), 10),
                muscles.name()
            )));
        }
    }
    let face = head.get("face").map(read_face).transpose()?;
    let profile = head.get("profile").map(|p| read_profile(p, muscles)).transpose()?;
    let manipulation = read_manipulation(head.get("manipulation"));
    let model = ModelRef { id: id.to_string(), version: v.to_string() };
    let meta = StimulusMeta { model, rate_hz: rate, muscles, face, profile, command_scale, view, manipulation };
    Ok((meta, frames))
}

/// A stimulus's fields as a link's header has them (JSON; `frames`, `jaw_shift` and `head_motion`
/// follow from the series and are not read), checked as the decoder checks them: what the page hands
/// the encoder.
pub fn meta_from_header(json: &str) -> Result<StimulusMeta> {
    match serde_json::from_str::<Value>(json) {
        Ok(Value::Object(head)) => Ok(read_meta(&head, None)?.0),
        _ => Err(err("the stimulus is not a header object (JSON)")),
    }
}

fn read_view(v: Option<&Value>) -> Result<View> {
    let field = |k: &str| v.and_then(|v| v.get(k));
    let mode = match field("mode") {
        Some(Value::String(m)) if m == "face" || m == "points" => m.clone(),
        m => return Err(err(format!("the link's view mode {} is not face or points", js_str(m, 40)))),
    };
    let text = |k: &str, what: &str, tail: &str| -> Result<Option<String>> {
        match field(k) {
            None => Ok(None),
            Some(Value::String(s)) => Ok(Some(s.clone())),
            Some(x) => Err(err(format!("the link's {what} {} is not {tail}", js_str(Some(x), 20)))),
        }
    };
    let background = text("background", "background", "a colour #rrggbb")?;
    let dot_px =
        match field("dotPx") {
            None => None,
            Some(x) => Some(num(Some(x)).ok_or_else(|| {
                err(format!("the link's dot size {} is not between 1 and 20 px", js_str(Some(x), 20)))
            })?),
        };
    let dots = text("dots", "dot region", "lips, jaw, cheeks or brows")?;
    let view = View { mode, background, dot_px, dots };
    check_view(&view)?;
    Ok(view)
}

/// The manipulations, each missing or malformed value read as its default (they are only shown).
fn read_manipulation(v: Option<&Value>) -> Manipulation {
    let field = |k: &str| v.and_then(|v| v.get(k));
    let d = Manipulation::default();
    let range = field("frameRange").and_then(Value::as_array).and_then(|a| match a.as_slice() {
        [x, y] => Some([num(Some(x))?, num(Some(y))?]),
        _ => None,
    });
    Manipulation {
        amplitude: num(field("amplitude")).unwrap_or(d.amplitude),
        time_scale: num(field("timeScale")).unwrap_or(d.time_scale),
        frame_range: range,
        lowpass_hz: num(field("lowpassHz")),
        source: field("source").and_then(Value::as_str).map(|s| short(s, 200)).unwrap_or_default(),
    }
}

/// `count` series of `frames` values (each its own run of differences, quantum `1/scale`), interleaved
/// frame-major, every value within ±`max`; `what(c)` names series `c` in the error.
fn read_series(
    r: &mut Reader,
    frames: usize,
    count: usize,
    scale: f64,
    max: f64,
    what: &dyn Fn(usize) -> String,
) -> Result<Vec<f64>> {
    let mut out = vec![0.0; count * frames];
    for c in 0..count {
        let mut q: i64 = 0;
        for f in 0..frames {
            q += r.varint()?;
            if q.abs() as f64 > max * scale {
                return Err(err(format!("{} at frame {f} is out of range", what(c))));
            }
            out[count * f + c] = q as f64 / scale;
        }
    }
    Ok(out)
}

/// An optional series' flag: absent, or `true`.
fn flag(head: &Map<String, Value>, key: &str) -> Result<bool> {
    match head.get(key) {
        None => Ok(false),
        Some(Value::Bool(true)) => Ok(true),
        Some(x) => Err(err(format!("the link's {key} {} is not true", js_str(Some(x), 10)))),
    }
}

/// At least one byte per value must remain: refused before anything is allocated.
fn need(r: &Reader, values: usize, what: &str, frames: usize) -> Result<()> {
    if r.left() < values {
        return Err(err(format!(
            "{what} is truncated: {frames} frames need at least {values} bytes, {} remain",
            r.left()
        )));
    }
    Ok(())
}

/// Decodes a link's hash (with or without `#`) for the model `version` at `rate_hz`.
pub fn decode(hash: &str, version: &str, rate_hz: f64) -> Result<Stimulus> {
    let bytes = payload(hash)?;
    let (head, mut r) = read_header(&bytes)?;
    let (meta, frames) = read_meta(&head, Some((version, rate_hz)))?;
    let nc = meta.muscles.controls().len();
    need(&r, (nc + 1) * frames, "the link data", frames)?;
    let commands = read_series(&mut r, frames, nc, CMD_SCALE, 30.0, &|c| format!("command {c}"))?;
    let jaw = read_series(&mut r, frames, 1, JAW_SCALE, std::f64::consts::PI, &|_| "the jaw angle".into())?;
    let jaw_shift = if flag(&head, "jaw_shift")? {
        need(&r, 2 * frames, "the link's jaw translation", frames)?;
        let name = |c: usize| format!("the jaw's {}", if c == 0 { "protrusion" } else { "lateral shift" });
        Some(read_series(&mut r, frames, 2, SHIFT_SCALE, MAX_SHIFT_M, &name)?)
    } else {
        None
    };
    let head_pose = if flag(&head, "head_motion")? {
        need(&r, 7 * frames, "the link's head motion", frames)?;
        let h = read_series(&mut r, frames, 7, POSE_SCALE, MAX_POSE, &|c| format!("the head pose's value {c}"))?;
        for (f, p) in h.chunks(7).enumerate() {
            let n = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2] + p[3] * p[3]).sqrt();
            if (n - 1.0).abs() > 1e-4 {
                return Err(err(format!("the head pose at frame {f} is not a rotation (|q| = {n:.6})")));
            }
        }
        Some(h)
    } else {
        None
    };
    if r.left() != 0 {
        return Err(err(format!("the link has {} unexpected bytes after the data", r.left())));
    }
    Ok(Stimulus { meta, commands, jaw, jaw_shift, head: head_pose })
}
