//! Issue #4: every parser on random and mutated input — no panic, no hang, output bounded by the input.
//! proptest (not cargo-fuzz: it needs a nightly toolchain and libFuzzer, and this runs inside `cargo
//! test` in CI). Case counts: FACEDYN_FUZZ_CASES (default 3000 per property); the closing note of issue
//! #4 states a longer run.
use crate::common;
use facedyn_core::io::{c3d, csv, ndi, read_bytes, trc, Format};
use proptest::prelude::*;

fn cases() -> u32 {
    std::env::var("FACEDYN_FUZZ_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(3000)
}

fn seed_files() -> Vec<Vec<u8>> {
    let t = common::small(&["A", "B", "C"], 4, 60.0);
    vec![
        c3d::write_float_intel(&t),
        c3d::write_variant(&t, "dec", false),
        c3d::write_variant(&t, "mips", true),
        ndi::write_float_file(&t),
        trc::write(&t, "x.trc").into_bytes(),
        csv::write(&t).into_bytes(),
        b"Number of frames: 2\nFrequency: 50\nUnits: mm\n\nFrame\tA x\tA y\tA z\t\n1\t1\t2\t3\t\n2\t\t\t\t\n".to_vec(),
    ]
}

fn check(bytes: &[u8]) {
    for f in
        [None, Some(Format::C3d), Some(Format::Trc), Some(Format::NdiExport), Some(Format::NdiFloat), Some(Format::Csv)]
    {
        if let Ok((_, t)) = read_bytes(bytes, f, &csv::CsvOptions { rate_hz: Some(60.0), units: None }) {
            assert!(t.validate().is_ok());
            // Memory bounded by the file: a sample takes at least one byte of input except for C3D/NDI
            // float records (12–16 bytes per point) — never more samples than bytes.
            assert!(t.data.len() / 3 <= bytes.len().max(1), "{} samples from {} bytes", t.data.len() / 3, bytes.len());
            assert!(t.data.iter().all(|v| v.is_finite() || v.is_nan()));
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(), failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..2048)) {
        check(&bytes);
    }

    #[test]
    fn mutated_files_never_panic(which in 0usize..7, edits in proptest::collection::vec((any::<u16>(), any::<u8>()), 1..12), cut in any::<u16>()) {
        let mut b = seed_files()[which].clone();
        for (at, v) in edits {
            if !b.is_empty() {
                let i = at as usize % b.len();
                b[i] = v;
            }
        }
        let keep = if cut % 4 == 0 { (cut as usize) % (b.len() + 1) } else { b.len() };
        b.truncate(keep);
        check(&b);
    }

    #[test]
    fn random_text_never_panics(s in "[0-9a-zA-Z_ .,;:\t\n#()\\[\\]-]{0,600}") {
        check(s.as_bytes());
        let with_header = format!("PathFileType\t4\t(X/Y/Z)\tx\n{s}");
        check(with_header.as_bytes());
        let ndi = format!("Number of frames: 3\nFrequency: 50\n{s}");
        check(ndi.as_bytes());
    }
}
