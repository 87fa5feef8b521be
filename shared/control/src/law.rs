//! The control law of one cycle: fused state (+ force term) → command + diagnostics.
//!
//! Stance runs the configured stance law (PD or one of the ID-CLF-QP variants); swing runs
//! PD on the swing reference (with the configured ankle offset for toe clearance), in the
//! thigh's phase or, when the reference has one, its terminal clock after the knee's peak
//! (`stance_gait::terminal`, timed by the state's stamp), the knee through its landing
//! ([`crate::swing_landing`]: rate-bounded extension, braking to the end posture) unless
//! that is off; the switch is the fused domain.
//! What the law does with bad input:
//!
//! | input | command |
//! |---|---|
//! | joints, phase or domain invalid, or domain unknown | damping (safe) |
//! | QP needs the base and it is invalid | the fallback |
//! | the force term the variant needs is missing or invalid | the QP without a force term, flagged in `diag.force_source` |
//! | the QP fails (not solved, time limit, non-finite) | the fallback (PD, hold or damping), `diag.fallback = 1` |
//!
//! A command holding a non-finite number is never returned: it becomes damping.

use nalgebra::SVector;
use stance_gait::{Domain as GaitDomain, GaitReference, TerminalTimer};
use stance_model::{Model, TermFrames};
use stance_msgs::{
    Command, CommandMode, ControllerDiag, ControllerKind, Domain, Force, ForceSource, Header,
    QpStatus as WireQpStatus, Role, SafeReason, State, state_valid,
};
use stance_qp::QpStatus;

use crate::clf::ResClf;
use crate::idclf::{IdClfError, IdClfInput, IdClfQp, IdClfSetupError, IdClfSolution};
use crate::outputs::{OutputError, OutputState, evaluate_outputs, evaluate_outputs_at};
use crate::swing_landing::SwingLanding;
use crate::{N_DOF, N_OUT};

pub use crate::law_config::{Fallback, JointPd, LawConfig, LawSetupError, MAX_GROUND_ANGLE};

/// Counters of the law since start.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct LawCounters {
    /// Cycles stepped.
    pub cycles: u64,
    /// States rejected (invalid bits, non-finite): damping published.
    pub rejected_states: u64,
    /// Cycles the variant's force term was missing or invalid.
    pub force_missing: u64,
    /// QP failures answered by the fallback.
    pub qp_failures: u64,
}

/// The law with its references, frames and the QP built once.
pub struct ControlLaw {
    cfg: LawConfig,
    reference: GaitReference,
    frames: TermFrames,
    clf: ResClf<N_OUT, { 2 * N_OUT }>,
    qp: Option<IdClfQp>,
    last_torque: [f64; N_OUT],
    /// The last cycle published a held torque ([`Fallback::Hold`]): a second failure in a
    /// row gets the PD.
    held: bool,
    last_solution: Option<IdClfSolution>,
    counters: LawCounters,
    /// Swing's terminal clock (when the swing reference has one) and the fused domain
    /// cycle count it last saw, to start afresh at every new swing.
    swing_clock: TerminalTimer,
    swing_cycles: u32,
    /// The swing knee's landing and the knee angle it lands at (the swing reference at its
    /// end, rad).
    landing: SwingLanding,
    landing_end: f64,
}

impl ControlLaw {
    /// Builds the law. The QP (if the kind uses one) is set up at a mid-stance posture of the
    /// stance reference so Clarabel's scaling fits the cycles to come.
    pub fn new(
        model: &Model<N_DOF>,
        reference: GaitReference,
        cfg: LawConfig,
    ) -> Result<Self, LawSetupError> {
        if !(cfg.uses_qp() || cfg.kind == ControllerKind::Pd) {
            return Err(LawSetupError::Kind(cfg.kind));
        }
        cfg.check_limits()?;
        let landing_end = swing_end_knee(&reference)?;
        let frames = TermFrames::lookup(model)?;
        let q = nalgebra::SMatrix::<f64, 4, 4>::from_diagonal(&SVector::from(cfg.idclf.clf_q));
        let clf = ResClf::new(&q, cfg.idclf.epsilon, cfg.idclf.rate_bound)
            .map_err(IdClfSetupError::from)?;
        let qp = if cfg.uses_qp() {
            // id-clf-qp-ess with no ε̄ runs without the term: the "none" point of the
            // study's ε̄ sweep (the same force, no margin).
            let mut idclf = cfg.idclf;
            if cfg.kind != ControllerKind::IdClfQpEss {
                idclf.ess_eps_bar = None;
            }
            let (q, qd) = mid_stance(model, &reference)?;
            let terms = model
                .terms(&q, &qd, &frames)
                .map_err(|_| LawSetupError::SetupState("model terms"))?;
            let outputs = evaluate_outputs(&reference.stance, &q, &qd, &[0.0; N_OUT])
                .map_err(|_| LawSetupError::SetupState("outputs"))?;
            Some(IdClfQp::new(
                idclf,
                IdClfInput {
                    terms: &terms,
                    outputs: &outputs,
                    force: None,
                    ankle_torque: Some(0.0),
                },
            )?)
        } else {
            None
        };
        Ok(Self {
            cfg,
            reference,
            frames,
            clf,
            qp,
            last_torque: [0.0; N_OUT],
            held: false,
            swing_clock: TerminalTimer::default(),
            swing_cycles: 0,
            landing: SwingLanding::default(),
            landing_end,
            last_solution: None,
            counters: LawCounters::default(),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &LawConfig {
        &self.cfg
    }

    /// Counters since start.
    pub fn counters(&self) -> LawCounters {
        self.counters
    }

    /// The QP solution of the last cycle that ran one successfully (`None` otherwise).
    pub fn last_solution(&self) -> Option<&IdClfSolution> {
        self.last_solution.as_ref()
    }

    /// The QP, when the kind uses one.
    pub fn qp(&self) -> Option<&IdClfQp> {
        self.qp.as_ref()
    }

    /// One cycle. Never panics, never allocates (beyond Clarabel's solve), never returns a
    /// non-finite command.
    pub fn step(
        &mut self,
        model: &Model<N_DOF>,
        state: &State,
        force: Option<&Force>,
    ) -> (Command, ControllerDiag) {
        self.counters.cycles += 1;
        self.last_solution = None;
        let mut header = Header::new(state.header.seq, state.header.origin_ns, Role::Controller);
        header.stamp_ns = state.header.stamp_ns;
        let mut diag = ControllerDiag {
            header,
            domain: state.domain,
            qp_status: WireQpStatus::NotRun.to_raw(),
            external_force: [f64::NAN; N_DOF],
            torque_limit: self.cfg.idclf.torque_limit,
            ..ControllerDiag::default()
        };
        let mut cmd = Command {
            header,
            ..Command::default()
        };
        let needed = state_valid::JOINTS | state_valid::PHASE | state_valid::DOMAIN;
        if state.valid & needed != needed {
            diag.missing_state = needed & !state.valid;
            return self.safe(cmd, diag, SafeReason::StateInvalid);
        }
        // Fusion publishes no non-finite number (it clears the field's bit and zeroes it):
        // one here is a broken or forged state, whichever bits it carries.
        if !state.q.iter().chain(state.qd.iter()).all(|v| v.is_finite()) {
            return self.safe(cmd, diag, SafeReason::StateInvalid);
        }
        // The ground's angle moves the stance phase: one that fusion could not have published
        // (non-finite, beyond its ±0.5 rad bound) is a broken or forged state.
        if !(state.ground_angle.is_finite() && state.ground_angle.abs() <= MAX_GROUND_ANGLE) {
            return self.safe(cmd, diag, SafeReason::StateInvalid);
        }
        let domain = match state.domain() {
            Some(Domain::Stance) => GaitDomain::Stance,
            Some(Domain::Swing) => GaitDomain::Swing,
            _ => return self.safe(cmd, diag, SafeReason::DomainUnknown),
        };
        let t_s = state.header.stamp_ns as f64 * 1e-9;
        self.track_swing(domain, state.domain_cycles, t_s);
        let q = SVector::<f64, N_DOF>::from(state.q);
        let qd = SVector::<f64, N_DOF>::from(state.qd);
        let offset = match domain {
            GaitDomain::Swing => [0.0, self.cfg.swing_ankle_offset],
            GaitDomain::Stance => [0.0; N_OUT],
        };
        // The stance phase in the frame of the ground under the foot. On soft ground the
        // loaded heel sinks and tilts that frame ~0.01–0.02 rad; measured in the world, τ
        // then lags the human's stride by ~3 %, and the exact-force walk on sand made 12 heel
        // strikes for 8.3 with 1.35 % of its cycles at a torque limit (2026-12-17).
        let mut q_phase = q;
        if domain == GaitDomain::Stance {
            stance_gait::pitch_over_ground(q_phase.as_mut_slice(), state.ground_angle);
        }
        let Ok(out) = self.outputs(domain, t_s, &q_phase, &qd, &offset) else {
            return self.safe(cmd, diag, SafeReason::Outputs);
        };
        fill_outputs(&mut diag, &out);
        if let Ok(e) = self.clf.evaluate(&out.y, &out.y_dot) {
            diag.v = e.v;
            diag.bound = e.bound;
        }
        let qp_now = domain == GaitDomain::Stance
            && self.qp.is_some()
            && state.domain_cycles >= self.cfg.qp_after_cycles;
        let mut holding = false;
        let torque = if qp_now {
            diag.controller = self.cfg.kind.to_raw();
            match self.solve_stance(model, state, force, &q, &qd, &out, &mut diag) {
                Ok(sol) => {
                    cmd.constraint_force = sol.constraint_force.into();
                    diag.external_force = sol.external_force.into();
                    sol.torque
                }
                Err(status) => {
                    self.counters.qp_failures += 1;
                    diag.qp_status = status.to_raw();
                    diag.fallback = 1;
                    diag.controller = ControllerKind::Fallback.to_raw();
                    match self.cfg.fallback {
                        // One cycle: held again, it would repeat through the stance.
                        Fallback::Hold if !self.held => {
                            holding = true;
                            self.last_torque
                        }
                        Fallback::Hold | Fallback::Pd => pd(&self.cfg.stance_pd, &out),
                        Fallback::Damping => {
                            return self.safe(cmd, diag, SafeReason::QpFallback);
                        }
                    }
                }
            }
        } else {
            diag.controller = ControllerKind::Pd.to_raw();
            let gains = match domain {
                GaitDomain::Stance => &self.cfg.stance_pd,
                GaitDomain::Swing => &self.cfg.swing_pd,
            };
            pd(gains, &out)
        };
        let limit = self.cfg.idclf.torque_limit;
        cmd.torque = [
            torque[0].clamp(-limit[0], limit[0]),
            torque[1].clamp(-limit[1], limit[1]),
        ];
        cmd.mode = CommandMode::Torque.to_raw();
        cmd.controller = diag.controller;
        diag.torque = cmd.torque;
        if !cmd.is_finite() {
            return self.safe(cmd, diag, SafeReason::NonFinite);
        }
        self.last_torque = cmd.torque;
        self.held = holding;
        (cmd, diag)
    }

    /// The swing's bookkeeping (the terminal clock's and the landing's), before anything
    /// else can answer the cycle: a stance cycle may be a heel strike, a swing whose fused
    /// domain count starts over (or goes back) is a new swing.
    fn track_swing(&mut self, domain: GaitDomain, domain_cycles: u32, t_s: f64) {
        match domain {
            GaitDomain::Stance => {
                self.swing_clock.stance(t_s);
                self.swing_cycles = 0;
                self.landing.reset();
            }
            GaitDomain::Swing => {
                if domain_cycles <= 1 || domain_cycles < self.swing_cycles {
                    self.swing_clock.reset();
                    self.landing.reset();
                }
                self.swing_clock.swing();
                self.swing_cycles = domain_cycles;
            }
        }
    }

    /// The outputs of the domain's reference at time `t_s` (s). In swing with a terminal
    /// clock the phase is the thigh's until the handover, then the clock's.
    fn outputs(
        &mut self,
        domain: GaitDomain,
        t_s: f64,
        q: &SVector<f64, N_DOF>,
        qd: &SVector<f64, N_DOF>,
        offset: &[f64; N_OUT],
    ) -> Result<OutputState, OutputError> {
        let reference = self.reference.domain(domain);
        let mut phase = reference
            .phase()
            .evaluate(q.as_slice(), qd.as_slice())
            .map_err(|e| OutputError::Reference(e.into()))?;
        if let (GaitDomain::Swing, Some(clock)) = (domain, reference.terminal_clock()) {
            phase = self.swing_clock.phase(clock, t_s, phase);
        }
        let mut out = evaluate_outputs_at(reference, &phase, q, qd, offset)?;
        if let (GaitDomain::Swing, Some(cfg)) = (domain, self.cfg.swing_landing) {
            // The knee tracks the landing follower; y_d and ẏ_d stay the reference's (what
            // the diagnostics and the comparison score against).
            let (r, r_dot) = self.landing.step(
                &cfg,
                out.desired[0],
                out.desired_dot[0],
                self.landing_end,
                t_s,
            );
            out.y[0] += out.desired[0] - r;
            out.y_dot[0] += out.desired_dot[0] - r_dot;
        }
        Ok(out)
    }

    /// The safe command: joint damping, counted as a rejected state, with its reason.
    fn safe(
        &mut self,
        mut cmd: Command,
        mut diag: ControllerDiag,
        reason: SafeReason,
    ) -> (Command, ControllerDiag) {
        self.counters.rejected_states += 1;
        diag.safe_reason = reason.to_raw();
        cmd.torque = [0.0; N_OUT];
        cmd.constraint_force = [0.0; N_DOF];
        cmd.damping = self.cfg.safe_damping;
        cmd.mode = CommandMode::Damping.to_raw();
        cmd.controller = ControllerKind::Fallback.to_raw();
        diag.controller = cmd.controller;
        diag.fallback = 1;
        diag.torque = [0.0; N_OUT];
        if diag.qp_status == WireQpStatus::NotRun.to_raw() {
            diag.qp_status = WireQpStatus::InvalidInput.to_raw();
        }
        self.last_torque = [0.0; N_OUT];
        self.held = false;
        (cmd, diag)
    }

    #[allow(clippy::too_many_arguments)]
    fn solve_stance(
        &mut self,
        model: &Model<N_DOF>,
        state: &State,
        force: Option<&Force>,
        q: &SVector<f64, N_DOF>,
        qd: &SVector<f64, N_DOF>,
        out: &OutputState,
        diag: &mut ControllerDiag,
    ) -> Result<IdClfSolution, WireQpStatus> {
        if state.valid & state_valid::FOR_CONTROL != state_valid::FOR_CONTROL {
            return Err(WireQpStatus::InvalidInput);
        }
        let terms = model
            .terms(q, qd, &self.frames)
            .map_err(|_| WireQpStatus::InvalidInput)?;
        let wanted = self.cfg.force_source();
        let f = match wanted {
            ForceSource::None => None,
            _ => force
                .filter(|f| {
                    f.valid == 1
                        && f.source() == Some(wanted)
                        && f.joint_force.iter().all(|v| v.is_finite())
                })
                .map(|f| SVector::<f64, N_DOF>::from(f.joint_force)),
        };
        if wanted != ForceSource::None && f.is_none() {
            self.counters.force_missing += 1;
        }
        diag.force_source = if f.is_some() {
            wanted
        } else {
            ForceSource::None
        }
        .to_raw();
        let qp = self.qp.as_mut().ok_or(WireQpStatus::NotRun)?;
        // The ankle PD toward the stance reference's varying set point: the ankle torque of
        // the knee-only formulation (unused when the ankle is an output), clamped to the
        // ankle's limit as the command will be, so that the QP plans the knee for the ankle
        // torque the drive applies, not for one it never gets.
        let ankle_limit = self.cfg.idclf.torque_limit[1];
        let ankle_pd = pd(&self.cfg.stance_pd, out)[1].clamp(-ankle_limit, ankle_limit);
        let r = qp.solve(IdClfInput {
            terms: &terms,
            outputs: out,
            force: f.as_ref(),
            ankle_torque: Some(ankle_pd),
        });
        match r {
            Ok(sol) => {
                diag.qp_status = wire_status(sol.qp.status).to_raw();
                diag.iterations = sol.qp.iterations;
                diag.solve_ns = (sol.qp.solve_time_s * 1e9) as u64;
                diag.v = sol.v;
                diag.v_dot = sol.v_dot;
                diag.bound = sol.bound;
                diag.zeta = sol.zeta;
                self.last_solution = Some(sol);
                Ok(sol)
            }
            Err(IdClfError::NotSolved(res)) => {
                diag.iterations = res.iterations;
                diag.solve_ns = (res.solve_time_s.max(0.0) * 1e9) as u64;
                Err(wire_status(res.status))
            }
            Err(_) => Err(WireQpStatus::InvalidInput),
        }
    }
}

fn wire_status(s: QpStatus) -> WireQpStatus {
    match s {
        QpStatus::Solved => WireQpStatus::Solved,
        QpStatus::AlmostSolved => WireQpStatus::AlmostSolved,
        QpStatus::MaxIterations => WireQpStatus::MaxIterations,
        QpStatus::TimeLimit => WireQpStatus::TimeLimit,
        QpStatus::PrimalInfeasible | QpStatus::DualInfeasible => WireQpStatus::Infeasible,
        QpStatus::NumericalError | QpStatus::InsufficientProgress | QpStatus::Other => {
            WireQpStatus::NumericalError
        }
    }
}

/// u = −K_p y − K_d ẏ.
fn pd(g: &JointPd, out: &OutputState) -> [f64; N_OUT] {
    core::array::from_fn(|i| -g.kp[i] * out.y[i] - g.kd[i] * out.y_dot[i])
}

/// The swing reference's knee angle at the end of swing (rad): where the landing stops.
/// Evaluated as the cycle evaluates it (the knee is output row 0), without the ankle bump.
fn swing_end_knee(reference: &GaitReference) -> Result<f64, LawSetupError> {
    let end = reference.swing.tau_range().1;
    let phase = stance_gait::Phase {
        tau: end,
        tau_raw: end,
        ..stance_gait::Phase::default()
    };
    let zero = SVector::<f64, N_DOF>::zeros();
    evaluate_outputs_at(&reference.swing, &phase, &zero, &zero, &[0.0; N_OUT])
        .ok()
        .map(|out| out.desired[0])
        .filter(|y| y.is_finite())
        .ok_or(LawSetupError::SetupState("swing reference end"))
}

fn fill_outputs(diag: &mut ControllerDiag, out: &OutputState) {
    diag.y = out.y.into();
    diag.y_dot = out.y_dot.into();
    diag.desired = out.desired.into();
    diag.desired_dot = out.desired_dot.into();
    diag.tau = out.phase.tau;
}

/// A mid-stance posture on the stance reference (τ = 0.5 joint angles, thigh upright, foot
/// on the ground below the hip) at rest, for the QP's one-time scaling.
fn mid_stance(
    model: &Model<N_DOF>,
    reference: &GaitReference,
) -> Result<(SVector<f64, N_DOF>, SVector<f64, N_DOF>), LawSetupError> {
    let r = &reference.stance;
    let (a, b) = r.tau_range();
    let phase = stance_gait::Phase {
        tau: 0.5 * (a + b),
        tau_raw: 0.5 * (a + b),
        ..stance_gait::Phase::default()
    };
    let mut d = [stance_gait::DesiredOutput::default(); N_OUT];
    r.evaluate_at(&phase, &mut d)
        .map_err(|_| LawSetupError::SetupState("stance reference"))?;
    let mut q = SVector::<f64, N_DOF>::zeros();
    for (o, d) in r.outputs().iter().zip(d.iter()) {
        q[o.joint.index()] = d.y;
    }
    q[1] = 0.9;
    let _ = model;
    Ok((q, SVector::zeros()))
}
