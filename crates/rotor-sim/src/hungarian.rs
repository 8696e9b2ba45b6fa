//! Optimal assignment (the Hungarian algorithm, O(n³), with potentials).

/// Minimum-cost assignment for a square `n × n` cost matrix (row-major).
///
/// Returns `col[i]`, the column assigned to row `i`; every column is used
/// once and `Σ cost[i][col[i]]` is minimal. Non-finite costs are treated as
/// a very large finite cost. Ties are broken deterministically.
pub fn hungarian(cost: &[f64], n: usize) -> Vec<usize> {
    assert_eq!(cost.len(), n * n, "hungarian: cost must be n × n");
    if n == 0 {
        return Vec::new();
    }
    let finite_max = cost
        .iter()
        .filter(|c| c.is_finite())
        .fold(0.0f64, |m, c| m.max(c.abs()));
    let big = (finite_max + 1.0) * (n as f64 + 1.0) * 1e3;
    let c = |i: usize, j: usize| {
        let x = cost[i * n + j];
        if x.is_finite() { x } else { big }
    };
    // 1-based arrays as in the classic formulation; row/column 0 is a sentinel.
    let mut u = vec![0.0f64; n + 1];
    let mut v = vec![0.0f64; n + 1];
    let mut p = vec![0usize; n + 1]; // p[j] = row matched to column j
    let mut way = vec![0usize; n + 1];
    let mut minv = vec![f64::INFINITY; n + 1];
    let mut used = vec![false; n + 1];
    for i in 1..=n {
        p[0] = i;
        let mut j0 = 0;
        minv.iter_mut().for_each(|x| *x = f64::INFINITY);
        used.iter_mut().for_each(|x| *x = false);
        loop {
            used[j0] = true;
            let i0 = p[j0];
            let mut delta = f64::INFINITY;
            let mut j1 = 0;
            for j in 1..=n {
                if !used[j] {
                    let cur = c(i0 - 1, j - 1) - u[i0] - v[j];
                    if cur < minv[j] {
                        minv[j] = cur;
                        way[j] = j0;
                    }
                    if minv[j] < delta {
                        delta = minv[j];
                        j1 = j;
                    }
                }
            }
            for j in 0..=n {
                if used[j] {
                    u[p[j]] += delta;
                    v[j] -= delta;
                } else {
                    minv[j] -= delta;
                }
            }
            j0 = j1;
            if p[j0] == 0 {
                break;
            }
        }
        loop {
            let j1 = way[j0];
            p[j0] = p[j1];
            j0 = j1;
            if j0 == 0 {
                break;
            }
        }
    }
    let mut col = vec![0usize; n];
    for j in 1..=n {
        col[p[j] - 1] = j - 1;
    }
    col
}

#[cfg(test)]
mod tests {
    use super::hungarian;

    fn total(cost: &[f64], n: usize, col: &[usize]) -> f64 {
        (0..n).map(|i| cost[i * n + col[i]]).sum()
    }

    fn brute(cost: &[f64], n: usize) -> f64 {
        fn rec(cost: &[f64], n: usize, i: usize, used: &mut Vec<bool>, acc: f64, best: &mut f64) {
            if i == n {
                *best = best.min(acc);
                return;
            }
            for j in 0..n {
                if !used[j] {
                    used[j] = true;
                    rec(cost, n, i + 1, used, acc + cost[i * n + j], best);
                    used[j] = false;
                }
            }
        }
        let mut best = f64::INFINITY;
        rec(cost, n, 0, &mut vec![false; n], 0.0, &mut best);
        best
    }

    fn is_permutation(col: &[usize]) -> bool {
        let mut seen = vec![false; col.len()];
        col.iter()
            .all(|&j| j < col.len() && !std::mem::replace(&mut seen[j], true))
    }

    #[test]
    fn known_3x3() {
        // Classic example: optimum 4 + 2 + ... → rows to (1, 0, 2): 1 + 2 + 2 = 5.
        let cost = [4.0, 1.0, 3.0, 2.0, 0.0, 5.0, 3.0, 2.0, 2.0];
        let col = hungarian(&cost, 3);
        assert_eq!(col, vec![1, 0, 2]);
        assert_eq!(total(&cost, 3, &col), 5.0);
    }

    #[test]
    fn identity_and_anti_identity() {
        let n = 6;
        let mut cost = vec![1.0; n * n];
        for i in 0..n {
            cost[i * n + i] = 0.0;
        }
        assert_eq!(hungarian(&cost, n), (0..n).collect::<Vec<_>>());
        let mut cost = vec![1.0; n * n];
        for i in 0..n {
            cost[i * n + (n - 1 - i)] = 0.0;
        }
        assert_eq!(hungarian(&cost, n), (0..n).rev().collect::<Vec<_>>());
    }

    #[test]
    fn empty_and_single() {
        assert!(hungarian(&[], 0).is_empty());
        assert_eq!(hungarian(&[3.5], 1), vec![0]);
    }

    #[test]
    fn non_finite_costs_avoided() {
        let cost = [f64::NAN, 1.0, 1.0, f64::INFINITY];
        assert_eq!(hungarian(&cost, 2), vec![1, 0]);
    }

    #[test]
    fn matches_brute_force_on_random_matrices() {
        // Deterministic LCG so the test needs no RNG crate.
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        for n in 1..=7 {
            for _ in 0..30 {
                let cost: Vec<f64> = (0..n * n).map(|_| (next() * 10.0).floor() - 3.0).collect();
                let col = hungarian(&cost, n);
                assert!(is_permutation(&col));
                assert_eq!(
                    total(&cost, n, &col),
                    brute(&cost, n),
                    "n = {n}, cost = {cost:?}"
                );
            }
        }
    }
}
