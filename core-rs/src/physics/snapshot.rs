//! A [`State`] as bytes, for the browser's playback snapshots and its persistence: "FDS1", the node
//! count (u32), the frame (u64), then little-endian f64s — positions, velocities, per control the
//! filter state, activation and command, the jaw angle and the jaw's shift (protrusion, lateral).
//! "FDS1" (before the 3-DOF jaw: no shift) is still read, its shift zero.

use crate::error::{CoreError, Result};
use crate::physics::integrator::State;
use glam::DVec3;

const MAGIC: &[u8; 4] = b"FDS2";
const MAGIC_V1: &[u8; 4] = b"FDS1";

/// Bytes of a state of `n` nodes and `nc` controls.
pub fn encoded_len(n: usize, nc: usize) -> usize {
    16 + n * 48 + 8 * (3 * nc + 3)
}

/// The state as bytes.
pub fn encode(s: &State) -> Vec<u8> {
    let mut out = Vec::with_capacity(encoded_len(s.x.len(), s.command.len()));
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&(s.x.len() as u32).to_le_bytes());
    out.extend_from_slice(&s.frame.to_le_bytes());
    let mut put = |v: f64| out.extend_from_slice(&v.to_le_bytes());
    for p in s.x.iter().chain(&s.v) {
        put(p.x);
        put(p.y);
        put(p.z);
    }
    for k in 0..s.command.len() {
        put(s.filt_y[k]);
        put(s.act[k]);
        put(s.command[k]);
    }
    put(s.jaw);
    put(s.jaw_shift[0]);
    put(s.jaw_shift[1]);
    out
}

/// Decodes bytes from [`encode`] for a model whose states look like `like` (same node and control counts).
pub fn decode(bytes: &[u8], like: &State) -> Result<State> {
    let n = like.x.len();
    let nc = like.command.len();
    let bad = |r: String| CoreError::Decode { what: "snapshot".into(), reason: r };
    let v1 = bytes.len() >= 4 && &bytes[..4] == MAGIC_V1;
    let want = encoded_len(n, nc) - if v1 { 16 } else { 0 };
    if bytes.len() < 16 || (&bytes[..4] != MAGIC && !v1) {
        return Err(bad("not a facedyn snapshot (bad magic)".into()));
    }
    let count = u32::from_le_bytes([bytes[4], bytes[5], bytes[6], bytes[7]]) as usize;
    if count != n || bytes.len() != want {
        return Err(bad(format!(
            "snapshot has {count} nodes and {} bytes; this model needs {n} nodes and {want} bytes ({nc} controls)",
            bytes.len()
        )));
    }
    let word = |b: &[u8]| <[u8; 8]>::try_from(b).map_or(0, u64::from_le_bytes);
    let mut words = bytes[16..].chunks_exact(8).map(word);
    let mut get = || f64::from_bits(words.next().unwrap_or(0));
    let mut s = like.clone();
    s.frame = word(&bytes[8..16]);
    for k in 0..2 * n {
        let p = DVec3::new(get(), get(), get());
        if k < n {
            s.x[k] = p;
        } else {
            s.v[k - n] = p;
        }
    }
    for k in 0..nc {
        s.filt_y[k] = get();
        s.act[k] = get();
        s.command[k] = get();
    }
    s.jaw = get();
    s.jaw_shift = if v1 { [0.0; 2] } else { [get(), get()] };
    if s.x.iter().chain(&s.v).any(|p| !p.is_finite())
        || !s.jaw.is_finite()
        || !s.jaw_shift.iter().all(|v| v.is_finite())
    {
        return Err(bad("snapshot holds non-finite values".into()));
    }
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Model, ModelConfig};

    #[test]
    fn a_state_round_trips_bit_for_bit_and_bad_bytes_are_refused() {
        let model = Model::new(&ModelConfig::default()).unwrap();
        let mut ws = model.workspace();
        let mut s = model.rest_state();
        for k in 0..5 {
            let u: Vec<f64> = (0..model.nc()).map(|c| [0.3, 0.5, 0.1, 0.7, 0.2, 0.4, 0.6][c % 7]).collect();
            let pose =
                crate::JawPose { angle: 0.02 * k as f64, protrusion: 2e-4 * k as f64, lateral: -1e-4 * k as f64 };
            model.step_frame(&mut ws, &mut s, &u, pose).unwrap();
        }
        let bytes = encode(&s);
        assert_eq!(bytes.len(), encoded_len(s.x.len(), model.nc()));
        let back = decode(&bytes, &model.rest_state()).unwrap();
        assert_eq!(encode(&back), bytes);
        assert_eq!((back.frame, back.jaw.to_bits()), (5, s.jaw.to_bits()));
        assert_eq!(back.jaw_shift.map(f64::to_bits), s.jaw_shift.map(f64::to_bits));
        assert!(s.jaw_shift[0] > 0.0 && s.jaw_shift[1] < 0.0);
        // a snapshot from before the 3-DOF jaw ("FDS1", no shift) still reads, its shift zero
        let mut v1 = bytes[..bytes.len() - 16].to_vec();
        v1[..4].copy_from_slice(b"FDS1");
        let old = decode(&v1, &s).unwrap();
        assert_eq!((old.jaw.to_bits(), old.jaw_shift), (s.jaw.to_bits(), [0.0; 2]));
        let e = decode(&bytes[..bytes.len() - 8], &s).unwrap_err().to_string();
        assert!(e.contains("bytes"), "{e}");
        let mut bad = bytes.clone();
        bad[0] = b'X';
        assert!(decode(&bad, &s).unwrap_err().to_string().contains("magic"));
        let mut nan = bytes.clone();
        nan[16..24].copy_from_slice(&f64::NAN.to_le_bytes());
        assert!(decode(&nan, &s).unwrap_err().to_string().contains("non-finite"));
    }
}
