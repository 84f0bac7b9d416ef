//! The stages of [`Model::build`](super::Model): the tissue layers offset under the surface, the
//! springs between them, the prisms, the jaw's mandible membership, the muscles on their landmarks, and
//! the implicit matrix with its factor.

use super::{law, Eye, Jaw, Model, Muscle, SpringLayer, Springs, Zone};
use crate::error::{CoreError, Result};
use crate::math::linalg::{SparseCholesky, SymmetricTriplets};
use crate::math::mesh::SurfaceMesh;
use crate::math::prism::{prism_volume, prism_volume_and_gradient};
use crate::physics::config::{AdaptConfig, EyeConfig, JawConfig, ModelConfig, MuscleKind, TissueConfig};
use glam::DVec3;

/// Node id of surface vertex `v` in `layer` (0 epidermis, 1 fascia, 2 skull).
fn id(ns: usize, layer: usize, v: u32) -> u32 {
    (layer * ns) as u32 + v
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

/// The three layers' rest positions (epidermis, fascia, skull: 3 × ns), the soft-tissue depth under
/// each surface vertex (m) and the smoothed surface normals. The depth is the regional map
/// ([`THICKNESS_BLOBS`] over 5 mm); where a prism would turn inside out (thin, folded places such as
/// the lip commissures), the tissue is thinned at its corners and the layers offset again.
pub(super) fn layers(
    surface: &SurfaceMesh,
    base: &SurfaceMesh,
    t: &TissueConfig,
    eyes: Option<&EyeConfig>,
    lid: &[bool],
) -> (Vec<DVec3>, Vec<f64>, Vec<DVec3>) {
    let ns = surface.len();
    let lm = |id: u32| base.vertices[id as usize];
    let mirror = base.mirror_map();
    let canthi: Vec<u32> = CANTHI_R.iter().flat_map(|&v| [v, mirror[v as usize]]).collect();
    let mut depth: Vec<f64> = surface
        .vertices
        .iter()
        .enumerate()
        .map(|(v, &p)| {
            if let (Some(e), true) = (eyes, lid[v] || canthi.contains(&(v as u32))) {
                // an eyelid is skin, orbicularis and tarsus over the globe: about a millimetre and a half
                return e.lid_thickness_mm * t.thickness_scale / 1000.0;
            }
            let mut d = 5.0;
            for &(id, amp, sigma) in &THICKNESS_BLOBS {
                let r = (p - lm(id)).length() * 1000.0;
                d += amp * libm::exp(-(r * r) / (2.0 * sigma * sigma));
            }
            d.clamp(3.0, 20.0) * t.thickness_scale / 1000.0
        })
        .collect();
    let normals = surface.smoothed_normals(t.normal_smoothing_passes as usize);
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
    (rest, depth, normals)
}

/// The springs (epidermis and fascia along the surface edges, dermal-fatty and muscle-layer springs
/// vertical and crossed) with their rest lengths, skull-connected ones last so that the integrator's
/// hot loop over mobile pairs has no branch; and how many join two mobile nodes.
pub(super) fn springs(
    surface: &SurfaceMesh,
    rest: &[DVec3],
    t: &TissueConfig,
    lid: &[bool],
    binding: &[f64],
    eyes: Option<&EyeConfig>,
) -> Result<(Springs, usize)> {
    let ns = surface.len();
    let id = |layer: usize, v: u32| id(ns, layer, v);
    let mut sp = Springs::default();
    let add = |sp: &mut Springs, a: u32, b: u32, lw: u8, k: f64, layer: SpringLayer| {
        sp.i.push(a);
        sp.j.push(b);
        sp.rest.push((rest[a as usize] - rest[b as usize]).length());
        sp.law.push(lw);
        sp.k.push(k);
        sp.layer.push(layer);
    };
    // the eyelids' thin skin: membrane springs scaled on every edge that touches a lid vertex
    let membrane = |a: u32, b: u32| match eyes {
        Some(e) if lid[a as usize] || lid[b as usize] => e.lid_skin_stiffness,
        _ => 1.0,
    };
    for &[a, b] in &surface.edges {
        add(&mut sp, id(0, a), id(0, b), law::LINEAR, t.epidermis_n_per_m * membrane(a, b), SpringLayer::Epidermis);
    }
    for &[a, b] in &surface.edges {
        add(&mut sp, id(1, a), id(1, b), law::LINEAR, t.fascia_n_per_m * membrane(a, b), SpringLayer::Fascia);
    }
    for v in 0..ns as u32 {
        add(&mut sp, id(0, v), id(1, v), law::BIPHASIC, t.dermal_alpha_n_per_m, SpringLayer::DermalFatty);
        add(
            &mut sp,
            id(1, v),
            id(2, v),
            law::LINEAR,
            t.muscle_layer_n_per_m * binding[v as usize],
            SpringLayer::MuscleLayer,
        );
    }
    for &[a, b] in &surface.edges {
        add(&mut sp, id(0, a), id(1, b), law::BIPHASIC, t.dermal_alpha_n_per_m, SpringLayer::DermalFatty);
        add(&mut sp, id(0, b), id(1, a), law::BIPHASIC, t.dermal_alpha_n_per_m, SpringLayer::DermalFatty);
        add(
            &mut sp,
            id(1, a),
            id(2, b),
            law::LINEAR,
            t.muscle_layer_n_per_m * binding[a as usize],
            SpringLayer::MuscleLayer,
        );
        add(
            &mut sp,
            id(1, b),
            id(2, a),
            law::LINEAR,
            t.muscle_layer_n_per_m * binding[b as usize],
            SpringLayer::MuscleLayer,
        );
    }
    let nm_nodes = (2 * ns) as u32;
    let mut order: Vec<usize> = (0..sp.i.len()).collect();
    order.sort_by_key(|&s| (sp.i[s] >= nm_nodes || sp.j[s] >= nm_nodes) as u8);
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
    let mobile = sp.i.iter().zip(&sp.j).filter(|(a, b)| **a < nm_nodes && **b < nm_nodes).count();
    Ok((sp, mobile))
}

/// The prisms (epidermis→fascia, fascia→skull, one per surface triangle each) and their rest volumes;
/// a folded one (volume ≤ 0) is refused with the triangle named.
pub(super) fn prisms(surface: &SurfaceMesh, rest: &[DVec3]) -> Result<(Vec<[u32; 6]>, Vec<f64>)> {
    let ns = surface.len();
    let id = |layer: usize, v: u32| id(ns, layer, v);
    let mut prisms = Vec::with_capacity(2 * surface.triangles.len());
    let mut volumes = Vec::with_capacity(2 * surface.triangles.len());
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
            volumes.push(vol);
        }
    }
    Ok((prisms, volumes))
}

fn smoothstep(s: f64) -> f64 {
    let s = s.clamp(0.0, 1.0);
    s * s * (3.0 - 2.0 * s)
}

/// The jaw hinge and each surface vertex's mandible membership: a smooth step below a boundary that
/// rises laterally past the mouth corners, then smoothed along the tissue (edge neighbours), not across
/// space: the open mouth has no edges, so the lips stay on their own bones while the commissures, where
/// the maxilla's and the mandible's soft tissue join, get a gradual transition and their thin prisms
/// do not shear.
pub(super) fn jaw(surface: &SurfaceMesh, base: &SurfaceMesh, j: &JawConfig) -> Jaw {
    let corner_x = base.vertices[291].x.abs();
    let mut weight: Vec<f64> = surface
        .vertices
        .iter()
        .map(|p| {
            let yb = j.boundary_y_m + j.lateral_rise * (p.x.abs() - corner_x).max(0.0);
            smoothstep((yb - p.y + j.band_m) / (2.0 * j.band_m))
        })
        .collect();
    let nbrs = surface.neighbours();
    for _ in 0..j.smoothing_passes {
        let prev = weight.clone();
        for v in 0..surface.len() {
            let s: f64 = nbrs[v].iter().map(|&u| prev[u as usize]).sum();
            weight[v] = (prev[v] + s) / (1 + nbrs[v].len()) as f64;
        }
    }
    Jaw {
        point: DVec3::from_array(j.axis_point_m),
        axis: DVec3::from_array(j.axis_dir).normalize(),
        weight,
        range: [j.angle_range_deg[0].to_radians(), j.angle_range_deg[1].to_radians()],
        max_speed: j.max_speed_deg_per_s.to_radians(),
        forward: occlusal_forward(DVec3::from_array(j.axis_dir).normalize(), DVec3::from_array(j.protrusion_dir)),
        protrusion_range: [j.protrusion_range_mm[0] * 1e-3, j.protrusion_range_mm[1] * 1e-3],
        lateral_range: [j.lateral_range_mm[0] * 1e-3, j.lateral_range_mm[1] * 1e-3],
        max_shift_speed: j.max_shift_speed_mm_per_s * 1e-3,
    }
}

/// The protrusion direction `dir` made perpendicular to the hinge `axis` (unit); `axis × up` when `dir`
/// is (nearly) along the axis.
fn occlusal_forward(axis: DVec3, dir: DVec3) -> DVec3 {
    let f = dir - axis * dir.dot(axis);
    if f.length() > 1e-6 {
        f.normalize()
    } else {
        axis.cross(DVec3::Y).normalize_or_zero()
    }
}

/// The right eye's lid margins on the default face (MediaPipe ids, lateral to medial): upper, lower; and
/// its canthi (lateral, medial).
const LID_UPPER_R: [u32; 7] = [246, 161, 160, 159, 158, 157, 173];
const LID_LOWER_R: [u32; 7] = [7, 163, 144, 145, 153, 154, 155];
const CANTHI_R: [u32; 2] = [33, 133];

/// The eyelid vertices of each eye (right, left): the lid margins and every vertex next to them, not
/// the canthi (the palpebral ligaments tie those to bone).
fn lid_vertices(base: &SurfaceMesh) -> [Vec<u32>; 2] {
    let nb = base.neighbours();
    let mirror = base.mirror_map();
    let margin: Vec<u32> = LID_UPPER_R.iter().chain(&LID_LOWER_R).copied().collect();
    let mut right: Vec<u32> = margin.clone();
    for &v in &margin {
        right.extend(nb[v as usize].iter().copied());
    }
    right.retain(|v| !CANTHI_R.contains(v));
    right.sort_unstable();
    right.dedup();
    let mut left: Vec<u32> = right.iter().map(|&v| mirror[v as usize]).collect();
    left.sort_unstable();
    [right, left]
}

/// Per surface vertex, whether it is an eyelid's (none without eyes).
pub(super) fn lid_mask(base: &SurfaceMesh, ns: usize, eyes: Option<&EyeConfig>) -> Vec<bool> {
    let mut lid = vec![false; ns];
    if eyes.is_some() {
        for v in lid_vertices(base).into_iter().flatten() {
            lid[v as usize] = true;
        }
    }
    lid
}

/// The mean rest position of eye `k`'s lid margins (0 right, 1 left).
fn lids_centre(rest: &[DVec3], mirror: &[u32], k: usize) -> DVec3 {
    let ids = LID_UPPER_R.iter().chain(&LID_LOWER_R).map(|&v| if k == 0 { v } else { mirror[v as usize] });
    ids.map(|v| rest[v as usize]).sum::<DVec3>() / (LID_UPPER_R.len() + LID_LOWER_R.len()) as f64
}

/// The eyeballs on the (possibly adapted) rest shape: each centred on the axis of its opening (the mean
/// of the lid margins and canthi, along the mean outward normal there), set back until every eyelid
/// fascia node is at least the clearance in front of the sphere.
pub(super) fn eyes(
    base: &SurfaceMesh,
    surface: &SurfaceMesh,
    rest: &[DVec3],
    normals: &[DVec3],
    e: &EyeConfig,
) -> Result<Vec<Eye>> {
    let ns = surface.len();
    let mirror = base.mirror_map();
    let (r, clear) = (e.radius_mm / 1000.0, e.clearance_mm / 1000.0);
    let mut out = Vec::new();
    for (k, lids) in lid_vertices(base).into_iter().enumerate() {
        let m = |v: u32| if k == 0 { v } else { mirror[v as usize] };
        let ring: Vec<u32> = LID_UPPER_R.iter().chain(&LID_LOWER_R).chain(&CANTHI_R).map(|&v| m(v)).collect();
        let c0 = ring.iter().map(|&v| rest[v as usize]).sum::<DVec3>() / ring.len() as f64;
        // straight ahead: the opening's mean normal without its component along the line between the
        // eyes (the normals there turn outward with the face's curvature)
        let across = (lids_centre(rest, &mirror, 1) - lids_centre(rest, &mirror, 0)).normalize_or_zero();
        let n = ring.iter().map(|&v| normals[v as usize]).sum::<DVec3>();
        let gaze = (n - across * n.dot(across)).normalize_or_zero();
        if gaze == DVec3::ZERO {
            return Err(CoreError::config("eyes", "the eye opening has no outward direction"));
        }
        // every mobile node in front of the globe's equator and over its disc (the lids, the canthi, the
        // tissue around the orbit) must be outside it at rest
        let mut back: f64 = 0.0;
        for n in 0..2 * ns {
            let p = rest[n] - c0;
            let a = p.dot(gaze);
            let q = (p - gaze * a).length();
            if q < r && a > -r {
                let gap = if n < ns { 2.0 * clear } else { clear };
                back = back.max((r * r - q * q).sqrt() - a + gap);
            }
        }
        let center = c0 - gaze * back;
        let mut nodes = Vec::new();
        let mut min_dist = Vec::new();
        for &v in &lids {
            for (layer, want) in [(1usize, r + clear), (0, r + 2.0 * clear)] {
                let n = layer * ns + v as usize;
                nodes.push(n as u32);
                min_dist.push(want.min(rest[n].distance(center)));
            }
        }
        out.push(Eye { center, radius: r, gaze, nodes, min_dist });
    }
    Ok(out)
}

/// The muscles, a right and a left one per definition (the left by the mesh's mirror map), on the
/// base mesh's landmark ids (kept by refinement): origins on skull nodes, insertion zones of fascia
/// nodes with a cosine taper; the optimal length is the rest length of the line or chain.
pub(super) fn muscles(cfg: &ModelConfig, base: &SurfaceMesh, rest: &[DVec3], ns: usize) -> Result<Vec<Muscle>> {
    let id = |layer: usize, v: u32| id(ns, layer, v);
    let mirror = base.mirror_map();
    let zone = |centre: u32, radius_m: f64, skin: bool| -> Zone {
        let c = rest[id(1, centre) as usize];
        let mut nodes = Vec::new();
        let mut weights = Vec::new();
        for v in 0..ns as u32 {
            let d = (rest[id(1, v) as usize] - c).length();
            if v == centre || d < radius_m {
                let w = if radius_m > 0.0 { libm::cos(std::f64::consts::FRAC_PI_2 * d / radius_m) } else { 1.0 };
                nodes.push(id(1, v));
                weights.push(w);
                if skin {
                    nodes.push(id(0, v));
                    weights.push(w);
                }
            }
        }
        let s: f64 = weights.iter().sum();
        weights.iter_mut().for_each(|w| *w /= s);
        Zone { nodes, weights }
    };
    let mut muscles = Vec::new();
    for def in &cfg.muscles {
        for side in ["R", "L"] {
            // a one-sided definition (the bilateral set) builds its side only
            if def.side.is_some_and(|s| (s == crate::physics::config::Side::Right) != (side == "R")) {
                continue;
            }
            let m = |idv: u32| if side == "R" { idv } else { mirror[idv as usize] };
            let r = def.zone_radius_mm / 1000.0;
            let (origin, zones) = match def.kind {
                MuscleKind::Linear => {
                    // `validate` guarantees both are present for linear muscles
                    let o = def.origin.ok_or_else(|| CoreError::config("muscles.origin", "missing"))?;
                    let i = def.insertion.ok_or_else(|| CoreError::config("muscles.insertion", "missing"))?;
                    (Some(id(2, m(o))), vec![zone(m(i), r, def.in_skin)])
                }
                MuscleKind::Sphincter => {
                    let last = def.chain.len() - 1;
                    let zones = def.chain.iter().enumerate().map(|(q, &c)| {
                        if def.anchored_ends && (q == 0 || q == last) {
                            Zone { nodes: vec![id(2, m(c))], weights: vec![1.0] }
                        } else {
                            zone(m(c), r, def.in_skin)
                        }
                    });
                    (None, zones.collect())
                }
            };
            let pts: Vec<DVec3> = zones.iter().map(|z| Model::zone_point(z, rest)).collect();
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
    Ok(muscles)
}

/// The implicit matrix's parts and its factor.
pub(super) struct Matrix {
    pub diag_stiffness: Vec<f64>,
    pub prism_pair_k: Vec<f64>,
    pub k_implicit: Vec<f64>,
    pub factor: SparseCholesky,
}

/// The implicit matrix A = M + h R + h² K̃ over the mobile nodes (see `integrator.rs`), factorised.
#[allow(clippy::too_many_arguments)]
pub(super) fn matrix(
    cfg: &ModelConfig,
    surface: &SurfaceMesh,
    sp: &Springs,
    prisms: &[[u32; 6]],
    prism_rest_volume: &[f64],
    rest: &[DVec3],
    restoration_k: &[f64],
    dt: f64,
) -> Result<Matrix> {
    let t = &cfg.tissue;
    let ns = surface.len();
    let nm = 2 * ns;
    let k_implicit: Vec<f64> = (0..sp.i.len())
        .map(|s| {
            cfg.integrator.implicit_factor * if sp.law[s] == law::BIPHASIC { t.dermal_beta_n_per_m } else { sp.k[s] }
        })
        .collect();
    let mut diag_stiffness = vec![0.0; nm];
    for v in 0..ns {
        diag_stiffness[ns + v] += cfg.integrator.implicit_factor * restoration_k[v];
    }
    // Volume stiffness in the implicit matrix: the prism's Hessian k g gᵀ / V₀ is bounded (Cauchy-Schwarz,
    // Σ g = 0) by (k/V₀)(Σ|g|²/6) times the Laplacian of the prism's complete graph, which, unlike a
    // diagonal bound, leaves rigid translations of the tissue undamped.
    let prism_pair_k: Vec<f64> = prisms
        .iter()
        .zip(prism_rest_volume)
        .map(|(p, &v0)| {
            let (_, g) = prism_volume_and_gradient(&p.map(|k| rest[k as usize]));
            cfg.integrator.implicit_factor * t.volume_modulus_pa / v0
                * g.iter().map(|x| x.length_squared()).sum::<f64>()
                / 6.0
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
    Ok(Matrix { diag_stiffness, prism_pair_k, k_implicit, factor })
}

/// The default face warped to a talker by the thin-plate spline of `a`'s landmarks: every node of the
/// three layers, the surface drawn, and the jaw hinge (its axis turned by the warp's Jacobian there); the
/// soft-tissue depth and the skull normals are measured again on the warped layers.
#[allow(clippy::type_complexity)]
pub(super) fn adapt(
    mut surface: SurfaceMesh,
    rest: Vec<DVec3>,
    mut jaw: Jaw,
    a: &AdaptConfig,
    t: &TissueConfig,
) -> Result<(SurfaceMesh, Vec<DVec3>, Vec<f64>, Vec<DVec3>, Jaw)> {
    let ns = surface.len();
    let src: Vec<DVec3> = a.landmarks.iter().map(|(v, _)| rest[*v as usize]).collect();
    let dst: Vec<DVec3> = a.landmarks.iter().map(|(_, p)| DVec3::from_array(*p)).collect();
    let f = crate::math::warp::Tps::fit(&src, &dst, a.smoothing_m)
        .map_err(|e| CoreError::config("adapt.landmarks", e.to_string()))?;
    let rest: Vec<DVec3> = rest.iter().map(|p| f.apply(*p)).collect();
    surface.vertices.copy_from_slice(&rest[..ns]);
    let normals = surface.smoothed_normals(t.normal_smoothing_passes as usize);
    let depth: Vec<f64> = (0..ns).map(|v| rest[v].distance(rest[2 * ns + v])).collect();
    let axis = (f.jacobian(jaw.point) * jaw.axis).normalize_or_zero();
    if axis == DVec3::ZERO || !rest.iter().all(|p| p.is_finite()) {
        return Err(CoreError::config("adapt", "the warp to the talker is degenerate"));
    }
    let forward = occlusal_forward(axis, f.jacobian(jaw.point) * jaw.forward);
    jaw.point = f.apply(jaw.point);
    jaw.axis = axis;
    jaw.forward = forward;
    Ok((surface, rest, depth, normals, jaw))
}
