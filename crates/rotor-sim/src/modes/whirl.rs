//! Frequencies, lab weight and whirl of one eigenpair (see the module docs).

use faer::c64;

use super::{IMAGE_WEIGHT, ModeOptions, Whirl};
use crate::model::Frame;

/// Whirl of one eigenpair (see the module docs): `(whirl, whirl_hz,
/// nr_weight)`, from the reported vectors' amplitudes `displacement`
/// ([`vector_displacements`](super::vector_displacements); empty without vector reports), the eigenvalue
/// `s`, `shift_hz` (what is added to `Im s / 2π` to give the lab frequency:
/// [`ModelInfo::lab_shift_hz`](crate::ModelInfo::lab_shift_hz)), and `scale_hz`, the frequency scale for "~0".
#[inline(always)]
pub fn classify_whirl(
    displacement: &[c64],
    s: c64,
    shift_hz: f64,
    scale_hz: f64,
    opts: &ModeOptions,
) -> (Whirl, f64, f64) {
    let omega_hz = s.im / std::f64::consts::TAU;
    let freq_hz = omega_hz + shift_hz;
    let sign = |f: f64| {
        if f.abs() <= opts.static_rtol * scale_hz {
            Whirl::Static
        } else if f > 0.0 {
            Whirl::Forward
        } else {
            Whirl::Backward
        }
    };
    let i = c64::new(0.0, 1.0);
    let (mut sp, mut sm) = (0.0, 0.0);
    for d in displacement.chunks_exact(3) {
        let (xh, yh) = (d[0], d[1]);
        sp += (xh + i * yh).norm_sqr();
        sm += (xh - i * yh).norm_sqr();
    }
    if sp + sm == 0.0 {
        return (sign(freq_hz), freq_hz, f64::NAN);
    }
    // A real eigenvalue is its own twin: its one line carries the motion.
    let weight = if s.im == 0.0 { 1.0 } else { sp / (sp + sm) };
    let whirl_hz = if weight >= 0.5 {
        freq_hz
    } else {
        -omega_hz + shift_hz
    };
    let whirl = if weight < IMAGE_WEIGHT {
        Whirl::Image
    } else {
        sign(freq_hz)
    };
    (whirl, whirl_hz, weight)
}

/// `(freq_rot_hz, freq_hz)` of an eigenvalue `s` of a model written in
/// `frame` at spin `spin_hz` (see the module docs): the frame's own
/// frequency is `Im s / 2π`, the other differs from it by the spin.
#[inline(always)]
pub fn frequencies(frame: Frame, s: c64, spin_hz: f64) -> (f64, f64) {
    let own = s.im / std::f64::consts::TAU;
    match frame {
        Frame::Rotating => (own, own + spin_hz),
        Frame::Lab => (own - spin_hz, own),
    }
}
