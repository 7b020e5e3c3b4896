//! A 64-bit fingerprint of a terrain layer's data (FNV-1a, Fowler–Noll–Vo), so that a layer
//! rebuilt from its parameters (after `fmi2DeSerializeFMUstate`) can be checked to be the one a
//! state was saved with, without storing the data in the state. Not cryptographic: it detects a
//! changed file or generator, not a forgery.

const OFFSET_BASIS: u64 = 0xcbf2_9ce4_8422_2325;
const PRIME: u64 = 0x0100_0000_01b3;

/// FNV-1a over a sequence of 64-bit words (each as its 8 little-endian bytes).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Fingerprint(u64);

impl Fingerprint {
    pub fn new() -> Self {
        Fingerprint(OFFSET_BASIS)
    }

    pub fn word(self, word: u64) -> Self {
        Fingerprint(word.to_le_bytes().iter().fold(self.0, |hash, &byte| {
            (hash ^ u64::from(byte)).wrapping_mul(PRIME)
        }))
    }

    pub fn value(self) -> u64 {
        self.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv1a_reference_values() {
        // FNV-1a 64 of the empty input is the offset basis; of the 8 bytes "\0"×8 a published
        // chain of eight steps (checked here against the byte-wise definition).
        assert_eq!(Fingerprint::new().value(), 0xcbf2_9ce4_8422_2325);
        let by_bytes = [0u8; 8]
            .iter()
            .fold(OFFSET_BASIS, |h, &b| (h ^ u64::from(b)).wrapping_mul(PRIME));
        assert_eq!(Fingerprint::new().word(0).value(), by_bytes);
        assert_ne!(
            Fingerprint::new().word(1).value(),
            Fingerprint::new().word(2).value()
        );
    }
}
