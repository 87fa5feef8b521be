//! The whole estimation and control chain in one thread, in lockstep with the pure plant:
//! plant → sensors → fusion → force term → control law → plant. No processes, no clock:
//! what the process set computes, cycle for cycle, for tests that check behaviour (force
//! estimate against the truth, tracking per controller) quickly and deterministically, and
//! for the benches that time the chain's steps (`stance-controller-bench`). A library of its
//! own (it was `stance_tests::closed_loop`) so that the benches need not depend on the tests
//! crate (issue 15).

use stance_config::{FusionSettings, GaitSource, RunConfig, SimConfig};
use stance_control::law::{ControlLaw, LawConfig};
use stance_estimate::{
    Applied, Fusion, Reported, ResidualConfig, ResidualEstimator, ResidualSample, force_sample,
};
use stance_gait::{BuildOptions, GaitReference, build_from_gait_csv};
use stance_model::{Coords, Model, TermFrames};
use stance_msgs::{
    Actuation, ActuationSource, Command, ControllerDiag, Force, ForceSource, Header, N_DOF, Role,
    SimTruth, State,
};
use stance_plant::Plant;

/// The shipped leg.
pub const URDF: &str = include_str!("../../../config/model/prosthesis.urdf");
/// The shipped gait data.
pub const GAIT: &str = include_str!("../../../config/gait/winter_gait_angles.csv");
/// 1 kHz.
pub const PERIOD_NS: u64 = 1_000_000;

/// One cycle of the chain, as the processes would publish it.
#[derive(Debug, Clone, Copy)]
pub struct CycleRecord {
    /// Raw readings of cycle k.
    pub raw: stance_msgs::SensorsRaw,
    /// Fused state of cycle k.
    pub state: State,
    /// Force sample of cycle k (estimating k−1 for the residual method).
    pub force: Force,
    /// Command of cycle k.
    pub command: Command,
    /// Diagnostics of cycle k.
    pub diag: ControllerDiag,
    /// Truth of cycle k (state at t_k, forces over the first sub-step of cycle k).
    pub truth: SimTruth,
}

/// What the chain runs.
#[derive(Debug, Clone)]
pub struct ChainOptions {
    /// The plant.
    pub sim: SimConfig,
    /// The control law.
    pub law: LawConfig,
    /// The force source force-est publishes.
    pub force_source: ForceSource,
    /// What `exact-offset` adds to the exact force (N, N, N·m, N·m, N·m).
    pub force_offset: [f64; N_DOF],
    /// The residual estimator's window, fit, gap limits and model-side filter.
    pub residual: ResidualConfig,
    /// Feed the residual estimator the plant's true q, q̇ instead of the fused state (to
    /// separate the estimator from the state estimate it differences).
    pub residual_from_truth: bool,
    /// Fusion's tunables.
    pub fusion: FusionSettings,
    /// Fit options of the reference (fitted to the shipped gait table).
    pub gait: BuildOptions,
    /// Give the controller (and the residual) the plant's true q, q̇ in place of the fused
    /// ones, with τ re-evaluated on them (fusion's domain is kept): separates the control
    /// law from the state estimate.
    pub state_from_truth: bool,
    /// Cycles whose command reaches the cycle owner too late (a stalled controller). With
    /// any, every command goes through the owner's hold-then-safe gate (`hold_cycles`,
    /// `rearm_cycles`; safe = zero torque, as the direct plant does), from cycle 0 on, as in
    /// the process set; with none, every command is applied as sent.
    pub late_commands: Vec<std::ops::Range<u64>>,
    /// The gate's `[loop] hold_cycles` and `rearm_cycles`.
    pub hold_cycles: u32,
    /// See `hold_cycles`.
    pub rearm_cycles: u32,
    /// The owner reports what it applied in `sensors/raw` (as the process set's owners do);
    /// `false`: unreported, and the residual takes the command of k−1 as applied.
    pub report_applied: bool,
}

impl ChainOptions {
    /// The stance law `kind`'s chain with every other default: the plant of `sim`, the
    /// force source the kind needs, fusion's defaults, N = 1, the residual's model side
    /// filtered like the fused velocities (as the loader does by default).
    pub fn new(sim: SimConfig, law: LawConfig) -> Self {
        let fusion = FusionSettings::default();
        Self {
            sim,
            force_source: law.force_source(),
            force_offset: [0.0; N_DOF],
            law,
            residual: ResidualConfig {
                applied_cutoff_hz: Some(fusion.joints.velocity_cutoff_hz),
                ..ResidualConfig::default()
            },
            residual_from_truth: false,
            fusion,
            gait: BuildOptions::default(),
            state_from_truth: false,
            late_commands: Vec::new(),
            hold_cycles: 3,
            rearm_cycles: 10,
            report_applied: true,
        }
    }

    /// The chain a run configuration describes: its `[sim]`, `[controller]`, `[force]`,
    /// `[fusion]` and `[gait]` (which must be the shipped stride table, fitted with any
    /// options). The solver's wall-clock limit is removed, as `stance compare` does.
    pub fn from_run(run: &RunConfig) -> Result<Self, String> {
        let sim = run.sim.clone().ok_or("the configuration has no [sim]")?;
        let gait = match run.gait.as_ref().map(|g| &g.source) {
            Some(GaitSource::StrideTable { options, .. }) => *options,
            None => BuildOptions::default(),
            Some(GaitSource::Coefficients { .. }) => {
                return Err(
                    "the chain fits the shipped stride table; [gait] names a coefficients file"
                        .into(),
                );
            }
        };
        let mut law = run.controller.law;
        if let stance_qp::QpSettings::Tuned { max_iter, .. } = law.idclf.settings {
            law.idclf.settings = stance_qp::QpSettings::Tuned {
                max_iter,
                time_limit_s: f64::INFINITY,
            };
        }
        Ok(Self {
            sim,
            law,
            force_source: run.force.source,
            force_offset: run.force.offset,
            residual: run.force.residual,
            residual_from_truth: false,
            fusion: run.fusion,
            gait,
            state_from_truth: false,
            late_commands: Vec::new(),
            hold_cycles: run.loop_.hold_cycles,
            rearm_cycles: run.loop_.rearm_cycles,
            report_applied: true,
        })
    }
}

/// The chain's parts.
pub struct Chain {
    /// The plant.
    pub plant: Plant,
    model: Model<N_DOF>,
    frames: TermFrames,
    fusion: Fusion,
    residual: ResidualEstimator,
    law: ControlLaw,
    source: ForceSource,
    force_offset: [f64; N_DOF],
    residual_from_truth: bool,
    state_from_truth: bool,
    phases: [stance_gait::PhaseVariable; 2],
    last_command: Command,
    last_truth: SimTruth,
    /// The owner's gate, when commands can be late.
    gate: Option<(stance_rt::CommandGate<Command>, Vec<std::ops::Range<u64>>)>,
    report_applied: bool,
    /// What the owner applied during the last period, and the command behind it.
    applied: (Actuation, Option<Command>),
}

/// The reference fitted to the shipped gait data with default options.
pub fn reference() -> GaitReference {
    reference_with(&BuildOptions::default())
}

/// The reference fitted to the shipped gait data with `options`.
pub fn reference_with(options: &BuildOptions) -> GaitReference {
    build_from_gait_csv(GAIT, options).expect("gait fit").0
}

impl Chain {
    /// Builds everything from the shipped model and gait data.
    pub fn new(opts: &ChainOptions) -> Self {
        let model = Model::<N_DOF>::from_urdf_str(URDF).expect("model");
        let reference = reference_with(&opts.gait);
        let gait = stance_gait::data::parse_gait_csv(GAIT).expect("gait data");
        let plant =
            Plant::new(model.clone(), &gait, &reference, &opts.sim, PERIOD_NS).expect("plant");
        let frames = TermFrames::lookup(&model).expect("frames");
        let fusion_cfg = opts
            .fusion
            .config(*reference.stance.phase(), *reference.swing.phase());
        let fusion = Fusion::new(&model, fusion_cfg).expect("fusion");
        let residual = ResidualEstimator::new(opts.residual).expect("residual");
        let phases = [*reference.stance.phase(), *reference.swing.phase()];
        let law = ControlLaw::new(&model, reference, opts.law).expect("law");
        Self {
            plant,
            model,
            frames,
            fusion,
            residual,
            law,
            source: opts.force_source,
            force_offset: opts.force_offset,
            residual_from_truth: opts.residual_from_truth,
            state_from_truth: opts.state_from_truth,
            phases,
            last_command: Command::default(),
            last_truth: SimTruth::default(),
            gate: (!opts.late_commands.is_empty()).then(|| {
                (
                    stance_rt::CommandGate::new(opts.hold_cycles, opts.rearm_cycles),
                    opts.late_commands.clone(),
                )
            }),
            report_applied: opts.report_applied,
            applied: (Actuation::own(ActuationSource::Safe, [0.0; 2]), None),
        }
    }

    /// The control law.
    pub fn law(&self) -> &ControlLaw {
        &self.law
    }

    /// What fusion refused or ignored so far.
    pub fn fusion_counters(&self) -> stance_estimate::FusionCounters {
        self.fusion.counters()
    }

    /// The controller's model (its frame handles belong to the law).
    pub fn model(&self) -> &Model<N_DOF> {
        &self.model
    }

    /// Runs one cycle.
    pub fn step(&mut self) -> CycleRecord {
        self.try_step().expect("plant")
    }

    /// Runs one cycle; the plant's error if it fails (diverged, model rejected the state).
    pub fn try_step(&mut self) -> Result<CycleRecord, stance_plant::StepError> {
        let mut raw = self.plant.sense()?;
        if self.report_applied {
            raw.applied = self.applied.0;
        }
        let mut state = self
            .fusion
            .step(&self.model, &raw, raw.header.stamp_ns as f64 * 1e-9);
        if self.state_from_truth {
            let (q, qd) = self.plant.state();
            state.q = q.into();
            state.qd = qd.into();
            let phase = match state.domain() {
                Some(stance_msgs::Domain::Stance) => Some(&self.phases[0]),
                Some(stance_msgs::Domain::Swing) => Some(&self.phases[1]),
                _ => None,
            };
            if let Some(Ok(p)) = phase.map(|v| v.evaluate(q.as_slice(), qd.as_slice())) {
                state.tau = p.tau;
                state.tau_dot = p.tau_dot;
            }
        }
        let force = if self.residual_from_truth {
            let (q, qd) = self.plant.state();
            let mut truth_state = state;
            truth_state.q = q.into();
            truth_state.qd = qd.into();
            self.force(&truth_state)
        } else {
            self.force(&state)
        };
        let (command, diag) = self.law.step(&self.model, &state, Some(&force));
        let k = raw.header.seq;
        let decision = match self.gate.as_mut() {
            Some((gate, late)) => {
                let on_time = !late.iter().any(|r| r.contains(&k));
                gate.on_cycle(on_time.then_some(command))
            }
            None => stance_rt::GateDecision::Apply(command),
        };
        let (torque, report) = match decision {
            stance_rt::GateDecision::Apply(c) => {
                let (t, a) = self.plant.applies(Some((&c, ActuationSource::Command)));
                (t, (a, Some(c)))
            }
            stance_rt::GateDecision::Hold(c) => {
                let (t, a) = self.plant.applies(Some((&c, ActuationSource::Held)));
                (t, (a, Some(c)))
            }
            stance_rt::GateDecision::Safe => {
                let (t, a) = self.plant.applies(None);
                (t, (a, None))
            }
        };
        self.applied = report;
        let truth = *self.plant.step(torque)?;
        self.last_command = command;
        self.last_truth = truth;
        Ok(CycleRecord {
            raw,
            state,
            force,
            command,
            diag,
            truth,
        })
    }

    /// The force sample force-est would publish for `state` (k), from the command of k−1.
    fn force(&mut self, state: &State) -> Force {
        let mut header = Header::new(state.header.seq, state.header.origin_ns, Role::ForceEst);
        header.stamp_ns = state.header.stamp_ns;
        let k = state.header.seq;
        let mut f = match self.source {
            ForceSource::Estimated => {
                // The owner's report (state k's), as force-est reads it; unreported: the
                // command of k−1 as sent.
                let limits = self.plant.effort_limits();
                let applied = match Reported::of(&state.applied, self.applied.1.as_ref(), k, limits)
                {
                    Reported::Applied(a) => Some(a),
                    Reported::Unreported => Some(Applied {
                        torque: self.last_command.torque,
                        constraint: Coords::from(self.last_command.constraint_force),
                    }),
                    Reported::Unusable => None,
                };
                let est = ResidualSample::from_state(state)
                    .zip(applied)
                    .and_then(|(s, a)| self.residual.step(&self.model, &s, &a).ok().flatten());
                force_sample(
                    header,
                    k.saturating_sub(1),
                    est.as_ref().map(|e| &e.force),
                    est.map_or(0, |e| e.count as u32),
                    ForceSource::Estimated,
                )
            }
            ForceSource::Sensed => {
                let q = Coords::from(state.q);
                let f = stance_estimate::sensed_force(
                    &self.model,
                    self.frames.socket,
                    &q,
                    &state.socket_wrench,
                )
                .ok();
                force_sample(header, k, f.as_ref(), 1, ForceSource::Sensed)
            }
            ForceSource::Exact => {
                let f = Coords::from(self.last_truth.interaction_joint);
                force_sample(header, k.saturating_sub(1), Some(&f), 1, ForceSource::Exact)
            }
            ForceSource::ExactOffset => {
                let f = Coords::from(self.last_truth.interaction_joint)
                    + Coords::from(self.force_offset);
                force_sample(
                    header,
                    k.saturating_sub(1),
                    Some(&f),
                    1,
                    ForceSource::ExactOffset,
                )
            }
            ForceSource::None => force_sample(header, k, None, 0, ForceSource::None),
        };
        f.truth = self.last_truth.interaction_joint;
        f.truth_valid = u32::from(k > 0);
        f.truth_seq = k.saturating_sub(1);
        f
    }
}
