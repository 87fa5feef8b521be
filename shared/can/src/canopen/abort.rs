//! SDO abort codes (CiA 301, table "SDO abort codes").

/// Why an SDO transfer was aborted.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SdoAbortCode {
    /// 0x0503_0000: toggle bit not alternated.
    ToggleBit,
    /// 0x0504_0000: SDO protocol timed out.
    Timeout,
    /// 0x0504_0001: client/server command specifier not valid or unknown.
    InvalidCommand,
    /// 0x0504_0002: invalid block size (block mode only).
    InvalidBlockSize,
    /// 0x0504_0003: invalid sequence number (block mode only).
    InvalidSequence,
    /// 0x0504_0004: CRC error (block mode only).
    CrcError,
    /// 0x0504_0005: out of memory.
    OutOfMemory,
    /// 0x0601_0000: unsupported access to an object.
    UnsupportedAccess,
    /// 0x0601_0001: attempt to read a write-only object.
    WriteOnly,
    /// 0x0601_0002: attempt to write a read-only object.
    ReadOnly,
    /// 0x0602_0000: object does not exist in the object dictionary.
    NoObject,
    /// 0x0604_0041: object cannot be mapped to the PDO.
    CannotMap,
    /// 0x0604_0042: the number and length of the objects to be mapped would exceed the PDO length.
    PdoTooLong,
    /// 0x0604_0043: general parameter incompatibility.
    ParameterIncompatible,
    /// 0x0604_0047: general internal incompatibility in the device.
    InternalIncompatible,
    /// 0x0606_0000: access failed due to a hardware error.
    HardwareError,
    /// 0x0607_0010: data type does not match, length of service parameter does not match.
    LengthMismatch,
    /// 0x0607_0012: data type does not match, length of service parameter too high.
    LengthTooHigh,
    /// 0x0607_0013: data type does not match, length of service parameter too low.
    LengthTooLow,
    /// 0x0609_0011: sub-index does not exist.
    NoSubindex,
    /// 0x0609_0030: invalid value for parameter (value range exceeded, download only).
    ValueRange,
    /// 0x0609_0031: value of parameter written too high.
    ValueTooHigh,
    /// 0x0609_0032: value of parameter written too low.
    ValueTooLow,
    /// 0x0609_0036: maximum value is less than minimum value.
    MaxBelowMin,
    /// 0x060A_0023: resource not available: SDO connection.
    NoResource,
    /// 0x0800_0000: general error.
    General,
    /// 0x0800_0020: data cannot be transferred or stored to the application.
    CannotTransfer,
    /// 0x0800_0021: data cannot be transferred or stored because of local control.
    LocalControl,
    /// 0x0800_0022: data cannot be transferred or stored because of the present device state.
    DeviceState,
    /// 0x0800_0023: object dictionary dynamic generation fails or no dictionary is present.
    NoDictionary,
    /// 0x0800_0024: no data available.
    NoData,
    /// A code not in the table (often manufacturer specific).
    Other(u32),
}

const TABLE: [(u32, SdoAbortCode, &str); 31] = {
    use SdoAbortCode::*;
    [
        (0x0503_0000, ToggleBit, "toggle bit not alternated"),
        (0x0504_0000, Timeout, "SDO protocol timed out"),
        (
            0x0504_0001,
            InvalidCommand,
            "client/server command specifier not valid or unknown",
        ),
        (0x0504_0002, InvalidBlockSize, "invalid block size"),
        (0x0504_0003, InvalidSequence, "invalid sequence number"),
        (0x0504_0004, CrcError, "CRC error"),
        (0x0504_0005, OutOfMemory, "out of memory"),
        (
            0x0601_0000,
            UnsupportedAccess,
            "unsupported access to an object",
        ),
        (
            0x0601_0001,
            WriteOnly,
            "attempt to read a write-only object",
        ),
        (0x0601_0002, ReadOnly, "attempt to write a read-only object"),
        (
            0x0602_0000,
            NoObject,
            "object does not exist in the object dictionary",
        ),
        (0x0604_0041, CannotMap, "object cannot be mapped to the PDO"),
        (
            0x0604_0042,
            PdoTooLong,
            "mapped objects would exceed the PDO length",
        ),
        (
            0x0604_0043,
            ParameterIncompatible,
            "general parameter incompatibility",
        ),
        (
            0x0604_0047,
            InternalIncompatible,
            "general internal incompatibility in the device",
        ),
        (
            0x0606_0000,
            HardwareError,
            "access failed due to a hardware error",
        ),
        (
            0x0607_0010,
            LengthMismatch,
            "data type does not match, length of service parameter does not match",
        ),
        (
            0x0607_0012,
            LengthTooHigh,
            "data type does not match, length of service parameter too high",
        ),
        (
            0x0607_0013,
            LengthTooLow,
            "data type does not match, length of service parameter too low",
        ),
        (0x0609_0011, NoSubindex, "sub-index does not exist"),
        (
            0x0609_0030,
            ValueRange,
            "invalid value for parameter (value range exceeded)",
        ),
        (
            0x0609_0031,
            ValueTooHigh,
            "value of parameter written too high",
        ),
        (
            0x0609_0032,
            ValueTooLow,
            "value of parameter written too low",
        ),
        (
            0x0609_0036,
            MaxBelowMin,
            "maximum value is less than minimum value",
        ),
        (
            0x060A_0023,
            NoResource,
            "resource not available: SDO connection",
        ),
        (0x0800_0000, General, "general error"),
        (
            0x0800_0020,
            CannotTransfer,
            "data cannot be transferred or stored to the application",
        ),
        (
            0x0800_0021,
            LocalControl,
            "data cannot be transferred or stored because of local control",
        ),
        (
            0x0800_0022,
            DeviceState,
            "data cannot be transferred or stored because of the present device state",
        ),
        (
            0x0800_0023,
            NoDictionary,
            "object dictionary dynamic generation fails or no object dictionary is present",
        ),
        (0x0800_0024, NoData, "no data available"),
    ]
};

impl SdoAbortCode {
    /// The code's meaning, from its raw value.
    pub fn from_code(code: u32) -> Self {
        TABLE
            .iter()
            .find(|(c, _, _)| *c == code)
            .map_or(Self::Other(code), |(_, a, _)| *a)
    }

    /// The raw 32-bit code.
    pub fn code(self) -> u32 {
        match self {
            Self::Other(c) => c,
            known => TABLE
                .iter()
                .find(|(_, a, _)| *a == known)
                .map_or(0x0800_0000, |(c, _, _)| *c),
        }
    }

    /// What the code means, in the words of CiA 301.
    pub fn text(self) -> &'static str {
        match self {
            Self::Other(_) => "unknown (manufacturer-specific) abort code",
            known => TABLE
                .iter()
                .find(|(_, a, _)| *a == known)
                .map_or("general error", |(_, _, t)| t),
        }
    }
}

impl core::fmt::Display for SdoAbortCode {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "{:#010x}: {}", self.code(), self.text())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_round_trips() {
        for (c, a, t) in TABLE {
            assert_eq!(SdoAbortCode::from_code(c), a);
            assert_eq!(a.code(), c);
            assert_eq!(a.text(), t);
        }
        assert_eq!(
            SdoAbortCode::from_code(0x1234_5678),
            SdoAbortCode::Other(0x1234_5678)
        );
        assert_eq!(SdoAbortCode::Other(0x1234_5678).code(), 0x1234_5678);
    }
}
