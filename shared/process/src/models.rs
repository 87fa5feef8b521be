//! Loading what a run's configuration points at, at the I/O edge: the model's URDF
//! (`[model]`), the gait reference (`[gait]`) and the sensors' DBC file (`[can.sensors]`). Pure crates take text; these read the
//! files and say which file was wrong. Set-up only (they allocate).

use anyhow::{Context, anyhow};
use stance_config::{CanConfig, GaitSource, RunConfig};
use stance_gait::{GaitReference, build_from_gait_csv, file::load_gait_reference};
use stance_model::Model;
use stance_msgs::N_DOF;

/// Reads and parses the URDF of `[model]` (or `sim.model` without it). The error names the
/// file and what was wrong with it.
pub fn load_model(run: &RunConfig) -> anyhow::Result<Model<N_DOF>> {
    let Some(model) = &run.model else {
        return Err(anyhow!(
            "{}: no [model] section (and no [sim] whose model could serve): add [model] urdf = \"...\"",
            run.path.display()
        ));
    };
    let path = &model.urdf_path;
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("model.urdf: cannot read {}", path.display()))?;
    Model::<N_DOF>::from_urdf_str(&text)
        .with_context(|| format!("model.urdf: {} is not a usable model", path.display()))
}

/// Reads the gait reference of `[gait]` (or `sim.gait` without it): a stride table is
/// fitted with the configured options, a coefficients file is parsed and checked. The
/// error names the file.
pub fn load_gait(run: &RunConfig) -> anyhow::Result<GaitReference> {
    let Some(gait) = &run.gait else {
        return Err(anyhow!(
            "{}: no [gait] section (and no [sim] whose stride table could serve): add [gait] reference = \"...\"",
            run.path.display()
        ));
    };
    let path = gait.path();
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("gait.reference: cannot read {}", path.display()))?;
    match &gait.source {
        GaitSource::StrideTable { options, .. } => build_from_gait_csv(&text, options)
            .map(|(reference, _report)| reference)
            .with_context(|| {
                format!(
                    "gait.reference: cannot fit a reference to the stride table {}",
                    path.display()
                )
            }),
        GaitSource::Coefficients { .. } => load_gait_reference(&text).with_context(|| {
            format!(
                "gait.reference: {} is not a usable coefficients file",
                path.display()
            )
        }),
    }
}

/// The text of `[can.sensors]`'s DBC file, `None` when `[can]` has no sensors. The error
/// names the field and the file. (Parsing is the reader's: can-io's sensor set, the
/// emulated sensors, `stance can decode`.)
pub fn load_dbc(can: &CanConfig) -> anyhow::Result<Option<String>> {
    let Some(s) = &can.sensors else {
        return Ok(None);
    };
    std::fs::read_to_string(&s.dbc_path)
        .map(Some)
        .with_context(|| format!("can.sensors.dbc: cannot read {}", s.dbc_path.display()))
}
