//! Issue #4 (first part): TRC import on the AnimFace recordings, round trip, and bad input.
use crate::common::shared;
use facedyn_core::io::{trc, Units};

#[test]
fn every_animface_take_imports_with_the_right_numbers() {
    let dir = shared().join("data/animface");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    for take in ["JawMoCap", "CheeksMoCap", "EyebrowsMoCap", "NoseMoCap"] {
        let text = std::fs::read_to_string(dir.join(format!("{take}.trc"))).unwrap();
        let t = trc::read(&text).unwrap_or_else(|e| panic!("{take}: {e}"));
        assert_eq!(t.markers(), 41, "{take}");
        assert_eq!(t.rate_hz, 60.0, "{take}");
        assert_eq!(t.units, Units::Mm, "{take}");
        assert_eq!(t.frames() as u64, summary[take]["frames"].as_u64().unwrap(), "{take}");
        let order: Vec<String> = summary[take]["markers_in_order"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_str().unwrap().to_string())
            .collect();
        assert_eq!(t.names, order, "{take}");
        assert_eq!(t.missing_samples(), 0, "{take} has no gaps");
        assert!(t.warnings.is_empty(), "{take}: {:?}", t.warnings);
    }
}

fn small() -> String {
    "PathFileType\t4\t(X/Y/Z)\tx.trc\t\t\n\
     DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n\
     100.00\t100.00\t3\t2\t     mm\t100\t1\t3\t\t\n\
     Frame#\tTime\tA\t\t\tB\t\t\t\n\
     \t\tX1\tY1\tZ1\tX2\tY2\tZ2\n\
     \t\t\t\t\n\
     1\t0.00\t1.5\t2\t3\t4\t5\t6\t\t\n\
     2\t0.01\t\t\t\t4.25\t5\t6\n\
     3\t0.02\tNaN\tNaN\tNaN\t-1e-3\t0\t7\n"
        .to_string()
}

#[test]
fn quirks_missing_cells_and_round_trip() {
    let t = trc::read(&small()).unwrap();
    assert_eq!((t.markers(), t.frames(), t.rate_hz, t.units), (2, 3, 100.0, Units::Mm));
    assert_eq!(t.missing_samples(), 2);
    let back = trc::read(&trc::write(&t, "x.trc")).unwrap();
    assert_eq!(back.names, t.names);
    assert_eq!(back.rate_hz, t.rate_hz);
    for (a, b) in t.data.iter().zip(&back.data) {
        assert!(a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()), "{a} vs {b}");
    }
    // a real take survives the round trip too
    let text = std::fs::read_to_string(shared().join("data/animface/NoseMoCap.trc")).unwrap();
    let t = trc::read(&text).unwrap();
    assert_eq!(trc::read(&trc::write(&t, "n.trc")).unwrap().data, t.data);
}

#[test]
fn bad_input_gets_a_clear_error_naming_the_place() {
    let e = |s: &str| trc::read(s).unwrap_err().to_string();
    assert!(e("").contains("empty"));
    assert!(e("hello\nworld").contains("not a TRC file"));
    assert!(e(&small().lines().take(3).collect::<Vec<_>>().join("\n")).contains("truncated header"));
    assert!(
        e(&small().replace("1.5", "abc")).contains("line 7")
            && e(&small().replace("1.5", "abc")).contains("not a number: `abc`")
    );
    assert!(e(&small().replace("\t4.25\t5\t6", "\t4.25")).contains("ragged row"));
    assert!(e(&small().replace("100.00\t100.00", "0\t100.00")).contains("DataRate must be a positive"));
    assert!(e(&small().replace("100.00\t100.00", "-5\t100.00")).contains("DataRate must be a positive"));
    assert!(e(&small().replace("100.00\t100.00", "NaN\t100.00")).contains("DataRate"));
    assert!(e(&small().replace("\tB\t", "\tA\t")).contains("duplicate marker name `A`"));
    assert!(e(&small().replace("1.5", "inf")).contains("not a finite coordinate"));
    assert!(e(&small().replace("     mm", "furlongs")).contains("unknown Units"));
    // a header claiming a billion frames in a small file: read what is there, say so, allocate nothing more
    let t = trc::read(&small().replace("\t3\t2\t", "\t1000000000\t2\t")).unwrap();
    assert_eq!(t.frames(), 3);
    assert!(t.warnings[0].contains("declares 1000000000 frames; 3 are present"));
    // binary junk
    let junk: String = (0..2000u32).map(|i| char::from_u32(1 + (i * 7919) % 250).unwrap()).collect();
    assert!(trc::read(&junk).is_err());
}
