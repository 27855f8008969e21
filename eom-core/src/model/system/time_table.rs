//! The run's table in time: what the right-hand side reads of the tanks at every evaluation —
//! every tank mode's parameters and the rigid body, tabulated once from
//! [`crate::model::System::tanks_at`] and read back by one Horner cubic per lane group.
//!
//! The nodes of a stretch follow the fills through their tanks' tables
//! ([`crate::model::tank::table`]): where a fill moves fast through a graded part of its table (near a
//! dome's apex) the nodes are as close in time.

use crate::model::mode::{MassProperties, Mode};
use crate::model::tank::spline::{self, LANES, Splines};
use nalgebra::{Matrix3, Vector3};

/// What the right-hand side reads of the tanks, as functions of time: every tank mode's mass,
/// stiffness, damping, anchor (along x_b) and length (and, with ring baffles, its damping law's
/// slope, which the fill sets), and the rigid body's mass, centre of mass
/// and inertia, tabulated at build time from [`crate::model::System::tanks_at`] and read back
/// by cubic splines — one Horner cubic per quantity at each evaluation, instead of each tank's
/// table, damping law and the rigid body's sum.
///
/// Everything here is a function of time alone (the flow and the thrust are given), smooth
/// between the tanks' breakpoints (the thrust's and the flow's knots, a tank running dry, a fill
/// crossing a joint of its wall: [`crate::model::System::tank_breakpoints`]; a torque pulse's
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
    /// Quantities a mode: five, six with the law slopes of ring baffles.
    quantities: usize,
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
    /// Quantities a mode: five, and the law's slope with `slopes`.
    fn quantities(slopes: bool) -> usize {
        5 + usize::from(slopes)
    }

    /// Lane groups holding the tank modes: `q` quantities a mode, one after the other (eight
    /// modes fill `q` groups exactly).
    fn mode_groups(modes: usize, q: usize) -> usize {
        (q * modes).div_ceil(LANES)
    }

    /// Quantities per node: the modes' groups, then ten of the rigid body in two groups.
    fn series(modes: usize, q: usize) -> usize {
        LANES * (Self::mode_groups(modes, q) + 2)
    }

    /// Most nodes a table of `modes` tank modes (with their law `slopes`) may have within
    /// [`MAX_TIME_TABLE_BYTES`].
    pub fn most_nodes(modes: usize, slopes: bool) -> usize {
        MAX_TIME_TABLE_BYTES / (Self::series(modes, Self::quantities(slopes)) * 40)
    }

    /// The table through the nodes of `stretches` (each a stretch's times, the stretches end to
    /// end, the run ending at `end`), of the `modes` tank modes from `first_mode` (with their
    /// law slopes when `slopes`): `compose(t)` gives every mode of the system and the rigid body
    /// at `t`.
    pub fn build(
        first_mode: usize,
        modes: usize,
        slopes: bool,
        stretches: &[Vec<f64>],
        end: f64,
        mut compose: impl FnMut(f64) -> (Vec<Mode>, MassProperties),
    ) -> Self {
        let q = Self::quantities(slopes);
        let mut sample = |t: f64| -> Vec<f64> {
            let (all, rigid) = compose(t);
            let mut row = Vec::with_capacity(Self::series(modes, q));
            for m in &all[first_mode..] {
                row.extend([m.mass, m.stiffness, m.damping, m.anchor.x, m.length]);
                if slopes {
                    row.push(m.law.map_or(0.0, |l| l.slope));
                }
            }
            row.resize(LANES * Self::mode_groups(modes, q), 0.0);
            let j = &rigid.inertia;
            row.extend([rigid.mass, rigid.cg.x, rigid.cg.y, rigid.cg.z]);
            row.extend([
                j[(0, 0)],
                j[(1, 1)],
                j[(2, 2)],
                j[(0, 1)],
                j[(0, 2)],
                j[(1, 2)],
            ]);
            row.resize(Self::series(modes, q), 0.0);
            row
        };
        // Sized once: the intervals are known (no reallocation of the largest array).
        let intervals: usize = stretches.iter().map(Vec::len).sum();
        let mut table = TimeTable {
            knots: Vec::with_capacity(intervals + 1),
            inverse_width: Vec::with_capacity(intervals),
            cubic: Vec::with_capacity(intervals * (Self::mode_groups(modes, q) + 2)),
            groups: Self::mode_groups(modes, q) + 2,
            first_mode,
            modes,
            quantities: q,
        };
        for times in stretches {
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
        table.knots.push(end);
        table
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

    /// Writes the tank modes at time `t` into `modes` (every mode of the system: the tank modes
    /// are `modes[first_mode..]`) and returns the rigid body then: five quantities a mode (six
    /// with law slopes), eight modes to five (six) lane groups, and two groups for the rigid
    /// body. `hint` is the caller's last interval (0 to start).
    #[inline]
    pub fn apply(&self, t: f64, modes: &mut [Mode], hint: &mut usize) -> MassProperties {
        if self.quantities == 6 {
            self.apply_quantities::<6>(t, modes, hint)
        } else {
            self.apply_quantities::<5>(t, modes, hint)
        }
    }

    /// [`TimeTable::apply`] with `Q` quantities a mode, known to the compiler.
    #[inline(always)]
    fn apply_quantities<const Q: usize>(
        &self,
        t: f64,
        modes: &mut [Mode],
        hint: &mut usize,
    ) -> MassProperties {
        let i = self.interval(t, hint);
        let x = ((t - self.knots[i]) * self.inverse_width[i]).clamp(0.0, 1.0);
        let groups = &self.cubic[i * self.groups..(i + 1) * self.groups];
        let at = |g: usize| spline::horner(&groups[g], x);
        // Eight modes at a time: their 8Q quantities are Q whole groups.
        const CHUNK: usize = 8;
        let mut v = [0.0; 6 * CHUNK];
        let modes = &mut modes[self.first_mode..self.first_mode + self.modes];
        for (c, chunk) in modes.chunks_mut(CHUNK).enumerate() {
            for g in 0..(Q * chunk.len()).div_ceil(LANES) {
                v[g * LANES..(g + 1) * LANES].copy_from_slice(&at(Q * c + g));
            }
            for (m, q) in chunk.iter_mut().zip(v.chunks_exact(Q)) {
                // A dry tank's modes were exactly zero at every node of the stretch: exactly
                // zero.
                m.mass = q[0];
                m.stiffness = q[1];
                m.damping = q[2];
                m.anchor.x = q[3];
                m.length = q[4];
                if Q == 6
                    && let Some(law) = m.law.as_mut()
                {
                    law.slope = q[5];
                }
            }
        }
        let rigid = Self::mode_groups(self.modes, Q);
        let (a, b) = (at(rigid), at(rigid + 1));
        let (xy, xz, yz) = (a[7], b[0], b[1]);
        MassProperties {
            mass: a[0],
            cg: Vector3::new(a[1], a[2], a[3]),
            inertia: Matrix3::new(a[4], xy, xz, xy, a[5], yz, xz, yz, a[6]),
        }
    }
}
