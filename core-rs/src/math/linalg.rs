//! A sparse Cholesky factorisation for the integrator's constant system matrix.
//!
//! The implicit step solves (M + h R + h² K̃) Δv = rhs with one scalar, symmetric positive definite
//! matrix of the mobile-node graph (the same for x, y and z), fixed for the life of a model. It is
//! factorised once; each substep does one forward and one backward substitution for three right-hand
//! sides at once.
//!
//! Why hand-written: the only pure-Rust sparse Cholesky crates with a fill-reducing ordering
//! (faer, nalgebra-sparse without ordering, sprs-ldl with RCM only) either pull a large dependency
//! into a wasm module that must stay under 1 MB or give envelope fill that grows as N^1.5 on a
//! surface mesh. The factorisation below is the classic up-looking algorithm (Davis, "Direct Methods
//! for Sparse Linear Systems", cs_chol/cs_ereach/cs_etree) with the better (fewer non-zeros) of two
//! fill-reducing orderings: a geometric nested dissection (the rest positions are known) and a plain
//! minimum degree.

use super::ordering::{etree_link, fill_reducing_order, NONE};
use crate::error::{CoreError, Result};
use glam::DVec3;

/// L of A = L Lᵀ for a permuted A, in compressed columns, diagonal first in each column.
#[derive(Debug, Clone)]
pub struct SparseCholesky {
    n: usize,
    /// perm[new] = old index.
    perm: Vec<u32>,
    lp: Vec<u32>,
    li: Vec<u32>,
    lx: Vec<f64>,
}

/// A symmetric matrix given as a diagonal plus strictly off-diagonal entries (each pair once).
#[derive(Debug, Clone, Default)]
pub struct SymmetricTriplets {
    /// Diagonal entries.
    pub diag: Vec<f64>,
    /// Off-diagonal entries (i, j, value), i ≠ j, each unordered pair at most once (duplicates are summed).
    pub off: Vec<(u32, u32, f64)>,
}

impl SymmetricTriplets {
    /// Each row's neighbours (the off-diagonal entries' other ends, in their order).
    fn graph(&self) -> Vec<Vec<u32>> {
        let mut adj = vec![Vec::new(); self.diag.len()];
        for &(i, j, _) in &self.off {
            adj[i as usize].push(j);
            adj[j as usize].push(i);
        }
        adj
    }
}

/// The columns of the upper triangle of C = P A Pᵀ (entries (i, k) with i < k, by row, duplicates
/// summed), for the ordering `perm` (new → old).
type Columns = Vec<Vec<(u32, f64)>>;

/// C = P A Pᵀ's upper triangle by columns, and its diagonal.
fn permuted_upper(a: &SymmetricTriplets, perm: &[u32]) -> (Columns, Vec<f64>) {
    let n = a.diag.len();
    let mut inv = vec![0u32; n];
    for (new, &old) in perm.iter().enumerate() {
        inv[old as usize] = new as u32;
    }
    let mut cols: Columns = vec![Vec::new(); n];
    for &(i, j, v) in &a.off {
        let (pi, pj) = (inv[i as usize], inv[j as usize]);
        let (r, c) = if pi < pj { (pi, pj) } else { (pj, pi) };
        cols[c as usize].push((r, v));
    }
    for c in cols.iter_mut() {
        c.sort_by_key(|e| e.0);
        // sum duplicates
        let mut merged: Vec<(u32, f64)> = Vec::with_capacity(c.len());
        for &(r, v) in c.iter() {
            match merged.last_mut() {
                Some(last) if last.0 == r => last.1 += v,
                _ => merged.push((r, v)),
            }
        }
        *c = merged;
    }
    let diag = (0..n).map(|k| a.diag[perm[k] as usize]).collect();
    (cols, diag)
}

/// The elimination tree (Liu), with path compression through `anc`: each column's parent (NONE: a root).
fn elimination_tree(cols: &Columns) -> Vec<u32> {
    let n = cols.len();
    let mut parent = vec![NONE; n];
    let mut anc = vec![NONE; n];
    for (k, col) in cols.iter().enumerate() {
        for &(i0, _) in col {
            etree_link(&mut parent, &mut anc, i0, k as u32);
        }
    }
    parent
}

/// The row pattern of L(k, :) into `stack` (ereach): the paths from column k's entries up the tree to
/// the nodes already flagged for row k, each pushed so that the stack read backwards is topologically
/// ordered.
fn ereach(k: usize, cols: &Columns, parent: &[u32], flag: &mut [u32], stack: &mut Vec<u32>) {
    stack.clear();
    flag[k] = k as u32;
    for &(i0, _) in &cols[k] {
        let mut path = Vec::new();
        let mut i = i0;
        while flag[i as usize] != k as u32 {
            path.push(i);
            flag[i as usize] = k as u32;
            i = parent[i as usize];
        }
        while let Some(p) = path.pop() {
            stack.push(p);
        }
    }
}

/// The start of each column of L in its arrays (column k's entries are lp[k] .. lp[k + 1], the
/// diagonal first), from the row patterns.
fn column_starts(cols: &Columns, parent: &[u32]) -> Vec<u32> {
    let n = cols.len();
    let mut flag = vec![NONE; n];
    let mut counts = vec![1u32; n]; // diagonal
    let mut stack = Vec::new();
    for k in 0..n {
        ereach(k, cols, parent, &mut flag, &mut stack);
        for &i in &stack {
            counts[i as usize] += 1;
        }
    }
    let mut lp = vec![0u32; n + 1];
    for k in 0..n {
        lp[k + 1] = lp[k] + counts[k];
    }
    lp
}

/// The numeric factor, row by row (up-looking): L's row indices and values in the columns `lp` gives;
/// an error at the first pivot that is not positive.
fn up_looking_factor(cols: &Columns, diag: &[f64], parent: &[u32], lp: &[u32]) -> Result<(Vec<u32>, Vec<f64>)> {
    let n = cols.len();
    let nnz = lp[n] as usize;
    let mut li = vec![0u32; nnz];
    let mut lx = vec![0.0f64; nnz];
    let mut next: Vec<u32> = lp[..n].to_vec();
    let mut x = vec![0.0f64; n];
    let mut flag = vec![NONE; n];
    let mut stack = Vec::new();
    for k in 0..n {
        ereach(k, cols, parent, &mut flag, &mut stack);
        for &(i, v) in &cols[k] {
            x[i as usize] = v;
        }
        let mut d = diag[k];
        // the stack holds, for every entry, the path from it toward the root; reading it back to
        // front gives a topological order (every node after the nodes below it in the tree)
        for t in (0..stack.len()).rev() {
            let i = stack[t] as usize;
            let lki = x[i] / lx[lp[i] as usize];
            x[i] = 0.0;
            for p in (lp[i] + 1) as usize..next[i] as usize {
                x[li[p] as usize] -= lx[p] * lki;
            }
            d -= lki * lki;
            let p = next[i] as usize;
            next[i] += 1;
            li[p] = k as u32;
            lx[p] = lki;
        }
        if d <= 0.0 || !d.is_finite() {
            return Err(CoreError::arg("matrix", format!("not positive definite at pivot {k}")));
        }
        let p = next[k] as usize;
        next[k] += 1;
        li[p] = k as u32;
        lx[p] = d.sqrt();
    }
    if li.iter().any(|&r| r as usize >= n) {
        return Err(CoreError::arg("matrix", "factor row index out of range"));
    }
    Ok((li, lx))
}

impl SparseCholesky {
    /// Factorises `a` (n × n) using `pos` (one point per row) for the ordering.
    pub fn new(a: &SymmetricTriplets, pos: &[DVec3]) -> Result<Self> {
        let n = a.diag.len();
        if pos.len() != n {
            return Err(CoreError::arg("pos", "one position per matrix row is needed"));
        }
        let perm = fill_reducing_order(&a.graph(), pos);
        let (cols, diag) = permuted_upper(a, &perm);
        let parent = elimination_tree(&cols);
        let lp = column_starts(&cols, &parent);
        let (li, lx) = up_looking_factor(&cols, &diag, &parent, &lp)?;
        Ok(SparseCholesky { n, perm, lp, li, lx })
    }

    /// Number of non-zeros in L (a measure of the solve's cost).
    pub fn nnz(&self) -> usize {
        self.lx.len()
    }

    /// Order of the matrix.
    pub fn order(&self) -> usize {
        self.n
    }

    /// Solves A x = b in place for three right-hand sides (the x, y, z components of `b`); `work` is
    /// scratch of [`Self::order`] entries (the caller's, so that the factor itself is never written
    /// and many workspaces share one).
    pub fn solve3(&self, b: &mut [DVec3], work: &mut [DVec3]) {
        let n = self.n;
        let w = &mut work[..n];
        for k in 0..n {
            w[k] = b[self.perm[k] as usize];
        }
        let (lp, li, lx) = (&self.lp, &self.li, &self.lx);
        for j in 0..n {
            let s = lp[j] as usize;
            let e = lp[j + 1] as usize;
            let xj = w[j] / lx[s];
            w[j] = xj;
            for (&r, &l) in li[s + 1..e].iter().zip(&lx[s + 1..e]) {
                // SAFETY: every row index in `li` is < n = w.len(); checked once in `new`.
                unsafe { *w.get_unchecked_mut(r as usize) -= xj * l };
            }
        }
        for j in (0..n).rev() {
            let s = lp[j] as usize;
            let e = lp[j + 1] as usize;
            let mut acc = w[j];
            for (&r, &l) in li[s + 1..e].iter().zip(&lx[s + 1..e]) {
                // SAFETY: as above.
                acc -= unsafe { *w.get_unchecked(r as usize) } * l;
            }
            w[j] = acc / lx[s];
        }
        for k in 0..n {
            b[self.perm[k] as usize] = w[k];
        }
    }
}

/// Solves S z = b in place for a symmetric positive definite `k`×`k` S (its lower triangle, row-major,
/// overwritten by its Cholesky factor); false (b untouched in part) if S is not positive definite.
/// Hand-written: a few dozen unknowns (the implicit muscle terms per substep, Gauss-Newton's step),
/// no allocation, no dependency for it. The one dense solver of the crate.
pub fn dense_cholesky_solve(s: &mut [f64], k: usize, b: &mut [f64]) -> bool {
    for j in 0..k {
        let mut d = s[j * k + j];
        for p in 0..j {
            d -= s[j * k + p] * s[j * k + p];
        }
        if !(d > 0.0) {
            return false;
        }
        let d = d.sqrt();
        s[j * k + j] = d;
        for i in j + 1..k {
            let mut v = s[i * k + j];
            for p in 0..j {
                v -= s[i * k + p] * s[j * k + p];
            }
            s[i * k + j] = v / d;
        }
    }
    for i in 0..k {
        let mut v = b[i];
        for p in 0..i {
            v -= b[p] * s[i * k + p];
        }
        b[i] = v / s[i * k + i];
    }
    for i in (0..k).rev() {
        let mut v = b[i];
        for p in i + 1..k {
            v -= b[p] * s[p * k + i];
        }
        b[i] = v / s[i * k + i];
    }
    true
}

/// The eigen-decomposition of a symmetric `n`×`n` matrix `a` (row-major, destroyed): eigenvalues in
/// decreasing order and the matching unit eigenvectors as the columns of an `n`×`n` row-major matrix.
/// Cyclic Jacobi rotations: hand-written like [`dense_cholesky_solve`] because it is needed once per
/// evaluation on a matrix of a hundred or so rows (the principal components of the markers), and the
/// same operations in the same order on every target keep the figures bit-identical natively and in wasm.
pub fn symmetric_eigen(a: &mut [f64], n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut v = vec![0.0; n * n];
    for i in 0..n {
        v[i * n + i] = 1.0;
    }
    let total: f64 = a.iter().map(|x| x * x).sum();
    for _sweep in 0..60 {
        let off: f64 = (0..n)
            .flat_map(|i| (0..n).filter(move |&j| j != i).map(move |j| (i, j)))
            .map(|(i, j)| a[i * n + j] * a[i * n + j])
            .sum();
        if !(off > 1e-30 * total) {
            break;
        }
        for p in 0..n {
            for q in p + 1..n {
                let apq = a[p * n + q];
                if apq == 0.0 {
                    continue;
                }
                let theta = (a[q * n + q] - a[p * n + p]) / (2.0 * apq);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..n {
                    let (akp, akq) = (a[k * n + p], a[k * n + q]);
                    a[k * n + p] = c * akp - s * akq;
                    a[k * n + q] = s * akp + c * akq;
                }
                for k in 0..n {
                    let (apk, aqk) = (a[p * n + k], a[q * n + k]);
                    a[p * n + k] = c * apk - s * aqk;
                    a[q * n + k] = s * apk + c * aqk;
                }
                for k in 0..n {
                    let (vkp, vkq) = (v[k * n + p], v[k * n + q]);
                    v[k * n + p] = c * vkp - s * vkq;
                    v[k * n + q] = s * vkp + c * vkq;
                }
            }
        }
    }
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&i, &j| a[j * n + j].total_cmp(&a[i * n + i]).then(i.cmp(&j)));
    let values = order.iter().map(|&i| a[i * n + i]).collect();
    let mut vectors = vec![0.0; n * n];
    for (col, &i) in order.iter().enumerate() {
        for k in 0..n {
            vectors[k * n + col] = v[k * n + i];
        }
    }
    (values, vectors)
}

#[cfg(test)]
mod tests {
    #[test]
    fn symmetric_eigen_reconstructs_the_matrix() {
        let n = 7;
        let b: Vec<f64> = (0..n * n).map(|i| ((i * 37 % 11) as f64 - 5.0) * 0.3).collect();
        // a = bᵀ b: symmetric, positive semi-definite
        let a: Vec<f64> = (0..n * n).map(|ij| (0..n).map(|k| b[k * n + ij / n] * b[k * n + ij % n]).sum()).collect();
        let (vals, vecs) = symmetric_eigen(&mut a.clone(), n);
        assert!(vals.windows(2).all(|w| w[0] >= w[1]), "{vals:?}");
        for i in 0..n {
            for j in 0..n {
                let r: f64 = (0..n).map(|k| vecs[i * n + k] * vals[k] * vecs[j * n + k]).sum();
                assert!((r - a[i * n + j]).abs() < 1e-9, "({i},{j}): {r} vs {}", a[i * n + j]);
            }
        }
    }

    use super::*;

    /// A 2-D grid Laplacian plus a diagonal shift, solved and checked by multiplying back.
    #[test]
    fn solves_grid_laplacian() {
        let m = 23;
        let n = m * m;
        let mut a = SymmetricTriplets { diag: vec![0.5; n], off: vec![] };
        let mut pos = vec![DVec3::ZERO; n];
        for y in 0..m {
            for x in 0..m {
                let i = y * m + x;
                pos[i] = DVec3::new(x as f64, y as f64, 0.0);
                for (dx, dy) in [(1, 0), (0, 1), (1, 1)] {
                    let (x2, y2) = (x + dx, y + dy);
                    if x2 < m && y2 < m {
                        let j = y2 * m + x2;
                        let w = 1.0 + ((i * 7 + j) % 5) as f64;
                        a.off.push((i as u32, j as u32, -w));
                        a.diag[i] += w;
                        a.diag[j] += w;
                    }
                }
            }
        }
        let ch = SparseCholesky::new(&a, &pos).unwrap();
        let xs: Vec<DVec3> = (0..n).map(|i| DVec3::new((i as f64).sin(), (i as f64 * 0.3).cos(), 1.0)).collect();
        // b = A x
        let mut b: Vec<DVec3> = (0..n).map(|i| xs[i] * a.diag[i]).collect();
        for &(i, j, v) in &a.off {
            b[i as usize] += xs[j as usize] * v;
            b[j as usize] += xs[i as usize] * v;
        }
        ch.solve3(&mut b, &mut vec![DVec3::ZERO; ch.order()]);
        for i in 0..n {
            assert!((b[i] - xs[i]).length() < 1e-10, "row {i}: {:?} vs {:?}", b[i], xs[i]);
        }
        // nested dissection keeps the fill well below the dense n²/2
        assert!(ch.nnz() < n * 40, "nnz {}", ch.nnz());
    }

    #[test]
    fn rejects_indefinite() {
        let a = SymmetricTriplets { diag: vec![1.0, 1.0], off: vec![(0, 1, 2.0)] };
        assert!(SparseCholesky::new(&a, &[DVec3::ZERO, DVec3::X]).is_err());
    }
}

#[cfg(test)]
mod irregular_tests {
    use super::*;

    /// An irregular graph (random points joined to their nearest neighbours), the shape of a face mesh.
    #[test]
    fn solves_irregular_graph() {
        let n = 700;
        let mut seed = 12345u64;
        let mut rnd = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let pos: Vec<DVec3> = (0..n).map(|_| DVec3::new(rnd(), rnd(), rnd() * 0.1)).collect();
        let mut a = SymmetricTriplets { diag: vec![0.1; n], off: vec![] };
        let mut seen = std::collections::BTreeSet::new();
        for i in 0..n {
            let mut d: Vec<(f64, usize)> = (0..n).filter(|&j| j != i).map(|j| (pos[i].distance(pos[j]), j)).collect();
            d.sort_by(|x, y| x.0.total_cmp(&y.0));
            for &(_, j) in d.iter().take(7) {
                let key = (i.min(j), i.max(j));
                if seen.insert(key) {
                    let w = 0.5 + rnd();
                    a.off.push((key.0 as u32, key.1 as u32, -w));
                    a.diag[i] += w;
                    a.diag[j] += w;
                }
            }
        }
        let ch = SparseCholesky::new(&a, &pos).unwrap();
        let xs: Vec<DVec3> = (0..n).map(|_| DVec3::new(rnd(), rnd(), rnd())).collect();
        let mut b: Vec<DVec3> = (0..n).map(|i| xs[i] * a.diag[i]).collect();
        for &(i, j, v) in &a.off {
            b[i as usize] += xs[j as usize] * v;
            b[j as usize] += xs[i as usize] * v;
        }
        ch.solve3(&mut b, &mut vec![DVec3::ZERO; ch.order()]);
        let err = (0..n).map(|i| (b[i] - xs[i]).length()).fold(0.0, f64::max);
        assert!(err < 1e-8, "max error {err}");
    }
}
