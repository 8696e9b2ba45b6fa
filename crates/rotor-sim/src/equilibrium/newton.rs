//! One Newton solve at one spin: the iteration, its line search and its end.

use super::step::{
    CHORD_MAX_STEP, LuWork, NewtonStep, Singular, Small, degenerate, final_chord_step, max_abs,
    newton_step, scaled_column_max,
};
use super::{Equilibrium, EquilibriumOptions};
use crate::error::{SimError, check_len, dominant_coordinates};
use crate::model::Model;

/// Evaluation buffers for one model.
struct Eval<'a> {
    model: &'a dyn Model,
    omega: f64,
    spin_hz: f64,
    p: &'a [f64],
    r: &'a mut [f64],
    jac: &'a mut [f64],
}

impl Eval<'_> {
    /// The residual and Jacobian at `q`, both checked finite.
    fn at(&mut self, q: &[f64]) -> Result<(), SimError> {
        self.model.residual(q, self.omega, self.p, self.r, self.jac);
        self.check_residual(q)?;
        let names = &self.model.info().coordinates;
        let n = q.len();
        if let Some(k) = crate::first_non_finite(self.jac) {
            return Err(SimError::NonFinite {
                spin_hz: self.spin_hz,
                quantity: format!(
                    "the equilibrium Jacobian ∂r[{}]/∂{} = {} at {}",
                    names[k / n],
                    names[k % n],
                    self.jac[k],
                    named_values(names, q)
                ),
            });
        }
        Ok(())
    }

    /// The residual alone at `q` (checked finite); the Jacobian is left as
    /// it was.
    fn value_at(&mut self, q: &[f64]) -> Result<(), SimError> {
        self.model.residual_value(q, self.omega, self.p, self.r);
        self.check_residual(q)
    }

    fn check_residual(&self, q: &[f64]) -> Result<(), SimError> {
        match crate::first_non_finite(self.r) {
            Some(j) => Err(SimError::NonFinite {
                spin_hz: self.spin_hz,
                quantity: format!(
                    "the equilibrium residual r[{}] = {} at {}",
                    self.model.info().coordinates[j],
                    self.r[j],
                    named_values(&self.model.info().coordinates, q)
                ),
            }),
            None => Ok(()),
        }
    }
}

/// The merit function `‖D r‖²` with the row weights `D` of the current
/// Jacobian: the Newton step is a descent direction for any fixed positive
/// weighting, and the equilibrated one keeps a stiff row (a large torque
/// scale) from hiding the progress of the others.
fn merit(r: &[f64], w: &[f64]) -> f64 {
    r.iter().zip(w).map(|(r, w)| (r * w) * (r * w)).sum()
}

/// The buffers of [`solve_newton`], per thread (a path allocates them once).
#[derive(Default)]
struct NewtonScratch {
    r: Vec<f64>,
    jac: Vec<f64>,
    q_try: Vec<f64>,
    r_old: Vec<f64>,
    jac_old: Vec<f64>,
    /// The LU factors of the last LU step, for the chord step.
    lu: LuWork,
}

thread_local! {
    static NEWTON_SCRATCH: std::cell::RefCell<NewtonScratch> = std::cell::RefCell::default();
}

pub(super) fn solve_newton(
    model: &dyn Model,
    omega: f64,
    spin_hz: f64,
    params: &[f64],
    start: &[f64],
    opts: &EquilibriumOptions,
    lu: bool,
) -> Result<Equilibrium, SimError> {
    crate::with_scratch(&NEWTON_SCRATCH, |s| {
        solve_newton_in(s, model, omega, spin_hz, params, start, opts, lu)
    })
}

/// [`solve_newton`] with the buffers `scratch`.
#[allow(clippy::too_many_arguments)]
fn solve_newton_in(
    scratch: &mut NewtonScratch,
    model: &dyn Model,
    omega: f64,
    spin_hz: f64,
    params: &[f64],
    start: &[f64],
    opts: &EquilibriumOptions,
    lu: bool,
) -> Result<Equilibrium, SimError> {
    let info = model.info();
    let n = info.n();
    check_len(
        "parameter vector",
        &info.name,
        info.params.len(),
        params.len(),
    )?;
    check_len("equilibrium start", &info.name, n, start.len())?;
    if let Some(j) = start.iter().position(|x| !x.is_finite()) {
        return Err(SimError::NonFinite {
            spin_hz,
            quantity: format!(
                "the equilibrium start {} = {}",
                info.coordinates[j], start[j]
            ),
        });
    }
    let NewtonScratch {
        r,
        jac,
        q_try,
        r_old,
        jac_old,
        lu: lu_work,
    } = scratch;
    for (b, len) in [
        (&mut *r, n),
        (&mut *jac, n * n),
        (&mut *q_try, n),
        (&mut *r_old, n),
        (&mut *jac_old, n * n),
    ] {
        b.clear();
        b.resize(len, 0.0);
    }
    let mut newton = Newton {
        ev: Eval {
            model,
            omega,
            spin_hz,
            p: params,
            r,
            jac,
        },
        opts,
        lu,
        lu_work,
        q: start.to_vec(),
        q_try,
        r_old,
        jac_old,
        start_scale: max_abs(start),
        chord: None,
        last_step: f64::INFINITY,
    };
    newton.ev.at(&newton.q)?;
    for it in 0..opts.max_iter {
        if let Next::Done(eq) = newton.iterate(it)? {
            return Ok(eq);
        }
    }
    Err(SimError::NotConverged {
        spin_hz,
        residual: max_abs(newton.ev.r),
        step: newton.last_step,
        iterations: opts.max_iter,
        reason: "iteration limit reached".into(),
    })
}

/// One Newton solve (see the module docs): the iterate `q`, the residual
/// and Jacobian there (in `ev`), those of the point before the last step,
/// and the chord step to take next, if any.
struct Newton<'a> {
    ev: Eval<'a>,
    opts: &'a EquilibriumOptions,
    /// LU steps where the Jacobian is well conditioned (else SVD only).
    lu: bool,
    /// The factors of the last LU step ([`final_chord_step`] reuses them).
    lu_work: &'a mut LuWork,
    q: Vec<f64>,
    q_try: &'a mut [f64],
    r_old: &'a mut [f64],
    jac_old: &'a mut [f64],
    /// `‖start‖∞`, part of the coordinate scale.
    start_scale: f64,
    /// A chord step to take instead of the next Newton step
    /// ([`final_chord_step`]).
    chord: Option<NewtonStep>,
    /// The last step, relative to the scale.
    last_step: f64,
}

/// How an iteration ended.
enum Next {
    /// Converged (or at the round-off floor): the root.
    Done(Equilibrium),
    /// Another iteration follows.
    Continue,
}

impl Newton<'_> {
    /// `max(‖q‖∞, ‖start‖∞, q_floor)`.
    fn scale(&self, q: &[f64]) -> f64 {
        max_abs(q).max(self.start_scale).max(self.opts.q_floor)
    }

    /// Iteration `it`: a Newton (or chord) step from `q`, taken whole near
    /// the root, else along a line search.
    fn iterate(&mut self, it: usize) -> Result<Next, SimError> {
        if self.ev.r.iter().all(|&x| x == 0.0) {
            return self.done(false, 0.0, it).map(Next::Done);
        }
        let is_chord = self.chord.is_some();
        let NewtonStep {
            mut dq,
            row_weights: w,
            lu: factored,
        } = self.direction(it)?;
        let f = merit(self.ev.r, &w);
        let step = max_abs(&dq) / self.scale(&self.q);
        self.last_step = step;
        if let Some(cap) = self.opts.max_step {
            let m = max_abs(&dq);
            if m > cap {
                dq.iter_mut().for_each(|d| *d *= cap / m);
            }
        }
        self.r_old.copy_from_slice(self.ev.r);
        self.jac_old.copy_from_slice(self.ev.jac);
        let step = Step {
            dq,
            w,
            f,
            size: step,
            factored,
        };
        if step.size <= self.opts.stall_rtol {
            self.full_step(it, &step, is_chord)
        } else {
            self.line_search(it, &step)
        }
    }

    /// The chord step when one is due, else the Newton step at `q`.
    fn direction(&mut self, it: usize) -> Result<NewtonStep, SimError> {
        let step = match self.chord.take() {
            Some(step) => Ok(step),
            None => newton_step(
                self.q.len(),
                self.ev.jac,
                self.ev.r,
                self.opts.singular_rcond,
                self.opts.degenerate_column,
                self.lu.then_some(&mut *self.lu_work),
            ),
        };
        step.map_err(|Singular { rcond, null }| SimError::SingularJacobian {
            spin_hz: self.ev.spin_hz,
            iteration: it,
            rcond,
            coordinates: dominant_coordinates(&self.ev.model.info().coordinates, &null),
        })
    }

    /// Near the root: take the full step. Keep iterating only while it
    /// still reduces the merit substantially; otherwise we are at the
    /// round-off floor and the better of the two points is the root.
    fn full_step(&mut self, it: usize, step: &Step, is_chord: bool) -> Result<Next, SimError> {
        let opts = self.opts;
        for ((t, q), d) in self.q_try.iter_mut().zip(&self.q).zip(&step.dq) {
            *t = q + d;
        }
        if is_chord && step.size <= opts.step_rtol {
            // The last step (it ends the iteration below): the residual
            // alone. The Jacobian left in `ev.jac` is the one at the point
            // the chord step started from, which differs from the one here
            // by far less than its conditioning allows (`final_chord_step`);
            // `done` checks its columns.
            self.ev.value_at(self.q_try)?;
        } else {
            self.ev.at(self.q_try)?;
        }
        let f_try = merit(self.ev.r, &step.w);
        if step.size > opts.step_rtol && f_try <= step.f {
            self.chord = final_chord_step(
                &*self.lu_work,
                step.factored,
                self.ev.r,
                &step.w,
                (self.jac_old, self.ev.jac),
                self.scale(self.q_try),
                opts.step_rtol,
            );
            if self.chord.is_some() {
                self.q.copy_from_slice(self.q_try);
                return Ok(Next::Continue);
            }
        }
        if step.size <= opts.step_rtol || f_try >= 0.25 * step.f {
            if f_try <= step.f {
                self.q.copy_from_slice(self.q_try);
                return self.done(false, step.size, it + 1).map(Next::Done);
            }
            return self.done(true, step.size, it).map(Next::Done);
        }
        self.q.copy_from_slice(self.q_try);
        Ok(Next::Continue)
    }

    /// Backtracking line search (Armijo) on the weighted ‖D r‖² along the
    /// step; after a full step of at most [`CHORD_MAX_STEP`], the chord step
    /// there may follow.
    fn line_search(&mut self, it: usize, step: &Step) -> Result<Next, SimError> {
        let mut lambda = 1.0;
        while lambda >= 1.0 / (1u64 << 30) as f64 {
            for ((t, q), d) in self.q_try.iter_mut().zip(&self.q).zip(&step.dq) {
                *t = q + lambda * d;
            }
            match self.ev.at(self.q_try) {
                Ok(_) if merit(self.ev.r, &step.w) <= (1.0 - 2e-4 * lambda) * step.f => {
                    self.q.copy_from_slice(self.q_try);
                    if lambda == 1.0 && step.size <= CHORD_MAX_STEP {
                        self.chord = final_chord_step(
                            &*self.lu_work,
                            step.factored,
                            self.ev.r,
                            &step.w,
                            (self.jac_old, self.ev.jac),
                            self.scale(&self.q),
                            self.opts.step_rtol,
                        );
                    }
                    return Ok(Next::Continue);
                }
                // A NaN far out along the step is a reason to shorten it.
                Ok(_) | Err(SimError::NonFinite { .. }) => lambda *= 0.5,
                Err(e) => return Err(e),
            }
        }
        Err(SimError::NotConverged {
            spin_hz: self.ev.spin_hz,
            residual: max_abs(self.r_old),
            step: step.size,
            iterations: it,
            reason: "line search could not reduce ‖r‖ along the Newton direction \
                     (a local minimum of ‖r‖ that is not a root)"
                .into(),
        })
    }

    /// The root `q` with the residual and Jacobian there (those before the
    /// last step when `old`). A root reached by iterating, where the
    /// residual does not see some coordinate, is not isolated: those
    /// coordinates hold whatever the steps left in them (noise), so say so.
    /// A start that is already an exact root is returned as given.
    fn done(&mut self, old: bool, step: f64, iterations: usize) -> Result<Equilibrium, SimError> {
        let (r, jac): (&[f64], &[f64]) = if old {
            (&*self.r_old, &*self.jac_old)
        } else {
            (&*self.ev.r, &*self.ev.jac)
        };
        let n = r.len();
        let residual = max_abs(r);
        if iterations > 0 {
            let col_max = scaled_column_max(n, jac);
            if let Some(Singular { rcond, null }) =
                degenerate(&col_max, self.opts.degenerate_column)
            {
                return Err(SimError::SingularJacobian {
                    spin_hz: self.ev.spin_hz,
                    iteration: iterations,
                    rcond,
                    coordinates: dominant_coordinates(&self.ev.model.info().coordinates, &null),
                });
            }
        }
        Ok(Equilibrium {
            spin_hz: self.ev.spin_hz,
            q: std::mem::take(&mut self.q),
            residual,
            step,
            iterations,
        })
    }
}

/// A step of [`Newton::iterate`]: the direction, the row weights of the
/// merit, the merit at its start, its size relative to the scale, and
/// whether it came from new LU factors.
struct Step {
    dq: Small,
    w: Small,
    f: f64,
    size: f64,
    factored: bool,
}

/// `x = 1e-4, y = 0` for the coordinates `names` at `q`, for messages.
fn named_values(names: &[String], q: &[f64]) -> String {
    names
        .iter()
        .zip(q)
        .map(|(n, v)| format!("{n} = {}", crate::Num(*v)))
        .collect::<Vec<_>>()
        .join(", ")
}
