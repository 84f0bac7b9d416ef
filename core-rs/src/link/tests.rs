//! The format's golden bytes (the same as the page's tests, `tests/wasm/link.test.ts`), the
//! quantisation's rules, and the round trip; the malformed links are the page's tests.

use super::encode::payload_for_test as payload;
use super::*;

fn meta(muscles: MuscleSet) -> StimulusMeta {
    StimulusMeta {
        model: ModelRef { id: MODEL_ID.into(), version: "0.1.0".into() },
        rate_hz: 60.0,
        muscles,
        face: None,
        profile: None,
        command_scale: 1.0,
        view: View { mode: "face".into(), ..View::default() },
        manipulation: Manipulation { source: "x".into(), ..Manipulation::default() },
    }
}

/// Two frames of the paper's 7 controls, worked out by hand in the page's golden test.
fn golden() -> Stimulus {
    let mut c = vec![0.0; 14];
    (c[0], c[7], c[2], c[9], c[12]) = (0.5, 0.25, 1.0, 1.0, 0.0001);
    Stimulus { meta: meta(MuscleSet::Paper), commands: c, jaw: vec![0.01, -0.02], jaw_shift: None, head: None }
}

const GOLDEN_HEADER: &str = r#"{"model":{"id":"facedyn-default-face","version":"0.1.0"},"rate_hz":60,"frames":2,"command_scale":1,"view":{"mode":"face"},"manipulation":{"amplitude":1,"timeScale":1,"frameRange":null,"lowpassHz":null,"source":"x"}}"#;
const GOLDEN_SERIES: [u8; 22] =
    [0x90, 0x4e, 0x87, 0x27, 0, 0, 0xa0, 0x9c, 0x01, 0, 0, 0, 0, 0, 0, 2, 0, 0, 0xd0, 0x0f, 0xef, 0x2e];

#[test]
fn the_payload_is_the_formats_golden_bytes() {
    let p = payload(&golden()).unwrap();
    let mut want = b"FDST\x01\xae\x03".to_vec();
    want.extend_from_slice(GOLDEN_HEADER.as_bytes());
    want.extend_from_slice(&GOLDEN_SERIES);
    assert_eq!(GOLDEN_HEADER.len(), 215);
    assert_eq!(String::from_utf8_lossy(&p), String::from_utf8_lossy(&want));
    let link = encode(&golden()).unwrap();
    assert!(link.starts_with("s=1.") && link[4..].bytes().all(|b| b.is_ascii_alphanumeric() || b == b'-' || b == b'_'));
    let d = decode(&format!("#{link}"), "0.1.0", 60.0).unwrap();
    assert_eq!(d, golden());
    assert!(decode(&link, "0.2.0", 60.0).unwrap_err().to_string().contains("model version 0.1.0"));
}

#[test]
fn a_translating_jaw_adds_two_series_after_the_angle_and_a_head_seven() {
    let mut s = Stimulus { jaw_shift: Some(vec![0.001, 0.0, 0.0015, -0.000_002]), ..golden() };
    let p = payload(&s).unwrap();
    assert!(String::from_utf8_lossy(&p).contains(r#""jaw_shift":true"#));
    // the angle's bytes as before, then protrusion 1000, +500 µm; lateral 0, −2 µm (zigzag varints)
    assert_eq!(&p[p.len() - 6..], &[0xd0, 0x0f, 0xe8, 0x07, 0, 3]);
    let (a, b) = (0.1f64, 0.2f64);
    s.head = Some(vec![
        0.0,
        (a / 2.0).sin(),
        0.0,
        (a / 2.0).cos(),
        0.001,
        0.0,
        -0.002,
        0.0,
        (b / 2.0).sin(),
        0.0,
        (b / 2.0).cos(),
        0.0,
        0.0,
        0.0,
    ]);
    let q = quantize(&s).unwrap();
    let d = decode(&encode(&s).unwrap(), "0.1.0", 60.0).unwrap();
    assert_eq!(d, q, "decode(encode(x)) = quantize(x), to the bit");
    assert_eq!(quantize(&q).unwrap(), q, "a quantised stimulus is unchanged");
}

#[test]
fn the_jaw_never_steps_faster_than_the_original() {
    // a take opened from rest at the model's speed limit, then held
    let lim = 4f64.to_radians();
    let jaw: Vec<f64> = (0..12).map(|f| if f < 5 { lim * (f + 1) as f64 } else { 5.0 * lim }).collect();
    let s = Stimulus { commands: vec![0.0; 7 * 12], jaw: jaw.clone(), ..golden() };
    let q = quantize(&s).unwrap().jaw;
    let (mut pq, mut pj) = (0.0, 0.0);
    for (k, &v) in q.iter().enumerate() {
        assert!((v - pq).abs() <= (jaw[k] - pj).abs() + 1e-12 && (v - jaw[k]).abs() < 1e-4, "frame {k}");
        (pq, pj) = (v, jaw[k]);
    }
}

#[test]
fn a_talkers_face_travels_in_the_header_exactly() {
    let face = AdaptConfig {
        landmarks: vec![
            (1, [0.1, -0.02, 1.0 / 3.0]),
            (13, [0.0, 0.01, 0.05]),
            (14, [0.0, -0.01, 0.05]),
            (61, [0.02, 0.0, 0.04]),
        ],
        smoothing_m: 0.0005,
    };
    let s = Stimulus {
        meta: StimulusMeta { face: Some(face.clone()), ..meta(MuscleSet::Face) },
        commands: vec![0.0; 40],
        ..golden()
    };
    let text = String::from_utf8_lossy(&payload(&s).unwrap()).into_owned();
    assert!(text.contains(r#""muscles":"face","controls":20,"face":{"landmarks":[[1,[0.1,-0.02,0.3333333333333333]],[13,[0,0.01,0.05]]"#), "{text}");
    let link = encode(&s).unwrap();
    assert_eq!(setup(&link), Some((MuscleSet::Face, Some(face.clone()))));
    assert_eq!(decode(&link, "0.1.0", 60.0).unwrap().meta.face, Some(face));
    assert_eq!(setup(&encode(&golden()).unwrap()), Some((MuscleSet::Paper, None)));
    assert_eq!(setup("#s=1.garbage"), None);
}

#[test]
fn what_no_decoder_would_read_is_not_written() {
    let bad = |s: Stimulus| encode(&s).unwrap_err().to_string();
    assert!(
        bad(Stimulus { commands: vec![0.0; 13], ..golden() }).contains("command frames of 7 controls for 2 jaw angles")
    );
    assert!(bad(Stimulus { jaw: vec![f64::NAN, 0.0], ..golden() }).contains("non-finite"));
    assert!(bad(Stimulus { jaw_shift: Some(vec![0.05; 4]), ..golden() }).contains("beyond ±20 mm"));
    let mut m = golden();
    m.meta.view.dots = Some("ears".into());
    assert!(bad(m).contains("dot region ears"));
    let mut m = golden();
    m.meta.command_scale = 4.0;
    assert!(bad(m).contains("command scale 4"));
}

#[test]
fn a_talkers_profile_travels_exactly_and_is_checked_against_the_set() {
    use crate::calibrate::{corrective::Field, Profile};
    let controls = MuscleSet::Paper.controls();
    let f = crate::calibrate::corrective::feature_count(7);
    let b: Vec<f64> = (0..3 * 2 * f).map(|i| (i as f64 * 0.7548776662466927).sin() * 1e-3 / 3.0).collect();
    let mut profile = Profile::neutral(&controls);
    profile.gains[1].1 = 1.2345678901234567;
    profile.corrective = Some(Field { features: f, ridge: 0.01, nodes: vec![13, 61], b });
    let mut s = golden();
    s.meta.profile = Some(profile.clone());
    let d = decode(&encode(&s).unwrap(), "0.1.0", 60.0).unwrap();
    assert_eq!(d.meta.profile.as_ref(), Some(&profile), "every number to the bit");
    // a gain for a control the set does not have, and a corrective of another set, are refused
    let mut other = s.clone();
    other.meta.profile.as_mut().unwrap().gains.push(("FROmed".into(), 1.0));
    assert!(encode(&other).unwrap_err().to_string().contains("gain for FROmed"));
    let mut other = s.clone();
    other.meta.profile.as_mut().unwrap().corrective.as_mut().unwrap().features = 24;
    assert!(encode(&other).unwrap_err().to_string().contains("corrective is not one for the paper set"));
}
