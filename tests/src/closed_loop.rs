//! The whole estimation and control chain in one thread, in lockstep with the pure plant:
//! plant → sensors → fusion → force term → control law → plant. No processes, no clock:
//! what the process set computes, cycle for cycle, for tests that check behaviour (force
//! estimate against the truth, tracking per controller) quickly and deterministically.

use stance_config::SimConfig;
use stance_control::law::{ControlLaw, LawConfig};
use stance_estimate::{
    Applied, Fusion, FusionConfig, ResidualConfig, ResidualEstimator, ResidualSample, force_sample,
};
use stance_gait::{BuildOptions, GaitReference, build_from_gait_csv};
use stance_model::{Coords, Model, TermFrames};
use stance_msgs::{
    Command, CommandMode, ControllerDiag, Force, ForceSource, Header, N_DOF, Role, SimTruth, State,
};
use stance_sim_plant::Plant;

/// The shipped leg.
pub const URDF: &str = include_str!("../../config/model/prosthesis.urdf");
/// The shipped gait data.
pub const GAIT: &str = include_str!("../../config/gait/winter_gait_angles.csv");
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
    /// Moving-average window of the residual estimate.
    pub window: usize,
    /// Feed the residual estimator the plant's true q, q̇ instead of the fused state (to
    /// separate the estimator from the state estimate it differences).
    pub residual_from_truth: bool,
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
    residual_from_truth: bool,
    last_command: Command,
    last_truth: SimTruth,
}

/// The reference fitted to the shipped gait data with default options.
pub fn reference() -> GaitReference {
    build_from_gait_csv(GAIT, &BuildOptions::default())
        .expect("gait fit")
        .0
}

impl Chain {
    /// Builds everything from the shipped model and gait data.
    pub fn new(opts: &ChainOptions) -> Self {
        let plant = Plant::from_texts(URDF, GAIT, &opts.sim, PERIOD_NS).expect("plant");
        let model = Model::<N_DOF>::from_urdf_str(URDF).expect("model");
        let frames = TermFrames::lookup(&model).expect("frames");
        let reference = reference();
        let fusion_cfg = FusionConfig::new(*reference.stance.phase(), *reference.swing.phase());
        let fusion = Fusion::new(&model, fusion_cfg).expect("fusion");
        let residual = ResidualEstimator::new(ResidualConfig {
            window: opts.window,
            // As the loader does: the model side lags like the filtered velocities.
            applied_cutoff_hz: Some(fusion_cfg.joints.velocity_cutoff_hz),
            ..ResidualConfig::default()
        })
        .expect("residual");
        let law = ControlLaw::new(&model, reference, opts.law).expect("law");
        Self {
            plant,
            model,
            frames,
            fusion,
            residual,
            law,
            source: opts.force_source,
            residual_from_truth: opts.residual_from_truth,
            last_command: Command::default(),
            last_truth: SimTruth::default(),
        }
    }

    /// The control law.
    pub fn law(&self) -> &ControlLaw {
        &self.law
    }

    /// The controller's model (its frame handles belong to the law).
    pub fn model(&self) -> &Model<N_DOF> {
        &self.model
    }

    /// Runs one cycle.
    pub fn step(&mut self) -> CycleRecord {
        let raw = self.plant.sense().expect("sense");
        let state = self
            .fusion
            .step(&self.model, &raw, raw.header.stamp_ns as f64 * 1e-9);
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
        let (_, qd) = self.plant.state();
        let torque = match command.mode() {
            Some(CommandMode::Torque) => command.torque,
            Some(CommandMode::Damping) => {
                [-command.damping[0] * qd[3], -command.damping[1] * qd[4]]
            }
            _ => [0.0; 2],
        };
        let truth = *self.plant.step(torque).expect("plant step");
        self.last_command = command;
        self.last_truth = truth;
        CycleRecord {
            raw,
            state,
            force,
            command,
            diag,
            truth,
        }
    }

    /// The force sample force-est would publish for `state` (k), from the command of k−1.
    fn force(&mut self, state: &State) -> Force {
        let mut header = Header::new(state.header.seq, state.header.origin_ns, Role::ForceEst);
        header.stamp_ns = state.header.stamp_ns;
        let k = state.header.seq;
        let mut f = match self.source {
            ForceSource::Estimated => {
                let applied = Applied {
                    torque: self.last_command.torque,
                    constraint: Coords::from(self.last_command.constraint_force),
                };
                let est = ResidualSample::from_state(state)
                    .and_then(|s| self.residual.step(&self.model, &s, &applied).ok().flatten());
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
            ForceSource::None => force_sample(header, k, None, 0, ForceSource::None),
        };
        f.truth = self.last_truth.interaction_joint;
        f.truth_valid = u32::from(k > 0);
        f.truth_seq = k.saturating_sub(1);
        f
    }
}
