//! One time of the analysis: the linear model, the loop broken at one gimbal command with the
//! other closed, its response and margins, each slosh mode's peak, and the closed loop's
//! eigenvalues with what each belongs to.

use super::answer::*;
use super::document::Channel;
use super::linearize::{Layout, LinearModel, OMEGA, OperatingPoint, THETA, linearize};
use super::margins::{degrees, margins, response, wrap};
use super::schur::{C64, SchurForm};
use crate::analysis::danger::{MAX_SCHUR_ITERATIONS, NEUTRAL};
use crate::model::system::System;
use nalgebra::{DMatrix, DVector};

/// The loop `L(s) = K(s) P(s)` as a state-space model (the other loop closed), its states
/// reduced to those the output depends on, in real Schur form.
pub struct Loop {
    /// The kept states' indices in the plant's state.
    pub kept: Vec<usize>,
    /// `A`, `B` (a column), `C` (a row) of the reduced loop.
    pub a: DMatrix<f64>,
    /// The broken command's column.
    pub b: DVector<f64>,
    /// `k_p θ + k_d ω` about the loop's axis.
    pub c: DVector<f64>,
    schur: SchurForm,
    qt_b: Vec<C64>,
    c_q: Vec<f64>,
    /// Where a solve works (one loop is evaluated on one thread).
    scratch: std::cell::RefCell<Vec<C64>>,
    /// The controller's sample period (s): a zero-order hold in `L`.
    period: Option<f64>,
}

impl Loop {
    /// `L(jω)` at each of `ws` (frequencies solved [`super::schur::LANES`] at a time).
    pub fn at_each(&self, ws: &[f64]) -> Vec<Option<C64>> {
        let zs: Vec<C64> = ws.iter().map(|&w| C64::new(0.0, w)).collect();
        let values = self.schur.transfers(&zs, &self.qt_b, &self.c_q);
        values
            .into_iter()
            .zip(&zs)
            .map(|(l, &z)| l.map(|l| self.held(l, z)))
            .collect()
    }

    /// `l` at `z = jω` with the controller's zero-order hold.
    fn held(&self, l: C64, z: C64) -> C64 {
        match self.period {
            Some(t) if z.im > 0.0 => l * (C64::new(1.0, 0.0) - (-z * t).exp()) / (z * t),
            _ => l,
        }
    }

    /// `L(jω)` with the hold, `None` at a pole.
    pub fn at(&self, w: f64) -> Option<C64> {
        let z = C64::new(0.0, w);
        let l = self
            .schur
            .transfer(z, &self.qt_b, &self.c_q, &mut self.scratch.borrow_mut())?;
        Some(self.held(l, z))
    }
}

/// The states of `a` something depends on: a state whose column is zero (and, with `c`, that
/// the output does not read) only adds an eigenvalue 0 and is dropped, again until none is
/// left (the body velocity; the uncontrolled roll angle, then its rate).
fn kept_states(a: &DMatrix<f64>, c: Option<&DVector<f64>>) -> Vec<usize> {
    let mut kept: Vec<usize> = (0..a.nrows()).collect();
    loop {
        let idle = kept
            .iter()
            .position(|&k| kept.iter().all(|&r| a[(r, k)] == 0.0) && c.is_none_or(|c| c[k] == 0.0));
        match idle {
            Some(i) => {
                kept.remove(i);
            }
            None => return kept,
        }
    }
}

fn restricted(a: &DMatrix<f64>, kept: &[usize]) -> DMatrix<f64> {
    DMatrix::from_fn(kept.len(), kept.len(), |i, j| a[(kept[i], kept[j])])
}

/// The gimbal's gains of a system with `control.gimbal`.
pub fn gains_of(system: &System) -> Gains {
    let g = system
        .control
        .as_ref()
        .and_then(|c| c.gimbal)
        .expect("a validated stability request has a gimbal");
    Gains { kp: g.kp, kd: g.kd }
}

/// `A` with the loop of `channel` closed: `δ = −(k_p θ + k_d ω)` about its axis.
fn closed(model: &LinearModel, gains: Gains, channel: Channel) -> DMatrix<f64> {
    let mut a = model.a.clone();
    let b = model.b.column(channel.input()).clone_owned();
    let axis = channel.axis();
    for (state, gain) in [(THETA + axis, gains.kp), (OMEGA + axis, gains.kd)] {
        let mut col = a.column_mut(state);
        col -= &b * gain;
    }
    a
}

/// The loop broken at `channel` (the other closed); `None` if its Schur form does not converge.
pub fn open_loop(
    model: &LinearModel,
    gains: Gains,
    channel: Channel,
    period: Option<f64>,
) -> Option<Loop> {
    let a = closed(model, gains, channel.other());
    let n = a.nrows();
    let mut c = DVector::zeros(n);
    c[THETA + channel.axis()] = gains.kp;
    c[OMEGA + channel.axis()] = gains.kd;
    let kept = kept_states(&a, Some(&c));
    let a = restricted(&a, &kept);
    let b = DVector::from_iterator(
        kept.len(),
        kept.iter().map(|&k| model.b[(k, channel.input())]),
    );
    let c = DVector::from_iterator(kept.len(), kept.iter().map(|&k| c[k]));
    let schur = SchurForm::new(a.clone(), MAX_SCHUR_ITERATIONS)?;
    let (qt_b, c_q) = (schur.qt(&b), schur.cq(&c));
    let scratch = std::cell::RefCell::new(qt_b.clone());
    Some(Loop {
        scratch,
        kept,
        a,
        b,
        c,
        schur,
        qt_b,
        c_q,
        period,
    })
}

/// The eigenvalues of `a` (restricted to `kept`) with each one's participation factors over
/// the kept states (`|w_k v_k|`, summing to 1), largest real part first.
fn eigen(
    a: &DMatrix<f64>,
    kept: &[usize],
    time: f64,
) -> Result<Vec<(C64, Vec<f64>)>, StabilityError> {
    if kept.is_empty() {
        return Ok(Vec::new());
    }
    let schur = SchurForm::new(restricted(a, kept), MAX_SCHUR_ITERATIONS)
        .ok_or(StabilityError::Eigenvalues(time))?;
    Ok(participation(&schur))
}

/// [`eigen`] of a matrix in Schur form.
fn participation(schur: &SchurForm) -> Vec<(C64, Vec<f64>)> {
    let n = schur.order();
    let factors = |l: C64| -> Vec<f64> {
        schur
            .eigenvectors(l)
            .map(|(v, w)| {
                let p: Vec<f64> = v.iter().zip(&w).map(|(v, w)| (v * w).norm()).collect();
                let sum: f64 = p.iter().sum();
                p.iter().map(|x| x / sum).collect()
            })
            .unwrap_or_else(|| vec![0.0; n])
    };
    // A complex pair's eigenvectors are conjugate: the lower one has the upper one's factors.
    let mut out: Vec<(C64, Vec<f64>)> = Vec::with_capacity(n);
    for &l in schur.eigenvalues() {
        let p = match out.last() {
            Some((upper, p)) if l.im < 0.0 && *upper == l.conj() => p.clone(),
            _ => factors(l),
        };
        out.push((l, p));
    }
    out.sort_by(|a, b| b.0.re.total_cmp(&a.0.re).then(b.0.im.total_cmp(&a.0.im)));
    out
}

/// What a state belongs to.
fn group(layout: &Layout, state: usize) -> String {
    match state {
        0 | 3 => "roll".into(),
        1 | 4 => "pitch".into(),
        2 | 5 => "yaw".into(),
        6..=8 => "translation".into(),
        s if s >= layout.actuator() && layout.lag => "actuator".into(),
        s => format!("slosh {}", (s - 9) / 4),
    }
}

/// The group with the largest share of the participation `p` over `kept`.
fn belongs_to(layout: &Layout, kept: &[usize], p: &[f64]) -> String {
    let mut shares: Vec<(String, f64)> = Vec::new();
    for (&k, &x) in kept.iter().zip(p) {
        let g = group(layout, k);
        match shares.iter_mut().find(|(n, _)| *n == g) {
            Some(s) => s.1 += x,
            None => shares.push((g, x)),
        }
    }
    shares
        .into_iter()
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .map_or_else(|| "unknown".into(), |s| s.0)
}

/// Mode `j`'s share of the participation `p` in the loop's plane (pitch: its `z, ż`; yaw:
/// its `y, ẏ`).
fn plane_share(layout: &Layout, kept: &[usize], p: &[f64], j: usize, channel: Channel) -> f64 {
    let first = layout.mode(j) + if channel == Channel::Pitch { 1 } else { 0 };
    kept.iter()
        .zip(p)
        .filter(|(k, _)| **k == first || **k == first + 2)
        .map(|(_, x)| x)
        .sum()
}

/// The pole of mode `j` in the loop's plane among `eigen` (the upper one of its pair).
fn pole_of(
    eigen: &[(C64, Vec<f64>)],
    layout: &Layout,
    kept: &[usize],
    j: usize,
    channel: Channel,
) -> Option<C64> {
    eigen
        .iter()
        .filter(|(l, _)| l.im >= 0.0)
        .max_by(|a, b| {
            plane_share(layout, kept, &a.1, j, channel)
                .total_cmp(&plane_share(layout, kept, &b.1, j, channel))
        })
        .map(|(l, _)| *l)
}

/// Half-width of the window a mode's peak is looked for in, as a factor on its pole's
/// frequency, and the points it is scanned at (0.25 % apart; Brent's method then refines
/// between the best one's neighbours, so a peak narrower than that is not missed).
const PEAK_WINDOW: (f64, usize) = (1.05, 41);

/// The peak of `|L|` near `pole`: the local maximum nearest the pole's frequency `|Im λ|`
/// within 5 %, refined by Brent's method; or `L` at the pole's frequency when there is none.
fn peak(l: &Loop, pole: C64) -> (f64, Option<C64>) {
    let w0 = pole.im.abs().max(1e-9);
    let (factor, n) = PEAK_WINDOW;
    let grid: Vec<f64> = (0..n)
        .map(|i| w0 * factor.powf(-1.0 + 2.0 * i as f64 / (n - 1) as f64))
        .collect();
    let mags: Vec<f64> = l
        .at_each(&grid)
        .into_iter()
        .map(|v| v.map_or(f64::INFINITY, |v| v.norm()))
        .collect();
    let centre = (n - 1) / 2;
    let best = (1..n - 1)
        .filter(|&i| mags[i] >= mags[i - 1] && mags[i] >= mags[i + 1])
        .min_by_key(|&i| i.abs_diff(centre));
    let Some(best) = best.filter(|&i| mags[i].is_finite()) else {
        return (w0, l.at(w0));
    };
    let f = |w: f64| l.at(w).map_or(f64::INFINITY, |v| v.norm());
    let w = maximum(&f, grid[best - 1], grid[best + 1], grid[best], mags[best]);
    (w, l.at(w))
}

/// The maximum of `f` on `[a, b]` from `x` inside it (`f(x) = fx` above both ends) by Brent's
/// method (Brent 1973, ch. 5): a parabola through the best three points where it falls well
/// inside the bracket, golden section where not, to 1e-10 of the frequency — about ten
/// evaluations from a scan's bracket where golden section alone takes forty.
fn maximum(f: &dyn Fn(f64) -> f64, mut a: f64, mut b: f64, x: f64, fx: f64) -> f64 {
    const GOLD: f64 = 0.381_966_011_250_105_1;
    // Brent minimises: the negated magnitude.
    let (mut x, mut w, mut v) = (x, x, x);
    let (mut fx, mut fw, mut fv) = (-fx, -fx, -fx);
    let (mut d, mut e) = (0.0_f64, 0.0_f64);
    for _ in 0..100 {
        let m = 0.5 * (a + b);
        let tol = 1e-10 * x.abs() + 1e-300;
        if (x - m).abs() <= 2.0 * tol - 0.5 * (b - a) {
            break;
        }
        let golden = |x: f64| if x >= m { a - x } else { b - x };
        if e.abs() > tol {
            let r = (x - w) * (fx - fv);
            let q = (x - v) * (fx - fw);
            let mut p = (x - v) * q - (x - w) * r;
            let mut q = 2.0 * (q - r);
            if q > 0.0 {
                p = -p;
            }
            q = q.abs();
            let previous = e;
            e = d;
            if p.abs() >= (0.5 * q * previous).abs() || p <= q * (a - x) || p >= q * (b - x) {
                e = golden(x);
                d = GOLD * e;
            } else {
                d = p / q;
                let u = x + d;
                if u - a < 2.0 * tol || b - u < 2.0 * tol {
                    d = tol.copysign(m - x);
                }
            }
        } else {
            e = golden(x);
            d = GOLD * e;
        }
        let u = if d.abs() >= tol {
            x + d
        } else {
            x + tol.copysign(d)
        };
        let fu = -f(u);
        if fu <= fx {
            if u >= x {
                a = x;
            } else {
                b = x;
            }
            (v, w, x) = (w, x, u);
            (fv, fw, fx) = (fw, fx, fu);
        } else {
            if u < x {
                a = u;
            } else {
                b = u;
            }
            if fu <= fw || w == x {
                (v, w) = (w, u);
                (fv, fw) = (fw, fu);
            } else if fu <= fv || v == x || v == w {
                (v, fv) = (u, fu);
            }
        }
    }
    x
}

/// A model's matrices and names for other tools.
fn state_space(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    c: &DMatrix<f64>,
    d: &DMatrix<f64>,
    names: [Vec<String>; 3],
) -> StateSpace {
    let rows = |m: &DMatrix<f64>| -> Vec<Vec<f64>> {
        (0..m.nrows())
            .map(|r| m.row(r).iter().copied().collect())
            .collect()
    };
    let [states, inputs, outputs] = names;
    StateSpace {
        states,
        inputs,
        outputs,
        a: rows(a),
        b: rows(b),
        c: rows(c),
        d: rows(d),
    }
}

/// Points a lightly damped pole's window adds to the grid the crossings are found on.
const POLE_POINTS: usize = 21;

/// The grid the crossings are looked for on: `grid`, and around each lightly damped pole of the
/// loop (`ζ < 0.1`) within it, [`POLE_POINTS`] more over `±8ζ` of its frequency (at least
/// ±0.1 %), where the phase turns by about 180°: between two points of a 600-point grid a mode
/// damped at ζ = 0.003 turns the phase through −180° and back unseen. With the indices of
/// `grid`'s own points in it.
fn refined(grid: &[f64], poles: &[(C64, Vec<f64>)]) -> (Vec<f64>, Vec<usize>) {
    let (lo, hi) = (grid[0], grid[grid.len() - 1]);
    let mut points: Vec<(f64, bool)> = grid.iter().map(|&w| (w, true)).collect();
    for (p, _) in poles.iter().filter(|(p, _)| p.im > 0.0) {
        let zeta = -p.re / p.norm();
        if zeta.abs() >= 0.1 {
            continue;
        }
        let half = (8.0 * zeta.abs()).max(1e-3);
        for k in 0..POLE_POINTS {
            let w = p.im * (1.0 + half * (2.0 * k as f64 / (POLE_POINTS - 1) as f64 - 1.0));
            if w > lo && w < hi {
                points.push((w, false));
            }
        }
    }
    points.sort_by(|a, b| a.0.total_cmp(&b.0));
    points.dedup_by(|a, b| {
        a.0 == b.0 && {
            b.1 |= a.1;
            true
        }
    });
    let user = (0..points.len()).filter(|&i| points[i].1).collect();
    (points.into_iter().map(|p| p.0).collect(), user)
}

/// The plant of `system` frozen at `time`, every loop open, with its names.
pub fn plant(system: &System, time: f64) -> Result<StateSpace, StabilityError> {
    let model = linearize(&OperatingPoint::new(system, time))
        .map_err(|error| StabilityError::Singular { time, error })?;
    let layout = model.layout;
    let names = [
        layout.state_names(),
        Layout::input_names(),
        layout.output_names(),
    ];
    Ok(crate::document::finite::checked(state_space(
        &model.a, &model.b, &model.c, &model.d, names,
    ))?)
}

/// The analysis of `system` frozen at `time`, the loop broken at `channel`, on `grid`.
pub fn analyse_at(
    system: &System,
    time: f64,
    channel: Channel,
    grid: &[f64],
) -> Result<StabilityAnswer, StabilityError> {
    let op = OperatingPoint::new(system, time);
    let model = linearize(&op).map_err(|error| StabilityError::Singular { time, error })?;
    let gains = gains_of(system);
    let layout = model.layout;
    let period = system.control.as_ref().and_then(|c| c.period);
    let l = open_loop(&model, gains, channel, period).ok_or(StabilityError::Eigenvalues(time))?;
    // The loop's own poles: each mode's peak, and where the crossings need a finer grid.
    let open_eigen = participation(&l.schur);
    let (fine, user) = refined(grid, &open_eigen);
    let fine_values: Vec<C64> = l
        .at_each(&fine)
        .into_iter()
        .map(|v| v.unwrap_or(C64::new(f64::INFINITY, 0.0)))
        .collect();
    let values: Vec<C64> = user.iter().map(|&i| fine_values[i]).collect();
    let (gain, phase) = margins(&fine, &fine_values, &|w| l.at(w));
    // Every loop closed.
    let mut all = closed(&model, gains, channel.other());
    let b = model.b.column(channel.input()).clone_owned();
    for (state, g) in [
        (THETA + channel.axis(), gains.kp),
        (OMEGA + channel.axis(), gains.kd),
    ] {
        let mut col = all.column_mut(state);
        col -= &b * g;
    }
    let kept_all = kept_states(&all, None);
    let closed_eigen = eigen(&all, &kept_all, time)?;
    let stable = closed_eigen.iter().all(|(l, _)| l.re <= NEUTRAL);
    let delay_margin = stable
        .then(|| {
            phase
                .iter()
                .map(|p| {
                    let pm = p.margin_deg.rem_euclid(360.0).to_radians();
                    pm / p.frequency
                })
                .min_by(f64::total_cmp)
        })
        .flatten();
    // The loop's own poles, for each mode's peak.
    let labels = &op.labels;
    let mut notes = op.notes.clone();
    // Symmetric tanks share a pole: its peak is found once.
    let mut peaks: Vec<(C64, (f64, Option<C64>))> = Vec::new();
    let slosh_peaks = (0..layout.modes)
        .filter_map(|j| {
            // The loop's kept states are indices into the plant's; the participation is over
            // them in the loop's order.
            let pole = pole_of(&open_eigen, &layout, &l.kept, j, channel)?;
            let (frequency, value) = match peaks.iter().find(|(p, _)| *p == pole) {
                Some((_, found)) => *found,
                None => {
                    let found = peak(&l, pole);
                    peaks.push((pole, found));
                    found
                }
            };
            let undamped = value.is_none_or(|v| !v.norm().is_finite() || v.norm() > 1e12);
            if undamped {
                notes.push(format!(
                    "slosh mode {j} is undamped: its peak in the loop is infinite"
                ));
            }
            let cl = pole_of(&closed_eigen, &layout, &kept_all, j, channel);
            let gain_db = (!undamped).then(|| 20.0 * value.map_or(0.0, |v| v.norm()).log10());
            let class = if cl.is_some_and(|c| c.re > NEUTRAL) {
                PeakClass::Unstable
            } else if gain_db.is_some_and(|g| g < 0.0) {
                PeakClass::Gain
            } else {
                PeakClass::Phase
            };
            Some(SloshPeak {
                mode: j,
                label: labels
                    .get(j)
                    .cloned()
                    .unwrap_or_else(|| format!("slosh {j}")),
                frequency,
                gain_db,
                phase_deg: value.map_or(0.0, |v| wrap(degrees(v))),
                class,
            })
        })
        .collect();
    if let Some(c) = &system.control {
        if c.period.is_some() {
            notes.push(
                "the controller's sample rate adds a zero-order hold to L (frequency response and margins); the eigenvalues are the continuous loop's"
                    .into(),
            );
        }
        if let Some(g) = c.gimbal {
            if let Some(tau) = g.time_constant {
                notes.push(format!(
                    "the actuator's lag (τ = {tau} s) is a state of the model"
                ));
            }
            if g.limit.is_some() || g.rate_limit.is_some() {
                notes.push("the gimbal's angle and rate limits are not in the linear model".into());
            }
        }
        if c.rcs.is_some() {
            notes.push("reaction control (on/off) is not in the linear model".into());
        }
    }
    // The uncontrolled roll's and the drift's zeros, where they did not drop out as states.
    let size = closed_eigen
        .iter()
        .fold(1.0, |m: f64, (l, _)| m.max(l.norm()));
    let eigenvalues = closed_eigen
        .iter()
        .map(|(l, p)| Eigenvalue {
            re: l.re,
            im: l.im,
            mode: belongs_to(&layout, &kept_all, p),
        })
        .filter(|e| {
            !(C64::new(e.re, e.im).norm() <= 1e-9 * size
                && (e.mode == "roll" || e.mode == "translation"))
        })
        .collect();
    let names = [
        layout.state_names(),
        Layout::input_names(),
        layout.output_names(),
    ];
    let loop_names = [
        l.kept.iter().map(|&k| names[0][k].clone()).collect(),
        vec![names[1][channel.input()].clone()],
        vec![format!(
            "{} theta[{a}] + {} omega[{a}]",
            gains.kp,
            gains.kd,
            a = channel.axis()
        )],
    ];
    let total = op.system.total_mass();
    Ok(StabilityAnswer {
        time,
        channel,
        axial_acceleration: op.thrust / total,
        gains,
        trim: op.trim,
        margins: Margins {
            gain,
            phase,
            delay_margin,
        },
        slosh_peaks,
        eigenvalues,
        response: response(grid, &values),
        loop_model: state_space(
            &l.a,
            &DMatrix::from_column_slice(l.b.len(), 1, l.b.as_slice()),
            &DMatrix::from_row_slice(1, l.c.len(), l.c.as_slice()),
            &DMatrix::zeros(1, 1),
            loop_names,
        ),
        model: state_space(&model.a, &model.b, &model.c, &model.d, names),
        slices: None,
        notes,
    })
}
