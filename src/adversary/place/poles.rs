//! The requested poles grouped into conjugate pairs and repeats, and the achieved poles matched
//! to the requested ones (the evidence [`super::Placement::max_pole_error`]).

use super::PlaceError;

/// A distinct requested pole (for a complex pair: the one with `im > 0`) and its multiplicity.
#[derive(Debug, Clone)]
pub(super) struct Group {
    pub(super) re: f64,
    pub(super) im: f64,
    pub(super) multiplicity: usize,
}

fn close(a: (f64, f64), b: (f64, f64), tol: f64) -> bool {
    let scale = 1f64.max(a.0.hypot(a.1)).max(b.0.hypot(b.1));
    (a.0 - b.0).hypot(a.1 - b.1) <= tol * scale
}

/// Pair complex poles with their conjugates and group repeated poles.
pub(super) fn group_poles(poles: &[(f64, f64)], tol: f64) -> Result<Vec<Group>, PlaceError> {
    let mut reals = Vec::new();
    let mut upper: Vec<(f64, f64)> = Vec::new();
    let mut lower: Vec<(f64, f64)> = Vec::new();
    for &p in poles {
        if p.1 == 0.0 {
            reals.push(p.0);
        } else if p.1 > 0.0 {
            upper.push(p);
        } else {
            lower.push(p);
        }
    }
    // Pair each upper pole with the closest unused conjugate of a lower one.
    let mut used = vec![false; lower.len()];
    let mut pairs = Vec::new();
    for &u in &upper {
        let best = lower
            .iter()
            .enumerate()
            .filter(|(j, _)| !used[*j])
            .map(|(j, l)| (j, (u.0 - l.0).hypot(u.1 + l.1)))
            .min_by(|x, y| x.1.total_cmp(&y.1));
        match best {
            Some((j, _)) if close(u, (lower[j].0, -lower[j].1), tol) => {
                used[j] = true;
                pairs.push((0.5 * (u.0 + lower[j].0), 0.5 * (u.1 - lower[j].1)));
            }
            _ => {
                return Err(PlaceError::UnpairedComplexPole { re: u.0, im: u.1 });
            }
        }
    }
    if let Some(j) = used.iter().position(|&x| !x) {
        return Err(PlaceError::UnpairedComplexPole {
            re: lower[j].0,
            im: lower[j].1,
        });
    }
    let mut groups = Vec::new();
    reals.sort_by(f64::total_cmp);
    cluster(reals.iter().map(|&r| (r, 0.0)).collect(), tol, &mut groups);
    pairs.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.total_cmp(&y.1)));
    cluster(pairs, tol, &mut groups);
    Ok(groups)
}

/// Greedy clustering of (sorted) values that lie within `tol` of the cluster's first member.
fn cluster(values: Vec<(f64, f64)>, tol: f64, out: &mut Vec<Group>) {
    let mut taken = vec![false; values.len()];
    for i in 0..values.len() {
        if taken[i] {
            continue;
        }
        let mut members = vec![values[i]];
        taken[i] = true;
        for j in i + 1..values.len() {
            if !taken[j] && close(values[i], values[j], tol) {
                taken[j] = true;
                members.push(values[j]);
            }
        }
        let k = members.len() as f64;
        let re = members.iter().map(|m| m.0).sum::<f64>() / k;
        let im = members.iter().map(|m| m.1).sum::<f64>() / k;
        out.push(Group {
            re,
            im,
            multiplicity: members.len(),
        });
    }
}

/// Relative distance used to match poles: `|p - q| / |p|`, absolute when `p = 0`.
fn rel_dist(p: (f64, f64), q: (f64, f64)) -> f64 {
    let d = (p.0 - q.0).hypot(p.1 - q.1);
    let s = p.0.hypot(p.1);
    if s > 0.0 { d / s } else { d }
}

/// Smallest achievable largest relative error over one-to-one matchings of `requested` to
/// `achieved` (bottleneck assignment: binary search on the threshold + bipartite matching).
pub(crate) fn match_poles(requested: &[(f64, f64)], achieved: &[(f64, f64)]) -> f64 {
    let n = requested.len();
    if n == 0 || achieved.len() != n {
        return if n == achieved.len() {
            0.0
        } else {
            f64::INFINITY
        };
    }
    let d: Vec<Vec<f64>> = requested
        .iter()
        .map(|&p| achieved.iter().map(|&q| rel_dist(p, q)).collect())
        .collect();
    let mut values: Vec<f64> = d.iter().flatten().cloned().collect();
    values.sort_by(f64::total_cmp);
    values.dedup();
    let (mut lo, mut hi) = (0usize, values.len() - 1);
    while lo < hi {
        let mid = (lo + hi) / 2;
        if perfect_matching(&d, values[mid]) {
            hi = mid;
        } else {
            lo = mid + 1;
        }
    }
    values[lo]
}

/// Kuhn's augmenting-path test for a perfect matching using edges with `d <= thr`.
fn perfect_matching(d: &[Vec<f64>], thr: f64) -> bool {
    let n = d.len();
    let mut owner: Vec<Option<usize>> = vec![None; n];
    fn augment(
        i: usize,
        d: &[Vec<f64>],
        thr: f64,
        seen: &mut [bool],
        owner: &mut [Option<usize>],
    ) -> bool {
        for j in 0..d.len() {
            if d[i][j] <= thr && !seen[j] {
                seen[j] = true;
                if owner[j].is_none_or(|o| augment(o, d, thr, seen, owner)) {
                    owner[j] = Some(i);
                    return true;
                }
            }
        }
        false
    }
    (0..n).all(|i| {
        let mut seen = vec![false; n];
        augment(i, d, thr, &mut seen, &mut owner)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matching_handles_permutations() {
        let req = [(-1.0, 0.0), (-2.0, 1.0), (-2.0, -1.0)];
        let ach = [(-2.0, -1.0), (-1.0, 1e-9), (-2.0, 1.0)];
        assert!(match_poles(&req, &ach) < 2e-9);
    }

    #[test]
    fn grouping_pairs_and_repeats() {
        let g = group_poles(
            &[(-1.0, 0.0), (-2.0, 1.0), (-1.0, 0.0), (-2.0, -1.0)],
            1e-10,
        )
        .expect("valid poles");
        assert_eq!(g.len(), 2);
        assert_eq!(g[0].multiplicity, 2);
        assert_eq!((g[1].re, g[1].im, g[1].multiplicity), (-2.0, 1.0, 1));
        assert!(matches!(
            group_poles(&[(-1.0, 1.0), (-1.0, 0.0)], 1e-10),
            Err(PlaceError::UnpairedComplexPole { .. })
        ));
    }
}
