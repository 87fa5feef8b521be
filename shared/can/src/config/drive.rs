//! The one builder of a drive from `[can.<joint>]`: its joint mapping and what its protocol
//! needs to talk to it (an MIT codec with the model's ranges, or a CANopen node id and the
//! encoder scaling). can-io, the emulated drives of `stance-plant` and `stance can` build
//! their drives here, so a new field or protocol is added once.

use stance_msgs::N_JOINTS;

use super::{CanConfig, CanJoint, DriveProtocol};
use crate::CodecError;
use crate::canopen::NodeId;
use crate::joint::{JOINT_NAMES, JointMap};
use crate::mit::{MitCodec, MitRanges, UnknownModel};

/// How to talk to one drive.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DriveSpec {
    /// An AK module in MIT mode: its id and the model's scaling ranges.
    Mit(MitCodec),
    /// A CiA 402 drive in cyclic synchronous torque.
    Cia402 {
        /// CANopen node id.
        node: NodeId,
        /// Position increments per drive shaft revolution (0x6064; 0x606C in increments/s).
        counts_per_rev: u32,
    },
}

/// One joint's drive as `[can.<joint>]` describes it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointDrive {
    /// The joint's name (`knee`, `ankle`).
    pub joint: &'static str,
    /// Joint ↔ drive coordinates.
    pub map: JointMap,
    /// The protocol side.
    pub spec: DriveSpec,
}

/// A `[can.<joint>]` that cannot make a drive. The config validation rejects every such
/// file with its line; these remain for sections built in code.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DriveSpecError {
    /// The MIT model name is not in the AK table.
    #[error("can.{joint}.model: {source}")]
    Model {
        /// Joint name.
        joint: &'static str,
        /// The codec's error.
        source: UnknownModel,
    },
    /// A CANopen node id outside 1..=127.
    #[error("can.{joint}.node_id: {source}")]
    NodeId {
        /// Joint name.
        joint: &'static str,
        /// The codec's error.
        source: CodecError,
    },
    /// A number of the section outside [`super::limits`].
    #[error("can.{joint}.{error}")]
    Limit {
        /// Joint name.
        joint: &'static str,
        /// The breach.
        error: stance_limits::LimitError,
    },
    /// A CiA 402 drive without its encoder scaling.
    #[error(
        "can.{joint}.counts_per_rev is missing (position increments per drive shaft revolution)"
    )]
    MissingCountsPerRev {
        /// Joint name.
        joint: &'static str,
    },
}

impl CanJoint {
    /// The joint ↔ drive mapping (gear ratio, direction, zero offset).
    pub fn map(&self) -> JointMap {
        JointMap {
            gear_ratio: self.gear_ratio,
            direction: self.direction,
            zero_offset: self.zero_offset,
        }
    }

    /// The drive of this section, named `joint` in errors.
    pub fn drive(&self, joint: &'static str) -> Result<JointDrive, DriveSpecError> {
        self.check_limits()
            .map_err(|error| DriveSpecError::Limit { joint, error })?;
        let spec = match self.protocol {
            DriveProtocol::Mit => {
                let ranges = MitRanges::for_model_name(self.model.as_deref().unwrap_or(""))
                    .map_err(|source| DriveSpecError::Model { joint, source })?;
                DriveSpec::Mit(MitCodec::new(self.node_id, ranges))
            }
            DriveProtocol::Cia402 => DriveSpec::Cia402 {
                node: NodeId::new(self.node_id)
                    .map_err(|source| DriveSpecError::NodeId { joint, source })?,
                counts_per_rev: self
                    .counts_per_rev
                    .ok_or(DriveSpecError::MissingCountsPerRev { joint })?,
            },
        };
        Ok(JointDrive {
            joint,
            map: self.map(),
            spec,
        })
    }
}

impl CanConfig {
    /// Knee and ankle drives, in [`JOINT_NAMES`] order.
    pub fn drives(&self) -> Result<[JointDrive; N_JOINTS], DriveSpecError> {
        Ok([
            self.joints[0].drive(JOINT_NAMES[0])?,
            self.joints[1].drive(JOINT_NAMES[1])?,
        ])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mit::AkModel;

    fn joint(protocol: DriveProtocol, node_id: u8) -> CanJoint {
        CanJoint {
            protocol,
            node_id,
            model: Some("AK10-9".into()),
            gear_ratio: 2.0,
            direction: -1.0,
            zero_offset: 0.25,
            torque_limit: 40.0,
            range: (-0.1, 2.0),
            max_temperature_c: 80.0,
            counts_per_rev: Some(4096),
        }
    }

    #[test]
    fn an_mit_section_gives_the_models_codec_and_the_mapping() {
        let d = joint(DriveProtocol::Mit, 3).drive("knee").unwrap();
        let ranges = MitRanges::for_model(AkModel::Ak10_9);
        assert_eq!(d.spec, DriveSpec::Mit(MitCodec::new(3, ranges)));
        assert_eq!(
            d.map,
            JointMap {
                gear_ratio: 2.0,
                direction: -1.0,
                zero_offset: 0.25
            }
        );
    }

    #[test]
    fn a_cia402_section_gives_the_node_and_its_scaling() {
        let d = joint(DriveProtocol::Cia402, 5).drive("ankle").unwrap();
        assert_eq!(
            d.spec,
            DriveSpec::Cia402 {
                node: NodeId::new(5).unwrap(),
                counts_per_rev: 4096
            }
        );
    }

    #[test]
    fn sections_that_cannot_make_a_drive_are_named() {
        let mut j = joint(DriveProtocol::Mit, 3);
        j.model = Some("AK99-1".into());
        let e = j.drive("knee").unwrap_err();
        assert!(matches!(e, DriveSpecError::Model { joint: "knee", .. }));
        assert!(
            e.to_string()
                .starts_with("can.knee.model: unknown AK motor model")
        );
        // A CANopen node id past 127 breaks the rule of the file.
        let e = joint(DriveProtocol::Cia402, 200)
            .drive("ankle")
            .unwrap_err();
        assert!(
            matches!(e, DriveSpecError::Limit { joint: "ankle", error } if error.field == "node_id"),
            "{e}"
        );
        assert_eq!(
            e.to_string(),
            "can.ankle.node_id = 200 is not allowed: 1..=127"
        );
        // More torque than the model gives through the gear ratio (65 N·m · 2).
        let mut j = joint(DriveProtocol::Mit, 3);
        j.torque_limit = 131.0;
        assert!(matches!(
            j.drive("knee").unwrap_err(),
            DriveSpecError::Limit { joint: "knee", error } if error.field == "torque_limit"
        ));
        j.torque_limit = 130.0;
        assert!(j.drive("knee").is_ok());
        let mut j = joint(DriveProtocol::Cia402, 5);
        j.counts_per_rev = None;
        assert_eq!(
            j.drive("ankle").unwrap_err(),
            DriveSpecError::MissingCountsPerRev { joint: "ankle" }
        );
    }
}
