//! Polylines fitted to a chart: clipped to its y range, simplified to its
//! pixel grid.

/// Pixels per data unit of a chart's plotting area along x and y.
pub(super) fn pixel_scale(dim: (u32, u32), x: (f64, f64), y: (f64, f64)) -> (f64, f64) {
    (
        f64::from(dim.0.max(1)) / (x.1 - x.0),
        f64::from(dim.1.max(1)) / (y.1 - y.0),
    )
}

/// The parts of a polyline inside `lo ≤ y ≤ hi`, cut where it crosses the
/// bounds (plotters would clamp the points outside onto the edge instead).
pub(super) fn clip_y(points: &[(f64, f64)], lo: f64, hi: f64) -> Vec<Vec<(f64, f64)>> {
    let inside = |p: &(f64, f64)| (lo..=hi).contains(&p.1);
    let cut = |a: (f64, f64), b: (f64, f64), y: f64| {
        let t = (y - a.1) / (b.1 - a.1);
        (a.0 + t * (b.0 - a.0), y)
    };
    let mut out: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut cur: Vec<(f64, f64)> = Vec::new();
    for (k, &p) in points.iter().enumerate() {
        if k == 0 {
            if inside(&p) {
                cur.push(p);
            }
            continue;
        }
        let a = points[k - 1];
        match (inside(&a), inside(&p)) {
            (true, true) => cur.push(p),
            (true, false) => {
                cur.push(cut(a, p, if p.1 > hi { hi } else { lo }));
                out.push(std::mem::take(&mut cur));
            }
            (false, true) => {
                cur.push(cut(a, p, if a.1 > hi { hi } else { lo }));
                cur.push(p);
            }
            (false, false) => {
                // Through the whole band in one step.
                if (a.1 < lo && p.1 > hi) || (a.1 > hi && p.1 < lo) {
                    let (y0, y1) = if a.1 < lo { (lo, hi) } else { (hi, lo) };
                    out.push(vec![cut(a, p, y0), cut(a, p, y1)]);
                }
            }
        }
    }
    if cur.len() > 1 {
        out.push(cur);
    }
    out.retain(|r| r.len() > 1);
    out
}

/// A polyline with the points dropped that move it by less than a third
/// of a pixel (Ramer–Douglas–Peucker in pixel units, after merging points
/// that fall on one pixel): a sweep of a million spins draws as fast as one
/// of a thousand, and looks the same.
pub(super) fn simplify(points: &[(f64, f64)], scale: (f64, f64)) -> Vec<(f64, f64)> {
    let px = |p: &(f64, f64)| (p.0 * scale.0, p.1 * scale.1);
    let mut pts: Vec<(f64, f64)> = Vec::with_capacity(points.len().min(4096));
    for p in points {
        let keep = match pts.last() {
            Some(q) => {
                let (a, b) = (px(q), px(p));
                (a.0 - b.0).abs() >= 0.5 || (a.1 - b.1).abs() >= 0.5
            }
            None => true,
        };
        if keep {
            pts.push(*p);
        }
    }
    if let (Some(&last), Some(&kept)) = (points.last(), pts.last()) {
        if kept != last {
            pts.push(last);
        }
    }
    let n = pts.len();
    if n <= 2 {
        return pts;
    }
    let q: Vec<(f64, f64)> = pts.iter().map(px).collect();
    let mut keep = vec![false; n];
    keep[0] = true;
    keep[n - 1] = true;
    let mut stack = vec![(0, n - 1)];
    while let Some((a, b)) = stack.pop() {
        let (ax, ay) = q[a];
        let (dx, dy) = (q[b].0 - ax, q[b].1 - ay);
        let len = dx.hypot(dy);
        let (mut worst, mut at) = (0.0, a);
        for (i, &(x, y)) in q.iter().enumerate().take(b).skip(a + 1) {
            let d = if len > 0.0 {
                ((x - ax) * dy - (y - ay) * dx).abs() / len
            } else {
                (x - ax).hypot(y - ay)
            };
            if d > worst {
                worst = d;
                at = i;
            }
        }
        if worst > 1.0 / 3.0 {
            keep[at] = true;
            stack.push((a, at));
            stack.push((at, b));
        }
    }
    pts.into_iter()
        .zip(keep)
        .filter_map(|(p, k)| k.then_some(p))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clipping_cuts_at_the_bounds_and_simplifying_keeps_the_shape() {
        let parts = clip_y(
            &[(0.0, 0.0), (1.0, 2.0), (2.0, 0.0), (3.0, -2.0), (4.0, 5.0)],
            -1.0,
            1.0,
        );
        assert_eq!(
            parts,
            vec![
                vec![(0.0, 0.0), (0.5, 1.0)],
                vec![(1.5, 1.0), (2.0, 0.0), (2.5, -1.0)],
                vec![(3.0 + 1.0 / 7.0, -1.0), (3.0 + 3.0 / 7.0, 1.0)],
            ]
        );
        // A straight line of many points becomes its two ends; a corner stays.
        let line: Vec<(f64, f64)> = (0..1000).map(|k| (k as f64, 2.0 * k as f64)).collect();
        assert_eq!(
            simplify(&line, (1.0, 1.0)),
            vec![(0.0, 0.0), (999.0, 1998.0)]
        );
        let mut vee: Vec<(f64, f64)> = (0..=100).map(|k| (k as f64, -(k as f64))).collect();
        vee.extend((101..=200).map(|k| (k as f64, k as f64 - 200.0)));
        assert_eq!(
            simplify(&vee, (1.0, 1.0)),
            vec![(0.0, 0.0), (100.0, -100.0), (200.0, 0.0)]
        );
    }
}
