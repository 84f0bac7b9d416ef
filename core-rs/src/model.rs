//! The face model: three node layers, springs, prisms, muscles and the jaw, built from a
//! [`ModelConfig`] on the epidermal surface (PM section I.A, eq. 2).
//!
//! Node ids are layer-major: `layer * nodes_per_layer + surface_vertex`, layer 0 = epidermis,
//! 1 = fascia, 2 = skull. Layers 0 and 1 are mobile (point masses); skull nodes are fixed, except the
//! mandible's, which rotate with the jaw. All arrays are flat (structure of arrays) with `u32` ids.

use crate::config::{ModelConfig, MuscleKind, CONTROL_NAMES};
use crate::error::{CoreError, Result};
use crate::hill::{ActivationFilter, HillCurves};
use crate::linalg::{SparseCholesky, SymmetricTriplets};
use crate::mesh::SurfaceMesh;
use glam::{DMat3, DVec3};
use serde::Serialize;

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

/// One muscle of the 16.
#[derive(Debug, Clone, Serialize)]
pub struct Muscle {
    /// Name with side, e.g. `ZYG_R`.
    pub name: String,
    /// Driving control (0..7).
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
    /// Node mass (kg), link damping (kg/s), restoration (N/m), volume modulus (Pa).
    pub(crate) mass: f64,
    pub(crate) damping: f64,
    pub(crate) restoration: f64,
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

/// Landmarks used to place the regional thickness map: (landmark, extra depth mm, sigma mm).
const THICKNESS_BLOBS: [(u32, f64, f64); 11] = [
    (205, 11.0, 20.0),
    (425, 11.0, 20.0),
    (0, 6.0, 12.0),
    (17, 6.0, 12.0),
    (61, 4.0, 10.0),
    (291, 4.0, 10.0),
    (199, 5.0, 15.0),
    (1, -2.0, 8.0),
    (4, -1.0, 8.0),
    (152, 2.0, 12.0),
    (18, 3.0, 10.0),
];

fn smoothstep(s: f64) -> f64 {
    let s = s.clamp(0.0, 1.0);
    s * s * (3.0 - 2.0 * s)
}

/// Volume of a prism [a b c | a' b' c'] (top triangle counter-clockwise seen from outside, bottom
/// offset inward) whose three side faces are bilinear patches; positive for a well-formed prism.
///
/// By the divergence theorem V = ⅓ Σ_faces ∫ x·n dA, and for a bilinear patch that flux is exactly
/// S·c̄ (its vector area ½ d₁×d₂ of the diagonals times the mean of its corners), which equals the mean
/// of its two triangulations. Unlike a split into tetrahedra this does not depend on where the
/// triangle's vertex list starts or on its winding, so mirror-image prisms get mirror-image forces.
pub fn prism_volume(p: &[DVec3; 6]) -> f64 {
    prism_volume_and_gradient(p).0
}

/// [`prism_volume`] and its gradient with respect to the six corners.
#[inline]
pub fn prism_volume_and_gradient(p: &[DVec3; 6]) -> (f64, [DVec3; 6]) {
    // work relative to the centroid (the value is translation invariant; this keeps digits)
    let o = (p[0] + p[1] + p[2] + p[3] + p[4] + p[5]) / 6.0;
    let q = p.map(|x| x - o);
    let mut g = [DVec3::ZERO; 6];
    let mut v6 = 0.0; // 6 V
    // caps: top (0,1,2), bottom (3,5,4) — outward
    for [i, j, k] in [[0usize, 1, 2], [3, 5, 4]] {
        let jk = q[j].cross(q[k]);
        v6 += q[i].dot(jk);
        g[i] += jk;
        g[j] += q[k].cross(q[i]);
        g[k] += q[i].cross(q[j]);
    }
    // side quads, outward order (a, a', b', b) for top edge a→b
    for [a, b] in [[0usize, 1], [1, 2], [2, 0]] {
        let (p0, p1, p2, p3) = (a, a + 3, b + 3, b);
        let d1 = q[p2] - q[p0];
        let d2 = q[p3] - q[p1];
        let gq = d1.cross(d2);
        let c = (q[p0] + q[p1] + q[p2] + q[p3]) * 0.25;
        v6 += gq.dot(c);
        let e2 = d2.cross(c);
        let e1 = c.cross(d1);
        let quarter = gq * 0.25;
        g[p0] += quarter - e2;
        g[p2] += quarter + e2;
        g[p1] += quarter - e1;
        g[p3] += quarter + e1;
    }
    let sixth = 1.0 / 6.0;
    (v6 * sixth, g.map(|x| x * sixth))
}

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

    fn build(cfg: &ModelConfig, surface: SurfaceMesh) -> Result<Self> {
        let t = &cfg.tissue;
        let ns = surface.len();
        let base = SurfaceMesh::canonical_face();
        let lm = |id: u32| base.vertices[id as usize];
        // regional soft-tissue depth
        let depth: Vec<f64> = surface
            .vertices
            .iter()
            .map(|&p| {
                let mut d = 5.0;
                for &(id, amp, sigma) in &THICKNESS_BLOBS {
                    let r = (p - lm(id)).length() * 1000.0;
                    d += amp * (-(r * r) / (2.0 * sigma * sigma)).exp();
                }
                d.clamp(3.0, 20.0) * t.thickness_scale / 1000.0
            })
            .collect();
        let normals = surface.smoothed_normals(t.normal_smoothing_passes as usize);
        // Offset the layers; where a prism would turn inside out (thin, folded places such as the lip
        // commissures), thin the tissue at its corners and try again.
        let mut depth = depth;
        let layers_at = |depth: &[f64]| -> Vec<DVec3> {
            let mut rest = Vec::with_capacity(3 * ns);
            rest.extend_from_slice(&surface.vertices);
            for v in 0..ns {
                rest.push(surface.vertices[v] - normals[v] * depth[v] * t.dermal_fraction);
            }
            for v in 0..ns {
                rest.push(surface.vertices[v] - normals[v] * depth[v]);
            }
            rest
        };
        let mut rest = layers_at(&depth);
        for _ in 0..40 {
            let mut bad = Vec::new();
            for layer in 0..2 {
                for tri in &surface.triangles {
                    let p = [0, 1, 2, 3, 4, 5].map(|c| rest[((layer + c / 3) * ns) + tri[c % 3] as usize]);
                    if !(prism_volume(&p) > 0.0) {
                        bad.extend_from_slice(tri);
                    }
                }
            }
            if bad.is_empty() {
                break;
            }
            for &v in &bad {
                depth[v as usize] *= 0.9;
            }
            rest = layers_at(&depth);
        }
        let id = |layer: usize, v: u32| (layer * ns) as u32 + v;

        // springs
        let mut sp = Springs::default();
        let add = |sp: &mut Springs, a: u32, b: u32, lw: u8, k: f64, layer: SpringLayer| {
            sp.i.push(a);
            sp.j.push(b);
            sp.rest.push((rest[a as usize] - rest[b as usize]).length());
            sp.law.push(lw);
            sp.k.push(k);
            sp.layer.push(layer);
        };
        for &[a, b] in &surface.edges {
            add(&mut sp, id(0, a), id(0, b), law::LINEAR, t.epidermis_n_per_m, SpringLayer::Epidermis);
        }
        for &[a, b] in &surface.edges {
            add(&mut sp, id(1, a), id(1, b), law::LINEAR, t.fascia_n_per_m, SpringLayer::Fascia);
        }
        for v in 0..ns as u32 {
            add(&mut sp, id(0, v), id(1, v), law::BIPHASIC, t.dermal_alpha_n_per_m, SpringLayer::DermalFatty);
            add(&mut sp, id(1, v), id(2, v), law::LINEAR, t.muscle_layer_n_per_m, SpringLayer::MuscleLayer);
        }
        for &[a, b] in &surface.edges {
            add(&mut sp, id(0, a), id(1, b), law::BIPHASIC, t.dermal_alpha_n_per_m, SpringLayer::DermalFatty);
            add(&mut sp, id(0, b), id(1, a), law::BIPHASIC, t.dermal_alpha_n_per_m, SpringLayer::DermalFatty);
            add(&mut sp, id(1, a), id(2, b), law::LINEAR, t.muscle_layer_n_per_m, SpringLayer::MuscleLayer);
            add(&mut sp, id(1, b), id(2, a), law::LINEAR, t.muscle_layer_n_per_m, SpringLayer::MuscleLayer);
        }

        // Skull-connected springs last, so the integrator's hot loop over mobile pairs has no branch.
        let nm_nodes = (2 * ns) as u32;
        let order: Vec<usize> = {
            let mut o: Vec<usize> = (0..sp.i.len()).collect();
            o.sort_by_key(|&s| (sp.i[s] >= nm_nodes || sp.j[s] >= nm_nodes) as u8);
            o
        };
        let sp = Springs {
            i: order.iter().map(|&s| sp.i[s].min(sp.j[s])).collect(),
            j: order.iter().map(|&s| sp.i[s].max(sp.j[s])).collect(),
            rest: order.iter().map(|&s| sp.rest[s]).collect(),
            law: order.iter().map(|&s| sp.law[s]).collect(),
            k: order.iter().map(|&s| sp.k[s]).collect(),
            layer: order.iter().map(|&s| sp.layer[s]).collect(),
        };
        if sp.i.iter().chain(&sp.j).any(|&n| n as usize >= 3 * ns) {
            return Err(CoreError::config("mesh", "a spring refers to a node that does not exist"));
        }
        let mobile_springs = sp.i.iter().zip(&sp.j).filter(|(a, b)| **a < nm_nodes && **b < nm_nodes).count();

        // prisms
        let mut prisms = Vec::with_capacity(2 * surface.triangles.len());
        let mut prism_rest_volume = Vec::with_capacity(2 * surface.triangles.len());
        for layer in 0..2 {
            for tri in &surface.triangles {
                let p = [
                    id(layer, tri[0]),
                    id(layer, tri[1]),
                    id(layer, tri[2]),
                    id(layer + 1, tri[0]),
                    id(layer + 1, tri[1]),
                    id(layer + 1, tri[2]),
                ];
                let vol = prism_volume(&p.map(|k| rest[k as usize]));
                if !(vol > 0.0) {
                    return Err(CoreError::config(
                        "tissue",
                        format!("the layers fold over at triangle {tri:?} (prism volume {vol:e} m³): reduce thickness_scale or raise normal_smoothing_passes"),
                    ));
                }
                prisms.push(p);
                prism_rest_volume.push(vol);
            }
        }

        // skull normals (outward) per vertex: the smoothed normals of the offset surface equal the
        // surface's smoothed normals by construction
        let skull_normal = normals.clone();
        let clearance: Vec<f64> = (0..ns).map(|v| depth[v] * (1.0 - t.dermal_fraction) * t.skull_clearance_fraction).collect();

        // jaw
        let j = &cfg.jaw;
        let corner_x = lm(291).x.abs();
        let weight: Vec<f64> = surface
            .vertices
            .iter()
            .map(|p| {
                let yb = j.boundary_y_m + j.lateral_rise * (p.x.abs() - corner_x).max(0.0);
                smoothstep((yb - p.y + j.band_m) / (2.0 * j.band_m))
            })
            .collect();
        // Smooth the membership along the tissue (edge neighbours), not across space: the open mouth
        // has no edges, so the lips stay on their own bones while the commissures, where the maxilla's
        // and the mandible's soft tissue join, get a gradual transition and their thin prisms do not shear.
        let nbrs = surface.neighbours();
        let mut weight = weight;
        for _ in 0..j.smoothing_passes {
            let prev = weight.clone();
            for v in 0..ns {
                let s: f64 = nbrs[v].iter().map(|&u| prev[u as usize]).sum();
                weight[v] = (prev[v] + s) / (1 + nbrs[v].len()) as f64;
            }
        }
        let jaw = Jaw {
            point: DVec3::from_array(j.axis_point_m),
            axis: DVec3::from_array(j.axis_dir).normalize(),
            weight,
            range: [j.angle_range_deg[0].to_radians(), j.angle_range_deg[1].to_radians()],
            max_speed: j.max_speed_deg_per_s.to_radians(),
        };

        // muscles: map landmark ids of the base mesh to this surface (ids are kept by refinement)
        let mirror = base.mirror_map();
        let zone = |centre: u32, radius_m: f64| -> Zone {
            let c = rest[id(1, centre) as usize];
            let mut nodes = Vec::new();
            let mut weights = Vec::new();
            for v in 0..ns as u32 {
                let d = (rest[id(1, v) as usize] - c).length();
                if v == centre || d < radius_m {
                    nodes.push(id(1, v));
                    weights.push(if radius_m > 0.0 { (std::f64::consts::FRAC_PI_2 * d / radius_m).cos() } else { 1.0 });
                }
            }
            let s: f64 = weights.iter().sum();
            weights.iter_mut().for_each(|w| *w /= s);
            Zone { nodes, weights }
        };
        let mut muscles = Vec::new();
        for def in &cfg.muscles {
            for side in ["R", "L"] {
                let m = |idv: u32| if side == "R" { idv } else { mirror[idv as usize] };
                let r = def.zone_radius_mm / 1000.0;
                let (origin, zones) = match def.kind {
                    MuscleKind::Linear => {
                        // `validate` guarantees both are present for linear muscles
                        let o = def.origin.ok_or_else(|| CoreError::config("muscles.origin", "missing"))?;
                        let i = def.insertion.ok_or_else(|| CoreError::config("muscles.insertion", "missing"))?;
                        (Some(id(2, m(o))), vec![zone(m(i), r)])
                    }
                    MuscleKind::Sphincter => (None, def.chain.iter().map(|&c| zone(m(c), r)).collect()),
                };
                let pts: Vec<DVec3> = zones.iter().map(|z| Self::zone_point(z, &rest)).collect();
                let l_opt = match origin {
                    Some(o) => (rest[o as usize] - pts[0]).length(),
                    None => pts.windows(2).map(|w| (w[1] - w[0]).length()).sum(),
                };
                if !(l_opt > 1e-4) {
                    return Err(CoreError::config(format!("muscles({})", def.name), "origin and insertion coincide"));
                }
                muscles.push(Muscle {
                    name: format!("{}_{}", def.name, side),
                    control: def.control,
                    kind: def.kind,
                    f_max: def.f_max_n,
                    origin,
                    zones,
                    l_opt,
                    protrusion: def.protrusion,
                });
            }
        }

        let ic = &cfg.integrator;
        let substeps = ic.substeps_per_frame;
        let dt = 1.0 / ic.frame_rate_hz / substeps as f64;
        let nm = 2 * ns;

        // implicit matrix A = M + h R + h² K̃ over the mobile nodes (see integrator.rs)
        let k_implicit: Vec<f64> = (0..sp.i.len())
            .map(|s| cfg.integrator.implicit_factor * if sp.law[s] == law::BIPHASIC { t.dermal_beta_n_per_m } else { sp.k[s] })
            .collect();
        let mut diag_stiffness = vec![0.0; nm];
        for v in 0..ns {
            diag_stiffness[ns + v] += cfg.integrator.implicit_factor * t.restoration_n_per_m;
        }
        // Volume stiffness in the implicit matrix: the prism's Hessian k g gᵀ / V₀ is bounded (Cauchy-Schwarz,
        // Σ g = 0) by (k/V₀)(Σ|g|²/6) times the Laplacian of the prism's complete graph, which, unlike a
        // diagonal bound, leaves rigid translations of the tissue undamped.
        let prism_pair_k: Vec<f64> = prisms
            .iter()
            .zip(&prism_rest_volume)
            .map(|(p, &v0)| {
                let (_, g) = prism_volume_and_gradient(&p.map(|k| rest[k as usize]));
                cfg.integrator.implicit_factor * t.volume_modulus_pa / v0 * g.iter().map(|x| x.length_squared()).sum::<f64>() / 6.0
            })
            .collect();
        let (h, r, m) = (dt, t.link_damping_kg_per_s, t.node_mass_kg);
        let mut a = SymmetricTriplets { diag: vec![m; nm], off: Vec::with_capacity(sp.i.len()) };
        for v in 0..nm {
            a.diag[v] += h * h * diag_stiffness[v];
        }
        for (p, &w) in prisms.iter().zip(&prism_pair_k) {
            for x in 0..6 {
                let i = p[x] as usize;
                if i < nm {
                    a.diag[i] += 5.0 * h * h * w;
                    for y in x + 1..6 {
                        let j = p[y] as usize;
                        if j < nm {
                            a.off.push((i as u32, j as u32, -h * h * w));
                        }
                    }
                }
            }
        }
        for s in 0..sp.i.len() {
            let (i, jn) = (sp.i[s] as usize, sp.j[s] as usize);
            let c = h * r + h * h * k_implicit[s];
            if i < nm {
                a.diag[i] += c;
            }
            if jn < nm {
                a.diag[jn] += c;
            }
            if i < nm && jn < nm {
                a.off.push((i as u32, jn as u32, -c));
            }
        }
        // Order by the surface position of each node's column, so that an epidermal node and the fascia
        // node under it stay together in the dissection (the graph is a surface two nodes thick).
        let order_pos: Vec<DVec3> = (0..nm).map(|k| surface.vertices[k % ns]).collect();
        let factor = SparseCholesky::new(&a, &order_pos)?;

        Ok(Model {
            config: cfg.clone(),
            surface,
            ns,
            rest,
            springs: sp,
            mobile_springs,
            prisms,
            prism_rest_volume,
            muscles,
            jaw,
            skull_normal,
            clearance,
            depth,
            diag_stiffness,
            prism_pair_k,
            k_implicit,
            mass: m,
            damping: r,
            restoration: t.restoration_n_per_m,
            volume_modulus: t.volume_modulus_pa,
            dermal_beta: t.dermal_beta_n_per_m,
            dermal_eps_c: t.dermal_strain_threshold,
            dt,
            substeps,
            hill: HillCurves::new(&cfg.hill),
            filter: ActivationFilter::new(dt, cfg.hill.tau_s),
            v_max: cfg.hill.v_max_per_s,
            factor,
        })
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
            controls: CONTROL_NAMES.len(),
            control_names: CONTROL_NAMES.iter().map(|s| s.to_string()).collect(),
            muscle_list: self
                .muscles
                .iter()
                .map(|m| MuscleInfo { name: m.name.clone(), control: m.control, kind: m.kind, rest_length_mm: m.l_opt * 1000.0, f_max_n: m.f_max })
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
