//! The face's point-light regions: the epidermal nodes of the lips, the jaw, the cheeks and the brows, on
//! the default face's landmarks (MediaPipe ids, both sides). The page shows them as point lights, and the
//! exports of the resynthesised face take them as a node selection.

use super::model::Model;
use glam::DVec3;

/// The regions by name, for messages and option lists.
pub const REGIONS: [&str; 4] = ["lips", "jaw", "cheeks", "brows"];

/// The orbicularis chains' landmarks: the lips are the nodes within 5 mm of them.
const LIP_LANDMARKS: [u32; 24] =
    [61, 185, 40, 39, 37, 0, 267, 269, 270, 409, 291, 146, 91, 181, 84, 17, 314, 405, 321, 375, 78, 308, 13, 14];
/// The cheeks: within 14 mm of these.
const CHEEK_LANDMARKS: [u32; 6] = [50, 280, 205, 425, 187, 411];
/// The brows: within 7 mm of these.
const BROW_LANDMARKS: [u32; 10] = [70, 300, 63, 293, 105, 334, 66, 296, 107, 336];

/// The epidermal nodes of a region (`lips`, `jaw`, `cheeks`, `brows`), ascending; `None` for a name that
/// is not a region. The jaw: the mandible (jaw weight ≥ 0.5) below the lower lip's landmark (17).
pub fn region_nodes(m: &Model, region: &str) -> Option<Vec<u32>> {
    Some(match region {
        "lips" => near(m, &LIP_LANDMARKS, 0.005),
        "jaw" => {
            let lip_y = m.rest.get(17).map_or(0.0, |p| p.y);
            (0..m.ns as u32)
                .filter(|&v| m.jaw.weight.get(v as usize).is_some_and(|w| *w >= 0.5) && m.rest[v as usize].y < lip_y)
                .collect()
        }
        "cheeks" => near(m, &CHEEK_LANDMARKS, 0.014),
        "brows" => near(m, &BROW_LANDMARKS, 0.007),
        _ => return None,
    })
}

/// The epidermal nodes within `r` (m) of any of the landmark nodes `ids` at rest.
fn near(m: &Model, ids: &[u32], r: f64) -> Vec<u32> {
    let pts: Vec<DVec3> = ids.iter().filter(|&&i| (i as usize) < m.ns).map(|&i| m.rest[i as usize]).collect();
    (0..m.ns as u32).filter(|&v| pts.iter().any(|p| p.distance(m.rest[v as usize]) <= r)).collect()
}
