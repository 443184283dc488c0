//! The stage kinds of the schedule (`run::schedule`): what one step of a stage is, and what happens
//! before, between and after its steps — [`Mechanical`] (explicit mechanical steps, stop at
//! equilibrium; with a servo, the platen's velocity set after every step from the largest unbalanced
//! force, `s ← clamp(s + gain·(1 − F/F_t), 0, 1)`, and the stage ended at the platen's displacement or,
//! with `drop_to`, past the peak of the platen's load), [`Thermal`] (thermal steps at their own stable step, the flow solved implicitly over
//! each where there is a network, the mechanics relaxed under the thermal strains every `relax_every`
//! steps, whenever a zone has warmed or cooled by `relax_temperature`, and at the end, with the
//! relaxations' own damping, `mechanics.relaxation_damping` and `relaxation_kinetic`) and [`Hydro`] (a
//! mechanical step, then the fluid flow over an interval of fluid time). The loop that steps them,
//! measures, records and checkpoints is [`super::schedule::run_stage`].

use super::cx::Cx;
use crate::domain::Reduction;
use crate::error::{Error, Failure, Result};
use crate::physics::{heat, loads, Unbalance};
use crate::scenario::{ServoSpec, StageSpec, Until};

/// A failure a stage kind kept from a step (steps return no error), reported with the stage's name.
/// Every subdomain meets it at the same step (the flow network's sub-steps and solves run alike on every
/// subdomain, their stable step is a reduction), so it is [`Error::Collective`].
fn take_failure(error: &mut Option<Failure>, stage: &StageSpec) -> Result<()> {
    match error.take() {
        Some(e) => Err(Error::Collective(format!("stage '{}': {e}", stage.name))),
        None => Ok(()),
    }
}

/// A kind of stage: what one step does, and what happens before, between and after the steps. The
/// schedule's loop ([`run_stage`]) does the rest.
pub(crate) trait StageStepper {
    /// Before the first step; `resumed` when continuing mid-stage from a checkpoint (state that the
    /// checkpoint holds, such as the thermal step, must then not be computed again).
    fn begin(&mut self, cx: &mut Cx, resumed: bool) -> Result<()>;
    /// Step `taken` (from 0) of the stage; with `measure`, this subdomain's part of the unbalance.
    fn step(&mut self, cx: &mut Cx, taken: u64, measure: bool) -> Unbalance;
    /// After step `taken` of `limit` (not after the last).
    fn between(&mut self, _cx: &mut Cx, _taken: u64, _limit: u64) -> Result<()> {
        Ok(())
    }
    /// After the last step.
    fn end(&mut self, _cx: &mut Cx) -> Result<()> {
        Ok(())
    }
    /// Whether the stage has reached an end of its own after the last step (a servo's displacement), and
    /// the word `summary.json` reports for it.
    fn finished(&self) -> Option<&'static str> {
        None
    }
    /// The ratio that ends an `until` stage, and the word `summary.json` reports for it.
    fn target(&self, cx: &Cx) -> (f64, &'static str);
    /// The steps of a stage that runs for `duration` seconds (after [`StageStepper::begin`]; `resumed` when
    /// continuing inside it, whose step the checkpoint holds).
    fn steps_for(&mut self, cx: &mut Cx, duration: f64, resumed: bool) -> Result<u64>;
}

/// `ceil(duration/dt)`, refused when it is not a sane count.
fn step_count(duration: f64, dt: f64, stage: &StageSpec) -> Result<u64> {
    let n = (duration / dt).ceil();
    if !(1.0..=1e12).contains(&n) {
        return Err(Error::Runtime(format!(
            "stage '{}': duration {duration:e} s at a step of {dt:e} s is {n:e} steps",
            stage.name
        )));
    }
    Ok(n as u64)
}

/// Mechanical steps, with the stage's servo if it has one.
pub(crate) struct Mechanical<'s> {
    stage: &'s StageSpec,
    servo: Option<Servo<'s>>,
}

/// A stage's servo at work (`scenario::ServoSpec`; its speed fraction is `Subdomain::servo.speed`).
struct Servo<'s> {
    spec: &'s ServoSpec,
    /// The group's index.
    group: usize,
    /// The group's mean displacement along the component after the last step (m).
    displacement: f64,
    /// The stage has reached `spec.displacement`.
    reached: bool,
    /// A measured step has found the platen's load below `drop_to` of the stage's peak: the stage ends.
    dropped: bool,
    /// A non-finite ratio met by the last step.
    error: Option<String>,
    /// Steps in a row with the platen at rest (`s = 0`), and at [`STALL`] of them where the largest
    /// unbalanced force was, how large, and the failure flags ever set ([`failure_marks`]): for the
    /// warning that the servo is stuck.
    at_rest: u64,
    stall: Option<([f64; 3], f64, f64)>,
}

/// Steps at rest after which a servo looks where its largest unbalanced force is; at twice as many, it
/// warns when that force has not fallen to half while no joint has failed further (a node that does not
/// settle, or a part nothing holds — not a failure running on, which holds the platen at rest with a
/// force that need not decay for thousands of steps: 2-3 times the bound in the 1 cm compression's drop,
/// 19 times in the 3 cm tension's, while sub-contacts go on softening, opening and slipping), saying
/// where the force is and whether it is where it was.
const STALL: u64 = 1000;

/// The failure flags ever set on the sub-contacts this subdomain owns (each flag of each sub-contact
/// once): it grows while a failure runs on.
fn failure_marks(sub: &crate::domain::Subdomain) -> f64 {
    let sc = &sub.sc;
    sc.state[..sc.n_owned].iter().map(|s| s.past.count_ones() as f64).sum()
}

impl<'s> Mechanical<'s> {
    pub(crate) fn new(stage: &'s StageSpec, model: &crate::model::Model) -> Self {
        let servo = stage.servo.as_ref().and_then(|spec| {
            let group = model.group(&spec.group)?;
            Some(Servo {
                spec,
                group,
                displacement: 0.0,
                reached: false,
                dropped: false,
                error: None,
                at_rest: 0,
                stall: None,
            })
        });
        Self { stage, servo }
    }
}

impl Servo<'_> {
    /// After a step: the largest unbalanced force (a maximum), the group's displacement and its reaction
    /// (exact sums) reduced over every subdomain, so the same on any split, then the speed fraction's
    /// update, the platen held at its new velocity and the peak load; `stage` names the stage in a warning.
    /// The drop below `drop_to` is looked for after `measured` steps only (every 10th of the stage and
    /// the recorded ones: the step that ends a stage writes a row, which needs a measured step), so that
    /// where a stage ends depends on nothing a checkpoint does not hold.
    fn update(&mut self, cx: &mut Cx, stage: &str, measured: bool) {
        let c = self.spec.axis();
        let (sum, n) = loads::group_displacement(cx.sh.model, cx.sub, &cx.groups, self.group, c);
        let sub = &*cx.sub;
        let largest = crate::physics::integrate::largest_unbalanced(&sub.gp, &sub.bodies, sub.settings.gravity);
        let mut r = Reduction { max: largest, ..Default::default() };
        r.sums[0] = sum;
        r.sums[1].add(n as f64);
        if self.spec.drop_to.is_some() {
            loads::group_reaction(sub, &cx.groups, self.group, c, &mut r.sums[2]);
        }
        // A NaN force would be lost by the maximum: flagged on its own.
        r.any = !largest.is_finite();
        cx.t.reduce(&mut r);
        if cx.t.failure().is_some() {
            return;
        }
        if r.any || !r.max.is_finite() {
            self.error = Some(format!("a non-finite unbalanced force at step {}: the model is unstable", cx.sub.step));
            return;
        }
        let count = r.sums[1].value();
        self.displacement = if count > 0.0 { r.sums[0].value() / count } else { 0.0 };
        self.reached = self.displacement * self.spec.velocity.signum() >= self.spec.displacement.abs();
        if let (Some(f), Some(above)) = (self.spec.drop_to, self.spec.drop_above) {
            // The load: the reaction against the platen's motion (compression pushed down, tension pulled
            // up: positive either way).
            let load = r.sums[2].value() * self.spec.velocity.signum();
            let servo = &mut cx.sub.servo;
            servo.peak = servo.peak.max(load);
            self.dropped = measured && servo.peak > above && load < f * servo.peak;
        }
        let gain = self.spec.gain.unwrap_or(ServoSpec::GAIN);
        let s = (cx.sub.servo.speed + gain * (1.0 - r.max / self.spec.force)).clamp(0.0, 1.0);
        cx.sub.servo.speed = s;
        loads::hold_component(cx.sub, &cx.groups, self.group, c, s * self.spec.velocity);
        // `s` is the same on every subdomain, so they all look (three reductions) at the same steps.
        self.at_rest = if s == 0.0 { self.at_rest + 1 } else { 0 };
        if self.at_rest == STALL || self.at_rest == 2 * STALL {
            let at = crate::physics::integrate::unbalanced_at(cx.sh.model, cx.sub, &mut *cx.t);
            let mut m = Reduction::default();
            m.sums[0].add(failure_marks(cx.sub));
            cx.t.reduce(&mut m);
            let marks = m.sums[0].value();
            match self.stall {
                Some((first, force, before))
                    if self.at_rest == 2 * STALL && r.max >= 0.5 * force && marks == before =>
                {
                    let same = if first == at { "stays at" } else { "is now at" };
                    if cx.sub.id == 0 && cx.sh.limit_warnings {
                        cx.progress.end_line();
                        eprintln!(
                            "warning: stage '{}': the servo has held its platen at rest for {} steps (step {}): the \
                             largest unbalanced force, {:.3e} N ({:.0}x the bound), does not decay and {same} the \
                             gridpoint at ({:.4}, {:.4}, {:.4}) m: a zone there that cannot settle, or a part that \
                             nothing holds? (`granite check` with the default model.min_dihedral names slivers; \
                             history quantity `unbalanced_at`)",
                            stage,
                            self.at_rest,
                            cx.sub.step,
                            r.max,
                            r.max / self.spec.force,
                            at[0],
                            at[1],
                            at[2]
                        );
                    }
                }
                _ => self.stall = Some((at, r.max, marks)),
            }
        }
    }
}

impl StageStepper for Mechanical<'_> {
    fn begin(&mut self, cx: &mut Cx, resumed: bool) -> Result<()> {
        let Some(sv) = &mut self.servo else {
            return Ok(());
        };
        // The group must move something: a servo on a group of no gridpoint would never end.
        let (sum, n) = loads::group_displacement(cx.sh.model, cx.sub, &cx.groups, sv.group, sv.spec.axis());
        let mut r = Reduction::default();
        (r.sums[0], r.sums[1]) = (sum, crate::domain::ExactSum::default());
        r.sums[1].add(n as f64);
        cx.t.reduce(&mut r);
        cx.check_peers()?;
        // Where the platen starts (a resumed stage: where the checkpoint left it), for the end's test.
        let count = r.sums[1].value();
        sv.displacement = if count > 0.0 { r.sums[0].value() / count } else { 0.0 };
        if count == 0.0 {
            return Err(Error::Runtime(format!(
                "stage '{}': the servo's group '{}' holds no gridpoint",
                self.stage.name, sv.spec.group
            )));
        }
        if !resumed {
            cx.sub.servo = crate::domain::ServoState::default();
        }
        // Resumed, the platen goes on at the checkpoint's speed (the loads replayed held it at rest).
        let v = cx.sub.servo.speed * sv.spec.velocity;
        loads::hold_component(cx.sub, &cx.groups, sv.group, sv.spec.axis(), v);
        Ok(())
    }
    fn step(&mut self, cx: &mut Cx, taken: u64, measure: bool) -> Unbalance {
        if cx.loads.ramping(taken) || (taken > 0 && cx.loads.ramping(taken - 1)) {
            loads::rebuild(cx.sh.model, cx.sub, &mut cx.loads, taken);
        }
        // The step that reaches the displacement ends the stage with a row, which needs a measured step:
        // measured are the steps that may reach it (two steps' travel short of it; measuring changes no bit).
        let ending = self.servo.as_ref().is_some_and(|sv| {
            let travel = 2.0 * (cx.sub.servo.speed * sv.spec.velocity).abs() * cx.sub.settings.dt;
            (sv.displacement * sv.spec.velocity.signum() + travel) >= sv.spec.displacement.abs()
        });
        let measured = measure || ending;
        let ub = crate::physics::step(cx.sub, &mut *cx.t, measured);
        if let Some(sv) = &mut self.servo {
            sv.update(cx, &self.stage.name, measured);
        }
        ub
    }
    fn between(&mut self, _cx: &mut Cx, _taken: u64, _limit: u64) -> Result<()> {
        self.servo_failed()
    }
    fn finished(&self) -> Option<&'static str> {
        self.servo.as_ref().and_then(|sv| if sv.reached { Some("displacement") } else { sv.dropped.then_some("drop") })
    }
    fn end(&mut self, cx: &mut Cx) -> Result<()> {
        self.servo_failed()?;
        let Some(sv) = &self.servo else {
            return Ok(());
        };
        // The platen stops where the stage ends, and stays held there; the next servo stage starts afresh.
        cx.sub.servo = crate::domain::ServoState::default();
        loads::hold_component(cx.sub, &cx.groups, sv.group, sv.spec.axis(), 0.0);
        if !sv.reached && !sv.dropped && cx.sub.id == 0 && cx.sh.limit_warnings {
            cx.progress.end_line();
            eprintln!(
                "warning: stage '{}' took its {} steps with the servo's platen at {:e} m of its {:e} m: the schedule \
                 goes on (raise `steps`, or the servo's `force` or `velocity`)",
                self.stage.name,
                self.stage.steps.unwrap_or(0),
                sv.displacement,
                sv.spec.displacement
            );
        }
        Ok(())
    }
    fn target(&self, cx: &Cx) -> (f64, &'static str) {
        (self.stage.ratio.unwrap_or(cx.sh.scenario.mechanics.equilibrium_ratio), "equilibrium")
    }
    fn steps_for(&mut self, cx: &mut Cx, duration: f64, _resumed: bool) -> Result<u64> {
        step_count(duration, cx.sub.settings.dt, self.stage)
    }
}

impl Mechanical<'_> {
    /// A servo's failure of the last step, reported with the stage's name.
    fn servo_failed(&mut self) -> Result<()> {
        match self.servo.as_mut().and_then(|sv| sv.error.take()) {
            // From a reduced force: every subdomain meets it at the same step.
            Some(e) => Err(Error::Collective(format!("stage '{}': {e}", self.stage.name))),
            None => Ok(()),
        }
    }
}

/// Unbalanced-force ratio each intermediate thermal-strain increment is relaxed to (the last one goes to
/// the stage's `relax_ratio`).
const INTERMEDIATE_RATIO: f64 = 1e-3;

/// Increments of a thermal strain whose largest zone stress change is `stress` (Pa) against the smallest
/// joint tensile strength `strength` (Pa, infinite without joints): a tenth of the strength per
/// increment, 1 to 1000.
pub(crate) fn thermal_increments(stress: f64, strength: f64) -> u64 {
    let n = (stress / (0.1 * strength)).ceil();
    if n.is_finite() {
        n.clamp(1.0, 1000.0) as u64
    } else {
        1
    }
}

/// Thermal steps (`physics::thermal_step`: in a model with a flow network the fluid first runs over each,
/// exchanging with the rock that the step then conducts), with the mechanics relaxed under the thermal
/// strains.
pub(crate) struct Thermal<'s>(pub &'s StageSpec, Option<Failure>);

impl<'s> Thermal<'s> {
    pub(crate) fn new(stage: &'s StageSpec) -> Self {
        Self(stage, None)
    }
    fn failed(&mut self) -> Result<()> {
        take_failure(&mut self.1, self.0)
    }

    /// The largest pending zone temperature change (K) over every subdomain (one reduction).
    fn pending_change(cx: &mut Cx) -> Result<f64> {
        let mut r = Reduction { max: heat::largest_pending_change(cx.sub), ..Default::default() };
        cx.t.reduce(&mut r);
        cx.check_peers()?;
        Ok(r.max)
    }

    /// Relaxes the mechanics under the pending thermal strain; `pending` is its largest zone change when
    /// the caller has reduced it already.
    fn relax_now(&self, cx: &mut Cx, pending: Option<f64>) -> Result<()> {
        let stage = self.0;
        if !stage.relax {
            return Ok(());
        }
        let n = match (stage.thermal_increments, stage.relax_temperature) {
            // A step that warmed a zone by more than twice `relax_temperature` (long implicit steps) has
            // its change entered in proportionally more increments, so that none exceeds what the given
            // count makes of a change just over the limit (at most 2·limit/n per increment).
            (Some(n), Some(limit)) => {
                let change = match pending {
                    Some(c) => c,
                    None => Self::pending_change(cx)?,
                };
                let times = (change / limit).floor();
                if times > 1.0 {
                    (n as f64 * times).min(1000.0) as u64
                } else {
                    n
                }
            }
            (Some(n), None) => n,
            (None, _) => {
                let change = match pending {
                    Some(c) => c,
                    None => Self::pending_change(cx)?,
                };
                let s = &cx.sub.settings;
                let stress = 3.0 * s.elastic.bulk * s.thermal.expansion * change;
                let strength =
                    cx.sub.laws.iter().map(|l| l.tension()).filter(|&t| t > 0.0).fold(f64::INFINITY, f64::min);
                thermal_increments(stress, strength)
            }
        };
        let mechanics = &cx.sh.scenario.mechanics;
        let target = stage.relax_ratio.unwrap_or(mechanics.equilibrium_ratio);
        let damping = cx.sub.settings.damping;
        cx.sub.settings.damping = mechanics.relaxation_damping.unwrap_or(damping);
        cx.sub.settings.kinetic_relaxation = mechanics.relaxation_kinetic;
        let relaxed = self.relax_increments(cx, n, target);
        cx.sub.settings.damping = damping;
        cx.sub.settings.kinetic_relaxation = false;
        cx.sub.settings.reset_velocities = false;
        relaxed?;
        cx.row(stage)
    }

    /// The pending thermal strain entered in `n` increments, each relaxed (the last to `target`).
    fn relax_increments(&self, cx: &mut Cx, n: u64, target: f64) -> Result<()> {
        let stage = self.0;
        for parts in (1..=n).rev() {
            heat::apply_thermal_strain(cx.sub, &mut *cx.t, parts);
            // An intermediate increment needs its transient damped, not a converged equilibrium.
            let ratio = if parts > 1 { target.max(INTERMEDIATE_RATIO) } else { target };
            let (_, reached) = cx.relax(ratio, stage.relax_max_steps.unwrap_or(1_000_000))?;
            if reached.is_nan() || reached >= ratio {
                cx.unconverged += 1;
            }
        }
        Ok(())
    }
}

impl StageStepper for Thermal<'_> {
    /// The stable thermal step, reduced over subdomains (capacity scaling if enabled).
    fn begin(&mut self, cx: &mut Cx, resumed: bool) -> Result<()> {
        // An implicit solve leaves a residual heat flow of up to its tolerance: a stage run to a steady
        // ratio solves to a tenth of that ratio, or the ratio would never be reached.
        let spec = cx.sh.model.heat_solver;
        // RKL2: the stage count follows from the stage's final step, at its first step (resumed or not).
        cx.sub.settings.rkl_stages = 0;
        cx.sub.settings.heat_solver.tolerance = match self.0.until {
            Some(Until::Steady) => spec.tolerance.min(0.1 * self.target(cx).0),
            _ => spec.tolerance,
        };
        if resumed {
            // The checkpoint holds this stage's thermal step and the capacities scaled for it.
            return Ok(());
        }
        cx.ratio = f64::NAN;
        let dt = heat::stage_thermal_step(cx.sub, &mut *cx.t);
        cx.check_peers()?;
        let Some(dt) = dt else {
            return Err(Error::Runtime(format!(
                "stage '{}': nothing conducts heat (no deformable block, or rock.conductivity = 0)",
                self.0.name
            )));
        };
        cx.sub.settings.dt_th = dt;
        Ok(())
    }
    fn step(&mut self, cx: &mut Cx, _taken: u64, measure: bool) -> Unbalance {
        let (ub, result) = crate::physics::thermal_step(cx.sub, &mut *cx.t, measure);
        if let Err(e) = result {
            self.1 = Some(e);
        }
        ub
    }
    fn between(&mut self, cx: &mut Cx, taken: u64, _limit: u64) -> Result<()> {
        self.failed()?;
        if self.0.relax_every.is_some_and(|every| taken.is_multiple_of(every)) {
            return self.relax_now(cx, None);
        }
        match self.0.relax_temperature {
            Some(limit) => {
                let change = Self::pending_change(cx)?;
                if change >= limit {
                    self.relax_now(cx, Some(change))
                } else {
                    Ok(())
                }
            }
            None => Ok(()),
        }
    }
    fn end(&mut self, cx: &mut Cx) -> Result<()> {
        self.failed()?;
        self.relax_now(cx, None)
    }
    fn target(&self, cx: &Cx) -> (f64, &'static str) {
        (self.0.ratio.unwrap_or(cx.sh.scenario.thermal.steady_ratio), "steady")
    }
    /// Whole steps of at most the stable thermal step: the step is shortened to `duration/n`, so that the
    /// stage ends exactly at its duration (a resumed stage has that step already).
    fn steps_for(&mut self, cx: &mut Cx, duration: f64, resumed: bool) -> Result<u64> {
        if resumed {
            // The checkpoint's step is duration/n already: n is its ratio, rounded (never ceil of n + ε).
            return Ok((duration / cx.sub.settings.dt_th).round() as u64);
        }
        let n = step_count(duration, cx.sub.settings.dt_th, self.0)?;
        cx.sub.settings.dt_th = duration / n as f64;
        Ok(n)
    }
}

/// Coupled hydro-mechanical steps (`physics::hydro_step`): a mechanical step with the fluid pressures on
/// the joints, then the flow over the interval, then the contact forces rebuilt with the new pressures.
pub(crate) struct Hydro<'s> {
    stage: &'s StageSpec,
    /// Fluid time per step (s): `flow_interval`, or `duration/n` for a duration stage.
    interval: f64,
    /// A flow failure of the last step, reported after it.
    error: Option<Failure>,
}

impl<'s> Hydro<'s> {
    pub(crate) fn new(stage: &'s StageSpec) -> Self {
        Self { stage, interval: stage.flow_interval.unwrap_or(0.0), error: None }
    }
    fn failed(&mut self) -> Result<()> {
        take_failure(&mut self.error, self.stage)
    }
}

impl StageStepper for Hydro<'_> {
    fn begin(&mut self, cx: &mut Cx, _resumed: bool) -> Result<()> {
        if cx.sh.model.flow.pos.is_empty() {
            return Err(Error::Runtime(format!(
                "stage '{}' is hydro but no joint carries fluid (set `flow = true` on a joint)",
                self.stage.name
            )));
        }
        Ok(())
    }
    fn step(&mut self, cx: &mut Cx, _taken: u64, measure: bool) -> Unbalance {
        let (ub, result) = crate::physics::hydro_step(cx.sub, &mut *cx.t, self.interval, measure);
        if let Err(e) = result {
            self.error = Some(e);
        }
        ub
    }
    fn between(&mut self, _cx: &mut Cx, _taken: u64, _limit: u64) -> Result<()> {
        self.failed()
    }
    fn end(&mut self, _cx: &mut Cx) -> Result<()> {
        self.failed()
    }
    fn target(&self, cx: &Cx) -> (f64, &'static str) {
        (self.stage.ratio.unwrap_or(cx.sh.scenario.mechanics.equilibrium_ratio), "equilibrium")
    }
    /// Whole intervals of at most `flow_interval`: the interval is shortened to `duration/n`.
    fn steps_for(&mut self, _cx: &mut Cx, duration: f64, _resumed: bool) -> Result<u64> {
        let n = step_count(duration, self.interval, self.stage)?;
        self.interval = duration / n as f64;
        Ok(n)
    }
}
