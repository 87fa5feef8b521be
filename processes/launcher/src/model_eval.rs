//! `stance model eval`: the model terms of a URDF at one state, for users checking their own
//! URDF (and for tests). The model is generic over the chain length N = 3 + joints; the
//! command tries the supported sizes and uses the one the URDF has.

use std::path::PathBuf;
use std::process::ExitCode;

use stance_model::{Coords, Model, ModelError, TermFrames};

/// Arguments of `stance model eval`.
#[derive(Debug, clap::Args)]
pub struct EvalArgs {
    /// The URDF file.
    #[arg(long)]
    urdf: PathBuf,
    /// Generalised coordinates: base x (m), base z (m), base pitch (rad), then one angle (rad)
    /// per URDF joint.
    #[arg(long, num_args = 1.., allow_negative_numbers = true, required = true)]
    q: Vec<f64>,
    /// Generalised velocities, one per coordinate.
    #[arg(long, num_args = 1.., allow_negative_numbers = true, required = true)]
    qd: Vec<f64>,
    /// Print JSON (D, H, G, heel/toe/socket poses, Jacobians, J̇q̇).
    #[arg(long)]
    json: bool,
}

/// Entry point.
pub fn main(args: &EvalArgs) -> ExitCode {
    match eval(args) {
        Ok(text) => {
            println!("{text}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("stance model eval: {e:#}");
            ExitCode::from(1)
        }
    }
}

fn eval(args: &EvalArgs) -> anyhow::Result<String> {
    let text = std::fs::read_to_string(&args.urdf)
        .map_err(|e| anyhow::anyhow!("{}: cannot read the URDF: {e}", args.urdf.display()))?;
    macro_rules! try_n {
        ($($n:literal),+) => {
            $(
                match Model::<$n>::from_urdf_str(&text) {
                    Ok(model) => return eval_with::<$n>(&model, args),
                    Err(ModelError::WrongJointCount { .. }) => {}
                    Err(e) => anyhow::bail!("{}: {e}", args.urdf.display()),
                }
            )+
        };
    }
    try_n!(4, 5, 6, 7, 8, 9);
    anyhow::bail!(
        "{}: supported chains have 1 to 6 revolute joints below the planar base",
        args.urdf.display()
    )
}

fn eval_with<const N: usize>(model: &Model<N>, args: &EvalArgs) -> anyhow::Result<String> {
    let names = model.joint_names().join(", ");
    for (flag, v) in [("--q", &args.q), ("--qd", &args.qd)] {
        anyhow::ensure!(
            v.len() == N,
            "{flag}: expected {N} numbers ({names}), got {}",
            v.len()
        );
        anyhow::ensure!(
            v.iter().all(|x| x.is_finite()),
            "{flag}: every number must be finite"
        );
    }
    let frames =
        TermFrames::lookup(model).map_err(|e| anyhow::anyhow!("{}: {e}", args.urdf.display()))?;
    let q = Coords::<N>::from_column_slice(&args.q);
    let qd = Coords::<N>::from_column_slice(&args.qd);
    let terms = model
        .terms(&q, &qd, &frames)
        .map_err(|e| anyhow::anyhow!("evaluation failed: {e:?}"))?;
    if args.json {
        Ok(serde_json::to_string_pretty(&terms)?)
    } else {
        Ok(format!(
            "coordinates: {names}\nD(q) =\n{}\nH(q, q̇) = {}\nG(q) = {}\n(use --json for the Jacobians and J̇q̇)",
            terms.mass_matrix,
            terms.nonlinear_effects.transpose(),
            terms.gravity.transpose()
        ))
    }
}
