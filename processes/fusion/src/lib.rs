//! # stance-fusion — `sensors/raw` → `state`
//!
//! The per-cycle logic of the fusion process, testable without processes: [`FusionStage`]
//! owns the model and the [`stance_estimate::Fusion`] filters, takes one raw sample, and
//! returns the `state` sample to publish — same `seq`, `origin_ns` and `stamp_ns` as the raw
//! sample, `publish_ns` set by the caller's clock. Fusion's clock is the measurement stamp
//! (`stamp_ns` · 1e−9 s, the simulated time in simulation), never the wall clock. The
//! phase variables come from the gait reference's domains, the tunables from `[fusion]`.
//!
//! The binary `stance-fusion` wires it to the transport: wake on the newest `sensors/raw`,
//! step, publish `state`, heartbeat. A cycle owner that restarts begins its stamps again:
//! after [`RESTART_AFTER`] samples in a row that do not advance, the filters start afresh
//! instead of rejecting the new run forever. [`FusionStage::step`] allocates nothing and never
//! outputs a non-finite number (fields whose validity bit is clear are zero).

use stance_config::FusionSettings;
use stance_estimate::{Fusion, FusionCounters, FusionSetupError};
use stance_gait::GaitReference;
use stance_model::Model;
use stance_msgs::{N_DOF, SensorsRaw, State, state_valid};

/// Consecutive samples whose stamp does not advance after which the cycle owner is taken to
/// have restarted (its clock and `seq` begin again) and the filters start afresh.
pub const RESTART_AFTER: u32 = 3;

/// The fusion stage of one process.
#[derive(Debug, Clone)]
pub struct FusionStage {
    model: Model<N_DOF>,
    fusion: Fusion,
    initial: Fusion,
    unusable: u64,
    stale_run: u32,
    restarts: u64,
    carried: FusionCounters,
}

impl FusionStage {
    /// Set-up: the model, the gait reference (its stance and swing phase variables) and the
    /// `[fusion]` tunables.
    pub fn new(
        model: Model<N_DOF>,
        gait: &GaitReference,
        settings: &FusionSettings,
    ) -> Result<Self, FusionSetupError> {
        let config = settings.config(*gait.stance.phase(), *gait.swing.phase());
        let fusion = Fusion::new(&model, config)?;
        Ok(Self {
            model,
            initial: fusion.clone(),
            fusion,
            unusable: 0,
            stale_run: 0,
            restarts: 0,
            carried: FusionCounters::default(),
        })
    }

    /// The model.
    pub fn model(&self) -> &Model<N_DOF> {
        &self.model
    }

    /// The filters' refusal counters since set-up (across restarts).
    pub fn counters(&self) -> FusionCounters {
        add(self.carried, self.fusion.counters())
    }

    /// The sole's tilt estimate (rad, toe up) and the strides used and refused for it.
    pub fn sole_tilt(&self) -> (f64, (u64, u64)) {
        self.fusion.sole_tilt()
    }

    /// Samples whose state lacks a bit a model-based controller needs
    /// ([`state_valid::FOR_CONTROL`]): the stage's "rejected inputs".
    pub fn unusable(&self) -> u64 {
        self.unusable
    }

    /// Times the filters started afresh after [`RESTART_AFTER`] samples in a row whose stamp
    /// did not advance (a restarted cycle owner).
    pub fn restarts(&self) -> u64 {
        self.restarts
    }

    /// One cycle: the state of `raw` at its measurement time, stamped `publish_ns`.
    /// Allocation-free, never panics, never outputs a non-finite number.
    pub fn step(&mut self, raw: &SensorsRaw, publish_ns: u64) -> State {
        let t = raw.header.stamp_ns as f64 * 1e-9;
        let rejected = self.fusion.counters().rejected_time;
        let mut state = self.fusion.step(&self.model, raw, t);
        if self.fusion.counters().rejected_time > rejected {
            self.stale_run += 1;
            if self.stale_run >= RESTART_AFTER {
                // The counters carry on: they count since the process started.
                self.carried = add(self.carried, self.fusion.counters());
                self.fusion = self.initial.clone();
                self.restarts += 1;
                self.stale_run = 0;
                state = self.fusion.step(&self.model, raw, t);
            }
        } else {
            self.stale_run = 0;
        }
        state.header.publish_ns = publish_ns;
        if !is_usable(&state) {
            self.unusable += 1;
        }
        state
    }
}

fn add(a: FusionCounters, b: FusionCounters) -> FusionCounters {
    FusionCounters {
        samples: a.samples + b.samples,
        rejected_time: a.rejected_time + b.rejected_time,
        gaps: a.gaps + b.gaps,
        invalid_joints: a.invalid_joints + b.invalid_joints,
        invalid_pitch: a.invalid_pitch + b.invalid_pitch,
        invalid_contact: a.invalid_contact + b.invalid_contact,
        invalid_load_cell: a.invalid_load_cell + b.invalid_load_cell,
        invalid_insole: a.invalid_insole + b.invalid_insole,
        flat_foot: a.flat_foot + b.flat_foot,
        joint_disagreements: a.joint_disagreements + b.joint_disagreements,
        domain_flickers: a.domain_flickers + b.domain_flickers,
        domain_held: a.domain_held + b.domain_held,
    }
}

/// Whether a state has every bit a model-based controller needs.
pub fn is_usable(state: &State) -> bool {
    state.valid & state_valid::FOR_CONTROL == state_valid::FOR_CONTROL
}
