//! The force source follows the controller: a stance law that needs a force term gets the
//! `[force] source` it needs. A run whose file (or `--set`) picks a controller kind with
//! another source would otherwise run the QP without a force term, silently (the controller
//! ignores a force of the wrong source): the launcher sets the source for the run and says
//! so, or refuses when the user set both and they disagree.

use stance_config::{Override, RunConfig};
use stance_msgs::ForceSource;

/// What to do about the run's force source.
#[derive(Debug, Clone, PartialEq)]
pub enum SourceFix {
    /// The source is the one the controller needs (or it needs none).
    Consistent,
    /// Add this override; the note says why.
    Set { set: Override, note: String },
}

/// Checks `config` (loaded with `overrides`) for a controller whose force source differs from
/// `[force] source`. An error when `overrides` set `force.source` themselves.
pub fn check(config: &RunConfig, overrides: &[Override]) -> Result<SourceFix, String> {
    let law = &config.controller.law;
    let needed = law.force_source();
    let have = config.force.source;
    if needed == ForceSource::None || needed == have {
        return Ok(SourceFix::Consistent);
    }
    let kind = law.kind.name();
    if needed == ForceSource::Exact && config.sim.is_none() {
        return Err(format!(
            "controller.kind = {kind} needs force.source = exact, the simulator's force, and {} has no [sim] section",
            config.path.display()
        ));
    }
    if overrides.iter().any(sets_force_source) {
        return Err(format!(
            "controller.kind = {kind} needs force.source = {}, but --set force.source={} was given: drop it or set {}",
            needed.name(),
            have.name(),
            needed.name()
        ));
    }
    let set = Override::parse(&format!("force.source={}", needed.name()))?;
    Ok(SourceFix::Set {
        set,
        note: format!(
            "controller.kind = {kind} needs force.source = {} ({} has {}): set for this run",
            needed.name(),
            config.path.display(),
            have.name()
        ),
    })
}

/// Whether an override sets `[force] source` (also as `force = { source = … }` or with
/// blanks around the dots, which the override parser accepts).
pub(crate) fn sets_force_source(o: &Override) -> bool {
    let parts: Vec<&str> = o.key.split('.').map(str::trim).collect();
    match parts.as_slice() {
        ["force", "source"] => true,
        ["force"] => o.value.get("source").is_some(),
        _ => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn o(text: &str) -> Override {
        Override::parse(text).unwrap()
    }

    #[test]
    fn every_spelling_of_the_force_source_counts_as_set() {
        assert!(sets_force_source(&o("force.source=sensed")));
        assert!(sets_force_source(&o("force. source=sensed")));
        assert!(sets_force_source(&o("force={source=\"sensed\"}")));
        assert!(!sets_force_source(&o("force.window=3")));
        assert!(!sets_force_source(&o("force={window=3}")));
        assert!(!sets_force_source(&o("controller.kind=pd")));
    }
}
