//! One long recording on several cores (issue #14): segments planned, inverted at once, stitched; the
//! stitched run against the sequential one on a real take; a divergence in a later segment.

use crate::common;

use facedyn_core::inversion::segments::{plan, Segment, DEFAULT_OVERLAP};
use facedyn_core::inversion::track::{replay_nodes, Inversion, InversionOptions, Stop};
use facedyn_core::study::Study;
use facedyn_core::ModelConfig;
use glam::DVec3;

#[test]
fn segments_cover_the_frames_in_order_with_their_warm_ups() {
    let p = plan(1000, 3, 60).unwrap();
    assert_eq!(
        p,
        vec![
            Segment { warm_from: 0, start: 0, end: 333 },
            Segment { warm_from: 273, start: 333, end: 666 },
            Segment { warm_from: 606, start: 666, end: 1000 }
        ]
    );
    // a short recording gets fewer segments, each keeping at least the overlap
    assert_eq!(plan(100, 8, 60).unwrap().len(), 1);
    assert_eq!(plan(130, 8, 60).unwrap().len(), 2);
    assert!(plan(0, 2, 60).is_err());
    assert!(plan(100, 0, 60).is_err());
}

/// JawMoCap's first `frames` frames, prepared with nothing chosen, Mouth_UpR1 and Chin_R2 held out.
fn jaw_take(frames: usize) -> Study {
    let bytes = std::fs::read(common::shared().join("data/animface/JawMoCap.trc")).unwrap();
    let mut study = Study::new(&ModelConfig::default()).unwrap();
    study.import(&bytes, None, &Default::default()).unwrap();
    let mut o = facedyn_core::preprocess::PrepareOptions::default();
    o.held_out = vec!["Mouth_UpR1".into(), "Chin_R2".into()];
    study.prepare(&o).unwrap();
    study.truncate(frames).unwrap();
    study
}

fn rms_mm(a: &[DVec3], b: &[DVec3]) -> f64 {
    (a.iter().zip(b).map(|(p, q)| (*p - *q).length_squared()).sum::<f64>() / a.len() as f64).sqrt() * 1e3
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

#[test]
fn a_real_take_in_two_segments_fits_as_the_sequential_run_does() {
    two_segments_fit_as_the_sequential_run(&InversionOptions::default());
}

#[test]
fn with_the_predicted_first_step_too() {
    // without the seed simulated every eighth frame (`inversion/predict.rs`) the second segment's skin
    // was 0.363 mm (median) from the sequential run's, against 0.158 with it (resumed: 0.139)
    two_segments_fit_as_the_sequential_run(&InversionOptions { predict_first_step: true, ..Default::default() });
}

fn two_segments_fit_as_the_sequential_run(opt: &InversionOptions) {
    let frames = 600;
    let mut study = jaw_take(frames);
    let opt = opt.clone();
    study.start_inversion(&opt).unwrap();
    study.run(&mut |_| true).unwrap();
    let seq = study.commands().to_vec();
    let seq_eval = study.evaluate().unwrap();

    study.start_inversion(&opt).unwrap();
    assert_eq!(study.run_segments(&opt, 2, DEFAULT_OVERLAP, &|_| true).unwrap(), None);
    let par = study.commands().to_vec();
    assert_eq!(par.len(), frames);
    let reports = &study.inversion().unwrap().result.reports;
    assert!(reports.iter().enumerate().all(|(k, r)| r.frame == k), "frames numbered across the segments");
    let par_eval = study.evaluate().unwrap();

    // determinism: the same segments again give the same commands, bit for bit
    study.start_inversion(&opt).unwrap();
    study.run_segments(&opt, 2, DEFAULT_OVERLAP, &|_| true).unwrap();
    assert!(study.commands() == par.as_slice(), "a segmented run is deterministic");

    // the first segment is the sequential run itself
    assert!(par[..300] == seq[..300]);

    // the replays: tracked and held-out nodes, per frame
    let nodes: Vec<u32> = study.tracked().iter().chain(study.held_out()).map(|p| p.1).collect();
    let model = study.model();
    let a = replay_nodes(model, &model.rest_state(), &seq, study.jaw(), &nodes).unwrap();
    let b = replay_nodes(model, &model.rest_state(), &par, study.jaw(), &nodes).unwrap();
    let diff: Vec<f64> = a[300..].iter().zip(&b[300..]).map(|(p, q)| rms_mm(p, q)).collect();
    // the yardstick: the sequential run resumed at frame 300 (the same state and seed, its Jacobian
    // recomputed) is as far from itself; the segmented run must be no farther than that (+50 %)
    let tracked: Vec<u32> = study.tracked().iter().map(|p| p.1).collect();
    let tg: Vec<Vec<DVec3>> =
        study.targets().iter().map(|f| study.tracked().iter().map(|&(m, _)| f[m]).collect()).collect();
    let mut inv =
        Inversion::resume(model, &model.rest_state(), &tracked, &opt, &seq[..300], &tg[..300], study.jaw()).unwrap();
    for f in 300..frames {
        inv.solve_frame(model, &tg[f], study.jaw()[f]).unwrap().unwrap();
    }
    let c = replay_nodes(model, &model.rest_state(), &inv.result.commands, study.jaw(), &nodes).unwrap();
    let yard: Vec<f64> = a[300..].iter().zip(&c[300..]).map(|(p, q)| rms_mm(p, q)).collect();
    let (md, my) = (median(diff.clone()), median(yard.clone()));
    let (xd, xy) = (diff.iter().copied().fold(0.0, f64::max), yard.iter().copied().fold(0.0, f64::max));
    // the worst frame: within the same margin, or 1 mm — the redundant controls leave equally good fits
    // apart (with the effort term w_size = 1e-6: median 0.093 against the resumed run's 0.140, but one
    // stretch near frame 448 0.68 mm apart against its 0.42, at a fit difference of 0.02 mm; without
    // it the maxima were 1.02 and 1.68 mm)
    assert!(
        md <= 1.5 * my + 0.02 && xd <= (1.5 * xy + 0.05).max(1.0),
        "segmented: median {md:.3}, max {xd:.3} mm; resumed: median {my:.3}, max {xy:.3} mm"
    );
    // and the fit is the same, frame by frame on average
    let fit = |p: &[DVec3], f: usize| {
        let d: Vec<f64> = tg[f]
            .iter()
            .enumerate()
            .filter(|(_, m)| m.is_finite())
            .map(|(i, m)| (p[i] - *m).length_squared())
            .collect();
        (d.iter().sum::<f64>() / d.len() as f64).sqrt() * 1e3
    };
    let dfit = (300..frames).map(|f| (fit(&a[f], f) - fit(&b[f], f)).abs()).sum::<f64>() / (frames - 300) as f64;
    // against the same yardstick: the resumed sequential run's fit differs from the sequential one by
    // 0.05 mm on average with the 3-DOF jaw (0.05 also with the 1-DOF hinge, where the segmented run
    // differs by 0.03)
    let dyard = (300..frames).map(|f| (fit(&a[f], f) - fit(&c[f], f)).abs()).sum::<f64>() / (frames - 300) as f64;
    assert!(
        dfit < 0.05f64.max(1.5 * dyard),
        "per-frame fit differs by {dfit:.3} mm on average (resumed: {dyard:.3} mm)"
    );
    // and it is no worse on the whole: the second half's mean fit within 5 % (measured: 2.36 against
    // 2.31 mm with the 3-DOF jaw; 2.86 against 2.88 with the 1-DOF hinge)
    let mean_fit = |p: &[Vec<DVec3>]| (300..frames).map(|f| fit(&p[f], f)).sum::<f64>() / (frames - 300) as f64;
    assert!(
        mean_fit(&b) <= 1.05 * mean_fit(&a),
        "second half: segmented {:.3} mm, sequential {:.3} mm",
        mean_fit(&b),
        mean_fit(&a)
    );
    eprintln!("segmented vs sequential: median {md:.3}, max {xd:.3} mm (resumed: {my:.3}, {xy:.3}); fit difference {dfit:.4} mm");
    let (s3, p3) = (seq_eval.table3.unwrap(), par_eval.table3.unwrap());
    assert!((s3.median - p3.median).abs() < 0.05, "RMS median {:.3} vs {:.3} mm", s3.median, p3.median);
    let (sh, ph) = (seq_eval.mean_rho_held_out.unwrap(), par_eval.mean_rho_held_out.unwrap());
    // the yardstick again: the resumed run's held-out ρ
    let rh = study.evaluate_commands(&inv.result.commands, &[]).unwrap().mean_rho_held_out.unwrap();
    eprintln!("held-out ρ: sequential {sh:.3}, segmented {ph:.3}, resumed {rh:.3}");
    // the boundary's cost: with the 1-DOF hinge 0.865 against 0.863; with the 3-DOF jaw 0.842 against
    // 0.871 (the inversion is more path-dependent: a 2 s warm-up gave 0.871, 1.5 s 0.875, 3.3 s 0.866)
    assert!((sh - ph).abs() < 0.035, "held-out ρ {sh:.3} vs {ph:.3} (resumed {rh:.3})");
}

#[test]
fn a_divergence_in_a_later_segment_keeps_the_frames_before_it() {
    let frames = 400;
    let mut study = jaw_take(frames);
    // frame 300's markers all thrown 60 mm off: the fit passes the divergence limit (20 mm) there
    let names = study.names().to_vec();
    let mut targets = study.targets().to_vec();
    for p in targets[300].iter_mut() {
        *p += DVec3::new(0.06, 0.0, 0.0);
    }
    let (tracked, held, jaw) = (study.tracked().to_vec(), study.held_out().to_vec(), study.jaw().to_vec());
    study.load_targets(names, 60.0, targets).unwrap();
    study.set_jaw(jaw).unwrap();
    study.set_correspondences(tracked, held).unwrap();
    let opt = InversionOptions::default();
    study.start_inversion(&opt).unwrap();
    let stop = study.run_segments(&opt, 2, DEFAULT_OVERLAP, &|_| true).unwrap();
    assert!(matches!(stop, Some(Stop::Diverged { frame: 300, .. })), "{stop:?}");
    assert_eq!(study.commands().len(), 300, "the frames before the divergence are kept, the rest dropped");
    assert!(stop.unwrap().to_string().contains("frame 300"));
    // the evaluation still runs on what was kept
    assert_eq!(study.evaluate().unwrap().tracked.len(), study.tracked().len());
}

#[test]
fn a_cancelled_segmented_run_keeps_a_contiguous_prefix() {
    let mut study = jaw_take(300);
    let opt = InversionOptions::default();
    study.start_inversion(&opt).unwrap();
    let n = std::sync::atomic::AtomicUsize::new(0);
    let stop =
        study.run_segments(&opt, 2, 30, &|k| n.fetch_add(k, std::sync::atomic::Ordering::Relaxed) < 100).unwrap();
    assert!(matches!(stop, Some(Stop::Cancelled { .. })), "{stop:?}");
    let kept = study.commands().len();
    assert!(kept < 300, "{kept} frames kept");
    assert!(study.inversion().unwrap().result.reports.iter().enumerate().all(|(k, r)| r.frame == k));
}
