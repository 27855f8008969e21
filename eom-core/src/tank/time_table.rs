//! The run's table in time: what the right-hand side reads of the tanks at every evaluation —
//! every tank mode's parameters and the rigid body, tabulated once from
//! [`crate::scenario::System::tanks_at`] and read back by one Horner cubic per lane group.
//!
//! The nodes of a stretch follow the fills through their tanks' tables
//! ([`super::table`]): where a fill moves fast through a graded part of its table (near a
//! dome's apex) the nodes are as close in time.

use super::spline::{LANES, Splines};
use nalgebra::{Matrix3, Vector3};

/// What the right-hand side reads of the tanks, as functions of time: every tank mode's mass,
/// stiffness, damping, anchor (along x_b) and length, and the rigid body's mass, centre of mass
/// and inertia, tabulated at build time from [`crate::scenario::System::tanks_at`] and read back
/// by cubic splines — one Horner cubic per quantity at each evaluation, instead of each tank's
/// table, damping law and the rigid body's sum.
///
/// Everything here is a function of time alone (the flow and the thrust are given), smooth
/// between the tanks' breakpoints (the thrust's and the flow's knots, a tank running dry, a fill
/// crossing a joint of its wall: [`crate::scenario::System::tank_breakpoints`]; a torque pulse's
/// knots are not among them), so the table has one not-a-knot spline per stretch between those,
/// with at least [`MIN_TIME_NODES`] nodes (a short stretch, such as a throttle ramp, can hold a
/// fast change of the acceleration), at most [`TIME_SPACING`] apart, and closer where a fill
/// moves fast through its tank's table: [`TIME_NODES_PER_TABLE_INTERVAL`] to each of its
/// intervals, so a fill near a dome's apex, where the tank's table is graded, is followed as
/// closely in time. The spline's error then stays within the tank tables' (1e-6; a test holds
/// it through a throttle ramp and through a drain from 92 % to 4 % full; with nodes evenly 1 s
/// apart that drain's frequencies missed by 1.3e-5).
#[derive(Clone, Debug, PartialEq)]
pub struct TimeTable {
    /// Start of every interval of every stretch, in order, then the end of the last.
    knots: Vec<f64>,
    /// `1/width` of every interval.
    inverse_width: Vec<f64>,
    /// Every interval's cubics, `groups` lane groups each ([`Splines::interval_groups`]), in
    /// one array: a lookup is one index, and its loads do not wait on each other.
    cubic: Vec<[[f64; LANES]; 4]>,
    /// Lane groups per interval: the modes' ([`TimeTable::mode_groups`]), two for the rigid body.
    groups: usize,
    /// Index of the first tank mode.
    first_mode: usize,
    /// Tank modes.
    modes: usize,
}

/// Longest spacing of a [`TimeTable`]'s nodes (s): a fill that moves slowly and a thrust
/// between its knots change little in a second (0.25 s, as before the nodes followed the fills,
/// gave the same error on the tests' scenarios: the throttle ramp's).
pub const TIME_SPACING: f64 = 1.0;

/// Largest [`TimeTable`] built (bytes: values, second derivatives and cubics of every node).
pub const MAX_TIME_TABLE_BYTES: usize = 32 << 20;

/// [`TimeTable`] nodes to every interval of a tank's table a fill crosses.
pub const TIME_NODES_PER_TABLE_INTERVAL: f64 = 2.0;

/// Fewest nodes of a stretch of a [`TimeTable`] (a short stretch, such as a throttle ramp, can
/// hold a fast change of the acceleration).
pub const MIN_TIME_NODES: usize = 9;

impl TimeTable {
    /// Lane groups holding the tank modes: five quantities a mode, one after the other (eight
    /// modes fill five groups exactly).
    fn mode_groups(modes: usize) -> usize {
        (5 * modes).div_ceil(LANES)
    }

    /// Quantities per node: the modes' groups, then ten of the rigid body in two groups.
    fn series(modes: usize) -> usize {
        LANES * (Self::mode_groups(modes) + 2)
    }

    /// The table of `system` (which has tanks) over its run; `None` when it would hold more than
    /// [`MAX_TIME_TABLE_BYTES`] (a run with very many profile knots): the right-hand side then
    /// composes the tanks at every evaluation ([`crate::scenario::System::tanks_at`]).
    pub fn build(system: &crate::scenario::System) -> Option<Self> {
        let first_mode = system.tanks[0].first_mode;
        let modes = system.modes.len() - first_mode;
        let mut edges = vec![0.0];
        edges.extend(system.tank_breakpoints());
        edges.push(system.duration);
        edges.dedup();
        let most = MAX_TIME_TABLE_BYTES / (Self::series(modes) * 40);
        let mut stretches = Vec::with_capacity(edges.len() - 1);
        let mut nodes = 0;
        for w in edges.windows(2) {
            let times = system.time_nodes(w[0], w[1], most.saturating_sub(nodes))?;
            nodes += times.len();
            if nodes > most {
                return None;
            }
            stretches.push(times);
        }
        let mut live = system.clone();
        let mut sample = |t: f64| -> Vec<f64> {
            system.tanks_at(t, &mut live);
            let mut row = Vec::with_capacity(Self::series(modes));
            for m in &live.modes[first_mode..] {
                row.extend([m.mass, m.stiffness, m.damping, m.anchor.x, m.length]);
            }
            row.resize(LANES * Self::mode_groups(modes), 0.0);
            let j = &live.inertia;
            row.extend([live.mass, live.cg.x, live.cg.y, live.cg.z]);
            row.extend([
                j[(0, 0)],
                j[(1, 1)],
                j[(2, 2)],
                j[(0, 1)],
                j[(0, 2)],
                j[(1, 2)],
            ]);
            row.resize(Self::series(modes), 0.0);
            row
        };
        // Sized once: the intervals are known (no reallocation of the largest array).
        let intervals = nodes;
        let mut table = TimeTable {
            knots: Vec::with_capacity(intervals + 1),
            inverse_width: Vec::with_capacity(intervals),
            cubic: Vec::with_capacity(intervals * (Self::mode_groups(modes) + 2)),
            groups: Self::mode_groups(modes) + 2,
            first_mode,
            modes,
        };
        for times in &stretches {
            let n = times.len();
            let (a, b) = (times[0], times[n - 1]);
            // The last node just inside the stretch: a quantity that jumps at its end (a tank
            // running dry) is read from the left.
            let rows: Vec<Vec<f64>> = times
                .iter()
                .enumerate()
                .map(|(k, &t)| sample(if k + 1 == n { b - 1e-9 * (b - a) } else { t }))
                .collect();
            let stretch = Splines::through(times, &rows);
            for (i, w) in times.windows(2).enumerate() {
                table.knots.push(w[0]);
                table.inverse_width.push(1.0 / (w[1] - w[0]));
                table.cubic.extend_from_slice(stretch.interval_groups(i));
            }
        }
        table.knots.push(*edges.last().expect("the run has an end"));
        Some(table)
    }

    /// The interval holding `t` (clamped to the run), starting the search at `hint` (the
    /// interval of the caller's last lookup: an integrator's next stage is in it or the next),
    /// which it updates.
    #[inline]
    fn interval(&self, t: f64, hint: &mut usize) -> usize {
        let last = self.inverse_width.len() - 1;
        let i = (*hint).min(last);
        let inside = |i: usize| self.knots[i] <= t && (t < self.knots[i + 1] || i == last);
        let i = if inside(i) {
            i
        } else if i < last && inside(i + 1) {
            i + 1
        } else {
            (self.knots[..=last].partition_point(|&s| s <= t).max(1) - 1).min(last)
        };
        *hint = i;
        i
    }

    /// Writes the tank modes and the rigid body at time `t` into `live`: five quantities a mode,
    /// eight modes to five lane groups, and two groups for the rigid body. `hint` is the caller's last interval (0 to start).
    #[inline]
    pub fn apply(&self, t: f64, live: &mut crate::scenario::System, hint: &mut usize) {
        let i = self.interval(t, hint);
        let x = ((t - self.knots[i]) * self.inverse_width[i]).clamp(0.0, 1.0);
        let groups = &self.cubic[i * self.groups..(i + 1) * self.groups];
        let at = |g: usize| super::spline::horner(&groups[g], x);
        // Eight modes at a time: their forty quantities are five whole groups.
        const CHUNK: usize = 8;
        let mut v = [0.0; 5 * CHUNK];
        let modes = &mut live.modes[self.first_mode..self.first_mode + self.modes];
        for (c, chunk) in modes.chunks_mut(CHUNK).enumerate() {
            for g in 0..(5 * chunk.len()).div_ceil(LANES) {
                v[g * LANES..(g + 1) * LANES].copy_from_slice(&at(5 * c + g));
            }
            for (m, q) in chunk.iter_mut().zip(v.chunks_exact(5)) {
                // A dry tank's modes were exactly zero at every node of the stretch: exactly
                // zero.
                m.mass = q[0];
                m.stiffness = q[1];
                m.damping = q[2];
                m.anchor.x = q[3];
                m.length = q[4];
            }
        }
        let rigid = Self::mode_groups(self.modes);
        let (a, b) = (at(rigid), at(rigid + 1));
        live.mass = a[0];
        live.cg = Vector3::new(a[1], a[2], a[3]);
        let (xy, xz, yz) = (a[7], b[0], b[1]);
        live.inertia = Matrix3::new(a[4], xy, xz, xy, a[5], yz, xz, yz, a[6]);
    }
}

impl crate::scenario::System {
    /// The nodes of a [`TimeTable`] stretch from `a` to `b` (both included, at least
    /// [`MIN_TIME_NODES`]): at most [`TIME_SPACING`] apart, and closer where a fill moves fast
    /// through its table — [`TIME_NODES_PER_TABLE_INTERVAL`] nodes to every table interval a fill
    /// crosses, so that a tank near a dome's apex, where its table is graded, is followed as
    /// closely in time. `None` past `most` nodes.
    fn time_nodes(&self, a: f64, b: f64, most: usize) -> Option<Vec<f64>> {
        let step = |t: f64| self.time_step(t);
        // March with the step at each step's midpoint, then shrink the steps evenly to land on b.
        let mut marks = vec![a];
        let mut t = a;
        while t < b {
            if marks.len() > most {
                return None;
            }
            t += step(t + 0.5 * step(t));
            marks.push(t);
        }
        let n = marks.len() - 1;
        if n < MIN_TIME_NODES - 1 {
            let n = MIN_TIME_NODES - 1;
            return Some(
                (0..=n)
                    .map(|k| {
                        if k == n {
                            b
                        } else {
                            a + (b - a) * k as f64 / n as f64
                        }
                    })
                    .collect(),
            );
        }
        let scale = (b - a) / (marks[n] - a);
        Some(
            marks
                .iter()
                .enumerate()
                .map(|(k, &m)| if k == n { b } else { a + (m - a) * scale })
                .collect(),
        )
    }

    /// The longest time step from `t` in which no fill crosses more than
    /// `1/TIME_NODES_PER_TABLE_INTERVAL` of its table's interval, at most [`TIME_SPACING`].
    fn time_step(&self, t: f64) -> f64 {
        let Some(first) = self.tanks.first() else {
            return TIME_SPACING;
        };
        let (burnt, rate) = (first.burnt.at(t), first.burnt.rate(t));
        let mut step = TIME_SPACING;
        for tank in &self.tanks {
            let outflow = tank.share * rate / tank.density;
            if outflow <= 0.0 {
                continue;
            }
            if let Some((width, area)) = tank.table_interval(tank.volume(burnt)) {
                // The fill falls at outflow/area.
                step = step.min(width * area / (TIME_NODES_PER_TABLE_INTERVAL * outflow));
            }
        }
        step
    }
}
