//! The collision refinement: every stable scan interval where two
//! eigenvalues may meet is bisected, so that the search does not depend
//! on the scan step for regions wider than its resolution.

use faer::c64;

use super::search::{Sample, Search, sample_at};
use super::{ROUNDING_PER_ROW, StabilityOptions};
use crate::hungarian::hungarian;
use crate::model::Model;
use crate::sweep::PointFailure;

/// At most this many sub-intervals of one scan interval are refined at one
/// level of the collision refinement (see the module docs).
pub const MAX_BRANCHES: usize = 8;

/// The eigenvalue speed bound used by the collision refinement is this many
/// times the largest speed seen between neighbouring scan points.
const SPEED_SAFETY: f64 = 2.0;

/// The eigenvalues of `b` paired with those of `a` by least total squared
/// movement: `b[pairing[i]]` is where `a[i]` went. `None` when the spectra
/// differ in size.
fn pairing(a: &[c64], b: &[c64]) -> Option<Vec<usize>> {
    let n = a.len();
    if b.len() != n {
        return None;
    }
    let cost: Vec<f64> = (0..n * n)
        .map(|k| (a[k / n] - b[k % n]).norm_sqr())
        .collect();
    Some(hungarian(&cost, n))
}

/// Each scan point's eigenvalue speeds (1/s per Hz): for each eigenvalue,
/// the larger of its movements per Hz to the previous and the next point.
fn point_speeds(scan: &[Sample]) -> Vec<Vec<f64>> {
    let mut speeds: Vec<Vec<f64>> = scan
        .iter()
        .map(|s| vec![0.0; s.eigenvalues.len()])
        .collect();
    for k in 0..scan.len().saturating_sub(1) {
        let (a, b) = (&scan[k].eigenvalues, &scan[k + 1].eigenvalues);
        let h = scan[k + 1].spin() - scan[k].spin();
        match pairing(a, b) {
            Some(p) => {
                for (i, &j) in p.iter().enumerate() {
                    let v = (a[i] - b[j]).norm() / h;
                    speeds[k][i] = speeds[k][i].max(v);
                    speeds[k + 1][j] = speeds[k + 1][j].max(v);
                }
            }
            None => {
                speeds[k].fill(f64::INFINITY);
                speeds[k + 1].fill(f64::INFINITY);
            }
        }
    }
    speeds
}

/// Eigenvalue speeds (1/s per Hz) near one scan interval: each eigenvalue
/// of its two ends with the largest speed it has in the intervals next to it.
struct Speeds(Vec<(c64, f64)>);

impl Speeds {
    /// The speed bound for an eigenvalue at `s`: that of the nearest listed
    /// eigenvalue, times the safety factor.
    pub(super) fn at(&self, s: c64) -> f64 {
        let nearest = self
            .0
            .iter()
            .min_by(|x, y| (x.0 - s).norm_sqr().total_cmp(&(y.0 - s).norm_sqr()));
        SPEED_SAFETY * nearest.map_or(f64::INFINITY, |n| n.1)
    }
}

/// Smallest distance between two eigenvalues of one spectrum.
fn closest_pair(s: &[c64]) -> f64 {
    let mut d = f64::INFINITY;
    for i in 0..s.len() {
        for j in i + 1..s.len() {
            d = d.min((s[i] - s[j]).norm());
        }
    }
    d
}

/// How far apart two eigenvalues of `s` may be and still be one multiple
/// eigenvalue split by rounding: `√δ · max|s|`, the split bound of
/// [`rounding_bounds`].
fn coincidence_tol(s: &[c64]) -> f64 {
    let radius = s.iter().fold(0.0f64, |m, z| m.max(z.norm()));
    (s.len() as f64 * ROUNDING_PER_ROW).sqrt() * radius
}

/// Whether two eigenvalues can meet between `a` and `b` and reach the
/// right half-plane there: some pair's distances at the two ends add up to
/// at most the distance `reach` their speeds let them cover together, and
/// the pair is within `reach` of `Re s = 0`. A pair that is one multiple
/// eigenvalue at both ends (apart by no more than rounding splits one,
/// [`coincidence_tol`]: a symmetry's degenerate modes, or a free body's)
/// gives [`Meeting::Coincident`] when no other pair can meet: a scan
/// interval with such a pair at both of its ends is not bisected, since
/// bisection cannot tell it from a meeting.
fn may_meet(a: &Sample, b: &Sample, speeds: &Speeds) -> Meeting {
    let dnu = b.spin() - a.spin();
    let (sa, sb) = (&a.eigenvalues, &b.eigenvalues);
    let fastest = speeds.0.iter().fold(0.0f64, |m, v| m.max(v.1)) * SPEED_SAFETY;
    // Every pair is at least as far apart as the closest one.
    if closest_pair(sa) + closest_pair(sb) > 2.0 * fastest * dnu {
        return Meeting::No;
    }
    let Some(pairing) = pairing(sa, sb) else {
        return Meeting::Maybe;
    };
    let (tol_a, tol_b) = (coincidence_tol(sa), coincidence_tol(sb));
    let n = sa.len();
    let v: Vec<f64> = sa.iter().map(|&s| speeds.at(s)).collect();
    let mut coincident = false;
    for i in 0..n {
        for j in i + 1..n {
            let reach = (v[i] + v[j]) * dnu;
            let (bi, bj) = (sb[pairing[i]], sb[pairing[j]]);
            let near_axis = sa[i].re.max(sa[j].re).max(bi.re).max(bj.re) >= -reach;
            let (da, db) = ((sa[i] - sa[j]).norm(), (bi - bj).norm());
            if !near_axis || da + db > reach {
                continue;
            }
            if da <= tol_a && db <= tol_b {
                coincident = true;
            } else {
                return Meeting::Maybe;
            }
        }
    }
    if coincident {
        Meeting::Coincident
    } else {
        Meeting::No
    }
}

/// What [`may_meet`] found for an interval.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Meeting {
    /// No two eigenvalues can meet there.
    No,
    /// Two can: the interval is bisected.
    Maybe,
    /// Only pairs that are one multiple eigenvalue at both ends could: a
    /// scan interval is left unresolved, not bisected.
    Coincident,
}

/// What the collision refinement of one scan interval found.
struct Refined {
    samples: Vec<Sample>,
    /// Why the interval was left unresolved, if it was.
    unresolved: Option<Unresolved>,
    attempted: usize,
}

/// Why the collision refinement left a scan interval unresolved.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Unresolved {
    /// More than [`MAX_BRANCHES`] sub-intervals stayed close at one level.
    CloseThroughout,
    /// A multiple eigenvalue at both ends ([`Meeting::Coincident`]).
    Multiple,
    /// The refinement's budget of points was spent.
    Budget,
}

/// Bisect the stable scan interval `[a, b]` wherever two eigenvalues may
/// meet (see the module docs), keeping every point evaluated, trying at
/// most `budget` points.
#[allow(clippy::too_many_arguments)]
fn refine_interval(
    model: &dyn Model,
    params: &[f64],
    a: &Sample,
    b: &Sample,
    speeds: &Speeds,
    opts: &StabilityOptions,
    budget: usize,
    failures: &mut Vec<PointFailure>,
) -> Refined {
    let mut out = Refined {
        samples: Vec::new(),
        unresolved: None,
        attempted: 0,
    };
    let mut level: Vec<(Sample, Sample)> = vec![(a.clone(), b.clone())];
    while !level.is_empty() {
        let close: Vec<(Sample, Sample)> = level
            .into_iter()
            .filter(|(lo, hi)| !lo.growth.unstable && !hi.growth.unstable)
            // (Inside a scan interval a pair that is one eigenvalue at both
            // ends of a sub-interval is bisected too: it may be about to
            // meet, and regions narrower than the step are found so.)
            .filter(|(lo, hi)| may_meet(lo, hi, speeds) != Meeting::No)
            .collect();
        if close.len() > MAX_BRANCHES {
            out.unresolved = Some(Unresolved::CloseThroughout);
            break;
        }
        if out.attempted + close.len() > budget {
            out.unresolved = Some(Unresolved::Budget);
            break;
        }
        let mut next = Vec::with_capacity(2 * close.len());
        for (lo, hi) in close {
            let floor = opts
                .resolution_hz
                .max(4.0 * f64::EPSILON * lo.spin().abs().max(hi.spin().abs()));
            let mid = 0.5 * (lo.spin() + hi.spin());
            if hi.spin() - lo.spin() <= floor || mid <= lo.spin() || mid >= hi.spin() {
                continue;
            }
            let start = if mid - lo.spin() <= hi.spin() - mid {
                &lo.q
            } else {
                &hi.q
            };
            out.attempted += 1;
            match sample_at(model, params, mid, start, opts) {
                Ok((m, _)) => {
                    out.samples.push(m.clone());
                    next.push((lo, m.clone()));
                    next.push((m, hi));
                }
                Err(e) => failures.push(PointFailure::new(mid, e)),
            }
        }
        level = next;
    }
    out
}

/// The scan's points with those the collision refinement added, in
/// increasing spin.
pub(super) struct RefinedScan {
    pub(super) points: Vec<Sample>,
    /// How many the refinement added.
    pub(super) added: usize,
    /// Intervals left unresolved (adjacent ones joined).
    pub(super) unresolved: Vec<(f64, f64)>,
    /// How many scan intervals were left unresolved, for each reason.
    pub(super) close_throughout: usize,
    pub(super) multiple: usize,
    pub(super) over_budget: usize,
}

impl RefinedScan {
    /// Record the scan interval `[a, b]` as unresolved for `why`.
    pub(super) fn unresolved(&mut self, a: f64, b: f64, why: Unresolved) {
        match why {
            Unresolved::CloseThroughout => self.close_throughout += 1,
            Unresolved::Multiple => self.multiple += 1,
            Unresolved::Budget => self.over_budget += 1,
        }
        match self.unresolved.last_mut() {
            Some(last) if last.1 == a => last.1 = b,
            _ => self.unresolved.push((a, b)),
        }
    }
}

impl Search<'_> {
    /// Each stable scan interval where two eigenvalues can meet, bisected
    /// ([`refine_interval`]).
    pub(super) fn refine_collisions(&mut self, scan: Vec<Sample>) -> RefinedScan {
        let speeds_at = point_speeds(&scan);
        let mut out = RefinedScan {
            points: Vec::new(),
            added: 0,
            unresolved: Vec::new(),
            close_throughout: 0,
            multiple: 0,
            over_budget: 0,
        };
        let mut budget = self.opts.max_refined_points;
        for (k, pair) in scan.windows(2).enumerate() {
            let (a, b) = (&pair[0], &pair[1]);
            if a.growth.unstable || b.growth.unstable {
                continue;
            }
            let speeds = Speeds(
                [k, k + 1]
                    .iter()
                    .flat_map(|&j| {
                        scan[j]
                            .eigenvalues
                            .iter()
                            .copied()
                            .zip(speeds_at[j].iter().copied())
                    })
                    .collect(),
            );
            match may_meet(a, b, &speeds) {
                Meeting::No => continue,
                Meeting::Coincident => {
                    out.unresolved(a.spin(), b.spin(), Unresolved::Multiple);
                    continue;
                }
                Meeting::Maybe => {}
            }
            let (model, params, opts) = (self.model, self.params, self.opts);
            let r = refine_interval(
                model,
                params,
                a,
                b,
                &speeds,
                opts,
                budget,
                &mut self.failures,
            );
            self.attempted += r.attempted;
            budget -= r.attempted;
            out.added += r.samples.len();
            if let Some(why) = r.unresolved {
                out.unresolved(a.spin(), b.spin(), why);
            }
            out.points.extend(r.samples);
        }
        // The scan's points (moved, not copied) with the added ones.
        let added = std::mem::replace(&mut out.points, scan);
        out.points.extend(added);
        out.points.sort_by(|x, y| x.spin().total_cmp(&y.spin()));
        out
    }
}
