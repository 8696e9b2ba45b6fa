//! The regions of a scan and their edges: bisection of each edge, the zero of
//! max Re s past a threshold edge, open edges.

use super::search::{Sample, Search};
use super::{Growth, Region};

/// Probes past a threshold edge at most (in doubling steps, so from 1 nHz
/// to well past any range).
const ZERO_PROBES: usize = 64;

/// Halvings of a probe step whose equilibrium does not converge.
const PROBE_RETRIES: usize = 3;

/// The final bracket of a bisection, `lo.spin() ≤ hi.spin()`.
struct Bracket {
    lo: Sample,
    hi: Sample,
    /// Unstable verdicts seen on the way.
    seen: Vec<Growth>,
}

impl Bracket {
    /// The edge: the middle of the bracket (Hz).
    pub(super) fn at(&self) -> f64 {
        0.5 * (self.lo.spin() + self.hi.spin())
    }

    /// Its uncertainty: half the bracket's width (Hz).
    fn err(&self) -> f64 {
        0.5 * (self.hi.spin() - self.lo.spin())
    }
}

/// Points walked back from an edge, through `|max Re s| ≤ threshold`, to
/// find the damped side of a zero of `max Re s`.
const EDGE_WALK: usize = 8;

/// The stable end of the bracket of the edge next to the unstable
/// `points[unstable]` on the side `step` (±1): its neighbour, or, where
/// `max Re s` is within round-off of 0 there (either sign: a scan point on
/// the edge itself), the first point farther out where it is clearly
/// negative (within [`EDGE_WALK`] points).
pub(super) fn stable_end(points: &[Sample], unstable: usize, step: isize) -> usize {
    let next = |i: usize| i.checked_add_signed(step).filter(|&j| j < points.len());
    let Some(mut j) = next(unstable) else {
        return unstable;
    };
    let neighbour = j;
    for _ in 0..EDGE_WALK {
        let g = &points[j].growth;
        if g.unstable || g.max_re < -g.threshold {
            break;
        }
        match next(j) {
            Some(k) => j = k,
            None => return neighbour,
        }
    }
    let g = &points[j].growth;
    if !g.unstable && g.max_re < -g.threshold {
        j
    } else {
        neighbour
    }
}

impl Search<'_> {
    /// The regions: each run of unstable points, its edges bisected.
    pub(super) fn regions(&mut self, points: &[Sample]) -> Vec<Region> {
        let mut regions = Vec::new();
        let mut k = 0;
        while k < points.len() {
            if !points[k].growth.unstable {
                k += 1;
                continue;
            }
            let first = k;
            while k + 1 < points.len() && points[k + 1].growth.unstable {
                k += 1;
            }
            regions.extend(self.region(points, first, k));
            k += 1;
        }
        regions
    }

    /// The region of the unstable run `points[first..=last]`, with its
    /// worst verdict (`None` if none was seen).
    fn region(&mut self, points: &[Sample], first: usize, last: usize) -> Option<Region> {
        let mut seen: Vec<Growth> = points[first..=last]
            .iter()
            .map(|p| p.growth.clone())
            .collect();
        let (lo, hi) = self.range;
        let (from_hz, from_err_hz, from_is_range_limit) = if first == 0 {
            open_edge(lo, points[0].spin())
        } else {
            let stable = &points[stable_end(points, first, -1)];
            let e = self.bisect(stable, &points[first]);
            let (at, err) = (e.at(), e.err());
            seen.extend(e.seen);
            (at, err, err == 0.0 && at == lo)
        };
        let (to_hz, to_err_hz, to_is_range_limit) = if last + 1 == points.len() {
            open_edge(hi, points[last].spin())
        } else {
            let stable = &points[stable_end(points, last, 1)];
            let e = self.bisect(&points[last], stable);
            let (at, err) = (e.at(), e.err());
            seen.extend(e.seen);
            (at, err, err == 0.0 && at == hi)
        };
        let peak = seen.iter().max_by(|a, b| a.max_re.total_cmp(&b.max_re))?;
        Some(Region {
            from_hz,
            to_hz,
            from_err_hz,
            to_err_hz,
            from_is_range_limit,
            to_is_range_limit,
            max_growth: peak.max_re,
            max_growth_at_hz: peak.spin_hz,
            kind: peak.kind,
            freq_hz: peak.freq_hz,
            whirl: peak.whirl,
            whirl_hz: peak.whirl_hz,
        })
    }

    /// The edge between a stable and an unstable point, `a.spin() <
    /// b.spin()`. Where the stable one is damped it is the zero of
    /// `max Re s`. Else it is first the point where `max Re s` exceeds the
    /// threshold, and then, if `max Re s` falls steadily below 0 on the
    /// stable side of it, the zero found there
    /// ([`Search::zero_past_threshold`]).
    fn bisect(&mut self, a: &Sample, b: &Sample) -> Bracket {
        let stable_is_lo = !a.growth.unstable;
        let stable = if stable_is_lo { a } else { b };
        if stable.growth.max_re < -stable.growth.threshold {
            return self.bisect_by(a, b, |g| g.max_re > 0.0);
        }
        let at_threshold = self.bisect_by(a, b, |g| g.unstable);
        match self.zero_past_threshold(&at_threshold, stable_is_lo) {
            Some(mut zero) => {
                zero.seen.extend(at_threshold.seen);
                zero
            }
            None => at_threshold,
        }
    }

    /// Bisect `[a, b]` on `side` until the bracket is `edge_tol_hz` wide
    /// (or 4 ulp of the spin), stepping to a quarter point where the
    /// midpoint fails; stops early where those fail too.
    fn bisect_by(&mut self, a: &Sample, b: &Sample, side: impl Fn(&Growth) -> bool) -> Bracket {
        let lo_side = side(&a.growth);
        let (mut lo, mut hi) = (a.clone(), b.clone());
        let mut seen = Vec::new();
        for _ in 0..self.opts.max_bisections {
            let width = hi.spin() - lo.spin();
            let limit = self
                .opts
                .edge_tol_hz
                .max(4.0 * f64::EPSILON * lo.spin().abs().max(hi.spin().abs()));
            if width <= limit {
                break;
            }
            // The midpoint; where it fails (the equilibrium jumps at a
            // critical speed), a point a quarter of the way from either end.
            let sampled = [0.5, 0.25, 0.75].into_iter().find_map(|t| {
                let mid = lo.spin() + t * width;
                if mid <= lo.spin() || mid >= hi.spin() {
                    return None;
                }
                // Continued from the nearer end; from the lower one at the
                // midpoint, as a rotor spun up follows its branch.
                let from = if t <= 0.5 { &lo } else { &hi };
                self.sample(mid, from)
            });
            let Some(m) = sampled else {
                break;
            };
            if m.growth.unstable {
                seen.push(m.growth.clone());
            }
            if side(&m.growth) == lo_side {
                lo = m;
            } else {
                hi = m;
            }
        }
        Bracket { lo, hi, seen }
    }

    /// The zero of `max Re s` beyond an edge found at the threshold θ, when
    /// the stable side was not damped at the scan's resolution. A damped
    /// mode whose `Re s` crosses 0 with slope σ exceeds θ only θ/σ later
    /// (1.3e-5 Hz for the bundled Jeffcott rotor); where the scan point on
    /// the stable side has `|max Re s| ≤ θ` (undamped at ν_s = 0, or close
    /// to the edge) that bias would stay. So where the bracket's stable end
    /// has `0 < max Re s ≤ θ`, probe outward from it in doubling steps, no
    /// farther than the range, while `max Re s` falls; at the first
    /// negative value, bisect on its sign. Still above 0 at the range's
    /// end, the region reaches it: the edge is that end.
    /// The round-off of an undamped stretch does not fall steadily, so
    /// there the edge stays at the threshold.
    fn zero_past_threshold(&mut self, edge: &Bracket, stable_is_lo: bool) -> Option<Bracket> {
        let near = if stable_is_lo { &edge.lo } else { &edge.hi };
        if near.growth.max_re <= 0.0 {
            return None; // the zero is inside the bracket already
        }
        let (outward, limit) = if stable_is_lo {
            (-1.0, self.range.0)
        } else {
            (1.0, self.range.1)
        };
        let mut step = (edge.hi.spin() - edge.lo.spin()).max(self.opts.edge_tol_hz);
        let mut prev = near.clone();
        for _ in 0..ZERO_PROBES {
            let x = near.spin() + outward * step;
            let at_limit = (x - limit) * outward >= 0.0;
            let x = if at_limit { limit } else { x };
            // Where the equilibrium does not continue that far in one step,
            // a probe halfway back, and again.
            let back = prev.spin();
            let probe = std::iter::successors(Some(x), |&x| Some(0.5 * (x + back)))
                .take(1 + PROBE_RETRIES)
                .find_map(|x| self.sample(x, &prev))?;
            let at_limit = at_limit && probe.spin() == limit;
            step = (probe.spin() - near.spin()).abs();
            if probe.growth.unstable || probe.growth.max_re >= prev.growth.max_re {
                return None;
            }
            if probe.growth.max_re < 0.0 {
                let (lo, hi) = if stable_is_lo {
                    (probe, prev)
                } else {
                    (prev, probe)
                };
                return Some(self.bisect_by(&lo, &hi, |g| g.max_re > 0.0));
            }
            if at_limit {
                // Still above 0 at the end of the range: the region reaches it.
                return Some(Bracket {
                    lo: probe.clone(),
                    hi: probe,
                    seen: Vec::new(),
                });
            }
            prev = probe;
            step *= 2.0;
        }
        None
    }
}

/// The edge of an unstable run that reaches the outermost computed point,
/// `spin`, on the side of the range limit `limit`: the limit itself, or,
/// when the spins out to it failed, a bracket reaching to it (the
/// instability may end anywhere there). Returns `(at, half-width,
/// at the range limit)`.
fn open_edge(limit: f64, spin: f64) -> (f64, f64, bool) {
    if spin == limit {
        (spin, 0.0, true)
    } else {
        (0.5 * limit + 0.5 * spin, 0.5 * (limit - spin).abs(), false)
    }
}
