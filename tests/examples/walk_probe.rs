//! Development probe: walks the one-thread chain and prints walk figures against the truth.
//! cargo run --release -p stance-tests --example walk_probe -- <kind> <seconds> [terrain]

use stance_config::SimClock;
use stance_control::law::LawConfig;
use stance_msgs::{CommandMode, Domain};
use stance_tests::closed_loop::{Chain, ChainOptions};

fn hf_share(x: &[f64], cutoff_hz: f64) -> f64 {
    let n = x.len();
    let mean = x.iter().sum::<f64>() / n as f64;
    let (mut hi, mut total) = (0.0, 0.0);
    for k in 1..=n / 2 {
        let (mut re, mut im) = (0.0, 0.0);
        let w = -2.0 * std::f64::consts::PI * k as f64 / n as f64;
        let (mut c, mut s) = (1.0f64, 0.0f64);
        let (cw, sw) = (w.cos(), w.sin());
        for v in x {
            re += (v - mean) * c;
            im += (v - mean) * s;
            let c2 = c * cw - s * sw;
            s = c * sw + s * cw;
            c = c2;
        }
        let p = re * re + im * im;
        total += p;
        if k as f64 * 1000.0 / n as f64 > cutoff_hz {
            hi += p;
        }
    }
    hi / total
}

fn main() {
    let mut args = std::env::args().skip(1);
    let mut overrides = vec![stance_config::Override::parse("record.enabled=false").unwrap()];
    let mut secs = 12.0;
    let mut config = std::path::PathBuf::from("config/sim.toml");
    let mut csv = None;
    let mut truth = false;
    let mut residual_truth = false;
    while let Some(a) = args.next() {
        match a.as_str() {
            "--set" => {
                overrides.push(stance_config::Override::parse(&args.next().unwrap()).unwrap())
            }
            "--seconds" => secs = args.next().unwrap().parse().unwrap(),
            "--csv" => csv = args.next(),
            "--truth" => truth = true,
            "--residual-truth" => residual_truth = true,
            other => config = other.into(),
        }
    }
    let bins = stance_config::BinarySearch {
        dirs: vec!["/tmp/fakebins".into()],
    };
    let run = stance_config::load_with_overrides(&config, &bins, &overrides)
        .unwrap_or_else(|e| panic!("{e}"));
    let mut opts = ChainOptions::from_run(&run).unwrap();
    opts.sim.clock = SimClock::Lockstep;
    opts.state_from_truth = truth;
    opts.residual_from_truth = residual_truth;
    let kind = opts.law.kind;
    let terrain = opts.sim.terrain;
    let mut chain = Chain::new(&opts);
    let n = (secs * 1000.0) as usize;
    let warm = 2000;
    let mut recs = Vec::with_capacity(n);
    let mut feet = Vec::with_capacity(n);
    let heel = chain.plant.model().frame("heel").unwrap();
    let toe = chain.plant.model().frame("toe").unwrap();
    for _ in 0..n {
        let (q, _) = chain.plant.state();
        let hz = chain.plant.model().frame_pose(&q, heel).unwrap().z;
        let tz = chain.plant.model().frame_pose(&q, toe).unwrap().z;
        let hp = match chain.plant.human() {
            stance_sim_plant::human::Human::Walk(w) => match w.phase() {
                stance_sim_plant::human::WalkPhase::Stance { .. } => 1,
                _ => 2,
            },
            _ => 0,
        };
        feet.push((hz, tz, hp));
        match chain.try_step() {
            Ok(r) => recs.push(r),
            Err(e) => {
                println!("  plant failed at cycle {}: {e}", recs.len());
                break;
            }
        }
    }
    let n = recs.len();
    let r = &recs[warm.min(n)..];
    let mut hs = 0;
    let mut fused_hs = 0;
    let mut stance = 0;
    let mut limit = 0;
    let mut safe = 0;
    let mut verr = [0.0; 2];
    let mut berr = [0.0f64; 3];
    let mut bn = 0usize;
    let mut perr_max: f64 = 0.0;
    let mut perr_sq = 0.0;
    let mut trk = [[0.0; 2]; 2];
    let mut trk_n = [0usize; 2];
    let lim = LawConfig::default().idclf.torque_limit;
    for w in r.windows(2) {
        if w[0].truth.domain == Domain::Swing.to_raw()
            && w[1].truth.domain == Domain::Stance.to_raw()
        {
            hs += 1;
        }
        if w[0].state.domain == Domain::Swing.to_raw()
            && w[1].state.domain == Domain::Stance.to_raw()
        {
            fused_hs += 1;
        }
    }
    for c in r {
        let t = &c.truth;
        if t.domain == Domain::Stance.to_raw() {
            stance += 1;
        }
        if c.command.mode() != Some(CommandMode::Torque) {
            safe += 1;
        }
        if (0..2).any(|j| c.command.torque[j].abs() >= lim[j] - 1e-9) {
            limit += 1;
        }
        for j in 0..2 {
            verr[j] += (c.state.qd[3 + j] - t.qd[3 + j]).powi(2);
        }
        if t.domain == Domain::Stance.to_raw() && c.state.domain == Domain::Stance.to_raw() {
            for i in 0..3 {
                berr[i] += (c.state.qd[i] - t.qd[i]).powi(2);
            }
            bn += 1;
        }
        let pe = c.state.q[2] - t.q[2];
        perr_max = perr_max.max(pe.abs());
        perr_sq += pe * pe;
        let d = if t.domain == Domain::Stance.to_raw() {
            0
        } else {
            1
        };
        for j in 0..2 {
            trk[d][j] += (t.q[3 + j] - c.diag.desired[j]).powi(2);
        }
        trk_n[d] += 1;
    }
    let m = r.len() as f64;
    let av: Vec<f64> = r.iter().map(|c| c.truth.qd[4]).collect();
    let kv: Vec<f64> = r.iter().map(|c| c.truth.qd[3]).collect();
    let expected = (m / 1000.0) * chain.plant.human().config().cadence_spm / 120.0;
    println!("{kind} {terrain:?} {secs} s (warm-up 2 s)");
    if let stance_sim_plant::human::Human::Walk(w) = chain.plant.human() {
        println!("  stance advance {:.3} m", w.stance_advance());
    }
    println!("  true heel strikes {hs} (cadence implies {expected:.1}); fused {fused_hs}");
    println!("  true stance share {:.1} %", 100.0 * stance as f64 / m);
    println!(
        "  ankle vel power >40 Hz {:.1} %, knee {:.1} %",
        100.0 * hf_share(&av, 40.0),
        100.0 * hf_share(&kv, 40.0)
    );
    println!(
        "  fused vel RMS err knee {:.3}, ankle {:.3} rad/s",
        (verr[0] / m).sqrt(),
        (verr[1] / m).sqrt()
    );
    println!(
        "  stance base vel RMS err x {:.4} m/s, z {:.4} m/s, pitch rate {:.4} rad/s",
        (berr[0] / bn as f64).sqrt(),
        (berr[1] / bn as f64).sqrt(),
        (berr[2] / bn as f64).sqrt()
    );
    println!(
        "  fused pitch err max {:.4}, rms {:.4} rad",
        perr_max,
        (perr_sq / m).sqrt()
    );
    println!(
        "  torque at limit {:.2} % of cycles; not torque mode {safe}",
        100.0 * limit as f64 / m
    );
    for (d, name) in [(0, "stance"), (1, "swing")] {
        let k = trk_n[d].max(1) as f64;
        println!(
            "  true tracking {name}: knee {:.2}°, ankle {:.2}° ({} cycles)",
            (trk[d][0] / k).sqrt().to_degrees(),
            (trk[d][1] / k).sqrt().to_degrees(),
            trk_n[d]
        );
    }
    if let Some(path) = csv {
        use std::io::Write;
        let mut f = std::fs::File::create(path).unwrap();
        writeln!(f, "k,x,z,pitch,knee,ankle,xd,zd,pd,kd,ad,dom,fdom,tk,ta,dk,da,fx,fz,fm,grfz,fpitch,fkd,fad,heelz,toez,hphase,fxd,fzd").unwrap();
        for (c, ft) in recs.iter().zip(&feet) {
            let t = &c.truth;
            writeln!(f, "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}", t.header.seq, t.q[0], t.q[1], t.q[2], t.q[3], t.q[4], t.qd[0], t.qd[1], t.qd[2], t.qd[3], t.qd[4], t.domain, c.state.domain, c.command.torque[0], c.command.torque[1], c.diag.desired[0], c.diag.desired[1], t.interaction_wrench[0], t.interaction_wrench[1], t.interaction_wrench[2], t.ground_reaction[1], c.state.q[2], c.state.qd[3], c.state.qd[4], ft.0, ft.1, ft.2, c.state.qd[0], c.state.qd[1]).unwrap();
        }
    }
}
