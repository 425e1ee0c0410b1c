//! The multigrid's setup: the fine level's strong graph, the greedy aggregates and the
//! smoothed prolongation (from the graph, or on the fine level from the matrix).

use super::*;

/// The strong part of `op`'s graph: particles `a` and `b` joined by a spring of rest length
/// `l <= STRONG * max(s_a, s_b)`, where `s_p` is the shortest positive rest length among `p`'s
/// springs (infinite without one, so zero-length springs and particles with only those keep
/// all their springs); every particle keeps its shortest spring. `rest` is indexed by spring.
pub(crate) fn strong_graph(op: &SpringOperator, rest: &[f64]) -> Graph {
    let n = op.size();
    let shortest: Vec<f64> = (0..n)
        .map(|a| {
            op.neighbours(a)
                .iter()
                .map(|&(s, _)| rest[s as usize])
                .filter(|&l| l > 0.0)
                .fold(f64::INFINITY, f64::min)
        })
        .collect();
    (0..n)
        .map(|a| {
            let mut g: Vec<u32> = op
                .neighbours(a)
                .iter()
                .filter(|&&(s, b)| rest[s as usize] <= STRONG * shortest[a].max(shortest[b as usize]))
                .map(|&(_, b)| b)
                .collect();
            g.sort_unstable();
            g.dedup();
            g
        })
        .collect()
}

/// Greedy aggregation of `graph` (in index order): each node's aggregate, and their number.
pub(super) fn aggregate(graph: &Graph) -> (Vec<u32>, usize) {
    let n = graph.len();
    let none = u32::MAX;
    let mut agg = vec![none; n];
    let mut count = 0u32;
    // 1. a node whose neighbours are all unaggregated starts an aggregate with them
    for i in 0..n {
        if agg[i] == none && graph[i].iter().all(|&j| agg[j as usize] == none) {
            agg[i] = count;
            for &j in &graph[i] {
                agg[j as usize] = count;
            }
            count += 1;
        }
    }
    // 2. a leftover joins the neighbouring aggregate it touches most (the first on ties)
    let first = agg.clone();
    for i in 0..n {
        if first[i] != none {
            continue;
        }
        let mut best = (0usize, none);
        for &j in &graph[i] {
            let a = first[j as usize];
            if a == none {
                continue;
            }
            let touches = graph[i].iter().filter(|&&k| first[k as usize] == a).count();
            if touches > best.0 {
                best = (touches, a);
            }
        }
        agg[i] = best.1;
    }
    // 3. what is still left (no aggregated neighbour) starts aggregates of its own
    for i in 0..n {
        if agg[i] == none {
            agg[i] = count;
            for &j in &graph[i] {
                if agg[j as usize] == none {
                    agg[j as usize] = count;
                }
            }
            count += 1;
        }
    }
    (agg, count as usize)
}

/// `P = (I - 2/3 D^-1 L) P0` of the graph Laplacian `L` (unit weights), `P0` the aggregates'
/// indicator: row `i` weighs its own aggregate 1/3 and each neighbour's aggregate 2/3 over
/// its degree (rows sum to one: constants are kept).
pub(super) fn smoothed_prolongation(graph: &Graph, agg: &[u32], count: usize) -> Prolong {
    let mut p = Prolong { row_start: vec![0], ..Default::default() };
    let mut entries: Vec<(u32, f64)> = Vec::new();
    for (i, nb) in graph.iter().enumerate() {
        entries.clear();
        if nb.is_empty() {
            entries.push((agg[i], 1.0));
        } else {
            entries.push((agg[i], 1.0 / 3.0));
            let w = 2.0 / 3.0 / nb.len() as f64;
            for &j in nb {
                entries.push((agg[j as usize], w));
            }
        }
        entries.sort_by_key(|e| e.0);
        let start = p.row.len();
        for &(c, w) in &entries {
            match p.row[start..].last_mut() {
                Some(last) if last.0 == c => last.1 += Matrix3::from_diagonal_element(w),
                _ => p.row.push((c, Matrix3::from_diagonal_element(w))),
            }
        }
        p.row_start.push(p.row.len() as u32);
    }
    let mut cols: Vec<Vec<(u32, u32)>> = vec![Vec::new(); count];
    for i in 0..graph.len() {
        for k in p.row_start[i]..p.row_start[i + 1] {
            cols[p.row[k as usize].0 as usize].push((i as u32, k));
        }
    }
    p.col_start.push(0);
    for c in cols {
        p.col.extend_from_slice(&c);
        p.col_start.push(p.col.len() as u32);
    }
    debug_assert_eq!(p.coarse_size(), count);
    p
}

/// A level's prolongation blocks `P = (I - omega D_f^-1 A_f) P0` ([`Smoothing`]): row `i` of
/// `A_f P0` sums, per aggregate, `A_f`'s blocks of row `i` whose columns are in it.
pub(super) fn smooth_from_matrix(op: &dyn BlockOp, sm: &Smoothing, omega: f64, p: &mut Prolong) {
    let mut rows: Vec<&mut [(u32, Matrix3<f64>)]> = Vec::with_capacity(p.row_start.len() - 1);
    let mut rest: &mut [(u32, Matrix3<f64>)] = &mut p.row;
    for i in 0..p.row_start.len() - 1 {
        let (head, tail) = rest.split_at_mut((p.row_start[i + 1] - p.row_start[i]) as usize);
        rows.push(head);
        rest = tail;
    }
    rows.into_par_iter().enumerate().with_min_len(ROWS).for_each(|(i, row)| {
        let kept = if sm.kept.is_empty() {
            &[][..]
        } else {
            &sm.kept[sm.kept_start[i] as usize..sm.kept_start[i + 1] as usize]
        };
        for e in row.iter_mut() {
            e.1 = Matrix3::zeros();
        }
        let slot =
            |row: &[(u32, Matrix3<f64>)], c: u32| row.binary_search_by_key(&c, |e| e.0).expect("P pattern");
        let own = slot(row, sm.agg[i]);
        let mut diag = Matrix3::zeros();
        let mut k = 0;
        op.row_blocks(i, &mut |j, block| {
            if j == i {
                diag += block;
                return;
            }
            if kept.is_empty() || kept[k] {
                row[slot(row, sm.agg[j])].1 += block;
            } else {
                diag += block;
            }
            k += 1;
        });
        row[own].1 += diag;
        let inv = block_inverse(&diag) * omega;
        for e in row.iter_mut() {
            e.1 = -(inv * e.1);
        }
        row[own].1 += Matrix3::identity();
    });
}
