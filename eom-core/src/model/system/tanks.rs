//! What a system's tanks make of time: their modes and the rigid body at `t`, the nominal
//! axial acceleration, the instants where they kink (breakpoints), and the system frozen at a
//! time for the fixed-parameter analyses.

use super::System;
use super::time_table::{MIN_TIME_NODES, TIME_NODES_PER_TABLE_INTERVAL, TIME_SPACING, TimeTable};
use crate::model::mode::{LawPower, MassProperties};
use crate::model::tank::flight::{DRY_FRACTION, Flow, TankModel};

impl System {
    /// Writes into `live` (a copy of this system) what the tanks make of time `t`: their modes'
    /// parameters and the rigid body (dry vehicle plus fixed liquid); returns the nominal axial
    /// acceleration. A system without tanks leaves `live` as it is.
    ///
    /// The `slosh` entries that give a frequency parameter follow the same acceleration:
    /// their stiffness becomes `m λ a` ([`System::follow_acceleration`]).
    pub fn tanks_at(&self, t: f64, live: &mut System) -> f64 {
        let a = self.nominal_acceleration(t);
        if self.tanks.is_empty() {
            self.follow_acceleration(a, live);
            return a;
        }
        let burnt = self.drain.burnt.at(t);
        let mut rigid = self.drain.dry_sum;
        for tank in &self.tanks {
            tank.apply(burnt, a, &mut live.modes, &mut rigid);
        }
        let props = rigid.properties();
        live.mass = props.mass;
        live.cg = props.cg;
        live.inertia = props.inertia;
        self.follow_acceleration(a, live);
        a
    }

    /// Whether some `slosh` entry's stiffness follows the acceleration (a frequency parameter).
    pub fn follows_acceleration(&self) -> bool {
        self.modes.iter().any(|m| m.frequency_parameter.is_some())
    }

    /// Sets the stiffness of every mode given by its frequency parameter `λ` to `m λ a`, for the
    /// nominal axial acceleration `a` (m/s²; none when `a` is not positive: the engine is off).
    pub fn follow_acceleration(&self, a: f64, live: &mut System) {
        for (m, out) in self.modes.iter().zip(live.modes.iter_mut()) {
            if let Some(lambda) = m.frequency_parameter {
                out.stiffness = m.mass * lambda * a.max(0.0);
            }
        }
    }

    /// The nominal axial acceleration at `t` (m/s²): the thrust over the whole mass then (the
    /// dry vehicle, the fixed `slosh` entries and every tank's liquid).
    pub fn nominal_acceleration(&self, t: f64) -> f64 {
        if self.tanks.is_empty() {
            return self.thrust.at(t) / self.total_mass();
        }
        let burnt = self.drain.burnt.at(t);
        let liquid: f64 = self.tanks.iter().map(|k| k.density * k.volume(burnt)).sum();
        self.thrust.at(t) / (self.drain.base_mass + liquid)
    }

    /// The times in `(0, duration)` where the tanks' state can kink or jump: the thrust's
    /// knots (the acceleration, and the flow it drives), the flow's own, the dry times and the
    /// fills crossing their walls' joints. The torque's and the commanded attitude's knots are
    /// not among them: the tanks do not see them.
    pub fn tank_breakpoints(&self) -> Vec<f64> {
        let mut knots: Vec<f64> = self
            .thrust
            .knots()
            .iter()
            .copied()
            .chain(self.dry_times().into_iter().map(|(_, t)| t))
            .chain(self.joint_times())
            .chain(match &self.flow {
                Flow::Rate(rate) => rate.knots().to_vec(),
                _ => Vec::new(),
            })
            .filter(|&t| t > 0.0 && t < self.duration)
            .collect();
        knots.sort_by(f64::total_cmp);
        knots.dedup();
        knots
    }

    /// Propellant burnt by time `t` (kg): what drains the tanks.
    pub fn burnt_at(&self, t: f64) -> f64 {
        if self.tanks.is_empty() {
            0.0
        } else {
            self.drain.burnt.at(t)
        }
    }

    /// The times in `(0, duration)` at which a tank falls below its dry level (its modes stop
    /// there: integration breakpoints), with the tank's index.
    pub fn dry_times(&self) -> Vec<(usize, f64)> {
        self.tanks
            .iter()
            .enumerate()
            .filter_map(|(i, tank)| {
                self.time_below(tank, DRY_FRACTION * tank.tank_volume)
                    .map(|t| (i, t))
            })
            .collect()
    }

    /// The times in `(0, duration)` at which a tank's fill crosses a joint of its wall (its
    /// table's splines meet there, and its parameters kink: [`crate::model::tank::table`]) or a
    /// ring baffle (its modes' damping jumps).
    pub fn joint_times(&self) -> Vec<f64> {
        self.tanks
            .iter()
            .flat_map(|tank| {
                (tank.joints.iter().chain(&tank.rings)).filter_map(|&v| self.time_below(tank, v))
            })
            .collect()
    }

    /// When `tank`'s liquid first falls below `volume`, if it does within the run: the burnt
    /// mass never decreases, so by bisection.
    fn time_below(&self, tank: &TankModel, volume: f64) -> Option<f64> {
        let below = |t: f64| tank.volume(self.burnt_at(t)) < volume;
        if tank.share <= 0.0 || !below(self.duration) || below(0.0) {
            return None;
        }
        let (mut lo, mut hi) = (0.0, self.duration);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if below(mid) {
                hi = mid;
            } else {
                lo = mid;
            }
            if hi - lo <= 1e-12 * self.duration.max(1.0) {
                break;
            }
        }
        Some(hi)
    }
}

impl System {
    /// The system frozen at time `t`: the tanks' modes and the rigid body as they are then, with
    /// fixed parameters and no flow — what a fixed-parameter analysis (the danger zone at `t`, a
    /// linearisation) works on. A system without tanks is returned as it is.
    pub fn frozen_at(&self, t: f64) -> System {
        self.frozen_labelled(t).0
    }

    /// [`System::frozen_at`], with the labels of the modes it keeps
    /// ([`System::mode_labels`]; a dry tank's modes are gone).
    pub fn frozen_labelled(&self, t: f64) -> (System, Vec<String>) {
        let mut labels = self.mode_labels();
        let mut out = self.clone();
        self.tanks_at(t, &mut out);
        // Frozen: the stiffness at `t` stays.
        out.modes
            .iter_mut()
            .for_each(|m| m.frequency_parameter = None);
        if self.tanks.is_empty() {
            return (out, labels);
        }
        // Dry tanks' modes have no mass: drop them.
        let mut kept = out.modes.iter().map(|m| m.mass > 0.0);
        labels.retain(|_| kept.next().unwrap_or(false));
        out.modes.retain(|m| m.mass > 0.0);
        out.tanks.clear();
        out.tank_times = None;
        out.flow = Flow::None;
        out.dry = MassProperties {
            mass: out.mass,
            cg: out.cg,
            inertia: out.inertia,
        };
        (out, labels)
    }
}

impl System {
    /// The time table of this system (which has tanks) over its run; `None` when it would hold
    /// more than [`super::time_table::MAX_TIME_TABLE_BYTES`] (a run with very many profile knots): the right-hand
    /// side then composes the tanks at every evaluation ([`System::tanks_at`]).
    pub fn time_table(&self) -> Option<TimeTable> {
        let first_mode = self.tanks[0].first_mode;
        let modes = self.modes.len() - first_mode;
        let mut edges = vec![0.0];
        edges.extend(self.tank_breakpoints());
        edges.push(self.duration);
        edges.dedup();
        // Ring baffles set their modes' law slopes by the fill: a sixth quantity a mode.
        let slopes = self.modes[first_mode..]
            .iter()
            .any(|m| m.law.is_some_and(|l| l.power == LawPower::SquareRoot));
        let most = TimeTable::most_nodes(modes, slopes);
        let mut stretches = Vec::with_capacity(edges.len() - 1);
        let mut nodes = 0;
        for w in edges.windows(2) {
            let times = self.time_nodes(w[0], w[1], most.saturating_sub(nodes))?;
            nodes += times.len();
            if nodes > most {
                return None;
            }
            stretches.push(times);
        }
        let mut live = self.clone();
        let end = *edges.last().expect("the run has an end");
        Some(TimeTable::build(
            first_mode,
            modes,
            slopes,
            &stretches,
            end,
            |t| {
                self.tanks_at(t, &mut live);
                let rigid = MassProperties {
                    mass: live.mass,
                    cg: live.cg,
                    inertia: live.inertia,
                };
                (live.modes.clone(), rigid)
            },
        ))
    }

    /// Brings `live` (a copy of this system) to time `t` through `table` (this system's time
    /// table): the tank modes and the rigid body, read back; `hint` is the caller's last
    /// interval.
    #[inline]
    pub fn tanks_from_table(&self, table: &TimeTable, t: f64, live: &mut System, hint: &mut usize) {
        let rigid = table.apply(t, &mut live.modes, hint);
        live.mass = rigid.mass;
        live.cg = rigid.cg;
        live.inertia = rigid.inertia;
    }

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
        if self.tanks.is_empty() {
            return TIME_SPACING;
        }
        let (burnt, rate) = (self.drain.burnt.at(t), self.drain.burnt.rate(t));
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
