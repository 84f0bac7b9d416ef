//! The face model: three node layers, springs, prisms, muscles and the jaw, built from a
//! [`ModelConfig`] on the epidermal surface (PM section I.A, eq. 2).
//!
//! Node ids are layer-major: `layer * nodes_per_layer + surface_vertex`, layer 0 = epidermis,
//! 1 = fascia, 2 = skull. Layers 0 and 1 are mobile (point masses); skull nodes are fixed, except the
//! mandible's, which rotate with the jaw. All arrays are flat (structure of arrays) with `u32` ids.
//!
//! ```
//! use facedyn_core::{Model, ModelConfig};
//!
//! let model = Model::new(&ModelConfig::default())?;
//! assert_eq!(model.rest.len(), 3 * model.ns); // epidermis, fascia, skull
//! let (mut ws, mut s) = (model.workspace(), model.rest_state());
//! // the upper lip's elevator (LLS, control 0) at full command for half a second
//! let mut u = vec![0.0; model.nc()];
//! u[0] = 1.0;
//! for _ in 0..30 {
//!     model.step_frame(&mut ws, &mut s, &u, 0.0)?;
//! }
//! let corner = 61; // MediaPipe vertex 61: the right mouth corner
//! assert!(s.x[corner].y > model.rest[corner].y + 0.0015, "the corner rises by more than 1.5 mm");
//! # Ok::<(), facedyn_core::CoreError>(())
//! ```

use crate::error::Result;
use crate::math::linalg::SparseCholesky;
use crate::math::mesh::SurfaceMesh;
use crate::physics::config::{ModelConfig, MuscleKind};
use crate::physics::hill::{ActivationFilter, HillCurves};
use glam::{DMat3, DVec3};
use serde::Serialize;

/// The share of the springs in the first part of the force pass ([`Model::spring_split`]); the second
/// part carries the other springs, the prisms, the fascia's restoration and the muscles. Chosen on the
/// default face (2026-12-16, `facedyn bench-forward` on 2 cores: 0.6 → 2.54, 0.8 → 2.34, 0.9 → 2.11–2.77
/// ms per frame, the machine's noise as wide as the differences; one core 3.6).
const SPRING_SPLIT: f64 = 0.9;

mod build;

/// Spring law ids stored per spring.
pub mod law {
    /// T = c (l − l⁰) in tension; logarithmic compression.
    pub const LINEAR: u8 = 0;
    /// Continuous biphasic (α below the strain threshold, β above); logarithmic compression.
    pub const BIPHASIC: u8 = 1;
}

/// Which tissue a spring belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SpringLayer {
    /// Along the skin surface.
    Epidermis,
    /// Epidermis to fascia (vertical and crossed).
    DermalFatty,
    /// Along the fascia surface.
    Fascia,
    /// Fascia to skull (vertical and crossed).
    MuscleLayer,
}

/// All springs, as parallel arrays.
#[derive(Debug, Clone, Default)]
pub struct Springs {
    /// First node.
    pub i: Vec<u32>,
    /// Second node.
    pub j: Vec<u32>,
    /// Rest length l⁰ (m).
    pub rest: Vec<f64>,
    /// Law id ([`law`]).
    pub law: Vec<u8>,
    /// Spring constant c (α for biphasic), N/m.
    pub k: Vec<f64>,
    /// Layer of each spring (for reports).
    pub layer: Vec<SpringLayer>,
}

impl Springs {
    /// Number of springs.
    pub fn len(&self) -> usize {
        self.i.len()
    }
    /// True when there is none.
    pub fn is_empty(&self) -> bool {
        self.i.is_empty()
    }
}

/// A weighted group of fascia nodes (an insertion zone or a chain point); weights sum to 1.
#[derive(Debug, Clone, Serialize)]
pub struct Zone {
    /// Node ids.
    pub nodes: Vec<u32>,
    /// Weights (sum 1).
    pub weights: Vec<f64>,
}

/// One muscle (16 in the paper's set).
#[derive(Debug, Clone, Serialize)]
pub struct Muscle {
    /// Name with side, e.g. `ZYG_R`.
    pub name: String,
    /// Driving control (index into the config's controls).
    pub control: usize,
    /// Linear or sphincter.
    pub kind: MuscleKind,
    /// Maximum isometric force (N).
    pub f_max: f64,
    /// Linear: skull node id of the origin.
    pub origin: Option<u32>,
    /// Linear: one zone (the insertion). Sphincter: one zone per chain point.
    pub zones: Vec<Zone>,
    /// Optimal length = rest length of the line or chain (m).
    pub l_opt: f64,
    /// Sphincter forward thrust factor.
    pub protrusion: f64,
}

/// An eyeball: a rigid sphere on the skull, and the eyelid nodes that may not enter it.
#[derive(Debug, Clone, Serialize)]
pub struct Eye {
    /// Centre (m).
    pub center: DVec3,
    /// Radius (m).
    pub radius: f64,
    /// The unit direction the eye looks (out of the opening).
    pub gaze: DVec3,
    /// Constrained mobile nodes (the eyelids' epidermis and fascia).
    pub nodes: Vec<u32>,
    /// Each node's least distance from the centre (m).
    pub min_dist: Vec<f64>,
}

/// The jaw hinge.
#[derive(Debug, Clone)]
pub struct Jaw {
    /// Point on the axis (m).
    pub point: DVec3,
    /// Unit axis.
    pub axis: DVec3,
    /// Mandible membership per surface vertex, 0 (skull) … 1 (mandible).
    pub weight: Vec<f64>,
    /// Allowed angle range (rad).
    pub range: [f64; 2],
    /// Fastest allowed rotation (rad/s).
    pub max_speed: f64,
    /// Unit protrusion direction: forward along the occlusal plane, perpendicular to the axis. The
    /// lateral shift runs along the axis (toward the face's left for a positive shift with the default
    /// axis (1, 0, 0): the face's +x).
    pub forward: DVec3,
    /// Allowed protrusion [min, max] (m).
    pub protrusion_range: [f64; 2],
    /// Allowed lateral shift [min, max] (m).
    pub lateral_range: [f64; 2],
    /// Fastest allowed translation of the mandible (m/s), each component.
    pub max_shift_speed: f64,
}

/// The mandible's pose: the rotation about the condylar axis, then a translation of the mandible by
/// `protrusion` along [`Jaw::forward`] and `lateral` along [`Jaw::axis`]. A bare angle (`f64`) is a pose
/// without translation (the paper's 1-DOF hinge).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct JawPose {
    /// Rotation about the hinge (rad), positive opens the mouth.
    pub angle: f64,
    /// Forward translation along the occlusal plane (m).
    pub protrusion: f64,
    /// Sideways translation along the condylar axis (m).
    pub lateral: f64,
}

impl From<f64> for JawPose {
    fn from(angle: f64) -> Self {
        JawPose { angle, protrusion: 0.0, lateral: 0.0 }
    }
}

impl JawPose {
    /// The translation `[protrusion, lateral]` (m).
    pub fn shift(&self) -> [f64; 2] {
        [self.protrusion, self.lateral]
    }
    /// Whether every component is finite.
    pub fn is_finite(&self) -> bool {
        self.angle.is_finite() && self.protrusion.is_finite() && self.lateral.is_finite()
    }
}

impl Jaw {
    /// Rotation matrix for angle `theta` (rad) about the axis (Rodrigues).
    pub fn rotation(&self, theta: f64) -> DMat3 {
        DMat3::from_axis_angle(self.axis, theta)
    }
    /// Rotates `p` by `theta` about the hinge.
    pub fn rotate(&self, p: DVec3, theta: f64) -> DVec3 {
        self.point + self.rotation(theta) * (p - self.point)
    }
    /// The mandible's translation for a shift `[protrusion, lateral]` (m).
    pub fn translation(&self, shift: [f64; 2]) -> DVec3 {
        self.forward * shift[0] + self.axis * shift[1]
    }
    /// Moves `p` (at rest) with the mandible at `pose`, its membership `w` scaling the motion.
    pub fn place(&self, p: DVec3, w: f64, theta: f64, shift: [f64; 2]) -> DVec3 {
        self.rotate(p, w * theta) + self.translation(shift) * w
    }
}

/// The static (never changing) part of the face model.
#[derive(Debug, Clone)]
pub struct Model {
    /// The configuration it was built from.
    pub config: ModelConfig,
    /// Epidermal surface.
    pub surface: SurfaceMesh,
    /// Nodes per layer (= surface vertices).
    pub ns: usize,
    /// Rest positions of all 3·ns nodes.
    pub rest: Vec<DVec3>,
    /// Springs.
    pub springs: Springs,
    /// Prisms: [top a, b, c, bottom a, b, c] node ids (epidermis→fascia and fascia→skull).
    pub prisms: Vec<[u32; 6]>,
    /// Rest volume of each prism (m³).
    pub prism_rest_volume: Vec<f64>,
    /// Muscles (16 by default).
    pub muscles: Vec<Muscle>,
    /// Jaw hinge.
    pub jaw: Jaw,
    /// Eyeballs (right, left), or none.
    pub eyes: Vec<Eye>,
    /// Per surface vertex, the nodal restoration constant of its fascia node (N/m).
    pub(crate) restoration_k: Vec<f64>,
    /// Outward skull-surface normal under each surface vertex, at rest.
    pub skull_normal: Vec<DVec3>,
    /// Minimum height of each fascia node above the skull surface (m).
    pub clearance: Vec<f64>,
    /// Soft-tissue depth under each surface vertex (m).
    pub depth: Vec<f64>,
    /// Mobile nodes' diagonal stiffness (restoration) used in the implicit matrix (N/m).
    pub(crate) diag_stiffness: Vec<f64>,
    /// Per prism, the pair stiffness of its complete-graph Laplacian in the implicit matrix (N/m).
    pub prism_pair_k: Vec<f64>,
    /// Spring constants used in the implicit matrix (N/m): factor × c (linear), factor × β (biphasic).
    pub(crate) k_implicit: Vec<f64>,
    /// Springs `0..mobile_springs` join two mobile nodes; the rest join a fascia node (`i`) to a skull node (`j`).
    pub mobile_springs: usize,
    /// The force pass runs in two parts at once natively: springs `0..spring_split`, and the other
    /// springs with the prisms, the fascia's restoration and the muscles (`integrator.rs`). A fixed
    /// share of the springs ([`SPRING_SPLIT`]), so that results do not depend on the threads there are.
    pub(crate) spring_split: usize,
    /// Node mass (kg), link damping (kg/s), volume modulus (Pa).
    pub(crate) mass: f64,
    pub(crate) damping: f64,
    pub(crate) volume_modulus: f64,
    pub(crate) dermal_beta: f64,
    pub(crate) dermal_eps_c: f64,
    /// Substep (s) and substeps per frame.
    pub dt: f64,
    /// Substeps per data frame.
    pub substeps: u32,
    /// Hill curves.
    pub hill: HillCurves,
    /// Activation filter for one substep.
    pub filter: ActivationFilter,
    /// Maximum shortening velocity (l_opt/s).
    pub v_max: f64,
    /// Factor of the implicit matrix.
    pub(crate) factor: SparseCholesky,
    /// The muscles' terms' weights coupled through the implicit matrix A, wᵢᵀ A⁻¹ wⱼ (row-major, one
    /// row and column per term of [`crate::physics::forces::MuscleDirections::term_start`]; A is isotropic, so
    /// Uᵀ A⁻¹ U = Σ (dᵢ·dⱼ) wᵢᵀ A⁻¹ wⱼ over the terms' present directions): what the integrator's
    /// implicit force-velocity term needs besides the factor. Empty when that term is off.
    pub(crate) term_coupling: Vec<f64>,
    /// A⁻¹ wₜ over the mobile nodes (one scalar field per row, A being isotropic) for every term of a
    /// sphincter whose damping is implicit, and `term_row[t]` its row (`u32::MAX` for the other terms):
    /// a sphincter's share of U z is exactly Σₜ dₜ zₜ wₜ, so its correction A⁻¹ U z is these rows
    /// scaled and summed — no second sparse solve when only sphincters are implicit (the default).
    pub(crate) term_response: Vec<f64>,
    /// See [`Model::term_response`].
    pub(crate) term_row: Vec<u32>,
}

/// Counts and settings reported by `facedyn info --json` and `Engine.info_json()`.
#[derive(Debug, Clone, Serialize)]
pub struct ModelInfo {
    /// All nodes (3 layers).
    pub nodes: usize,
    /// Nodes per layer.
    pub nodes_per_layer: usize,
    /// Mobile nodes (epidermis + fascia).
    pub mobile_nodes: usize,
    /// Springs.
    pub springs: usize,
    /// Springs per tissue layer.
    pub springs_by_layer: std::collections::BTreeMap<String, usize>,
    /// Prisms (two per surface triangle).
    pub prisms: usize,
    /// Surface triangles.
    pub triangles: usize,
    /// Muscles.
    pub muscles: usize,
    /// Controls.
    pub controls: usize,
    /// Control names.
    pub control_names: Vec<String>,
    /// `paper` or `face` when the muscles are one of the sets, else absent (a hand-made config).
    pub muscle_set: Option<String>,
    /// Muscle names, controls and kinds.
    pub muscle_list: Vec<MuscleInfo>,
    /// Substep (s).
    pub dt_s: f64,
    /// Substeps per frame.
    pub substeps_per_frame: u32,
    /// Frame rate (Hz).
    pub frame_rate_hz: f64,
    /// Non-zeros of the implicit matrix's Cholesky factor.
    pub factor_nnz: usize,
    /// Jaw angle range (degrees).
    pub jaw_range_deg: [f64; 2],
    /// Crate version.
    pub version: String,
}

/// Per-muscle summary.
#[derive(Debug, Clone, Serialize)]
pub struct MuscleInfo {
    /// Name with side.
    pub name: String,
    /// Control index.
    pub control: usize,
    /// linear / sphincter.
    pub kind: MuscleKind,
    /// Rest (optimal) length, mm.
    pub rest_length_mm: f64,
    /// Maximum force, N.
    pub f_max_n: f64,
}

pub use crate::math::prism::{prism_volume, prism_volume_and_gradient};

impl Model {
    /// Builds the model on the default face.
    pub fn new(config: &ModelConfig) -> Result<Self> {
        let base = SurfaceMesh::canonical_face();
        config.validate(base.len())?;
        let surface = match config.mesh.refine_below_y_m {
            Some(y) => base.refine_below(y),
            None => base,
        };
        Self::build(config, surface)
    }

    /// Builds the model on `surface`, stage by stage: tissue layers, springs, prisms, jaw, muscles, the
    /// implicit matrix and its factor (each stage in `build.rs`).
    fn build(cfg: &ModelConfig, surface: SurfaceMesh) -> Result<Self> {
        let t = &cfg.tissue;
        let base = SurfaceMesh::canonical_face();
        // the eyelids (a property of the default face's tissue, like the mandible) and their binding to
        // the skull: the eyes' `lid_binding` under them, 1 elsewhere
        let lid = build::lid_mask(&base, surface.len(), cfg.eyes.as_ref());
        let binding: Vec<f64> = lid
            .iter()
            .map(|&l| match (&cfg.eyes, l) {
                (Some(e), true) => e.lid_binding,
                _ => 1.0,
            })
            .collect();
        let (rest, depth, normals) = build::layers(&surface, &base, t, cfg.eyes.as_ref(), &lid);
        // the mandible's membership is the default face's (a property of the tissue, not of its shape)
        let jaw = build::jaw(&surface, &base, &cfg.jaw);
        let (surface, rest, depth, normals, jaw) = match &cfg.adapt {
            None => (surface, rest, depth, normals, jaw),
            Some(a) => build::adapt(surface, rest, jaw, a, t)?,
        };
        let (springs, mobile_springs) = build::springs(&surface, &rest, t, &lid, &binding, cfg.eyes.as_ref())?;
        let (prisms, prism_rest_volume) = build::prisms(&surface, &rest).map_err(|e| {
            if cfg.adapt.is_some() {
                crate::error::CoreError::config(
                    "adapt",
                    format!(
                        "the warp to the talker folds the tissue ({e}): give more landmarks or raise adapt.smoothing_m"
                    ),
                )
            } else {
                e
            }
        })?;
        let spring_split = (springs.i.len() as f64 * SPRING_SPLIT) as usize;
        let ns = surface.len();
        // under the eyelids the globe, not the bone, is what the tissue may not enter
        let clearance: Vec<f64> = (0..ns)
            .map(|v| {
                if lid[v] {
                    f64::NEG_INFINITY
                } else {
                    depth[v] * (1.0 - t.dermal_fraction) * t.skull_clearance_fraction
                }
            })
            .collect();
        let muscles = build::muscles(cfg, &base, &rest, ns)?;
        let ic = &cfg.integrator;
        let substeps = ic.substeps_per_frame;
        let dt = 1.0 / ic.frame_rate_hz / substeps as f64;
        let restoration_k: Vec<f64> = binding.iter().map(|b| b * t.restoration_n_per_m).collect();
        let eyes = match &cfg.eyes {
            Some(e) => build::eyes(&base, &surface, &rest, &normals, e)?,
            None => Vec::new(),
        };
        // the force pass reads node ids without bounds checks (`integrator.rs`): every spring end and
        // prism corner must be a node of the three layers
        let bad_id = springs.i.iter().chain(&springs.j).chain(prisms.iter().flatten()).find(|&&n| n as usize >= 3 * ns);
        if let Some(n) = bad_id {
            return Err(crate::error::CoreError::config(
                "mesh",
                format!("node id {n} in a spring or prism is beyond the {} nodes of the three layers", 3 * ns),
            ));
        }
        let m = build::matrix(cfg, &surface, &springs, &prisms, &prism_rest_volume, &rest, &restoration_k, dt)?;
        Ok(Model {
            config: cfg.clone(),
            surface,
            ns,
            rest,
            springs,
            mobile_springs,
            spring_split,
            prisms,
            prism_rest_volume,
            muscles,
            jaw,
            eyes,
            restoration_k,
            // the smoothed normals of the offset surface equal the surface's by construction
            skull_normal: normals,
            clearance,
            depth,
            diag_stiffness: m.diag_stiffness,
            prism_pair_k: m.prism_pair_k,
            k_implicit: m.k_implicit,
            mass: t.node_mass_kg,
            damping: t.link_damping_kg_per_s,
            volume_modulus: t.volume_modulus_pa,
            dermal_beta: t.dermal_beta_n_per_m,
            dermal_eps_c: t.dermal_strain_threshold,
            dt,
            substeps,
            hill: HillCurves::new(&cfg.hill),
            filter: ActivationFilter::new(dt, cfg.hill.tau_s),
            v_max: cfg.hill.v_max_per_s,
            factor: m.factor,
            term_coupling: Vec::new(),
            term_response: Vec::new(),
            term_row: Vec::new(),
        }
        .with_muscle_coupling())
    }

    /// The epidermal node nearest to `p` (m, model frame) at rest, and its distance (m).
    pub fn nearest_node(&self, p: DVec3) -> (u32, f64) {
        let mut best = (0u32, f64::INFINITY);
        for v in 0..self.ns {
            let d = self.rest[v].distance_squared(p);
            if d < best.1 {
                best = (v as u32, d);
            }
        }
        (best.0, best.1.sqrt())
    }

    /// Number of controls (the length of a command vector).
    pub fn nc(&self) -> usize {
        self.config.controls.len()
    }

    /// The control names, in command order.
    pub fn control_names(&self) -> &[String] {
        &self.config.controls
    }

    /// Number of mobile nodes (epidermis + fascia).
    pub fn n_mobile(&self) -> usize {
        2 * self.ns
    }

    /// Model counts and settings.
    pub fn info(&self) -> ModelInfo {
        let mut by = std::collections::BTreeMap::new();
        for l in &self.springs.layer {
            let key = serde_json::to_value(l).ok().and_then(|v| v.as_str().map(String::from)).unwrap_or_default();
            *by.entry(key).or_insert(0) += 1;
        }
        ModelInfo {
            nodes: self.rest.len(),
            nodes_per_layer: self.ns,
            mobile_nodes: self.n_mobile(),
            springs: self.springs.i.len(),
            springs_by_layer: by,
            prisms: self.prisms.len(),
            triangles: self.surface.triangles.len(),
            muscles: self.muscles.len(),
            controls: self.nc(),
            control_names: self.config.controls.clone(),
            muscle_set: self.config.muscle_set().map(|s| s.name().to_string()),
            muscle_list: self
                .muscles
                .iter()
                .map(|m| MuscleInfo {
                    name: m.name.clone(),
                    control: m.control,
                    kind: m.kind,
                    rest_length_mm: m.l_opt * 1000.0,
                    f_max_n: m.f_max,
                })
                .collect(),
            dt_s: self.dt,
            substeps_per_frame: self.substeps,
            frame_rate_hz: self.config.integrator.frame_rate_hz,
            factor_nnz: self.factor.nnz(),
            jaw_range_deg: [self.jaw.range[0].to_degrees(), self.jaw.range[1].to_degrees()],
            version: env!("CARGO_PKG_VERSION").to_string(),
        }
    }

    /// Position of a zone (weighted mean of its nodes).
    pub fn zone_point(z: &Zone, x: &[DVec3]) -> DVec3 {
        let mut p = DVec3::ZERO;
        for (&n, &w) in z.nodes.iter().zip(&z.weights) {
            p += x[n as usize] * w;
        }
        p
    }

    /// Muscle lines for display: for each muscle, consecutive point pairs (origin→insertion, or chain
    /// segments), as (muscle index, start, end).
    pub fn muscle_segments(&self, x: &[DVec3]) -> Vec<(usize, DVec3, DVec3)> {
        let mut out = Vec::new();
        for (k, m) in self.muscles.iter().enumerate() {
            let pts: Vec<DVec3> = m.zones.iter().map(|z| Self::zone_point(z, x)).collect();
            match m.origin {
                Some(o) => out.push((k, x[o as usize], pts[0])),
                None => {
                    for w in pts.windows(2) {
                        out.push((k, w[0], w[1]));
                    }
                }
            }
        }
        out
    }
}
