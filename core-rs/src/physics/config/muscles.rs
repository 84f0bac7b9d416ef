//! The muscles: the control names, the two muscle sets (the paper's and the whole face's), a muscle's
//! definition with its bounds and units, and every muscle of both sets with its anatomy and its force.

use crate::error::{CoreError, Result};
use serde::{Deserialize, Serialize};

/// Names of the paper's 7 controls (commands M̄) in their fixed order. LAO and ZYG share one command [S:PM].
pub const PAPER_CONTROLS: [&str; 7] = ["LLS", "LAO+ZYG", "DAO", "DLI", "MENT", "OOS", "OOI"];

/// The whole face's controls after the paper's 7 (see [`face_muscles`]).
pub const FACE_EXTRA_CONTROLS: [&str; 13] =
    ["FROmed", "FROlat", "CORR+PROC", "OOCo", "OOCp", "LPS", "NAS", "LLSAN", "ZYGmin", "RIS", "BUC", "PLAT", "INC"];

/// Which muscles a model has: the paper's lower face, or the whole face (the paper's 7 controls first,
/// unchanged, then the upper face's and the other lower-face muscles'). See [`default_muscles`] and
/// [`face_muscles`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MuscleSet {
    /// PM's 16 muscles on 7 controls.
    Paper,
    /// The whole face (brows, eyelids, nose, cheeks and the paper's lower face).
    Face,
    /// The whole face with the left and right muscles of every control driven apart: each control `N`
    /// becomes `N_R` and `N_L` (the talker's right and left), 40 controls; with both halves equal it is
    /// the whole face exactly (the same muscles in the same order).
    #[serde(rename = "face-bilateral")]
    FaceBilateral,
}

impl MuscleSet {
    /// Parses `paper` or `face`.
    pub fn parse(s: &str) -> Result<Self> {
        match s.trim().to_ascii_lowercase().as_str() {
            "paper" => Ok(MuscleSet::Paper),
            "face" | "whole" | "whole-face" => Ok(MuscleSet::Face),
            "face-bilateral" | "bilateral" => Ok(MuscleSet::FaceBilateral),
            other => {
                Err(CoreError::arg("muscles", format!("`{other}` is not a muscle set: paper, face or face-bilateral")))
            }
        }
    }
    /// The name used in reports and links.
    pub fn name(self) -> &'static str {
        match self {
            MuscleSet::Paper => "paper",
            MuscleSet::Face => "face",
            MuscleSet::FaceBilateral => "face-bilateral",
        }
    }
    /// Its control names, in order.
    pub fn controls(self) -> Vec<String> {
        match self {
            MuscleSet::Paper => PAPER_CONTROLS.iter().map(|s| s.to_string()).collect(),
            MuscleSet::Face => PAPER_CONTROLS.iter().chain(FACE_EXTRA_CONTROLS.iter()).map(|s| s.to_string()).collect(),
            MuscleSet::FaceBilateral => bilateral(&MuscleSet::Face.controls(), &[]).0,
        }
    }
    /// Its muscle definitions.
    pub fn muscles(self) -> Vec<MuscleDef> {
        match self {
            MuscleSet::Paper => default_muscles(),
            MuscleSet::Face => face_muscles(),
            MuscleSet::FaceBilateral => bilateral(&MuscleSet::Face.controls(), &face_muscles()).1,
        }
    }
    /// True for the sets with eyes (all but the paper's).
    pub fn has_eyes(self) -> bool {
        self != MuscleSet::Paper
    }
    /// The `integrator.implicit_factor` its forces need: 1.5 for the whole face (its forces, calibrated
    /// to a real range of motion, blow up at 0.5; see `IntegratorConfig::implicit_factor`), 0.5 for the
    /// paper's set as up to model 0.3.0: its forces never needed more, and at 1.5 its inversions lose
    /// what the extra numerical damping hides (the warped synthetic talker of `tests/adapt.rs`: RMS
    /// median 0.054 → 0.18 mm; the step-halving difference 0.068 → 0.114 mm RMS; measured
    /// 2026-12-18), so Experiment 1 keeps its figures.
    pub fn implicit_factor(self) -> f64 {
        if self == MuscleSet::Paper {
            0.5
        } else {
            1.5
        }
    }
    /// Whether its sphincters' force-velocity damping is implicit
    /// (`integrator.implicit_sphincter_damping`): the whole face's yes (explicit, the lips' orbicularis
    /// chatter and break the mirror symmetry at its forces), the paper's set no, as up to model 0.3.0
    /// (Experiment 1 keeps its figures).
    pub fn implicit_sphincter_damping(self) -> bool {
        self != MuscleSet::Paper
    }
}

/// A side of the face (the talker's).
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum Side {
    /// The talker's right (x < 0 on the default face).
    Right,
    /// The talker's left.
    Left,
}

/// Splits every control into its right and left halves: control `c` named `N` becomes `2c` (`N_R`) and
/// `2c + 1` (`N_L`), and each muscle definition (a right and a left muscle) becomes one per side on its
/// half, in the same order (so that equal halves drive exactly the symmetric model).
pub fn bilateral(controls: &[String], muscles: &[MuscleDef]) -> (Vec<String>, Vec<MuscleDef>) {
    let names = controls.iter().flat_map(|n| [format!("{n}_R"), format!("{n}_L")]).collect();
    let defs = muscles
        .iter()
        .flat_map(|d| {
            let sides = match d.side {
                None => vec![Side::Right, Side::Left],
                Some(s) => vec![s],
            };
            sides.into_iter().map(move |s| MuscleDef {
                control: 2 * d.control + usize::from(s == Side::Left),
                side: Some(s),
                ..d.clone()
            })
        })
        .collect();
    (names, defs)
}

/// How a muscle acts.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum MuscleKind {
    /// A line of action from a bony origin (skull node) to an insertion zone of fascia nodes.
    Linear,
    /// A chain of contractile segments along the lip (orbicularis oris).
    Sphincter,
}

/// One muscle (the right-side muscle, x < 0; its mirror image is added for the left side).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MuscleDef {
    /// Short name (e.g. "ZYG"); the two sides are named `<name>_R` and `<name>_L`.
    pub name: String,
    /// Index of the control (into [`ModelConfig::controls`]) that drives it.
    pub control: usize,
    /// Linear or sphincter.
    pub kind: MuscleKind,
    /// Linear: landmark id whose skull-layer node is the origin. Required for linear muscles.
    #[serde(default)]
    pub origin: Option<u32>,
    /// Linear: landmark id whose fascia node is the centre of the insertion zone. Required for linear muscles.
    #[serde(default)]
    pub insertion: Option<u32>,
    /// Sphincter: landmark ids along the lip, corner first (fascia nodes). Required for sphincters (≥ 2).
    #[serde(default)]
    pub chain: Vec<u32>,
    /// Maximum isometric force, N. Bounds: 0 < F ≤ 100.
    pub f_max_n: f64,
    /// Radius of the insertion's zone of influence (cosine taper), mm. Default 6. Bounds: 0 … 30.
    #[serde(default = "default_zone")]
    pub zone_radius_mm: f64,
    /// Sphincter only: fraction of the chain tension pushed outward along the skull normal at each
    /// chain node — the lumped forward thrust of a lip compressed against the teeth (the mass-spring
    /// layers alone cannot evert a lip). Default 0. Bounds: 0 … 2.
    #[serde(default)]
    pub protrusion: f64,
    /// Sphincter only: the chain's first and last points are the skull nodes under them (a muscle
    /// between two ligaments on bone, like the palpebral orbicularis between the canthal tendons) rather
    /// than soft tissue. Default false.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub anchored_ends: bool,
    /// The muscle acts on the skin and the fascia under it together (a muscle inside a thin tissue with
    /// no fat between it and the skin, like the eyelids' orbicularis) rather than on the fascia alone.
    /// Default false.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub in_skin: bool,
    /// Only the muscle of this side (the talker's `right` or `left`); absent: both, one per side.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub side: Option<Side>,
}

fn default_zone() -> f64 {
    6.0
}

/// The 8 muscle pairs of PM on the canonical face. Landmarks (right side, x < 0) were chosen from
/// standard anatomy (docs/model-notes.md §3.3); forces calibrated so that full activation moves the lips by
/// 3–20 mm (tests/anatomy.rs).
pub fn default_muscles() -> Vec<MuscleDef> {
    let lin = |name, control, origin, insertion, f| linear(name, control, origin, insertion, f, 6.0);
    let sph = |name, control, chain, f| MuscleDef { protrusion: 1.5, ..sphincter(name, control, chain, f, 4.0, false) };
    vec![
        // levator labii superioris: infra-orbital margin -> upper lip lateral to the midline
        lin("LLS", 0, 101, 40, 3.0),
        // levator anguli oris: canine fossa -> modiolus
        lin("LAO", 1, 36, 57, 1.5),
        // zygomaticus major: zygomatic bone -> modiolus
        lin("ZYG", 1, 123, 57, 4.0),
        // depressor anguli oris: oblique line of the mandible -> modiolus
        lin("DAO", 2, 150, 57, 4.5),
        // depressor labii inferioris: mandible near the mental foramen -> lower lip
        lin("DLI", 3, 140, 181, 3.0),
        // mentalis: incisive fossa of the mandible -> chin skin below it
        lin("MENT", 4, 83, 208, 3.0),
        // orbicularis oris superior / inferior: corner -> midline along the vermilion
        sph("OOS", 5, &[61, 185, 40, 39, 37, 0], 4.0),
        sph("OOI", 6, &[61, 146, 91, 181, 84, 17], 4.0),
    ]
}

/// The whole face: the paper's 8 pairs on their 7 controls, then the upper face and the other lower-face
/// muscles on [`FACE_EXTRA_CONTROLS`].
pub fn face_muscles() -> Vec<MuscleDef> {
    let c = |name: &str| {
        PAPER_CONTROLS.iter().chain(FACE_EXTRA_CONTROLS.iter()).position(|n| *n == name).unwrap_or(usize::MAX)
    };
    let lin = |name, control, origin, insertion, f, zone| linear(name, c(control), origin, insertion, f, zone);
    // a muscle between two ligaments on bone also acts on the skin over it (the eyelids' orbicularis)
    let sph = |name, control, chain, f, zone, anchored_ends| MuscleDef {
        in_skin: anchored_ends,
        ..sphincter(name, c(control), chain, f, zone, anchored_ends)
    };
    // the lower face's linear muscles of the paper's set insert into the dermis of the lips and the
    // modiolus, not the fascia under the fat alone (the mimetic muscles are skin muscles: their fibres
    // end in the dermis); on the fascia alone LLS raised the upper lip 4.6 mm and DLI lowered the lower
    // lip 5.4 mm at full command (12.7 and 11.9 mm in the skin; real lips move 8–20 mm). The paper's set
    // (`default_muscles`, `--muscles paper`) keeps its insertions, so Experiment 1 is unchanged.
    //
    // Their forces are calibrated to a real face's range of motion (issue #10, item 4). No published
    // F_max was found for these muscles (MODEL.md, "F_max per facial muscle [E]": calibrate so that
    // M = 1 reaches what faces do). With the paper's set's forces, LAO+ZYG at full command moved the
    // corners 4.9 mm (real smiles 10–20 mm; CheeksMoCap's corners 16–20 mm), the orbicularis
    // protruded the lips 4.4 mm and drew the corners in 6.9 mm (targets 6 and 8) — and with the
    // orbicularis' damping implicit (chatter-free, `integrator.implicit_sphincter_damping`) less still.
    // So LAO and ZYG pull 3.5× the paper's (5.25 and 14 N), OOS 1.75× (7 N), OOI 3× (12 N): smile
    // 11.1 mm, lips protruded 6.6 (OOS) and 8.0 (OOI), corners in 8.2 (`facedyn anatomy`, 2026-12-18).
    let force = |name: &str| match name {
        "LAO" | "ZYG" => 3.5,
        "OOS" => 1.75,
        "OOI" => 3.0,
        _ => 1.0,
    };
    let mut m: Vec<MuscleDef> = default_muscles()
        .into_iter()
        .map(|d| MuscleDef { in_skin: d.kind == MuscleKind::Linear, f_max_n: d.f_max_n * force(&d.name), ..d })
        .collect();
    m.extend([
        // frontalis, medial belly: galea aponeurotica high on the forehead -> skin of the inner brow
        lin("FROmed", "FROmed", 109, 107, 6.0, 10.0),
        // frontalis, lateral belly: galea -> skin of the middle and outer brow
        lin("FROlat", "FROlat", 67, 105, 6.0, 10.0),
        // corrugator supercilii: medial superciliary arch (frontal bone by the nasion) -> skin above the
        // middle of the orbital margin: draws the brow down and toward the midline
        lin("CORR", "CORR+PROC", 8, 66, 3.0, 8.0),
        // procerus: nasal bone -> skin between the brows: pulls the glabella and the inner brows down
        lin("PROC", "CORR+PROC", 122, 55, 2.0, 6.0),
        // orbicularis oculi, orbital part: a ring on the orbital margin (upper and lower halves, lateral
        // end first): lowers the brow, raises the cheek (the "cheek raiser")
        sph("OOCo_U", "OOCo", &[226, 113, 225, 224, 223, 222, 221, 189], 3.0, 8.0, false),
        sph("OOCo_D", "OOCo", &[226, 31, 228, 229, 230, 231, 232, 233, 244], 3.0, 8.0, false),
        // orbicularis oculi, palpebral part: the upper and lower lids' arcs (lateral canthus first), and
        // the lumped closing pull of the pretarsal fibres wrapped over the globe: upper lid toward the
        // lower lid's anchor
        sph("OOCp_U", "OOCp", &[33, 246, 161, 160, 159, 158, 157, 173, 133], 1.0, 3.0, true),
        sph("OOCp_D", "OOCp", &[33, 7, 163, 144, 145, 153, 154, 155, 133], 0.5, 3.0, true),
        MuscleDef { in_skin: true, ..lin("OOCp", "OOCp", 230, 159, 3.2, 6.0) },
        // levator palpebrae superioris: the orbit's roof -> the upper lid (tarsus): opens the eye
        MuscleDef { in_skin: true, ..lin("LPS", "LPS", 223, 159, 0.25, 4.0) },
        // nasalis, alar part: maxilla over the lateral incisor -> the nose wing: flares the nostril
        lin("NAS", "NAS", 203, 129, 1.5, 5.0),
        // levator labii superioris alaeque nasi: frontal process of the maxilla -> the nose wing
        lin("LLSAN", "LLSAN", 188, 129, 3.0, 6.0),
        // zygomaticus minor: the zygomatic bone's malar surface -> the cheek over the nasolabial fold
        // and the upper lip beside it: raises the cheek
        MuscleDef { in_skin: true, ..lin("ZYGmin", "ZYGmin", 117, 205, 4.0, 14.0) },
        // risorius: parotid fascia over the masseter -> the modiolus: pulls the corner straight out
        lin("RIS", "RIS", 213, 57, 3.0, 6.0),
        // buccinator: the alveolar processes behind the molars -> the modiolus: pulls the corner back
        lin("BUC", "BUC", 187, 57, 3.0, 6.0),
        // platysma (its facial part): over the mandible's lower border -> the lower lip beside the corner
        lin("PLAT", "PLAT", 136, 43, 3.0, 8.0),
        // incisivus labii superioris / inferioris: the incisive fossae -> the modiolus: draws the
        // corners in and the lips forward (pucker)
        lin("INCs", "INC", 167, 61, 2.0, 5.0),
        lin("INCi", "INC", 83, 61, 2.0, 5.0),
    ]);
    m
}

/// A linear muscle on the fascia: `origin`'s skull node to the zone around `insertion` (`zone_mm`).
fn linear(name: &str, control: usize, origin: u32, insertion: u32, f_max_n: f64, zone_mm: f64) -> MuscleDef {
    MuscleDef {
        name: name.into(),
        control,
        kind: MuscleKind::Linear,
        origin: Some(origin),
        insertion: Some(insertion),
        chain: vec![],
        f_max_n,
        zone_radius_mm: zone_mm,
        protrusion: 0.0,
        anchored_ends: false,
        in_skin: false,
        side: None,
    }
}

/// A sphincter along `chain` on the fascia, without forward thrust.
fn sphincter(name: &str, control: usize, chain: &[u32], f_max_n: f64, zone_mm: f64, anchored_ends: bool) -> MuscleDef {
    MuscleDef {
        name: name.into(),
        control,
        kind: MuscleKind::Sphincter,
        origin: None,
        insertion: None,
        chain: chain.to_vec(),
        f_max_n,
        zone_radius_mm: zone_mm,
        protrusion: 0.0,
        anchored_ends,
        in_skin: false,
        side: None,
    }
}
