//! Issue #4: C3D, NDI (export and float file) and CSV import on the shared fixtures and on files made
//! here in every variant; content sniffing; round trips; bad input named by line, column or byte.
use crate::common;
use facedyn_core::io::{c3d, csv, detect, ndi, read_bytes, trc, Format, Trajectory, Units};

fn read_file(rel: &str) -> (Format, Trajectory) {
    common::read_shared(rel)
}

/// A small synthetic recording: 3 markers, 5 frames, one missing sample.
fn synth() -> Trajectory {
    common::small(&["Lip_Up", "Chin", "Nose tip"], 5, 100.0)
}

fn same(a: &Trajectory, b: &Trajectory, tol: f64) {
    assert_eq!(a.names, b.names);
    assert_eq!(a.frames(), b.frames());
    for (i, (x, y)) in a.data.iter().zip(&b.data).enumerate() {
        assert!(x.is_nan() == y.is_nan() && (x.is_nan() || (x - y).abs() <= tol), "value {i}: {x} vs {y}");
    }
}

#[test]
fn ndi_exports_import_with_the_right_numbers() {
    let (f, t) = read_file("data/ndi-first-principles/test_optotrak_full_500frames.tsv");
    assert_eq!(f, Format::NdiExport);
    assert_eq!((t.markers(), t.frames(), t.rate_hz, t.units), (12, 500, 50.0, Units::Mm));
    assert!(t.warnings.is_empty(), "{:?}", t.warnings);
    let (_, s) = read_file("data/ndi-first-principles/test_optotrak_trimmed.tsv");
    assert_eq!((s.markers(), s.frames(), s.rate_hz), (2, 10, 50.0));
    assert_eq!(s.names, vec!["Beam1", "Beam2"]);
    assert_eq!(s.data[0], 486.618957520);
    assert_eq!(s.data[5], -2552.003173828);
}

#[test]
fn optotrak_c3d_reports_29_of_1149_frames() {
    let (f, t) = read_file("data/optotrak-c3d/Optotrak.c3d");
    assert_eq!(f, Format::C3d);
    assert_eq!((t.markers(), t.frames(), t.rate_hz, t.units), (54, 29, 30.0, Units::Mm));
    assert!(t.warnings.iter().any(|w| w.contains("1149") && w.contains("29")), "{:?}", t.warnings);
    assert_eq!(t.names[0], "Marker_1");
    assert!(t.missing_samples() > 0 && t.missing_samples() < 54 * 29);
    // Present points are body markers in mm: within a few metres of the camera, none at the origin.
    for p in t.data.chunks(3).filter(|p| p[0].is_finite()) {
        assert!(p.iter().all(|v| v.abs() < 5000.0) && p.iter().any(|v| v.abs() > 1.0), "{p:?}");
    }
}

#[test]
fn c3d_every_processor_and_data_format_round_trips() {
    let t = synth();
    for proc_ in ["intel", "dec", "mips"] {
        for float in [true, false] {
            let bytes = c3d::write_variant(&t, proc_, float);
            assert_eq!(detect(&bytes).unwrap(), Format::C3d, "{proc_} {float}");
            let r = c3d::read(&bytes).unwrap_or_else(|e| panic!("{proc_} float={float}: {e}"));
            assert_eq!(r.rate_hz, 100.0);
            // float32 keeps ~7 digits; integer data is quantised by POINT:SCALE (max/30000).
            let tol = if float { 1e-4 } else { 300.0 / 30000.0 };
            same(&t, &r, tol);
        }
    }
}

/// A gait lab's C3D: markers, then model outputs stored as POINT entries (an angle, a moment at 25,165, a
/// power) and a garbage channel — read as the field's readers read it.
#[test]
fn c3d_point_entries_that_are_not_markers_are_kept_apart_and_garbage_is_masked() {
    let names = ["LASI", "LKneeAngles", "LHipMomentAbs", "RASI", "LAnklePower", "Channel152"];
    let mut t = common::small(&names, 6, 100.0);
    t.data[(3 * 6 + 2) * 3] = 25_165.0e3; // a moment in N·mm, far beyond any marker
    for f in 0..6 {
        t.data[(f * 6 + 5) * 3 + 2] = if f % 2 == 0 { 9.9e12 } else { -7.0e11 };
        // garbage every frame
    }
    let lists = vec![
        ("ANGLES", vec!["LKneeAngles".to_string()]),
        ("MOMENTS", vec!["LHipMomentAbs".to_string()]),
        ("POWERS", vec!["LAnklePower".to_string()]),
    ];
    let r = c3d::read(&c3d::write_float_intel_with(&t, &lists)).unwrap();
    assert_eq!(r.names, vec!["LASI", "RASI", "Channel152"]);
    let kinds: Vec<(&str, &str)> = r.not_markers.iter().map(|n| (n.name.as_str(), n.kind.as_str())).collect();
    assert_eq!(kinds, vec![("LKneeAngles", "angle"), ("LHipMomentAbs", "moment"), ("LAnklePower", "power")]);
    // the markers' numbers are the markers' own (not shifted by the entries taken out)
    assert_eq!(r.data[3], t.data[3 * 3] as f32 as f64);
    // the garbage channel: every sample masked, one warning naming it, its frames and count
    let w: Vec<&String> = r.warnings.iter().filter(|w| w.contains("beyond")).collect();
    assert_eq!(w.len(), 1, "{:?}", r.warnings);
    assert!(w[0].contains("`Channel152`") && w[0].contains("6 sample(s)") && w[0].contains("frames 0–5"), "{}", w[0]);
    assert!((0..6).all(|f| r.data[(f * 3 + 2) * 3].is_nan()));
    // the summary shows them apart
    let s = facedyn_core::io::summary_json(Format::C3d, &r);
    assert_eq!(s["markers"], 3);
    assert_eq!(s["not_markers"][1]["name"], "LHipMomentAbs");
    // per-point units (as NDI writes them): a point in degrees is not a marker
    let units = vec!["mm".to_string(), "deg".into(), "mm".into(), "mm".into(), "mm".into(), "mm".into()];
    let r = c3d::read(&c3d::write_float_intel_with(&t, &[("UNITS", units)])).unwrap();
    assert_eq!(r.not_markers.len(), 1);
    assert_eq!((r.not_markers[0].name.as_str(), r.not_markers[0].kind.as_str()), ("LKneeAngles", "unit deg"));
    assert_eq!(r.units, Units::Mm);
    // a file of nothing but angles is refused, saying so
    let lists = vec![("ANGLES", names.iter().map(|s| s.to_string()).collect())];
    let e = c3d::read(&c3d::write_float_intel_with(&t, &lists)).unwrap_err().to_string();
    assert!(e.contains("no marker") && e.contains("6 3-D points"), "{e}");
}

#[test]
fn ndi_float_file_round_trips_and_reads_the_missing_code() {
    let t = synth();
    let b = ndi::write_float_file(&t);
    assert_eq!(detect(&b).unwrap(), Format::NdiFloat);
    let r = ndi::read_float_file(&b).unwrap();
    assert_eq!(r.names, vec!["Marker_01", "Marker_02", "Marker_03"]);
    assert_eq!(r.missing_samples(), 1);
    for (x, y) in t.data.iter().zip(&r.data) {
        assert!(x.is_nan() == y.is_nan() && (x.is_nan() || (x - y).abs() < 1e-4));
    }
    // Declared frames beyond the bytes: read what is there, say so.
    let mut big = b.clone();
    big[5..9].copy_from_slice(&1_000_000_000i32.to_le_bytes());
    let r = ndi::read_float_file(&big).unwrap();
    assert_eq!(r.frames(), 5);
    assert!(r.warnings[0].contains("1000000000"));
}

#[test]
fn csv_and_trc_round_trips_are_exact() {
    let t = synth();
    let text = csv::write(&t);
    let r = csv::read(&text, &Default::default()).unwrap();
    assert_eq!(r.rate_hz, t.rate_hz);
    assert_eq!(r.units, t.units);
    same(&t, &r, 0.0);
    let r = trc::read(&trc::write(&t, "x.trc")).unwrap();
    same(&t, &r, 0.0);
}

#[test]
fn csv_header_spellings_delimiters_and_inference() {
    for (delim, sep) in [(",", "_"), (";", " "), ("\t", "."), (",", ":")] {
        let axes = if sep == "." { ["X", "Y", "Z"] } else { ["x", "y", "z"] };
        let head: Vec<String> = ["frame".to_string(), "time".to_string()]
            .into_iter()
            .chain(["A", "B"].iter().flat_map(|m| axes.iter().map(move |a| format!("{m}{sep}{a}"))))
            .collect();
        let mut s = head.join(delim) + "\n";
        for f in 0..4 {
            let row: Vec<String> = [format!("{}", f + 1), format!("{}", f as f64 / 50.0)]
                .into_iter()
                .chain((0..6).map(|c| format!("{}", 40.0 * c as f64 + f as f64)))
                .collect();
            s += &(row.join(delim) + "\n");
        }
        let t = csv::read(&s, &Default::default()).unwrap_or_else(|e| panic!("delim {delim:?} sep {sep:?}: {e}"));
        assert_eq!(t.names, vec!["A", "B"], "{delim:?} {sep:?}");
        assert_eq!(t.rate_hz, 50.0);
        assert_eq!(t.units, Units::Mm);
        assert!(t.warnings.iter().any(|w| w.contains("inferred")), "{:?}", t.warnings);
        assert_eq!(t.data[3], 120.0);
    }
    // Units from the title, rate from the caller.
    let t = csv::read(
        "M_x (m),M_y (m),M_z (m)\n0.1,0.2,0.3\n0.1,0.2,0.31\n",
        &csv::CsvOptions { rate_hz: Some(60.0), units: None },
    )
    .unwrap();
    assert_eq!((t.units, t.rate_hz), (Units::M, 60.0));
    assert!(t.warnings.is_empty());
}

fn error_of(bytes: &[u8], format: Option<Format>) -> String {
    match read_bytes(bytes, format, &Default::default()) {
        Ok((f, t)) => panic!("accepted as {f:?}: {} markers {} frames", t.markers(), t.frames()),
        Err(e) => e.to_string(),
    }
}

#[test]
fn bad_input_gets_a_clear_error_naming_where() {
    let trc_ok = trc::write(&synth(), "x.trc");
    let csv_ok = csv::write(&synth());
    let ndi_ok = "Number of frames: 2\nFrequency: 50\nUnits: mm\n\nFrame\tA x\tA y\tA z\tB x\tB y\tB z\t\n1\t1\t2\t3\t4\t5\t6\t\n2\t1\t2\t3\t4\t5\t6\t\n";
    assert!(read_bytes(ndi_ok.as_bytes(), None, &Default::default()).is_ok());
    let c3d_ok = c3d::write_float_intel(&synth());
    let c3d_data_start = (c3d_ok[16] as usize - 1) * 512; // header word 9: the data section's block
    let cases: Vec<(&str, Vec<u8>, Option<Format>, &[&str])> = vec![
        ("0 bytes", vec![], None, &["empty"]),
        ("0-byte C3D", vec![], Some(Format::C3d), &["empty"]),
        ("C3D truncated in its header", c3d_ok[..300].to_vec(), Some(Format::C3d), &["byte", "512"]),
        ("C3D truncated in its parameters", c3d_ok[..600].to_vec(), Some(Format::C3d), &["byte"]),
        (
            "C3D wrong magic",
            {
                let mut b = c3d_ok.clone();
                b[1] = 0x51;
                b
            },
            Some(Format::C3d),
            &["byte 1", "0x50"],
        ),
        (
            "C3D unknown processor",
            {
                let mut b = c3d_ok.clone();
                b[512 + 3] = 99;
                b
            },
            Some(Format::C3d),
            &["processor"],
        ),
        ("C3D with no data", c3d_ok[..c3d_data_start].to_vec(), Some(Format::C3d), &["no complete frame"]),
        ("NDI float truncated header", vec![32u8; 100], Some(Format::NdiFloat), &["byte", "256"]),
        (
            "NDI float wrong filetype",
            {
                let mut b = ndi::write_float_file(&synth());
                b[0] = 7;
                b
            },
            Some(Format::NdiFloat),
            &["filetype"],
        ),
        (
            "NDI float zero rate",
            {
                let mut b = ndi::write_float_file(&synth());
                b[9..13].copy_from_slice(&0f32.to_le_bytes());
                b
            },
            Some(Format::NdiFloat),
            &["frequency"],
        ),
        (
            "TRC non-numeric cell",
            trc_ok.replacen("\t-250\t", "\tabc\t", 1).into_bytes(),
            None,
            &["line 7", "column 3", "abc"],
        ),
        (
            "TRC ragged row",
            {
                let mut l: Vec<&str> = trc_ok.lines().collect();
                let short = "1\t0\t1\t2";
                l[6] = short;
                (l.join("\n") + "\n").into_bytes()
            },
            None,
            &["line 7", "ragged"],
        ),
        ("TRC zero rate", trc_ok.replacen("100\t100\t5", "0\t0\t5", 1).into_bytes(), None, &["DataRate", "positive"]),
        (
            "TRC negative rate",
            trc_ok.replacen("100\t100\t5", "-60\t-60\t5", 1).into_bytes(),
            None,
            &["DataRate", "positive"],
        ),
        ("TRC NaN rate", trc_ok.replacen("100\t100\t5", "NaN\tNaN\t5", 1).into_bytes(), None, &["DataRate"]),
        ("TRC duplicate names", trc_ok.replacen("Chin", "Lip_Up", 1).into_bytes(), None, &["duplicate", "Lip_Up"]),
        (
            "TRC infinite coordinate",
            trc_ok.replacen("\t-250\t", "\tinf\t", 1).into_bytes(),
            None,
            &["line 7", "finite"],
        ),
        (
            "CSV non-numeric",
            csv_ok.replacen(",-250,", ",1.2.3,", 1).into_bytes(),
            None,
            &["line 4", "column 3", "1.2.3"],
        ),
        ("CSV ragged", (csv_ok.clone() + "9,1,2\n").into_bytes(), None, &["line 9", "ragged"]),
        (
            "CSV duplicate column",
            "# rate_hz: 60\nA_x,A_y,A_z,A_x\n1,2,3,4\n".as_bytes().to_vec(),
            None,
            &["line 2", "duplicate"],
        ),
        ("CSV missing axis", "# rate_hz: 60\nA_x,A_y\n1,2\n".as_bytes().to_vec(), None, &["no z column"]),
        ("CSV zero rate", csv_ok.replacen("rate_hz: 100", "rate_hz: 0", 1).into_bytes(), None, &["positive"]),
        ("CSV no rate", "A_x,A_y,A_z\n1,2,3\n".as_bytes().to_vec(), None, &["rate is unknown"]),
        (
            "CSV unknown column",
            "# rate_hz: 60\nfoo,A_x,A_y,A_z\n1,1,2,3\n".as_bytes().to_vec(),
            None,
            &["column 1", "foo"],
        ),
        ("CSV infinite coordinate", csv_ok.replacen(",-250,", ",-inf,", 1).into_bytes(), None, &["line 4", "finite"]),
        (
            "binary junk as CSV",
            (0..2000u32).map(|i| (i.wrapping_mul(2654435761) >> 13) as u8).collect(),
            Some(Format::Csv),
            &["byte"],
        ),
        (
            "binary junk sniffed",
            (0..2000u32).map(|i| (i.wrapping_mul(2654435761) >> 13) as u8).collect(),
            None,
            &["byte"],
        ),
        (
            "NDI export ragged",
            ndi_ok.replacen("2\t1\t2\t3\t4\t5\t6\t", "2\t1\t2", 1).into_bytes(),
            None,
            &["line 7", "ragged"],
        ),
        (
            "NDI export bad frequency",
            ndi_ok.replacen("Frequency: 50", "Frequency: -5", 1).into_bytes(),
            None,
            &["line 2", "Frequency"],
        ),
        (
            "NDI export non-numeric",
            ndi_ok.replacen("1\t1\t2", "1\tx1\t2", 1).into_bytes(),
            None,
            &["line 6", "column 2", "x1"],
        ),
        (
            "NDI export duplicate names",
            ndi_ok.replacen("B x\tB y\tB z", "A x\tA y\tA z", 1).into_bytes(),
            None,
            &["line 5", "duplicate"],
        ),
        (
            "NDI export no rows",
            "Number of frames: 1000000000\nFrequency: 50\nUnits: mm\n\nFrame\tA x\tA y\tA z\t\n".as_bytes().to_vec(),
            None,
            &["no data rows"],
        ),
    ];
    assert!(cases.len() >= 30);
    for (what, bytes, fmt, needles) in cases {
        let e = error_of(&bytes, fmt);
        for n in needles {
            assert!(e.contains(n), "{what}: `{e}` lacks `{n}`");
        }
    }
}

#[test]
fn a_billion_declared_frames_in_a_small_file_reads_what_is_there() {
    let t = synth();
    let text = trc::write(&t, "x.trc").replacen("\t5\t3\tmm", "\t1000000000\t3\tmm", 1);
    let r = trc::read(&text).unwrap();
    assert_eq!(r.frames(), 5);
    assert!(r.warnings[0].contains("1000000000"), "{:?}", r.warnings);
    let ndi = "Number of frames: 1000000000\nFrequency: 50\nUnits: mm\n\nFrame\tA x\tA y\tA z\t\n1\t1\t2\t3\t\n";
    let r = ndi::read_export(ndi).unwrap();
    assert_eq!(r.frames(), 1);
    // C3D declaring 65535 frames (the header maximum) with 5 present.
    let mut b = c3d::write_float_intel(&t);
    b[8..10].copy_from_slice(&65535u16.to_le_bytes());
    // … in both the header word 5 and POINT:FRAMES (name, offset, type, ndims, then the int16).
    let at = b.windows(6).position(|w| w == b"FRAMES").unwrap() + 6 + 2 + 2;
    b[at..at + 2].copy_from_slice(&(-1i16).to_le_bytes());
    let r = c3d::read(&b).unwrap();
    assert_eq!(r.frames(), 5);
}

#[test]
fn c3d_point_frames_past_the_header_range_are_block_padding() {
    // a vendor's file: the header's range 1 … 5, POINT:FRAMES 6, the data padded with a zero frame
    let t = synth();
    let mut b = c3d::write_float_intel(&t);
    let at = b.windows(6).position(|w| w == b"FRAMES").unwrap() + 6 + 2 + 2;
    b[at..at + 2].copy_from_slice(&6i16.to_le_bytes());
    let frame_bytes = 3 * 4 * 4;
    b.extend(std::iter::repeat_n(0u8, frame_bytes));
    let r = c3d::read(&b).unwrap();
    assert_eq!(r.frames(), 5, "the padding was read as a frame");
    assert!(r.warnings.iter().any(|w| w.contains("POINT:FRAMES says 6") && w.contains("read 5")), "{:?}", r.warnings);
    same(&t, &r, 1e-4);
}
