//! The fill-reducing orderings of the sparse Cholesky factor ([`super::linalg::SparseCholesky`]): a
//! geometric nested dissection on the rows' positions and a minimum degree on the explicit elimination
//! graph, whichever fills the factor less (counted by a symbolic elimination). Done once per model.

use glam::DVec3;

/// No node (an elimination tree's root, an unset flag).
pub(super) const NONE: u32 = u32::MAX;

/// One step of Liu's elimination-tree algorithm with path compression: row k has an entry in column i
/// (i < k), so every root on i's path becomes a child of k.
pub(super) fn etree_link(parent: &mut [u32], anc: &mut [u32], i: u32, k: u32) {
    let mut t = i;
    while t != NONE && t < k {
        let next = anc[t as usize];
        anc[t as usize] = k;
        if next == NONE {
            parent[t as usize] = k;
        }
        t = next;
    }
}

/// Geometric nested dissection: orders `ids` so that each half comes before the separator between them.
fn nested_dissection(
    ids: &mut Vec<u32>,
    pos: &[DVec3],
    adj: &[Vec<u32>],
    out: &mut Vec<u32>,
    mark: &mut [u32],
    stamp: &mut u32,
) {
    if ids.len() <= 16 {
        out.extend_from_slice(ids);
        return;
    }
    // Try splits at several quantiles along each axis; keep the one with the smallest separator, with
    // a penalty for imbalance (on a mesh denser in one region the median cut is rarely the shortest).
    let mut best: Option<(f64, Vec<u32>, Vec<u32>, Vec<u32>)> = None;
    for axis in 0..3 {
        let mut sorted = ids.clone();
        sorted.sort_by(|&a, &b| pos[a as usize][axis].total_cmp(&pos[b as usize][axis]).then(a.cmp(&b)));
        for frac in [0.35, 0.4, 0.45, 0.5, 0.55, 0.6, 0.65] {
            let cut = ((sorted.len() as f64 * frac) as usize).clamp(1, sorted.len() - 1);
            *stamp += 1;
            let left_stamp = *stamp;
            for &i in &sorted[..cut] {
                mark[i as usize] = left_stamp;
            }
            let mut right = Vec::new();
            let mut sep = Vec::new();
            for &i in &sorted[cut..] {
                if adj[i as usize].iter().any(|&j| mark[j as usize] == left_stamp) {
                    sep.push(i);
                } else {
                    right.push(i);
                }
            }
            let big = cut.max(right.len()) as f64 / ids.len() as f64;
            let score = sep.len() as f64 * (1.0 + 2.0 * (big - 0.5));
            if best.as_ref().is_none_or(|b| score < b.0) {
                best = Some((score, sorted[..cut].to_vec(), right, sep));
            }
        }
    }
    let Some((_, mut left, mut right, sep)) = best else { return };
    if sep.len() * 2 > ids.len() {
        // no useful separator (dense block): stop dissecting
        out.extend_from_slice(ids);
        return;
    }
    nested_dissection(&mut left, pos, adj, out, mark, stamp);
    nested_dissection(&mut right, pos, adj, out, mark, stamp);
    out.extend_from_slice(&sep);
}

/// Minimum-degree ordering on the explicit elimination graph (lowest id on ties, so deterministic):
/// each step eliminates a node of least degree and joins its neighbours into a clique. Quadratic in the
/// worst case, fine for the few thousand nodes of a face and done once per model. The neighbour sets are
/// sorted vectors merged in place of ordered sets: the same sets, so the same order, at a fifth of the
/// time (a tree insert per clique edge was 42 % of building the face). The node to eliminate is found by
/// a scan of the degrees, not a tree of (degree, id) kept up to date at every merge: the same node, the
/// ordering of the face 6.9 → 5.0 ms natively (the largest step of its build; the merges are the rest).
fn minimum_degree(adj: &[Vec<u32>]) -> Vec<u32> {
    let n = adj.len();
    let mut g: Vec<Vec<u32>> = adj
        .iter()
        .map(|v| {
            let mut s = v.clone();
            s.sort_unstable();
            s.dedup();
            s
        })
        .collect();
    // the degree of each node still in the graph; usize::MAX once it is eliminated
    let mut degree: Vec<usize> = g.iter().map(Vec::len).collect();
    let mut order = Vec::with_capacity(n);
    let mut merged = Vec::new();
    while let Some(v) = least_degree(&degree) {
        degree[v] = usize::MAX;
        order.push(v as u32);
        let nb: Vec<u32> =
            std::mem::take(&mut g[v]).into_iter().filter(|&u| degree[u as usize] != usize::MAX).collect();
        for &u in &nb {
            let gu = &mut g[u as usize];
            merge_clique(gu, &nb, u, v as u32, &mut merged);
            std::mem::swap(gu, &mut merged);
            degree[u as usize] = gu.len();
        }
    }
    order
}

/// The node of least degree, the lowest id among equals (what a tree of (degree, id) pops first);
/// None when every node has been eliminated.
fn least_degree(degree: &[usize]) -> Option<usize> {
    let mut best: Option<(usize, usize)> = None;
    for (i, &d) in degree.iter().enumerate() {
        if d != usize::MAX && best.is_none_or(|(bd, _)| d < bd) {
            best = Some((d, i));
        }
    }
    best.map(|(_, i)| i)
}

/// `out` ← (`gu` ∪ `nb`) ∖ {`u`, `v`}, both sorted, merged.
fn merge_clique(gu: &[u32], nb: &[u32], u: u32, v: u32, out: &mut Vec<u32>) {
    out.clear();
    let (mut i, mut j) = (0, 0);
    while i < gu.len() || j < nb.len() {
        let next = match (gu.get(i), nb.get(j)) {
            (Some(&a), Some(&b)) if a == b => {
                i += 1;
                j += 1;
                a
            }
            (Some(&a), Some(&b)) if a < b => {
                i += 1;
                a
            }
            (Some(_), Some(&b)) | (None, Some(&b)) => {
                j += 1;
                b
            }
            (Some(&a), None) => {
                i += 1;
                a
            }
            (None, None) => unreachable!(),
        };
        if next != u && next != v {
            out.push(next);
        }
    }
}

/// Non-zeros of the Cholesky factor for an ordering (symbolic elimination via the elimination tree's
/// row counts; cheap enough to compare orderings).
fn factor_nnz(adj: &[Vec<u32>], perm: &[u32]) -> usize {
    let n = adj.len();
    let mut inv = vec![0u32; n];
    for (new, &old) in perm.iter().enumerate() {
        inv[old as usize] = new as u32;
    }
    let mut parent = vec![NONE; n];
    let mut anc = vec![NONE; n];
    let mut flag = vec![NONE; n];
    let mut nnz = 0usize;
    for k in 0..n {
        let old = perm[k] as usize;
        flag[k] = k as u32;
        nnz += 1;
        for &j in &adj[old] {
            let mut i = inv[j as usize];
            if i as usize >= k {
                continue;
            }
            etree_link(&mut parent, &mut anc, i, k as u32);
            // row pattern of L(k, :): walk up from i until a node already flagged for this row
            while flag[i as usize] != k as u32 {
                flag[i as usize] = k as u32;
                nnz += 1;
                i = parent[i as usize];
            }
        }
    }
    nnz
}

/// The fill-reducing ordering of a symmetric matrix's graph (`adj`: each row's neighbours): nested dissection on the rows' positions or minimum
/// degree, whichever fills the factor less (new → old).
pub(super) fn fill_reducing_order(adj: &[Vec<u32>], pos: &[DVec3]) -> Vec<u32> {
    let n = adj.len();
    let mut ids: Vec<u32> = (0..n as u32).collect();
    let mut nd = Vec::with_capacity(n);
    let mut mark = vec![0u32; n];
    let mut stamp = 0;
    nested_dissection(&mut ids, pos, adj, &mut nd, &mut mark, &mut stamp);
    let md = minimum_degree(adj);
    if factor_nnz(adj, &md) < factor_nnz(adj, &nd) {
        md
    } else {
        nd
    }
}
