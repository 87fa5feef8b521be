//! The crate's own CAN (FD) frame: a plain `Copy` value that codecs read and write.
//! Sockets (SocketCAN, the virtual bus) convert to and from it at the edge.

use crate::CodecError;

/// Largest standard (11-bit) identifier.
pub const MAX_STANDARD_ID: u32 = 0x7FF;
/// Largest extended (29-bit) identifier.
pub const MAX_EXTENDED_ID: u32 = 0x1FFF_FFFF;
/// Data lengths a CAN FD frame can carry (DLC 0–15).
pub const FD_LENGTHS: [usize; 16] = [0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64];

/// One CAN or CAN FD frame.
///
/// Invariants (kept by every constructor, so the fields are private): the identifier fits
/// its format; the length is ≤ 8 for a classic frame and one of [`FD_LENGTHS`] for an FD
/// frame; data bytes past the length are zero, so two equal frames compare equal.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CanFrame {
    id: u32,
    extended: bool,
    rtr: bool,
    error: bool,
    fd: bool,
    len: u8,
    data: [u8; 64],
}

impl CanFrame {
    /// A classic data frame with an 11-bit identifier.
    pub fn new_standard(id: u32, data: &[u8]) -> Result<Self, CodecError> {
        Self::from_parts(id, false, false, false, false, data)
    }

    /// A classic data frame with a 29-bit identifier.
    pub fn new_extended(id: u32, data: &[u8]) -> Result<Self, CodecError> {
        Self::from_parts(id, true, false, false, false, data)
    }

    /// A CAN FD data frame (`extended` selects the 29-bit identifier format).
    pub fn new_fd(id: u32, extended: bool, data: &[u8]) -> Result<Self, CodecError> {
        Self::from_parts(id, extended, false, false, true, data)
    }

    /// A classic remote (RTR) frame requesting `len` bytes (≤ 8).
    pub fn new_remote(id: u32, extended: bool, len: u8) -> Result<Self, CodecError> {
        if len > 8 {
            return Err(CodecError::LengthOutOfRange(usize::from(len)));
        }
        let mut f = Self::from_parts(id, extended, false, false, false, &[])?;
        f.rtr = true;
        f.len = len;
        Ok(f)
    }

    /// Any frame from its raw parts, as a socket back end receives it; checks every
    /// invariant and returns an error instead of building an impossible frame.
    pub fn from_parts(
        id: u32,
        extended: bool,
        rtr: bool,
        error: bool,
        fd: bool,
        data: &[u8],
    ) -> Result<Self, CodecError> {
        let max_id = if extended {
            MAX_EXTENDED_ID
        } else {
            MAX_STANDARD_ID
        };
        if id > max_id {
            return Err(CodecError::IdOutOfRange(id));
        }
        let n = data.len();
        let len_ok = if fd { FD_LENGTHS.contains(&n) } else { n <= 8 };
        if !len_ok {
            return Err(CodecError::LengthOutOfRange(n));
        }
        if fd && rtr {
            // CAN FD has no remote frames.
            return Err(CodecError::NotDataFrame);
        }
        let mut buf = [0u8; 64];
        // n ≤ 64 was checked above, so both ranges are in bounds.
        buf[..n].copy_from_slice(data);
        Ok(Self {
            id,
            extended,
            rtr,
            error,
            fd,
            len: n as u8,
            data: buf,
        })
    }

    /// A classic standard data frame from an id and bytes the caller knows are valid
    /// (id ≤ 0x7FF, ≤ 8 bytes): used where both come from validated values, so no
    /// error path is needed. Out-of-range inputs are masked / cut, never a panic.
    pub(crate) fn standard_known(id: u32, data: &[u8]) -> Self {
        debug_assert!(id <= MAX_STANDARD_ID && data.len() <= 8);
        let n = data.len().min(8);
        let mut buf = [0u8; 64];
        buf[..n].copy_from_slice(&data[..n]);
        Self {
            id: id & MAX_STANDARD_ID,
            extended: false,
            rtr: false,
            error: false,
            fd: false,
            len: n as u8,
            data: buf,
        }
    }

    /// The identifier (11 or 29 bits, without format flags).
    pub fn id(&self) -> u32 {
        self.id
    }

    /// True for a 29-bit identifier.
    pub fn is_extended(&self) -> bool {
        self.extended
    }

    /// True for a remote (RTR) frame.
    pub fn is_remote(&self) -> bool {
        self.rtr
    }

    /// True for an error frame.
    pub fn is_error(&self) -> bool {
        self.error
    }

    /// True for a CAN FD frame.
    pub fn is_fd(&self) -> bool {
        self.fd
    }

    /// Data length in bytes (for a remote frame: the length requested).
    pub fn len(&self) -> usize {
        usize::from(self.len)
    }

    /// True when the frame carries no data bytes.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The data bytes (empty for a remote frame).
    pub fn data(&self) -> &[u8] {
        if self.rtr {
            return &[];
        }
        self.data.get(..self.len()).unwrap_or(&[])
    }

    /// The data bytes of a data frame with an 11-bit id, or why it is not one.
    pub(crate) fn standard_data(&self) -> Result<&[u8], CodecError> {
        if self.rtr || self.error {
            return Err(CodecError::NotDataFrame);
        }
        if self.extended {
            return Err(CodecError::WrongIdFormat);
        }
        Ok(self.data())
    }

    /// Exactly `N` data bytes of a standard data frame.
    pub(crate) fn standard_array<const N: usize>(&self) -> Result<[u8; N], CodecError> {
        let d = self.standard_data()?;
        d.try_into().map_err(|_| CodecError::WrongLength {
            expected: N as u8,
            got: self.len,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_impossible_frames() {
        assert_eq!(
            CanFrame::new_standard(0x800, &[]),
            Err(CodecError::IdOutOfRange(0x800))
        );
        assert!(CanFrame::new_extended(0x1FFF_FFFF, &[]).is_ok());
        assert_eq!(
            CanFrame::new_standard(1, &[0; 9]),
            Err(CodecError::LengthOutOfRange(9))
        );
        assert_eq!(
            CanFrame::new_fd(1, false, &[0; 9]),
            Err(CodecError::LengthOutOfRange(9))
        );
        assert_eq!(
            CanFrame::new_fd(1, false, &[0; 12]).map(|f| f.len()),
            Ok(12)
        );
        assert_eq!(
            CanFrame::new_fd(1, false, &[0; 65]),
            Err(CodecError::LengthOutOfRange(65))
        );
    }

    #[test]
    fn remote_frame_has_no_data() {
        let f = CanFrame::new_remote(0x705, false, 1).unwrap();
        assert!(f.is_remote());
        assert_eq!(f.len(), 1);
        assert!(f.data().is_empty());
        assert_eq!(f.standard_data(), Err(CodecError::NotDataFrame));
    }
}
