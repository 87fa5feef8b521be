//! Bit layouts of DBC signals, done by byte windows (not bit by bit).
//!
//! - Intel (`@1`, little endian): `start` is the signal's least significant bit; frame
//!   bit `b` is bit `b % 8` of byte `b / 8`, and the signal is bits `start .. start+size`
//!   of the frame read as one little-endian integer.
//! - Motorola (`@0`, big endian): `start` is the signal's most significant bit in the
//!   same numbering. Renumbered MSB-first (`lin = 8·(b/8) + 7 − b%8`), the signal is the
//!   `size` consecutive bits from `lin(start)`, read as one big-endian integer.

/// Byte order of a signal.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Order {
    /// Intel, `@1`.
    Intel,
    /// Motorola, `@0`.
    Motorola,
}

/// Where a signal's bits are: a window of whole bytes and a shift within it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Placement {
    /// First byte of the window.
    pub first: usize,
    /// Last byte of the window (inclusive); ≤ first + 8.
    pub last: usize,
    /// Right shift of the signal within the window integer.
    pub shift: u32,
    /// Bits, 1–64.
    pub size: u32,
    /// Byte order of the window integer.
    pub order: Order,
}

impl Placement {
    /// The placement of a signal, or `None` if `size` is not 1–64 or `start` is past the
    /// 512 bits of a 64-byte frame. Bounds against a message's length are the caller's
    /// check, with [`Placement::last`].
    pub fn new(start: u32, size: u32, order: Order) -> Option<Self> {
        if !(1..=64).contains(&size) || start > 511 {
            return None;
        }
        match order {
            Order::Intel => {
                let end = start + size - 1;
                Some(Self {
                    first: (start / 8) as usize,
                    last: (end / 8) as usize,
                    shift: start % 8,
                    size,
                    order,
                })
            }
            Order::Motorola => {
                let msb = 8 * (start / 8) + 7 - start % 8;
                let end = msb + size - 1;
                Some(Self {
                    first: (msb / 8) as usize,
                    last: (end / 8) as usize,
                    shift: 7 - end % 8,
                    size,
                    order,
                })
            }
        }
    }

    fn mask(&self) -> u128 {
        (1u128 << self.size) - 1
    }

    /// Reads the window (≤ 9 bytes) as an integer; `None` if it lies beyond `data`.
    fn window(&self, data: &[u8]) -> Option<u128> {
        let bytes = data.get(self.first..=self.last)?;
        Some(match self.order {
            Order::Intel => bytes
                .iter()
                .rev()
                .fold(0u128, |acc, &b| acc << 8 | u128::from(b)),
            Order::Motorola => bytes.iter().fold(0u128, |acc, &b| acc << 8 | u128::from(b)),
        })
    }

    /// The raw (unsigned) signal value, or `None` if `data` is too short to hold it.
    pub fn extract(&self, data: &[u8]) -> Option<u64> {
        let w = self.window(data)?;
        Some(((w >> self.shift) & self.mask()) as u64)
    }

    /// Writes the low `size` bits of `raw` into `data`, leaving other bits alone.
    /// Returns `false` (and writes nothing) if `data` is too short.
    pub fn insert(&self, data: &mut [u8], raw: u64) -> bool {
        let Some(w) = self.window(data) else {
            return false;
        };
        let m = self.mask() << self.shift;
        let w = (w & !m) | ((u128::from(raw) << self.shift) & m);
        let Some(bytes) = data.get_mut(self.first..=self.last) else {
            return false;
        };
        let n = bytes.len();
        for (i, b) in bytes.iter_mut().enumerate() {
            let k = match self.order {
                Order::Intel => i,
                Order::Motorola => n - 1 - i,
            };
            *b = (w >> (8 * k)) as u8;
        }
        true
    }
}

/// Sign-extends the low `size` bits of `raw`.
pub fn sign_extend(raw: u64, size: u32) -> i64 {
    let s = 64 - size.clamp(1, 64);
    ((raw << s) as i64) >> s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn motorola_16_at_7_is_bytes_0_1() {
        let p = Placement::new(7, 16, Order::Motorola).unwrap();
        assert_eq!((p.first, p.last, p.shift), (0, 1, 0));
        assert_eq!(p.extract(&[0x12, 0x34]), Some(0x1234));
    }

    #[test]
    fn intel_16_at_0_is_bytes_0_1() {
        let p = Placement::new(0, 16, Order::Intel).unwrap();
        assert_eq!(p.extract(&[0x34, 0x12]), Some(0x1234));
        assert_eq!(p.extract(&[0x34]), None);
    }

    #[test]
    fn sign_extension() {
        assert_eq!(sign_extend(0xFFF, 12), -1);
        assert_eq!(sign_extend(0x7FF, 12), 2047);
        assert_eq!(sign_extend(0x800, 12), -2048);
        assert_eq!(sign_extend(u64::MAX, 64), -1);
    }
}
